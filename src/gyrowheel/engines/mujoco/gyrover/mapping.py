"""Paper coordinates <-> MuJoCo qpos/qvel: the only place where this engine converts states.

Two chains (``model.py``, docs/engines/mujoco.md "The model"):

``ball`` (the default)::

    qpos = [x, y, z, qw, qx, qy, qz, q3, q7, q8]    (bare disk: [x, y, z, qw, qx, qy, qz])
    qvel = [xdot, ydot, zdot, wx, wy, wz, q3dot, q7dot, q8dot]

(x, y, z) is the wheel centre C* in A (three slides of the body ``centre``, which never turns),
the quaternion the wheel's orientation relative to B0 (a ball joint, so (wx, wy, wz) is the
wheel's angular velocity in its own frame C), q3 the hinge between the wheel and the carrier
(the carrier is C turned back by q3 about b3, so it is B while its pitch constraint holds),
q7 the tilt hinge about -b1 and q8 the rotor hinge about f3. q1, q2, q3 come from the wheel's
pose (``kinematics.angles_from_wheel``), q3 continued along the carrier hinge's reading.

``hinge`` (the earlier chain)::

    qpos = [x, y, z, q1, q2, q3, q7, q8]        (rotor model; q7, q8 absent for the bare disk)
    qvel = d/dt qpos                             (every joint is a slide or a hinge)

q1 the heading hinge about a_z, q2 the lean hinge about -b1 (so that B is H0 turned by -q2
about b1, docs/conventions.md), q3 the wheel hinge about b3, q7 the tilt hinge about -b1 and q8 the
rotor hinge about f3.

Both: the contact point (q4, q5) = C* - Rw b2, the centre's position and velocity under rolling
without slip, and the generalized speeds u (the wheel's angular velocity in B), all through
:mod:`gyrowheel.models.gyrover.kinematics`. tests/test_engine_mujoco.py checks both chains against MuJoCo's own
body poses and velocities, so that these readings really are the paper's angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ....contract import roundtrip_states
from ....models.gyrover import kinematics as kin
from ..common import mat_to_quat, quat_to_mat

__all__ = ["Layout", "layout", "rim_height", "to_engine", "from_engine", "wheel_motion", "lean",
           "qpos_rate", "normalize", "contact_diagnostics", "quat_to_mat", "mat_to_quat", "R_B0", "roundtrip_error"]

CHAINS = ("ball", "hinge")

# the wheel's (ball chain) and the carrier's (hinge chain) frame at qpos0: B0, b1 = a_x, b2 = a_z,
# b3 = -a_y (the lean frame at q1 = q2 = 0); as a MuJoCo quaternion (w, x, y, z) in model._QUAT_B0
R_B0 = kin.R_AB(0.0, 0.0)


@dataclass(frozen=True)
class Layout:
    """Where each coordinate sits: qpos indices (``x`` .. ``spin``) and dof indices (``*_dof``).

    Slides and hinges have one qpos and one dof entry; the ball joint (``quat``: 4 qpos entries,
    ``ang``: 3 dofs) has none of ``heading``, ``lean``."""

    rotor: bool
    chain: str
    nq: int
    nv: int
    x: int = 0
    y: int = 1
    z: int = 2
    heading: int | None = None
    lean: int | None = None
    quat: int | None = None
    ang: int | None = None
    wheel: int | None = None
    wheel_dof: int | None = None
    tilt: int | None = None
    tilt_dof: int | None = None
    spin: int | None = None
    spin_dof: int | None = None


def layout(rotor: bool = True, chain: str = "ball") -> Layout:
    """The robot (rotor: tilt and spin joints) or the bare disk, in the ``ball`` or ``hinge`` chain."""
    if chain == "hinge":
        if rotor:
            return Layout(rotor=True, chain="hinge", nq=8, nv=8, heading=3, lean=4, wheel=5, wheel_dof=5,
                          tilt=6, tilt_dof=6, spin=7, spin_dof=7)
        return Layout(rotor=False, chain="hinge", nq=6, nv=6, heading=3, lean=4, wheel=5, wheel_dof=5)
    if chain != "ball":
        raise ValueError(f"chain must be one of {CHAINS}, got {chain!r}")
    if rotor:
        return Layout(rotor=True, chain="ball", nq=10, nv=9, quat=3, ang=3, wheel=7, wheel_dof=6,
                      tilt=8, tilt_dof=7, spin=9, spin_dof=8)
    return Layout(rotor=False, chain="ball", nq=7, nv=6, quat=3, ang=3)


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


# ------------------------------------------------------------------ quaternions (w, x, y, z): ../common.py


def _quat_rate(q, w_local):
    """dq/dt = 1/2 q (x) (0, w) for a body-frame angular velocity w (MuJoCo's ball joint)."""
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    wx, wy, wz = np.moveaxis(w_local, -1, 0)
    return 0.5 * np.stack([-qx * wx - qy * wy - qz * wz,
                           qw * wx + qy * wz - qz * wy,
                           qw * wy - qx * wz + qz * wx,
                           qw * wz + qx * wy - qy * wx], -1)


# ------------------------------------------------------------------------------ conversions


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
    qvel = np.zeros(np.shape(q1) + (lay.nv,))
    qpos[..., lay.x], qpos[..., lay.y] = xc[..., 0], xc[..., 1]
    qpos[..., lay.z] = xc[..., 2] if height is None else height
    qvel[..., lay.x], qvel[..., lay.y], qvel[..., lay.z] = (bv["v_C"][..., i] for i in range(3))
    if lay.chain == "hinge":
        qpos[..., lay.heading], qpos[..., lay.lean], qpos[..., lay.wheel] = q1, q2, q3
        qvel[..., lay.heading], qvel[..., lay.lean], qvel[..., lay.wheel] = bv["q1d"], bv["q2d"], bv["q3d"]
    else:
        RC = kin.R_AC(q1, q2, q3)
        qpos[..., lay.quat:lay.quat + 4] = mat_to_quat(R_B0.T @ RC)
        qvel[..., lay.ang:lay.ang + 3] = np.einsum("...ji,...j->...i", RC, bv["w_C"])
        if lay.wheel is not None:
            qpos[..., lay.wheel], qvel[..., lay.wheel_dof] = q3, bv["q3d"]
    if lay.rotor:
        qpos[..., lay.tilt], qpos[..., lay.spin] = q7, q8
        qvel[..., lay.tilt_dof], qvel[..., lay.spin_dof] = q7dot, Omega
    return qpos, qvel


def wheel_motion(qpos, qvel, lay: Layout):
    """The wheel's pose and motion in A from (N, nq) qpos and (N, nv) qvel.

    Returns (R_AC, x_C, v_C, w_C): wheel orientation (N, 3, 3), centre (N, 3), centre velocity
    (N, 3) and angular velocity (N, 3), all in A coordinates.
    """
    qpos = np.atleast_2d(qpos)
    qvel = np.atleast_2d(qvel)
    x_C = qpos[:, [lay.x, lay.y, lay.z]]
    v_C = qvel[:, [lay.x, lay.y, lay.z]]
    if lay.chain == "hinge":
        q1, q2, q3 = qpos[:, lay.heading], qpos[:, lay.lean], qpos[:, lay.wheel]
        RB = kin.R_AB(q1, q2)
        az = np.array([0.0, 0.0, 1.0])
        # the chain's joint axes: heading about a_z, lean about -b1, wheel about b3
        w_C = (qvel[:, lay.heading, None] * az - qvel[:, lay.lean, None] * RB[:, :, 0]
               + qvel[:, lay.wheel, None] * RB[:, :, 2])
        return Motion((kin.R_AC(q1, q2, q3), x_C, v_C, w_C))
    R_AC = R_B0 @ quat_to_mat(qpos[:, lay.quat:lay.quat + 4])
    w_C = np.einsum("nij,nj->ni", R_AC, qvel[:, lay.ang:lay.ang + 3])
    return Motion((R_AC, x_C, v_C, w_C))


class Motion(tuple):
    """:func:`wheel_motion`'s (R_AC, x_C, v_C, w_C), keeping the wheel's angles once computed
    (:func:`wheel_angles`), so that the rows and the contact diagnostics share them."""

    angles = None


def wheel_angles(R_AC, motion=None):
    """kinematics.wheel_angles of R_AC, computed once per :class:`Motion`."""
    if motion is None or not isinstance(motion, Motion):
        return kin.wheel_angles(R_AC)
    if motion.angles is None:
        motion.angles = kin.wheel_angles(R_AC)
    return motion.angles


def lean(qpos, lay: Layout):
    """q2 (rad) of (N, nq) qpos, cheaply (the fall check): a_z . b3 = sin q2."""
    qpos = np.atleast_2d(qpos)
    if lay.chain == "hinge":
        return qpos[:, lay.lean]
    w, x, y, z = qpos[:, lay.quat:lay.quat + 4].T
    n2 = w * w + x * x + y * y + z * z
    # row 2 of R_B0 is (0, 1, 0): a_z . b3 = R_q[1, 2]
    return np.arcsin(np.clip(2.0 * (y * z - w * x) / n2, -1.0, 1.0))


def from_engine(qpos, qvel, Rw, lay: Layout, *, q7=None, like=None, motion=None):
    """Paper state (q (N, 6), u (N, 3)) of N engine states.

    hinge chain: q1, q2, q3 are the hinge readings (continuous). ball chain: q1, q2, q3 from
    the wheel's pose, q1 (and for the bare disk q3) unwrapped along the N states, the first
    within pi of ``like`` = (q1, q3) when given; the robot's q3 continued along its carrier
    hinge. q4, q5 are the ideal contact point C* - Rw b2 and u the wheel's angular velocity in
    B, both from kinematics. For the bare disk (no tilt joint) ``q7`` (N,) gives the tilt.
    ``motion``: :func:`wheel_motion` of these states, when the caller has it already.
    """
    qpos = np.atleast_2d(qpos)
    qvel = np.atleast_2d(qvel)
    R_AC, x_C, _, w_C = motion if motion is not None else wheel_motion(qpos, qvel, lay)
    q1, q2, q3, q4, q5, u1, u2, u3 = kin.state_from_wheel(R_AC, x_C, w_C, Rw, angles=wheel_angles(R_AC, motion))
    if lay.chain == "hinge":
        q1, q2, q3 = qpos[:, lay.heading], qpos[:, lay.lean], qpos[:, lay.wheel]
    else:
        ref1, ref3 = like if like is not None else (None, None)
        q1 = kin.unwrap_like(q1, ref1)
        if lay.wheel is not None:
            h = qpos[:, lay.wheel]
            q3 = h + np.angle(np.exp(1j * (q3 - h)))
        else:
            q3 = kin.unwrap_like(q3, ref3)
    if lay.rotor:
        q7 = qpos[:, lay.tilt]
    elif q7 is None:
        q7 = np.zeros(len(qpos))
    q = np.column_stack([q1, q2, q3, q4, q5, q7])
    return q, np.column_stack([u1, u2, u3])


def qpos_rate(qpos, qvel, lay: Layout):
    """d/dt qpos (N, nq) from qvel (N, nv): qvel itself for slides and hinges, 1/2 q (x) (0, w)
    for the ball joint's quaternion (cubic Hermite resampling uses it as the slope)."""
    qpos = np.atleast_2d(qpos)
    qvel = np.atleast_2d(qvel)
    if lay.chain == "hinge":
        return qvel.copy()
    out = np.empty_like(qpos)
    a, b = lay.quat, lay.ang
    out[:, :a] = qvel[:, :b]
    out[:, a:a + 4] = _quat_rate(qpos[:, a:a + 4], qvel[:, b:b + 3])
    out[:, a + 4:] = qvel[:, b + 3:]
    return out


def normalize(qpos, lay: Layout):
    """qpos with its quaternion (ball chain) scaled back to unit length (after interpolation)."""
    qpos = np.array(np.atleast_2d(qpos), dtype=float)
    if lay.quat is not None:
        qq = qpos[:, lay.quat:lay.quat + 4]
        qpos[:, lay.quat:lay.quat + 4] = qq / np.linalg.norm(qq, axis=1, keepdims=True)
    return qpos


def contact_diagnostics(qpos, qvel, Rw, lay: Layout, *, motion=None):
    """``slip`` (m/s): horizontal speed of the wheel's material point at the ideal contact (the
    lowest rim point in the wheel plane), from the state itself; ``penetration`` (m):
    Rw cos q2 - z(C*). ``motion``: :func:`wheel_motion` of these states, when the caller has it."""
    R_AC, x_C, v_C, w_C = motion if motion is not None else wheel_motion(qpos, qvel, lay)
    c = kin.contact_slip(R_AC, x_C, v_C, w_C, Rw, angles=wheel_angles(R_AC, motion))
    return {"slip": c["slip_speed"], "penetration": c["penetration"]}


def roundtrip_error(scenario) -> float:
    """Max abs difference of paper states mapped to qpos/qvel and back, in both chains: the
    scenario's initial state and two asymmetric ones (every coordinate and speed nonzero, q2 of
    both signs); the bare disk has no tilt joint, so its q7 is passed through."""
    ini = scenario.initial
    q, u = roundtrip_states(scenario)
    rotor = scenario.params.has_rotor
    Rw = scenario.params.Rw
    err = 0.0
    for chain in CHAINS:
        lay = layout(rotor, chain)
        for i in range(len(q)):
            qpos, qvel = to_engine(q[i], u[i], 0.3, ini.Omega, Rw, lay)
            q_back, u_back = from_engine(qpos, qvel, Rw, lay, q7=None if rotor else q[i:i + 1, 5],
                                         like=(q[i, 0], q[i, 2]))
            err = max(err, float(np.abs(q_back[0] - q[i]).max()), float(np.abs(u_back[0] - u[i]).max()))
    return err
