"""Output paths: parents only on request, the umask's file mode, nothing half-written, and a
compare folder made consistent with the run that wrote it."""

from __future__ import annotations

import os
import stat

import pytest

from conftest import require_engine
from gyrowheel.cli import main
from gyrowheel.trajectory import OutputPathError, file_mode, write_atomic


def _cli(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, [ln for ln in cap.err.splitlines() if ln.strip()]


def test_write_atomic_needs_the_folder(tmp_path):
    target = tmp_path / "no" / "such" / "x.txt"
    with pytest.raises(OutputPathError, match="does not exist"):
        write_atomic(target, "x")
    assert not (tmp_path / "no").exists()
    assert write_atomic(target, "x", parents=True).read_text() == "x"


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_umasks_mode(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        assert file_mode() == mode
        p = write_atomic(tmp_path / "f.txt", "hello")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == mode
    assert [x.name for x in tmp_path.iterdir()] == ["f.txt"]  # no temporary left


def test_simulate_out_in_missing_folder(tmp_path, capsys):
    out = tmp_path / "nonexistent" / "dir" / "x.csv"
    rc, _, err = _cli(capsys, "simulate", "--scenario", "paper_robot", "--duration", "0.05", "--out", str(out),
                      "--quiet")
    assert rc == 2 and len(err) == 1 and "does not exist" in err[0] and "--parents" in err[0]
    assert not (tmp_path / "nonexistent").exists()
    rc, _, _ = _cli(capsys, "simulate", "--scenario", "paper_robot", "--duration", "0.05", "--out", str(out),
                    "--quiet", "--parents")
    assert rc == 0 and out.is_file()


def test_existing_output_is_kept_when_a_run_is_refused(tmp_path, capsys):
    out = tmp_path / "x.csv"
    out.write_text("earlier result\n")
    rc, _, err = _cli(capsys, "simulate", "--scenario", "paper_robot", "--out", str(out), "--quiet",
                      "--set", "rtol=-1")
    assert rc == 2 and len(err) == 1
    assert out.read_text() == "earlier result\n"
    rc, _, _ = _cli(capsys, "simulate", "--scenario", "paper_robot", "--duration", "0.05", "--out", str(out),
                    "--quiet")
    assert rc == 0 and out.read_text().startswith("# gyrowheel-trajectory ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]


def test_compare_out_needs_its_parent(tmp_path, capsys):
    out = tmp_path / "a" / "b"
    rc, _, err = _cli(capsys, "compare", "--scenario", "paper_robot", "--engines", "kane", "--duration", "0.05",
                      "--repeats", "1", "--out", str(out), "--quiet")
    assert rc == 2 and len(err) == 1 and "--parents" in err[0] and not (tmp_path / "a").exists()


def test_compare_folder_made_consistent(tmp_path, capsys):
    """A rerun removes what the earlier compare there wrote and this one did not (its manifest),
    and nothing else: a user's own files in the folder stay (issue 17, item 6)."""
    require_engine("mujoco")
    out = tmp_path / "cmp"
    rc, _, _ = _cli(capsys, "compare", "--scenario", "paper_robot", "--engines", "kane,mujoco", "--duration", "0.05",
                    "--repeats", "1", "--out", str(out), "--quiet")
    assert rc == 0 and (out / "trajectories" / "kane.csv").is_file()
    old_plots = {p.name for p in (out / "plots").iterdir()}
    mine = [out / "trajectories" / "my_measurements.csv", out / "plots" / "my_thesis_figure.pdf", out / "notes.txt"]
    for f in mine:
        f.write_text("the user's own\n")
    rc, _, _ = _cli(capsys, "compare", "--scenario", "paper_robot", "--engines", "mujoco", "--duration", "0.05",
                    "--repeats", "1", "--out", str(out), "--quiet")
    assert rc == 0
    assert not (out / "trajectories" / "kane.csv").exists()  # the earlier run's, not written again
    assert all(f.read_text() == "the user's own\n" for f in mine)  # never the user's
    assert sorted(p.name for p in (out / "trajectories").iterdir()) == ["mujoco.csv", "my_measurements.csv",
                                                                      "reference.csv"]
    assert any((out / "plots").iterdir()) and old_plots  # this run's plots are there
    for p in out.rglob("*"):
        if p.is_file():  # no temporary file left; the one hidden file is the tool's manifest
            assert not p.name.startswith(".") or p.name == ".gyrowheel-manifest.json", p