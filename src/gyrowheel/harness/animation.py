"""The robot in motion from stored trajectories: the wheel, the gyro and the contact path.

Geometry comes from the paper's coordinates through :mod:`gyrowheel.models.gyrover.kinematics` alone
(no engine runs): the wheel is the circle of radius Rw about C* in the plane of c1, c2 with two
spokes along c1 and c2 (they show the spin q3), the gyro the circle of radius Rg about C* in
the plane of f1, f2 with its spin axis f3 (it shows the tilt q7), the contact path the trace of
P = (q4, q5, 0) up to the frame's time, and the line P -> C* (the lean q2).

Two renderers, chosen by :func:`pick_renderer`:

- ``mujoco``: MuJoCo's offscreen renderer (``mujoco.Renderer``; MUJOCO_GL=egl without a
  display) draws the same geometry as scene geoms over a checkered floor: shaded, lit, fast.
- ``matplotlib``: a 3-D line drawing; GIF through Pillow, MP4 through ffmpeg.

Several trajectories go side by side (one panel each, ``layout="side"``) or into one panel in
their engines' colours (``layout="overlay"``). GIF needs only Pillow; MP4 needs ffmpeg on PATH.
The file appears whole or not at all.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..models.gyrover import kinematics as kin
from ..models.gyrover.params import DEFAULTS, Params

__all__ = ["Pose", "Drawing", "poses", "frame_times", "animate", "pick_renderer", "gl_available", "FORMATS",
           "AnimationError", "COLOURS", "floor_xml", "add_robot_geoms", "params_of"]

FORMATS = (".gif", ".mp4")
# one colour per trajectory, in the order given (RGB 0..1); the first is the reference's black-ish
COLOURS = ((0.10, 0.10, 0.10), (0.90, 0.45, 0.10), (0.15, 0.45, 0.80), (0.20, 0.65, 0.25),
           (0.75, 0.20, 0.55), (0.55, 0.35, 0.20), (0.50, 0.50, 0.50))
N_RIM = 48  # points on each circle


class AnimationError(ValueError):
    """Bad input for an animation (one line naming the option)."""


@dataclass
class Pose:
    """One frame of one trajectory, in A (m): the centre C*, the contact point P, the wheel's
    rim (N_RIM, 3) and spokes (2, 2, 3), the gyro's rim (N_RIM, 3) or None (bare disk) and its
    spin axis (2, 3), the path travelled (k, 3); R_AC and R_AF (3, 3)."""

    t: float
    centre: np.ndarray
    contact: np.ndarray
    rim: np.ndarray
    spokes: np.ndarray
    gyro: np.ndarray | None
    gyro_axis: np.ndarray
    path: np.ndarray
    R_AC: np.ndarray
    R_AF: np.ndarray
    Rw: float
    Rg: float


@dataclass
class Drawing:
    """One frame of one trajectory of a model drawn as polylines (m, z up): ``centre`` the view
    follows, ``contact`` on the ground, ``lines`` [(points (n, 3), width)], the ``path`` so far,
    ``Rw`` the size scale (the default half width of the view is 3 of it). A model's figure
    module (harness/figures/<model>.py) makes them with ``drawings(traj, times)``."""

    t: float
    centre: np.ndarray
    contact: np.ndarray
    lines: list
    path: np.ndarray
    Rw: float
    azim: float | None = None  # the camera's azimuth (deg) that shows it from the side; None: the default


def params_of(traj) -> Params:
    """The trajectory's robot (its scenario's params in the CSV header), else the paper's."""
    d = (traj.meta.get("scenario") or {}).get("params")
    return Params(**d) if d else DEFAULTS


def frame_times(trajs, fps: float, speed: float = 1.0, duration: float | None = None) -> np.ndarray:
    """Frame times (s of simulated time): 0 to the longest trajectory's end (or ``duration``),
    ``speed`` simulated seconds per second of the animation."""
    end = max(float(tr.t[-1]) for tr in trajs)
    if duration is not None:
        end = min(end, duration)
    n = max(1, int(math.floor(end * fps / speed + 1e-9)) + 1)
    return np.minimum(np.arange(n) * speed / fps, end)


