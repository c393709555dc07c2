"""`gyrowheel animate` (GIF without ffmpeg, MP4 with it, both renderers) and `gyrowheel view` without a display."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import gyrowheel
from gyrowheel.harness import animation

EXE = Path(sys.executable).with_name("gyrowheel")


@pytest.fixture(scope="module")
def trajs(tmp_path_factory):
    d = tmp_path_factory.mktemp("anim")
    robot = gyrowheel.simulate("paper_robot", duration=0.2, sample=0.01)
    disk = gyrowheel.simulate("paper_disk", duration=0.3, sample=0.01)
    a, b = d / "robot.csv", d / "disk.csv"
    robot.write_csv(a)
    disk.write_csv(b)
    return d, a, b, robot


def _animate(*args):
    return subprocess.run([str(EXE), "animate", *map(str, args)], capture_output=True, text=True)


def _frames(path):
    im = Image.open(path)
    out = []
    for i in range(im.n_frames):
        im.seek(i)
        out.append(np.asarray(im.convert("RGB"), dtype=float))
    return out


def test_the_geometry_is_the_papers():
    tr = gyrowheel.simulate("paper_robot", duration=0.2, sample=0.01)
    for p in animation.poses(tr, [0.0, 0.1, 0.2]):
        c3 = p.R_AC[:, 2]
        assert np.allclose(np.linalg.norm(p.rim - p.centre, axis=1), p.Rw)  # the rim, radius Rw about C*
        assert np.allclose((p.rim - p.centre) @ c3, 0.0, atol=1e-12)  # in the wheel's plane
        # the contact point P is on the rim (in the plane, Rw from C*) and on the ground
        assert abs(np.linalg.norm(p.contact - p.centre) - p.Rw) < 1e-12 and abs((p.contact - p.centre) @ c3) < 1e-12
        assert p.contact[2] == 0.0 and p.centre[2] > 0.0
        assert np.allclose(np.linalg.norm(p.gyro - p.centre, axis=1), p.Rg)
    # the path grows with time, and ends where the robot is
    ps = animation.poses(tr, [0.05, 0.2])
    assert len(ps[1].path) > len(ps[0].path) and np.allclose(ps[1].path[-1, :2], ps[1].contact[:2])


def test_gif_side_by_side_with_the_plain_renderer(trajs, tmp_path):
    _, a, b, _ = trajs
    out = tmp_path / "robot.gif"
    r = _animate(a, b, "--out", out, "--renderer", "matplotlib", "--fps", "10", "--size", "200x160")
    assert r.returncode == 0, r.stderr
    assert "renderer matplotlib" in r.stdout
    frames = _frames(out)
    assert len(frames) == 4  # 0 to the longer run's 0.3 s at 10 fps
    assert frames[0].shape == (160, 400, 3)  # two panels side by side
    assert np.abs(frames[-1] - frames[0]).max() > 50  # the robots moved
    assert [p.name for p in tmp_path.iterdir()] == ["robot.gif"]  # no temporary left behind


def test_overlay_with_mujocos_offscreen_renderer_or_a_one_line_refusal(trajs, tmp_path):
    _, a, b, _ = trajs
    out = tmp_path / "overlay.gif"
    # probed in a fresh process, like the command (MuJoCo picks its GL backend when first imported)
    probe = "from gyrowheel.harness.animation import gl_available; print(gl_available()[0])"
    ok = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True).stdout.strip() == "True"
    r = _animate(a, b, "--out", out, "--renderer", "mujoco", "--layout", "overlay", "--fps", "10",
                 "--size", "160x120")
    if ok:
        assert r.returncode == 0, r.stderr
        frames = _frames(out)
        assert len(frames) == 4 and frames[0].shape == (120, 160, 3)  # one panel
        assert np.abs(frames[-1] - frames[0]).max() > 50
    else:  # no GL here: --renderer mujoco is refused (auto falls back to matplotlib)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--renderer mujoco" in r.stderr
        assert not out.exists()


def test_mp4_with_ffmpeg_or_a_one_line_refusal(trajs, tmp_path):
    _, a, _, _ = trajs
    out = tmp_path / "robot.mp4"
    r = _animate(a, "--out", out, "--renderer", "matplotlib", "--fps", "10", "--size", "160x120")
    if shutil.which("ffmpeg"):
        assert r.returncode == 0, r.stderr
        data = out.read_bytes()
        assert data[4:8] == b"ftyp" and len(data) > 1000  # an MP4 container with frames in it
    else:
        assert r.returncode == 2 and "needs ffmpeg" in r.stderr and not out.exists()


def test_bad_input_is_one_line_and_writes_nothing(trajs, tmp_path, capsys):
    from gyrowheel.cli import main

    _, a, _, _ = trajs
    for args, word in ((("--out", tmp_path / "x.png"), ".gif or .mp4"),
                       (("--out", tmp_path / "x.gif", "--size", "big"), "--size"),
                       (("--out", tmp_path / "no" / "x.gif"), "does not exist")):
        assert main(["animate", str(a), *map(str, args)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and word in err, err
    assert main(["animate", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "x.gif")]) == 2
    assert "not found" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_view_without_a_display_says_so_in_one_line(trajs, monkeypatch, capsys):
    from gyrowheel.cli import main

    _, a, _, _ = trajs
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    for src in (str(a), "paper_robot"):
        assert main(["view", src]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "needs a display" in err


def test_progress_on_stderr_silenced_by_quiet_and_parents(trajs, tmp_path):
    """Drawing takes seconds to minutes: a progress line on stderr (the shared gyrowheel.progress),
    then one while the file is written; --quiet prints nothing there; --parents makes the folders
    (and a failing animation leaves none behind)."""
    _, a, _, _ = trajs
    out = tmp_path / "new" / "deeper" / "robot.gif"
    args = ("--renderer", "matplotlib", "--fps", "10", "--size", "120x90")
    r = _animate(a, "--out", out, *args, "--parents")
    assert r.returncode == 0 and out.is_file(), r.stderr
    lines = r.stderr.splitlines()
    assert any(x.startswith("animate: drawing: 1/3 frames") for x in lines), lines  # 0 to 0.2 s at 10 fps
    assert any(x.startswith("animate: drawing: 3/3 frames") for x in lines), lines
    assert lines[-1] == f"animate: writing {out}"
    q = _animate(a, "--out", tmp_path / "q.gif", *args, "--quiet")
    assert q.returncode == 0 and q.stderr == "" and "3 frames" in q.stdout
    r = _animate(a, "--out", tmp_path / "x" / "y" / "robot.png", *args, "--parents")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not (tmp_path / "x").exists()
