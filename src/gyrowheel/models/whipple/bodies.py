"""The bicycle's four bodies, as an engine must build them (Meijaard et al. 2007, Table 1 and Sec. 2).

One place for the masses, inertia tensors, mass centres and driven joints of the rear wheel R,
the rear frame B (with the rider), the front frame H (fork and handlebar) and the front wheel
F. Frames and positions are Meijaard's reference configuration (upright, straight, rear contact
at the origin; x forward, y right, z down), so the mass centres above the ground have z < 0;
the tensors are about each body's mass centre in those axes, the product I_xz as Table 1 gives
it (a tensor entry).
"""

from __future__ import annotations

from ...modelspec import Body, diagonal_inertia
from .params import Params

__all__ = ["bodies", "by_name"]

_REF = "reference configuration (x forward, y right, z down)"


def bodies(p: Params) -> tuple[Body, ...]:
    """(R, B, H, F) for parameters ``p``."""
    return (
        Body("R", _REF, p.mR, diagonal_inertia(p.IRxx, p.IRyy, p.IRxx), centre=(0.0, 0.0, -p.rR), parent="B",
             joint="rear wheel angle about the rear axle (y)", drive="torque"),  # T_theta
        Body("B", _REF, p.mB, ((p.IBxx, 0.0, p.IBxz), (0.0, p.IByy, 0.0), (p.IBxz, 0.0, p.IBzz)),
             centre=(p.xB, 0.0, p.zB), parent="ground",
             joint="x, y, yaw, roll, pitch (pitch dependent: both wheels touch the ground)", drive="torque"),  # T_phi
        Body("H", _REF, p.mH, ((p.IHxx, 0.0, p.IHxz), (0.0, p.IHyy, 0.0), (p.IHxz, 0.0, p.IHzz)),
             centre=(p.xH, 0.0, p.zH), parent="B", joint="steer about the steer axis, tilted lam from z",
             drive="torque"),  # T_delta
        Body("F", _REF, p.mF, diagonal_inertia(p.IFxx, p.IFyy, p.IFxx), centre=(p.w, 0.0, -p.rF), parent="H",
             joint="front wheel angle about the front axle"),
    )


def by_name(p: Params) -> dict:
    """{name: Body}."""
    return {b.name: b for b in bodies(p)}
