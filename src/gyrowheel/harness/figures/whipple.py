"""The bicycle's figures and animation frames, from stored trajectories only.

Figures: the generic ones (every coordinate and speed, the ground path; harness/figures); the
animation: both wheels (rims and two spokes each, so their spin shows), the rear frame from
the rear hub to the head, the steering axis down to the ground (its tilt lam and the trail c),
the fork to the front hub, and the rear contact's path. Geometry from
gyrowheel.models.whipple.geometry alone; drawn with z up (Meijaard's z points down: the
drawing flips y and z, a half turn about x, so left and right are as seen from behind).
"""

from __future__ import annotations

import numpy as np

from ...models.whipple.geometry import bodies, rim
from ...models.whipple.params import Params
from . import generic_figures

__all__ = ["figures", "drawings"]

_FLIP = np.array([1.0, -1.0, -1.0])  # Meijaard's (x fwd, y right, z down) -> drawn (x, y left, z up)


def figures(traj, out_dir, prefix: str = "", reference=None, label=None):
    return generic_figures(traj, out_dir, prefix=prefix, reference=reference, label=label)


def _params(traj) -> Params:
    d = (traj.meta.get("scenario") or {}).get("params")
    return Params(**d) if d else Params()


def drawings(traj, times) -> list:
    """One ``animation.Drawing`` per time (after a fall the last row holds)."""
    from ..animation import Drawing, path_so_far

    p = _params(traj)
    t = np.asarray(traj.t, float)
    tt = np.clip(np.asarray(times, float), t[0], t[-1])
    names = ("x", "y", "yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel")
    cols = {k: np.interp(tt, t, traj[k]) for k in names}
    P_all = np.column_stack([traj["x"], traj["y"], np.zeros(len(t))]) * _FLIP
    out = []
    for i, ti in enumerate(tt):
        b = bodies([cols[k][i] for k in names], p)
        lines = []
        for c, R, r in ((b["C_R"], b["R_wR"], p.rR), (b["C_F"], b["R_wF"], p.rF)):
            lines.append((rim(c, R, r) * _FLIP, 2.0))
            for e in (R[:, 0], R[:, 2]):
                lines.append((np.array([c - r * e, c + r * e]) * _FLIP, 1.0))
        lines.append((np.array([b["C_R"], b["S_top"]]) * _FLIP, 2.5))  # the rear frame
        lines.append((np.array([b["S_top"], b["C_F"]]) * _FLIP, 2.5))  # head and fork
        lines.append((np.array([b["C_F"], b["S_ground"]]) * _FLIP, 0.8))  # the steering axis on to the ground
        lines.append((np.array([b["P_F"], b["S_ground"]]) * _FLIP, 0.8))  # the trail
        k = int(np.searchsorted(t, ti, side="right"))
        path = path_so_far(P_all, k)
        # the view follows the middle of the wheelbase, 0.45 w of scale (1.35 w either side), seen
        # from behind on the left, whatever the heading
        head = (b["R_B"][:, 0] * _FLIP)
        azim = float(np.degrees(np.arctan2(head[1], head[0]))) - 150.0
        out.append(Drawing(float(ti), 0.5 * (b["C_R"] + b["C_F"]) * _FLIP, b["P_R"] * _FLIP, lines, path, 0.45 * p.w,
                           azim))
    return out
