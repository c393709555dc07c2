"""Security: nothing is written outside --out, nothing is followed through a symlink or written
into a FIFO or device, nothing the tool did not write is deleted (issue 17, items 1-6).

Each test is one of the issue's repros, run through the real command line."""

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from gyrowheel.cli import main

EXE = Path(sys.executable).with_name("gyrowheel")


def _scenario(tmp_path, name, description="a crafted scenario", **extra) -> Path:
    p = tmp_path / "crafted.toml"
    lines = [f"name = {json.dumps(name)}", f"description = {json.dumps(description)}", "duration = 0.05"]
    p.write_text("\n".join(lines) + "\n")
    return p


def _files(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file() or p.is_symlink()}


@pytest.mark.parametrize("name", ["../../../../ESCAPED", "/tmp/gyrowheel_absolute_ESCAPED", "..", ".hidden/../x"])
def test_a_scenario_name_never_decides_a_path(tmp_path, capsys, name):
    """compare and report write only inside --out, whatever the scenario's name (item 1)."""
    box = tmp_path / "box"
    work = box / "a" / "b"
    work.mkdir(parents=True)
    sc = _scenario(tmp_path, name)
    before = _files(tmp_path)
    out = work / "out"
    assert main(["compare", "--scenario", str(sc), "--engines", "kane", "--duration", "0.05", "--repeats", "1",
                 "--out", str(out), "--quiet"]) == 0
    assert main(["report", str(out), "--out", str(work / "rep")]) == 0
    after = _files(tmp_path)
    new = after - before
    assert new and all(p.startswith(("box/a/b/out/", "box/a/b/rep/")) for p in new), sorted(new)[:10]
    assert not Path("/tmp/gyrowheel_absolute_ESCAPED").exists()
    assert not any("ESCAPED" in p for p in after - before if not p.startswith(("box/a/b/out/", "box/a/b/rep/")))
    # the report really has the crafted run in it (something happened)
    assert "kane" in (work / "rep" / "report.md").read_text()