def _circle(c, e1, e2, r) -> np.ndarray:
    s = np.linspace(0.0, 2.0 * math.pi, N_RIM)
    return c + r * (np.cos(s)[:, None] * e1 + np.sin(s)[:, None] * e2)


def poses(traj, times) -> list:
    """A :class:`Pose` per time (the robot), or the model's own :class:`Drawing` per time (its
    figure module's ``drawings``); after the trajectory's last row (a fall) it stays there."""
    from .. import models
    from .figures import figures_module

    model = traj.meta.get("model") or models.DEFAULT
    if model != "gyrover":
        mod = figures_module(model)
        if mod is None or not hasattr(mod, "drawings"):
            raise AnimationError(f"model {model!r} has no animation (harness/figures/{model}.py: drawings)")
        return mod.drawings(traj, times)
    p = params_of(traj)
    t = np.asarray(traj.t, float)
    tt = np.clip(np.asarray(times, float), t[0], t[-1])
    q = {k: np.interp(tt, t, traj[k]) for k in ("q1", "q2", "q3", "q4", "q5", "q7")}
    P_all = np.column_stack([traj["q4"], traj["q5"], np.zeros(len(t))])
    out = []
    for i, ti in enumerate(tt):
        q1, q2, q3, q4, q5, q7 = (float(q[k][i]) for k in ("q1", "q2", "q3", "q4", "q5", "q7"))
        c = np.asarray(kin.centre(q1, q2, q4, q5, p.Rw), float)
        P = np.array([q4, q5, 0.0])
        RC = np.asarray(kin.R_AC(q1, q2, q3), float)
        RF = np.asarray(kin.R_AF(q1, q2, q7), float)
        c1, c2 = RC[:, 0], RC[:, 1]
        spokes = np.array([[c - p.Rw * c1, c + p.Rw * c1], [c - p.Rw * c2, c + p.Rw * c2]])
        has_gyro = p.Rg > 0.0
        gyro = _circle(c, RF[:, 0], RF[:, 1], p.Rg) if has_gyro else None
        ax_len = max(p.Rg, 0.3 * p.Rw)
        axis = np.array([c - ax_len * RF[:, 2], c + ax_len * RF[:, 2]])
        k = int(np.searchsorted(t, ti, side="right"))
        path = path_so_far(P_all, k)
        out.append(Pose(float(ti), c, P, _circle(c, c1, c2, p.Rw), spokes, gyro, axis, path, RC, RF, p.Rw, p.Rg))
    return out


MAX_PATH_POINTS = 2000  # a drawn path needs no more; each frame's path is a view, never a copy


def path_so_far(P_all: np.ndarray, k: int) -> np.ndarray:
    """The first k points of the path (n, 3), thinned to at most about MAX_PATH_POINTS, as a view
    of ``P_all`` (so that a long trajectory's frames do not each hold a copy: issue 17, item 12),
    with the k-th point always last."""
    if k <= 0:
        return P_all[:0]
    stride = max(1, len(P_all) // MAX_PATH_POINTS)
    pts = P_all[:k:stride]
    if stride > 1 and (k - 1) % stride:
        pts = np.vstack([pts, P_all[k - 1:k]])
    return pts


def _label(traj) -> str:
    s = traj.meta.get("settings") or {}
    knob = next((f"{k}={s[k]:g}" for k in ("dt", "rtol") if isinstance(s.get(k), (int, float))), "")
    return f"{traj.engine} ({knob})" if knob else traj.engine


# ------------------------------------------------------------------ output files (atomic)

def _check_out(out) -> Path:
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise AnimationError(f"--out {str(out)!r}: give a file ending in {' or '.join(FORMATS)}")
    if out.is_dir():
        raise AnimationError(f"--out {str(out)!r} is a directory; give a file name")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError(f"--out {str(out)!r}: MP4 needs ffmpeg on PATH (e.g. apt-get install ffmpeg); "
                             "a .gif needs only Pillow")
    return out


def _tmp_like(out: Path) -> Path:
    fd, tmp = tempfile.mkstemp(prefix="." + out.stem + ".", suffix=out.suffix, dir=out.parent)
    os.close(fd)
    return Path(tmp)


def _write_frames(frames, out: Path, fps: float) -> None:
    """RGB uint8 frames (h, w, 3) -> GIF (Pillow) or MP4 (ffmpeg), atomically."""
    tmp = _tmp_like(out)
    try:
        if out.suffix.lower() == ".gif":
            from PIL import Image

            imgs = [Image.fromarray(f) for f in frames]
            imgs[0].save(tmp, save_all=True, append_images=imgs[1:], duration=int(round(1000.0 / fps)),
                         loop=0, optimize=False)
        else:
            h, w = frames[0].shape[:2]
            cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
                   "-r", f"{fps:g}", "-i", "-", "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p",
                   "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-f", "mp4", str(tmp)]
            proc = subprocess.run(cmd, input=b"".join(np.ascontiguousarray(f).tobytes() for f in frames),
                                  capture_output=True)
            if proc.returncode != 0:
                raise RuntimeError(f"ffmpeg failed: {proc.stderr.decode(errors='replace').strip()[-300:]}")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # a new file's usual mode (mkstemp makes it 0600)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


