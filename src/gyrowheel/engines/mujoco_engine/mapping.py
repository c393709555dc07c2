"""Paper coordinates <-> MuJoCo qpos/qvel: the only place where this engine converts states.

The chain of ``mjcf.py`` is built so that its joint coordinates are, nearly, the paper's own:

    qpos = [x, y, z, q1, q2, q3, q7, q8]        (rotor model; q7, q8 absent for the bare disk)
    qvel = d/dt qpos                             (every joint is a slide or a hinge)

(x, y, z) is the wheel centre C* in A (three slides), q1 the heading hinge about a_z, q2 the
lean hinge about -b1 (so that B is H0 turned by -q2 about b1, PHYSICS.md), q3 the wheel hinge
about b3, q7 the tilt hinge about -b1 and q8 the rotor hinge about f3. What is converted: the
contact point (q4, q5) = C* - Rw b2, the centre's position and velocity under rolling without
slip, and the generalized speeds u (the wheel's angular velocity in B), all through
:mod:`gyrowheel.kinematics`. tests/test_engine_mujoco.py checks the chain against MuJoCo's own
body poses and velocities, so that these joint readings really are the paper's angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import kinematics as kin

__all__ = ["Layout", "layout", "rim_height", "to_engine", "from_engine", "wheel_motion",
           "contact_diagnostics"]


@dataclass(frozen=True)
class Layout:
    """Where each coordinate sits in qpos (the same index in qvel)."""

    rotor: bool
    nq: int
    x: int = 0
    y: int = 1
    z: int = 2
    heading: int = 3
    lean: int = 4
    wheel: int = 5
    tilt: int | None = None
    spin: int | None = None


def layout(rotor: bool = True) -> Layout:
    """The robot (rotor: tilt and spin joints) or the bare disk (no rotor joints)."""
    return Layout(rotor=True, nq=8, tilt=6, spin=7) if rotor else Layout(rotor=False, nq=6)


def rim_height(q2, Rw, rim="ellipsoid", halfwidth=0.0):
    """Height of C* at which the rim geom's lowest point touches z = 0 (m).

    The ideal knife edge touches at Rw cos q2; an ellipsoid with radii (Rw, Rw, w) at
    sqrt(Rw^2 cos^2 q2 + w^2 sin^2 q2), a cylinder of half-width w at Rw cos q2 + w |sin q2|.
    """
    c, s = np.cos(q2), np.sin(q2)
    if rim == "ellipsoid":
        return np.sqrt((Rw * c) ** 2 + (halfwidth * s) ** 2)
    if rim == "cylinder":
        return Rw * c + halfwidth * np.abs(s)
    return Rw * c


def to_engine(q, u, q7dot, Omega, Rw, lay: Layout, *, height=None, q8=0.0):
    """(qpos, qvel) of the paper state q = (q1, q2, q3, q4, q5, q7), u = (u1, u2, u3).

    Rolling without slip fixes the centre's velocity (kinematics.body_velocities); ``height``
    (m) is z(C*), default Rw cos q2 (the knife edge touching); ``q8`` the rotor angle, q7dot
    the tilt rate and Omega the rotor's spin rate. One state (1-D q, u) or N ((N, 6), (N, 3)).
    """
    q = np.asarray(q, dtype=float)
    u = np.asarray(u, dtype=float)
    q1, q2, q3, q4, q5, q7 = np.moveaxis(q, -1, 0)
    u1, u2, u3 = np.moveaxis(u, -1, 0)
    bv = kin.body_velocities(q1, q2, q7, u1, u2, u3, q7dot, Omega, Rw)
    xc = kin.centre(q1, q2, q4, q5, Rw)
    qpos = np.zeros(np.shape(q1) + (lay.nq,))
    qvel = np.zeros_like(qpos)
    qpos[..., lay.x], qpos[..., lay.y] = xc[..., 0], xc[..., 1]
    qpos[..., lay.z] = xc[..., 2] if height is None else height
    qvel[..., lay.x], qvel[..., lay.y], qvel[..., lay.z] = (bv["v_C"][..., i] for i in range(3))
    qpos[..., lay.heading], qpos[..., lay.lean], qpos[..., lay.wheel] = q1, q2, q3
    qvel[..., lay.heading], qvel[..., lay.lean], qvel[..., lay.wheel] = bv["q1d"], bv["q2d"], bv["q3d"]
    if lay.rotor:
        qpos[..., lay.tilt], qpos[..., lay.spin] = q7, q8
        qvel[..., lay.tilt], qvel[..., lay.spin] = q7dot, Omega
    return qpos, qvel


def wheel_motion(qpos, qvel, lay: Layout):
    """The wheel's pose and motion in A from (N, nq) qpos and (N, nv) qvel.

    Returns (R_AC, x_C, v_C, w_C): wheel orientation (N, 3, 3), centre (N, 3), centre velocity
    (N, 3) and angular velocity (N, 3), all in A coordinates.
    """
    qpos = np.atleast_2d(qpos)
    qvel = np.atleast_2d(qvel)
    q1, q2, q3 = qpos[:, lay.heading], qpos[:, lay.lean], qpos[:, lay.wheel]
    RB = kin.R_AB(q1, q2)
    az = np.array([0.0, 0.0, 1.0])
    # the chain's joint axes: heading about a_z, lean about -b1, wheel about b3
    w_C = (qvel[:, lay.heading, None] * az - qvel[:, lay.lean, None] * RB[:, :, 0]
           + qvel[:, lay.wheel, None] * RB[:, :, 2])
    x_C = qpos[:, [lay.x, lay.y, lay.z]]
    v_C = qvel[:, [lay.x, lay.y, lay.z]]
    return kin.R_AC(q1, q2, q3), x_C, v_C, w_C


def from_engine(qpos, qvel, Rw, lay: Layout, *, q7=None):
    """Paper state (q (N, 6), u (N, 3)) of N engine states.

    q1, q2, q3 are the hinge readings (continuous: no unwrapping needed); q4, q5 the ideal
    contact point C* - Rw b2 and u the wheel's angular velocity in B, both from kinematics.
    For the bare disk (no tilt joint) ``q7`` (N,) gives the prescribed tilt.
    """
    qpos = np.atleast_2d(qpos)
    qvel = np.atleast_2d(qvel)
    R_AC, x_C, _, w_C = wheel_motion(qpos, qvel, lay)
    _, _, _, q4, q5, u1, u2, u3 = kin.state_from_wheel(R_AC, x_C, w_C, Rw)
    if lay.rotor:
        q7 = qpos[:, lay.tilt]
    elif q7 is None:
        q7 = np.zeros(len(qpos))
    q = np.column_stack([qpos[:, lay.heading], qpos[:, lay.lean], qpos[:, lay.wheel], q4, q5, q7])
    return q, np.column_stack([u1, u2, u3])


def contact_diagnostics(qpos, qvel, Rw, lay: Layout):
    """``slip`` (m/s): horizontal speed of the wheel's material point at the ideal contact (the
    lowest rim point in the wheel plane), from the state itself; ``penetration`` (m):
    Rw cos q2 - z(C*)."""
    R_AC, x_C, v_C, w_C = wheel_motion(qpos, qvel, lay)
    c = kin.contact_slip(R_AC, x_C, v_C, w_C, Rw)
    return {"slip": c["slip_speed"], "penetration": c["penetration"]}
