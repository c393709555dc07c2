"""The one-wheel robot's figures: the paper's figures 2-4 (robot) and 5-7 (bare disk).

The generalized coordinates over time, the contact path (q4, q5) in the ground plane, and the
rates qdot_i with the generalized speeds u_i. A trajectory is the disk's when its scenario has
I_G = 0 (no rotor inertia). From stored trajectories only.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ...models.gyrover.kinematics import coordinate_rates
from ...models.gyrover.params import Params
from ...output import mkdirs
from ...trajectory import Trajectory
from ..drawing import REFERENCE_STYLE, engine_style
from ..drawing import contact_path as _contact_path
from ..drawing import invariant_panel as _invariant_panel
from ..drawing import panel as _panel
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
    paths = []

    def ser(fn, style=est, label=lab):
        s = [(r.t, fn(r), dict(REFERENCE_STYLE), "reference (Kane, rtol 1e-12)") for r in refs]
        return s + [(t, fn(traj), style, label)]

    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for a, (col, ylab, scale) in zip(ax.flat, [
        ("q1", "heading q1 [deg]", np.degrees), ("q2", "lean q2 [deg]", np.degrees),
        ("q4", "contact x, q4 [m]", lambda v: v), ("q5", "contact y, q5 [m]", lambda v: v),
    ]):
        _panel(a, t, ser(lambda tr, c=col, f=scale: f(tr[c])), ylab)
    for a in ax[1]:
        a.set_xlabel("time t [s]")
    ax[0, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle(_title(traj, f"Fig. {n0}: generalized coordinates of the {body}"))
    paths.append(_save(fig, out / f"{prefix}fig{n0}_coordinates.png"))

    fig, a = plt.subplots(figsize=(7, 7))
    path_series = []
    for r in refs:
        path_series.append((r, dict(REFERENCE_STYLE), "reference (Kane, rtol 1e-12)"))
    path_series.append((traj, est, lab))
    _contact_path(a, path_series)
    a.set_title(_title(traj, f"Fig. {n0 + 1}: contact path of the {body}"))
    paths.append(_save(fig, out / f"{prefix}fig{n0 + 1}_contact_path.png"))

    qd = qdot(traj)
    qdr = [qdot(r) for r in refs]
    fig, ax = plt.subplots(2, 4, figsize=(16, 7.5), sharex=True)
    for i, ylab in enumerate(["q1dot [rad/s]", "q2dot [rad/s]", "q3dot [rad/s]"]):
        s = [(r.t, q[:, i], dict(REFERENCE_STYLE), "reference") for r, q in zip(refs, qdr)] + [(t, qd[:, i], est, lab)]
        _panel(ax[0, i], t, s, ylab)
    s = [(r.t, q[:, 3], dict(REFERENCE_STYLE), "reference q4dot") for r, q in zip(refs, qdr)]
    s += [(t, qd[:, 3], est, f"{lab}: q4dot"), (t, qd[:, 4], dict(est, color="C9", linestyle="--"), f"{lab}: q5dot")]
    s += [(r.t, q[:, 4], dict(REFERENCE_STYLE), "reference q5dot") for r, q in zip(refs, qdr)]
    _panel(ax[0, 3], t, s, "contact velocity [m/s]")
    ax[0, 3].legend(loc="lower left", fontsize=6)
    for i in range(3):
        _panel(ax[1, i], t, ser(lambda tr, c=f"u{i + 1}": tr[c], dict(est, color="C2") if is_ref else est), f"u{i + 1} [rad/s]")
    _invariant_panel(ax[1, 3], [(r, dict(REFERENCE_STYLE), "reference") for r in refs] + [(traj, est, lab)])
    for a in ax[1]:
        a.set_xlabel("time t [s]")
    fig.suptitle(_title(traj, f"Fig. {n0 + 2}: rates qdot_i and generalized speeds u_i of the {body}"))
    paths.append(_save(fig, out / f"{prefix}fig{n0 + 2}_rates.png"))
    return paths