# ------------------------------------------------------------------ renderers

def gl_available() -> tuple[bool, str]:
    """(True, backend) when MuJoCo can open an offscreen GL context here, else (False, why).
    MuJoCo picks its GL backend when first imported: without a display this sets MUJOCO_GL=egl
    first, which works only if mujoco was not imported yet in this process."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # read when mujoco is first imported
    try:
        import mujoco
    except ModuleNotFoundError:
        return False, "mujoco is not installed"
    try:
        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        r = mujoco.Renderer(m, 8, 8)
        r.update_scene(mujoco.MjData(m))
        r.render()
        r.close()
    except Exception as e:  # noqa: BLE001 - any GL failure means: use the plain renderer
        return False, f"no OpenGL context ({os.environ.get('MUJOCO_GL', 'default')}): {str(e).splitlines()[0][:120]}"
    return True, os.environ.get("MUJOCO_GL", "default")


def pick_renderer(renderer: str = "auto") -> str:
    if renderer not in ("auto", "mujoco", "matplotlib"):
        raise AnimationError(f"--renderer: {renderer!r}; choose auto, mujoco or matplotlib")
    if renderer == "matplotlib":
        return renderer
    ok, why = gl_available()
    if ok:
        return "mujoco"
    if renderer == "mujoco":
        raise AnimationError(f"--renderer mujoco: {why}")
    return "matplotlib"


def _bounds(panel_poses, follow: bool, i: int, half: float):
    """(centre xy, half width) of the view of frame i: around the first robot, or the whole path."""
    if follow:
        c = panel_poses[0][i].centre
        return c[:2], half
    pts = np.vstack([ps[-1].path[:, :2] if len(ps[-1].path) else ps[-1].contact[None, :2] for ps in panel_poses])
    lo, hi = pts.min(0), pts.max(0)
    return 0.5 * (lo + hi), max(0.5 * float((hi - lo).max()) + 1.5 * panel_poses[0][0].Rw, half)


def _render_matplotlib(panels, labels, colours, size, follow, half, times, progress=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = size
    n = len(panels)
    dpi = 100
    fig = plt.figure(figsize=(w * n / dpi, h / dpi), dpi=dpi)
    axes = [fig.add_subplot(1, n, j + 1, projection="3d") for j in range(n)]
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.95, wspace=0.0)
    frames = []
    for i, t in enumerate(times):
        for ax, panel, labs, cols in zip(axes, panels, labels, colours):
            ax.cla()
            xy, hw = _bounds(panel, follow, i, half)
            for ps, col in zip(panel, cols):
                p = ps[i]
                if len(p.path):
                    ax.plot(p.path[:, 0], p.path[:, 1], p.path[:, 2], color=col, lw=1.0, alpha=0.7)
                if isinstance(p, Drawing):
                    for pts, lw in p.lines:
                        ax.plot(*np.asarray(pts).T, color=col, lw=lw)
                    continue
                ax.plot(*p.rim.T, color=col, lw=2.0)
                for s in p.spokes:
                    ax.plot(*s.T, color=col, lw=1.0)
                ax.plot(*np.array([p.contact, p.centre]).T, color=col, lw=0.8, ls=":")
                if p.gyro is not None:
                    ax.plot(*p.gyro.T, color=col, lw=1.5, alpha=0.8)
                ax.plot(*p.gyro_axis.T, color=col, lw=1.2, alpha=0.8)
            ax.set_xlim(xy[0] - hw, xy[0] + hw)
            ax.set_ylim(xy[1] - hw, xy[1] + hw)
            ax.set_zlim(0.0, 2 * hw if not follow else max(2 * panel[0][0].Rw + 0.05, hw))
            ax.set_box_aspect((1, 1, (2 * hw if not follow else max(2 * panel[0][0].Rw + 0.05, hw)) / (2 * hw)))
            ax.set_xlabel("x [m]", fontsize=7)
            ax.set_ylabel("y [m]", fontsize=7)
            ax.tick_params(labelsize=6)
            az = getattr(panel[0][i], "azim", None)
            ax.view_init(elev=25, azim=-60 if az is None else az)
            ax.set_title(f"{' / '.join(labs)}  t = {t:.2f} s", fontsize=8)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        if progress is not None:
            progress(i + 1)
    plt.close(fig)
    return frames


_SCENE = """<mujoco model="gyrowheel-view">
  <visual><headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5"/><quality shadowsize="0"/>
    <global offwidth="{w}" offheight="{h}"/></visual>
  <asset><texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.70 0.72 0.75"
    width="256" height="256"/><material name="grid" texture="grid" texrepeat="{rep} {rep}" texuniform="false"/></asset>
  <worldbody><light pos="0 0 5" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="{half} {half} 0.05" material="grid"/></worldbody>
