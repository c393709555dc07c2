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
    cache = root / "a" / "__pycache__" / "model.solve-1.py311.nbi"
    cache.write_text("old")
    assert nc.guard() is True and not cache.exists()  # no stamp yet: caches of unknown sources go
    cache.write_text("fresh")
    (root / "plain.py").write_text("x = 2\n")
    assert nc.guard() is False and cache.exists()  # nothing compiled changed
    src.write_text("import numba\n# edited\n")
    assert nc.guard() is True and not cache.exists()