def test_an_engine_name_in_a_crafted_result_never_decides_a_path(tmp_path, capsys):
    """report on a compare.json whose engine is ``../../../../escaped_engine`` (item 1)."""
    out = tmp_path / "w" / "res"
    out.parent.mkdir()
    assert main(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.05", "--repeats", "1",
                 "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "compare.json").read_text())
    doc["engines"][0]["engine"] = "../../../../escaped_engine"
    (out / "compare.json").write_text(json.dumps(doc))
    before = _files(tmp_path)
    assert main(["report", str(out), "--out", str(tmp_path / "w" / "rep"), "--quiet"]) == 0
    new = _files(tmp_path) - before
    assert new and all(p.startswith("w/rep/") for p in new), sorted(new)[:10]
    # a trajectory path in a crafted result must lie inside its folder
    doc["engines"][0]["trajectory"] = "../../../../etc/passwd"
    (out / "compare.json").write_text(json.dumps(doc))
    assert main(["report", str(out), "--out", str(tmp_path / "w" / "rep2"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lies outside its folder" in err[0]


def test_symlinked_output_folders_are_refused_and_their_targets_untouched(tmp_path, capsys):
    """OUT/plots and OUT/trajectories symlinked elsewhere: compare refuses in one line, and the
    files in the targets stay (item 3)."""
    out = tmp_path / "out"
    elsewhere = tmp_path / "elsewhere"
    for sub in ("plots", "trajectories"):
        (elsewhere / sub).mkdir(parents=True)
        (elsewhere / sub / "precious.txt").write_text("keep me\n")
    out.mkdir()
    (out / "plots").symlink_to(elsewhere / "plots")
    (out / "trajectories").symlink_to(elsewhere / "trajectories")
    rc = main(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.05", "--repeats", "1",
               "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "symlink" in err[0], err
    for sub in ("plots", "trajectories"):
        assert sorted(p.name for p in (elsewhere / sub).iterdir()) == ["precious.txt"]
        assert (elsewhere / sub / "precious.txt").read_text() == "keep me\n"


def test_a_symlinked_output_file_is_refused_not_followed(tmp_path, capsys):
    """A symlink planted at an output file (modes.png, a compare plot, simulate's CSV) has its
    target left alone (item 3)."""
    target = tmp_path / "victim.txt"
    target.write_text("the user's\n")
    link = tmp_path / "robot.csv"
    link.symlink_to(target)
    rc = main(["simulate", "--engine", "kane", "--scenario", "paper_disk", "--duration", "0.05", "--out", str(link)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "symlink" in err[0]
    assert target.read_text() == "the user's\n" and link.is_symlink()
    # modes.png planted as a symlink
    out = tmp_path / "modes"
    out.mkdir()
    (out / "modes.png").symlink_to(target)
    rc = main(["modes", "--scenario", "paper_disk", "--about", "upright", "--sweep", "initial.u3=4,6",
               "--out", str(out)])
    assert rc == 2 and target.read_text() == "the user's\n"


def test_a_symlinked_sweep_table_is_refused(tmp_path, capsys):
    out = tmp_path / "sw"
    out.mkdir()
    target = tmp_path / "victim.csv"
    target.write_text("the user's\n")
    (out / "sweep.csv").symlink_to(target)
    rc = main(["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=5,6", "--engines", "kane",
               "--duration", "0.05", "--workers", "0", "--out", str(out), "--quiet"])
    assert rc == 2 and target.read_text() == "the user's\n"


def test_a_fifo_at_out_is_refused_and_stays_a_fifo(tmp_path, capsys):
    """simulate --out X where X is a FIFO: refused in one line, X untouched (item 4)."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    rc = main(["simulate", "--engine", "kane", "--scenario", "paper_disk", "--duration", "0.05", "--out", str(fifo)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "FIFO" in err[0]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


@pytest.mark.skipif(os.geteuid() != 0, reason="making a device node needs root")
def test_a_device_at_out_is_refused_and_stays_a_device(tmp_path, capsys):
    """A character device (a copy of /dev/null's node, made here, never the system's) at --out."""
    dev = tmp_path / "null.csv"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("mknod is not permitted in this container")
    rc = main(["simulate", "--engine", "kane", "--scenario", "paper_disk", "--duration", "0.05", "--out", str(dev)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "character device" in err[0]
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


def test_control_characters_from_data_never_reach_the_terminal(tmp_path):
    """A scenario name with an escape sequence (clear screen, set the window title): printed as
    text, never sent to the terminal (item 5)."""
    sc = _scenario(tmp_path, "ok\u001b[2J\u001b]0;PWNED\u0007")
    r = subprocess.run([str(EXE), "simulate", "--engine", "kane", "--scenario", str(sc), "--out",
                        str(tmp_path / "x.csv")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "\x1b" not in r.stdout + r.stderr and "\x07" not in r.stdout + r.stderr
    assert "PWNED" in r.stdout  # the name is shown, as text


def test_a_second_run_into_a_busy_folder_refuses(tmp_path, capsys):
    """The lock: a live run's .gyrowheel.lock makes another refuse in one line (item 10)."""
    out = tmp_path / "busy"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".gyrowheel.lock").write_text(f"{sleeper.pid}\n")
        rc = main(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.05",
                   "--repeats", "1", "--out", str(out), "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and f"pid {sleeper.pid}" in err[0]
        assert sorted(p.name for p in out.iterdir()) == [".gyrowheel.lock"]
    finally:
        sleeper.kill()
        sleeper.wait()
    # a lock left by a run that is gone is taken over
    rc = main(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.05",
               "--repeats", "1", "--out", str(out), "--quiet"])
    assert rc == 0 and (out / "compare.json").is_file() and not (out / ".gyrowheel.lock").exists()