</mujoco>"""


def floor_xml(width: int, height: int, half: float) -> str:
    """The MJCF of the view: a checkered floor (1 m squares of two 0.5 m checks) and lights."""
    return _SCENE.format(w=width, h=height, half=half, rep=int(half * 2))


def _add_geom(mujoco, scn, gtype, size, pos, mat, rgba):
    if scn.ngeom >= scn.maxgeom:
        return
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, gtype, np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
    scn.ngeom += 1


def _add_segment(mujoco, scn, a, b, width, rgba, gtype=None):
    if scn.ngeom >= scn.maxgeom:
        return
    g = scn.geoms[scn.ngeom]
    gtype = mujoco.mjtGeom.mjGEOM_CAPSULE if gtype is None else gtype
    mujoco.mjv_initGeom(g, gtype, np.zeros(3), np.zeros(3), np.eye(3).reshape(9), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, gtype, width, np.asarray(a, float), np.asarray(b, float))
    scn.ngeom += 1


def add_robot_geoms(mujoco, scn, p: Pose, colour, path_stride: int = 5) -> None:
    """The geometry of one pose as MuJoCo scene geoms (the offscreen renderer and the viewer)."""
    G = mujoco.mjtGeom
    rgba = (*colour, 1.0)
    if isinstance(p, Drawing):  # a model drawn as polylines: capsules along every segment
        for pts, lw in p.lines:
            pts = np.asarray(pts)
            for a, b in zip(pts[:-1], pts[1:]):
                _add_segment(mujoco, scn, a, b, 0.002 * lw, rgba)
        path = p.path[::path_stride]
        z = np.array([0.0, 0.0, 0.002])
        for a, b in zip(path[:-1], path[1:]):
            _add_segment(mujoco, scn, a + z, b + z, 0.004, rgba)
        return
    # the wheel: a thin cylinder about c3, spokes along c1 and c2
    _add_geom(mujoco, scn, G.mjGEOM_CYLINDER, (p.Rw, 0.004, 0), p.centre, p.R_AC, (*colour, 0.55))
    for s in p.spokes:
        _add_segment(mujoco, scn, s[0], s[1], 0.006, rgba)
    _add_segment(mujoco, scn, p.contact, p.centre, 0.003, (*colour, 0.8))
    if p.gyro is not None:
        _add_geom(mujoco, scn, G.mjGEOM_CYLINDER, (p.Rg, 0.008, 0), p.centre, p.R_AF, (0.85, 0.75, 0.2, 1.0))
    _add_segment(mujoco, scn, p.gyro_axis[0], p.gyro_axis[1], 0.004, (0.85, 0.2, 0.2, 1.0))
    path = p.path[::path_stride]
    if len(p.path):
        path = np.vstack([path, p.path[-1:]])
    z = np.array([0.0, 0.0, 0.002])
    for a, b in zip(path[:-1], path[1:]):
        _add_segment(mujoco, scn, a + z, b + z, 0.004, rgba)


def _render_mujoco(panels, labels, colours, size, follow, half, times, progress=None):
    import mujoco
    from PIL import Image, ImageDraw

    w, h = size
    extent = max(half * 4, 10.0)
    m = mujoco.MjModel.from_xml_string(floor_xml(w, h, extent))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    r = mujoco.Renderer(m, h, w, max_geom=20000)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.elevation, cam.azimuth = -30.0, 120.0
    frames = []
    try:
        for i, t in enumerate(times):
            row = []
            for panel, labs, cols in zip(panels, labels, colours):
                xy, hw = _bounds(panel, follow, i, half)
                cam.lookat[:] = (xy[0], xy[1], panel[0][0].Rw * 0.8)
                cam.distance = 2.6 * hw
                r.update_scene(d, camera=cam)
                for ps, col in zip(panel, cols):
                    add_robot_geoms(mujoco, r.scene, ps[i], col)
                img = Image.fromarray(r.render())
                draw = ImageDraw.Draw(img)
                text = f"{' / '.join(labs)}  t = {t:.2f} s"
                box = draw.textbbox((6, 4), text)
                draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=(255, 255, 255))
                draw.text((6, 4), text, fill=(0, 0, 0))
                row.append(np.asarray(img))
            frames.append(np.hstack(row))
            if progress is not None:
                progress(i + 1)
    finally:
        r.close()
    return frames


def animate(trajs, out, *, layout: str = "side", renderer: str = "auto", fps: float = 25.0,
            speed: float = 1.0, size=(480, 360), follow: bool = True, half_width: float | None = None,
            duration: float | None = None, progress=None) -> tuple[Path, str, int]:
    """Write an animation of ``trajs`` (Trajectory objects) to ``out`` (.gif or .mp4).

    ``layout``: ``side`` (a panel each) or ``overlay`` (one panel, a colour each); ``follow``:
    the view moves with the first robot (``half_width`` m either side, default 3 Rw), else it
    holds the whole path. ``speed``: simulated seconds per second. ``progress(stage, done, total)``
    is called as the work goes: stage ``"frames"`` after each frame drawn, ``"write"`` (0 of 1,
    then 1 of 1) around the encoding. Returns (path, renderer used, frames)."""
    if not trajs:
        raise AnimationError("give at least one trajectory")
    if layout not in ("side", "overlay"):
        raise AnimationError(f"--layout: {layout!r}; choose side or overlay")
    if not (fps > 0 and math.isfinite(fps)) or not (speed > 0 and math.isfinite(speed)):
        raise AnimationError("--fps and --speed must be positive")
    for tr in trajs:
        if len(tr) < 2:
            raise AnimationError(f"trajectory of {tr.engine!r} has {len(tr)} row(s); an animation needs two")
    out = _check_out(out)
    if not out.parent.is_dir():
        raise AnimationError(f"--out {str(out)!r}: the folder {str(out.parent)!r} does not exist")
    which = pick_renderer(renderer)
    times = frame_times(trajs, fps, speed, duration)
    all_poses = [poses(tr, times) for tr in trajs]
    labels = [_label(tr) for tr in trajs]
    colours = [COLOURS[k % len(COLOURS)] for k in range(len(trajs))]
    half = half_width if half_width else 3.0 * all_poses[0][0].Rw
    if layout == "overlay":
        panels, labs, cols = [all_poses], [labels], [colours]
    else:
        panels, labs, cols = [[ps] for ps in all_poses], [[x] for x in labels], [[c] for c in colours]
    render = _render_mujoco if which == "mujoco" else _render_matplotlib
    n = len(times)
    step = None if progress is None else (lambda k: progress("frames", k, n))
    frames = render(panels, labs, cols, tuple(int(v) for v in size), follow, half, times, step)
    if progress is not None:
        progress("write", 0, 1)
    _write_frames(frames, out, fps)
    if progress is not None:
        progress("write", 1, 1)
    return out, which, len(frames)
