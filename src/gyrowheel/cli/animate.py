"""``gyrowheel animate | view``: the robot in motion from stored trajectories (docs/animation.md)."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from .common import CLIError, add_parents, add_quiet, positive

__all__ = ["add_commands"]


def _read(files) -> list:
    from ..trajectory import Trajectory

    out = []
    for f in files:
        p = Path(f)
        if not p.is_file():
            raise CLIError(f"trajectory file {str(p)!r}: not found")
        try:
            out.append(Trajectory.read_csv(p))
        except (ValueError, OSError) as e:
            raise CLIError(str(e)) from None
    return out


def _size(text: str) -> tuple:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CLIError(f"--size: expected WIDTHxHEIGHT in pixels, e.g. 480x360, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise CLIError(f"--size: {text!r}: each side from 16 to 4096 pixels")
    return w, h


class _AnimateProgress:
    """animation.animate's progress(stage, done, total) as the shared progress line on stderr
    (gyrowheel.progress: a bar on a terminal, a line per 10 % in a log), then one line for the
    encoding; nothing with --quiet."""

    def __init__(self, out, enabled: bool):
        self.out, self.enabled, self.bar = out, enabled, None

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        if stage == "frames":
            if self.bar is None:
                from ..progress import Progress

                self.bar = Progress("animate: drawing", total, unit="frames")
            self.bar(done)
        elif stage == "write" and done == 0:
            self.close()
            print(f"animate: writing {self.out}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _make_parents(out: Path) -> list:
    """The missing folders above ``out``, made (--parents); returns them, deepest last."""
    made = []
    p = out.parent
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    for d in reversed(made):
        d.mkdir()
    return list(reversed(made))


def cmd_animate(args) -> int:
    from ..harness import animation

    trajs = _read(args.files)
    size = _size(args.size)
    out_path = Path(args.out)
    made = _make_parents(out_path) if args.parents else []
    prog = _AnimateProgress(out_path, enabled=not args.quiet)
    try:
        out, which, n = animation.animate(trajs, args.out, layout=args.layout, renderer=args.renderer,
                                          fps=args.fps, speed=args.speed, size=size,
                                          follow=args.view == "follow", half_width=args.half_width,
                                          duration=args.duration, progress=prog)
    except BaseException as e:
        prog.close()
        for d in reversed(made):  # nothing left behind: the folders made for it go again (if empty)
            try:
                d.rmdir()
            except OSError:
                break
        if isinstance(e, animation.AnimationError):
            raise CLIError(str(e)) from None
        raise
    print(f"{out}: {n} frames at {args.fps:g} fps, {len(trajs)} trajectory(ies) {args.layout}, renderer {which}")
    return 0


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("win32", "darwin")


def cmd_view(args) -> int:
    if not _has_display():
        raise CLIError("view opens MuJoCo's interactive window and needs a display (no DISPLAY or WAYLAND_DISPLAY "
                       "is set); for a file use `gyrowheel animate TRAJ.csv --out robot.gif`")
    try:
        import mujoco
        import mujoco.viewer
    except ModuleNotFoundError:
        raise CLIError("view needs MuJoCo's viewer: pip install mujoco") from None
    from ..harness import animation

    src = args.source
    if src.endswith(".csv"):
        trajs = _read([src])
    else:
        from .. import engines
        from .common import load_scenario

        args.scenario = src
        sc = load_scenario(args)
        trajs = [engines.simulate(args.engine, sc, sample=1.0 / args.fps)]
    times = animation.frame_times(trajs, args.fps, args.speed)
    poses = [animation.poses(tr, times) for tr in trajs]
    m = mujoco.MjModel.from_xml_string(animation.floor_xml(640, 480, 10.0))
    d = mujoco.MjData(m)
    with mujoco.viewer.launch_passive(m, d) as v:
        while v.is_running():
            for i in range(len(times)):
                if not v.is_running():
                    break
                t0 = time.perf_counter()
                with v.lock():
                    v.user_scn.ngeom = 0
                    for k, ps in enumerate(poses):
                        animation.add_robot_geoms(mujoco, v.user_scn, ps[i], animation.COLOURS[k % len(animation.COLOURS)])
                v.sync()
                time.sleep(max(0.0, 1.0 / args.fps - (time.perf_counter() - t0)))
            if not args.loop:
                break
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("animate", help="draw stored trajectories as a GIF or MP4: wheel, gyro, contact path",
                       description="Animate one or more trajectory CSVs (`gyrowheel simulate`, `compare`): the wheel "
                       "with spokes, the gyro and its spin axis, the contact path; several side by side or overlaid. "
                       "Headless: MuJoCo's offscreen renderer where OpenGL (EGL) works, else matplotlib. GIF needs "
                       "only Pillow; MP4 needs ffmpeg.")
    p.add_argument("files", nargs="+", metavar="TRAJ.csv", help="trajectory files")
    p.add_argument("--out", required=True, help="output file: .gif or .mp4 (its folder must exist, or --parents)")
    p.add_argument("--layout", choices=("side", "overlay"), default="side",
                   help="side: a panel per trajectory (default); overlay: one panel, a colour each")
    p.add_argument("--renderer", choices=("auto", "mujoco", "matplotlib"), default="auto",
                   help="auto (default): MuJoCo where an offscreen GL context opens, else matplotlib")
    p.add_argument("--fps", type=positive("--fps"), default=25.0, help="frames per second (default 25)")
    p.add_argument("--speed", type=positive("--speed"), default=1.0,
                   help="simulated seconds per second of animation (default 1)")
    p.add_argument("--duration", type=positive("--duration"), help="animate only the first DURATION s")
    p.add_argument("--size", default="480x360", help="pixels per panel, WIDTHxHEIGHT (default 480x360)")
    p.add_argument("--view", choices=("follow", "whole"), default="follow",
                   help="follow: the camera moves with the (first) robot (default); whole: the whole path")
    p.add_argument("--half-width", type=positive("--half-width", 1e3, "metres of the follow view"), help="follow view: metres either side "
                   "(default 3 wheel radii)")
    add_parents(p, "--out's")
    add_quiet(p, "animate draws without its progress line")
    p.set_defaults(func=cmd_animate)

    p = sub.add_parser("view", help="play a trajectory or a scenario in MuJoCo's interactive viewer (needs a display)",
                       description="Open MuJoCo's interactive viewer and play a trajectory CSV, or a scenario simulated "
                       "first with --engine (default kane). Needs a display; on macOS run it with mjpython.")
    p.add_argument("source", help="a trajectory .csv, or a scenario (built-in name or .toml)")
    p.add_argument("--engine", default="kane", help="engine for a scenario (default kane)")
    p.add_argument("--duration", type=positive("--duration"), help="scenario duration, s")
    p.add_argument("--fps", type=positive("--fps"), default=60.0, help="frames per second (default 60)")
    p.add_argument("--speed", type=positive("--speed"), default=1.0, help="simulated seconds per second")
    p.add_argument("--loop", action="store_true", help="play again until the window is closed")
    p.set_defaults(func=cmd_view)
