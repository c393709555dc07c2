"""gyrowheel._numba_cache: numba checks only a cached function's own file, so a change in a
compiled source it calls must remove the stale caches (it did not: the models' cached solve
inlines integrate/dop853_loop.py)."""

from gyrowheel import _numba_cache as nc


def test_a_changed_compiled_source_removes_every_cache_and_an_unchanged_one_keeps_them(tmp_path, monkeypatch):
    root = tmp_path / "pkg"
    (root / "a" / "__pycache__").mkdir(parents=True)
    src = root / "a" / "loop.py"
    src.write_text("import numba\n")
    (root / "plain.py").write_text("x = 1\n")  # not compiled: not in the stamp
    monkeypatch.setattr(nc, "ROOT", root)
    monkeypatch.setattr(nc, "STAMP", root / "__pycache__" / "numba-sources.sha256")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    cache = root / "a" / "__pycache__" / "model.solve-1.py311.nbi"
    cache.write_text("old")
    assert nc.guard() is True and not cache.exists()  # no stamp yet: caches of unknown sources go
    cache.write_text("fresh")
    (root / "plain.py").write_text("x = 2\n")
    assert nc.guard() is False and cache.exists()  # nothing compiled changed
    src.write_text("import numba\n# edited\n")
    assert nc.guard() is True and not cache.exists()


def test_a_numba_cache_dir_is_guarded_too_and_only_the_packages_folders_in_it(tmp_path, monkeypatch):
    """With NUMBA_CACHE_DIR (a cache shared by CI jobs or Dask workers) the caches live there, one
    folder per source folder (numba's naming): a changed source removes this package's, no other's."""
    root = tmp_path / "pkg"
    (root / "a").mkdir(parents=True)
    src = root / "a" / "loop.py"
    src.write_text("import numba\n")
    shared = tmp_path / "shared"
    monkeypatch.setattr(nc, "ROOT", root)
    monkeypatch.setattr(nc, "STAMP", root / "__pycache__" / "numba-sources.sha256")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(shared))
    mine = nc.user_cache_folder(shared, root / "a")
    assert mine.name.startswith("a_") and len(mine.name) == 2 + 40
    other = shared / "elsewhere_0123"
    for d in (mine, other):
        d.mkdir(parents=True)
        (d / "f-1.py311.nbi").write_text("old")
    assert nc.guard() is True and not (mine / "f-1.py311.nbi").exists()
    assert (other / "f-1.py311.nbi").exists()  # another project's cache in the shared folder
    stamp, folders = nc.locations()
    assert stamp.parent == shared and stamp.is_file() and folders == [mine]
    (mine / "f-1.py311.nbi").write_text("fresh")
    assert nc.guard() is False and (mine / "f-1.py311.nbi").exists()
    src.write_text("import numba\n# edited\n")
    assert nc.guard() is True and not (mine / "f-1.py311.nbi").exists()
