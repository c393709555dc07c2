"""The one-wheel robot's figures: the paper's figures 2-4 (robot) and 5-7 (bare disk).

The generalized coordinates over time, the contact path (q4, q5) in the ground plane, and the
rates qdot_i with the generalized speeds u_i. A trajectory is the disk's when its scenario has
I_G = 0 (no rotor inertia). From stored trajectories only.

Every panel is a :func:`harness.drawing.time_cell`: a rate that the nutation dominates (the
robot's 19 Hz, the disk's 3.3 Hz, a band whose scale hides everything slow) is drawn as its
running mean and running amplitude, each on its own scale, over a window of the last periods
with every sample; one legend below the panels.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ...models.gyrover.kinematics import coordinate_rates
from ...models.gyrover.params import Params
from ...output import mkdirs
from ...trajectory import Trajectory
from ..drawing import REFERENCE_STYLE, engine_style, figure_legend, path_figure, time_cell
from ..drawing import contact_path as _contact_path
from ..drawing import invariant_panel as _invariant_panel
from ..drawing import save as _save
from ..drawing import title as _title

__all__ = ["figures", "is_disk", "qdot", "params_of"]


def params_of(traj: Trajectory) -> Params:
    """The robot's parameters recorded in the trajectory's provenance (the paper's if absent)."""
    return Params(**traj.meta.get("scenario", {}).get("params", {}))


def is_disk(traj: Trajectory) -> bool:
    """The bare disk (no rotor inertia, model.Params.has_rotor)."""
    return not params_of(traj).has_rotor


def qdot(traj: Trajectory) -> np.ndarray:
    """(N, 5) rates q1dot..q5dot = S(q) u (model.kinematics.coordinate_rates)."""
    return coordinate_rates(traj["q1"], traj["q2"], traj["u1"], traj["u2"], traj["u3"], params_of(traj).Rw)


def figures(traj: Trajectory, out_dir, prefix: str = "", reference: Trajectory | None = None,
            label: str | None = None) -> list[Path]:
    """Write the three figures for ``traj`` into ``out_dir``, with ``reference`` (a Trajectory of
    the Kane reference on the same scenario) under it when given; ``label`` names the run in the
    legends (default: its engine); returns their paths."""
    out = Path(out_dir)
    mkdirs(out)
    disk = is_disk(traj)
    n0 = 5 if disk else 2
    body = "rolling disk" if disk else "one-wheel robot"
    t = traj.t
    name = traj.meta.get("engine", "engine")
    is_ref = reference is None or reference is traj
    est = dict(color="C0", lw=1.1, zorder=3) if is_ref else engine_style(name)
    est.setdefault("color", "C0")
    lab = label or (name if not is_ref else f"{name} (this run)")
    refs = [] if is_ref else [reference]
    ref_label = "reference (Kane, rtol 1e-12)"
    entries = [(ref_label, dict(REFERENCE_STYLE)) for _ in refs] + [(lab, est)]
    paths = []

    def ser(fn, style=est):
        s = [(r.t, fn(r), dict(REFERENCE_STYLE), ref_label) for r in refs]
        return s + [(t, fn(traj), style, lab)]

    def legend(fig, cells, extra=()):
        figure_legend(fig, entries + list(extra), envelope=any(c.envelope for c in cells),
                      window=any(c.zoom is not None for c in cells), ncol=4)

    fig = plt.figure(figsize=(12, 9.5), layout="constrained")
    gs = fig.add_gridspec(2, 2)
    cells = []
    for k, (col, ylab, scale) in enumerate([
        ("q1", "heading q1 [deg]", np.degrees), ("q2", "lean q2 [deg]", np.degrees),
        ("q4", "contact x, q4 [m]", lambda v: v), ("q5", "contact y, q5 [m]", lambda v: v),
    ]):
        cells.append(time_cell(fig, gs[k // 2, k % 2], ser(lambda tr, c=col, f=scale: f(tr[c])), ylab))
    legend(fig, cells)
    fig.suptitle(_title(traj, f"Fig. {n0}: generalized coordinates of the {body}"))
    paths.append(_save(fig, out / f"{prefix}fig{n0}_coordinates.png"))

    fig, a, z, lg = path_figure()
    path_series = [(r, dict(REFERENCE_STYLE), ref_label) for r in refs] + [(traj, est, lab)]
    _contact_path(a, path_series, zoom_ax=z, legend_ax=lg)
    a.set_title(_title(traj, f"Fig. {n0 + 1}: contact path of the {body}"))
    paths.append(_save(fig, out / f"{prefix}fig{n0 + 1}_contact_path.png"))

    qd = qdot(traj)
    qdr = [qdot(r) for r in refs]
    fig = plt.figure(figsize=(18, 11.5), layout="constrained")
    gs = fig.add_gridspec(2, 4)
    cells = []
    for i, ylab in enumerate(["q1dot [rad/s]", "q2dot [rad/s]", "q3dot [rad/s]"]):
        s = [(r.t, q[:, i], dict(REFERENCE_STYLE), ref_label) for r, q in zip(refs, qdr)] + [(t, qd[:, i], est, lab)]
        cells.append(time_cell(fig, gs[0, i], s, ylab))
    q5 = dict(est, color="C9", linestyle="--") if est.get("color") != "C9" else dict(est, color="C1", linestyle="--")
    ref5 = dict(REFERENCE_STYLE, linestyle=(0, (3, 1.5)))  # the reference's q5dot: told from its q4dot
    s = [(r.t, q[:, 3], dict(REFERENCE_STYLE), ref_label) for r, q in zip(refs, qdr)]
    s += [(r.t, q[:, 4], ref5, ref_label) for r, q in zip(refs, qdr)]
    s += [(t, qd[:, 3], est, f"{lab}: q4dot"), (t, qd[:, 4], q5, f"{lab}: q5dot")]
    cells.append(time_cell(fig, gs[0, 3], s, "contact velocity q4dot, q5dot [m/s]"))
    for i in range(3):
        cells.append(time_cell(fig, gs[1, i], ser(lambda tr, c=f"u{i + 1}": tr[c], dict(est, color="C2") if is_ref else est),
                               f"u{i + 1} [rad/s]"))
    a = fig.add_subplot(gs[1, 3])
    _invariant_panel(a, [(r, dict(REFERENCE_STYLE), ref_label) for r in refs] + [(traj, est, lab)])
    a.set_xlabel("time t [s]", fontsize=9)
    extra = [(f"{lab}: q4dot (contact velocity)", est), (f"{lab}: q5dot (contact velocity)", q5)]
    if refs:
        extra.append(("reference: q5dot (contact velocity)", ref5))
    if is_ref:
        extra.append((f"{lab}: u1, u2, u3", dict(est, color="C2")))
    legend(fig, cells, extra)
    fig.suptitle(_title(traj, f"Fig. {n0 + 2}: rates qdot_i and generalized speeds u_i of the {body}"))
    paths.append(_save(fig, out / f"{prefix}fig{n0 + 2}_rates.png"))
    return paths
