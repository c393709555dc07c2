"""Paper coordinates <-> poses and velocities of the bodies in the inertial frame A.

The one place where the geometry of docs/conventions.md becomes numbers. Every engine adapter maps
its state through these functions (its own module adds only its engine's conventions:
quaternion order, joint signs, where its joint frames sit).

Rotation matrices ``R_AX`` have the unit vectors of frame X as columns, in A coordinates:
a vector with X-components v has A-components ``R_AX @ v``. Frames: B lean (b1 heading, b2
from P to C*, b3 axle), C wheel, F gimbal, G rotor (q8 = rotor angle about f3). All functions
take scalars or equal-length arrays and return arrays with a trailing (3,) or (3, 3).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "R_x", "R_z", "R_AB", "coordinate_rates", "R_AC", "R_AF", "R_AG", "centre", "contact_point",
    "body_velocities", "angles_from_wheel", "speeds_from_wheel", "contact_slip",
    "state_from_wheel", "unwrap_like", "wheel_angles",
]


def _a(x):
    return np.asarray(x, dtype=float)


def R_x(a):
    a = _a(a)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def R_z(a):
    a = _a(a)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


# B0 (upright): b1 = h1, b2 = a_z, b3 = h1 x a_z = -h2, as columns in H coordinates
_R_HB0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def R_AB(q1, q2):
    """Lean frame: H = A turned by q1 about a_z; B = B0 turned by -q2 about b1."""
    if np.ndim(q1) == 0 and np.ndim(q2) == 0:  # one pose: the product written out (the same bits)
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        return np.array([[c1, -s1 * s2, s1 * c2], [s1, c1 * s2, -c1 * c2], [0.0, c2, s2]])
    # many poses: the same product written out, element by element (R_z(q1) @ R_HB0 @ R_x(-q2)
    # as matrix products cost 0.6 ms per 250 rows, most of the harness's MuJoCo mapping; issue 22)
    q1, q2 = np.broadcast_arrays(_a(q1), _a(q2))
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    R = np.empty(q1.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = c1, -s1 * s2, s1 * c2
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = s1, c1 * s2, -c1 * c2
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = 0.0, c2, s2
    return R


def R_AC(q1, q2, q3):
    """Wheel: B turned by q3 about b3."""
    return R_AB(q1, q2) @ R_z(q3)


def R_AF(q1, q2, q7):
    """Gimbal: B turned by -q7 about b1."""
    return R_AB(q1, q2) @ R_x(-_a(q7))


def R_AG(q1, q2, q7, q8):
    """Rotor: F turned by q8 about f3."""
    return R_AF(q1, q2, q7) @ R_z(q8)


def centre(q1, q2, q4, q5, Rw):
    """Position of the wheel centre C* in A (m): P + Rw b2, at height Rw cos q2."""
    b2 = R_AB(q1, q2)[..., :, 1]
    P = np.stack([_a(q4), _a(q5), np.zeros_like(_a(q4))], -1)
    return P + Rw * b2


def contact_point(q4, q5):
    return np.stack([_a(q4), _a(q5), np.zeros_like(_a(q4))], -1)


def coordinate_rates(q1, q2, u1, u2, u3, Rw):
    """(q1dot, ..., q5dot) = S(q) u under rolling without slip (docs/conventions.md, kinematics),
    stacked on a trailing axis of 5."""
    q1, q2, u1, u2, u3 = (_a(x) for x in (q1, q2, u1, u2, u3))
    tan2 = np.tan(q2)
    roll = Rw * (u2 * tan2 - u3)
    return np.stack([u2 / np.cos(q2), -u1, u3 - u2 * tan2, roll * np.cos(q1), roll * np.sin(q1)], -1)


def body_velocities(q1, q2, q7, u1, u2, u3, q7d, Omega, Rw):
    """Velocities in A coordinates under rolling without slip (docs/conventions.md).

    Returns dict: ``v_C`` (centre, m/s), ``w_B`` (lean frame / carrier), ``w_C`` (wheel),
    ``w_F`` (gimbal), ``w_G`` (rotor), all rad/s, and the rates ``q1d, q2d, q3d, q4d, q5d``.
    """
    q1, q2, u1, u2, u3 = (_a(x) for x in (q1, q2, u1, u2, u3))
    RB = R_AB(q1, q2)
    b1, b2, b3 = RB[..., :, 0], RB[..., :, 1], RB[..., :, 2]
    tan2 = np.tan(q2)
    w_C = u1[..., None] * b1 + u2[..., None] * b2 + u3[..., None] * b3
    w_B = u1[..., None] * b1 + u2[..., None] * b2 + (u2 * tan2)[..., None] * b3
    w_F = w_B - _a(q7d)[..., None] * b1
    f3 = R_AF(q1, q2, q7)[..., :, 2]
    w_G = w_F + _a(Omega)[..., None] * f3
    v_C = Rw * (u1[..., None] * b3 - u3[..., None] * b1)
    roll = Rw * (u2 * tan2 - u3)
    return {
        "v_C": v_C, "w_B": w_B, "w_C": w_C, "w_F": w_F, "w_G": w_G,
        "q1d": u2 / np.cos(q2), "q2d": -u1, "q3d": u3 - u2 * tan2,
        "q4d": roll * np.cos(q1), "q5d": roll * np.sin(q1),
    }


def angles_from_wheel(R_AC_):
    """(q1, q2, q3) from the wheel's orientation, each in (-pi, pi]; see :func:`unwrap_like`."""
    return wheel_angles(R_AC_)[:3]


def wheel_angles(R_AC_):
    """(q1, q2, q3, R_AB(q1, q2)): :func:`angles_from_wheel` and the lean frame it computes on the
    way, for the callers that need both (:func:`state_from_wheel`, :func:`contact_slip` take it
    as ``angles``: the same numbers, computed once; issue 22)."""
    R = _a(R_AC_)
    b3 = R[..., :, 2]  # the axle: (cos q2 sin q1, -cos q2 cos q1, sin q2)
    q2 = np.arcsin(np.clip(b3[..., 2], -1.0, 1.0))
    q1 = np.arctan2(b3[..., 0], -b3[..., 1])
    RB = R_AB(q1, q2)
    c1 = R[..., :, 0]
    q3 = np.arctan2(np.sum(c1 * RB[..., :, 1], -1), np.sum(c1 * RB[..., :, 0], -1))
    return q1, q2, q3, RB


def speeds_from_wheel(R_AC_, w_C):
    """(u1, u2, u3): the wheel's angular velocity (A coordinates) in the lean frame B."""
    q1, q2, _ = angles_from_wheel(R_AC_)
    RB = R_AB(q1, q2)
    w = _a(w_C)
    return tuple(np.sum(w * RB[..., :, i], -1) for i in range(3))


def contact_slip(R_AC_, x_C, v_C, w_C, Rw, angles=None):
    """Kinematics of the ideal contact of a knife-edge wheel with pose (R_AC, x_C).

    Returns dict: ``P`` the lowest rim point (m), ``vP`` the velocity of the wheel's material
    point there (m/s, all three components), ``slip`` its horizontal part, ``slip_speed`` the
    norm of that, ``penetration`` Rw cos q2 - z(C*) (m, positive = the rim is below the ground).
    ``angles``: :func:`wheel_angles` of R_AC when the caller has it.
    """
    q1, q2, _, RB = angles if angles is not None else wheel_angles(R_AC_)
    b2 = RB[..., :, 1]
    x_C, v_C, w_C = _a(x_C), _a(v_C), _a(w_C)
    P = x_C - Rw * b2
    vP = v_C + np.cross(w_C, P - x_C)
    vP_h = vP.copy()
    vP_h[..., 2] = 0.0
    return {
        "P": P,
        "vP": vP,
        "slip": vP_h,
        "slip_speed": np.linalg.norm(vP_h, axis=-1),
        "penetration": Rw * np.cos(q2) - x_C[..., 2],
    }


def state_from_wheel(R_AC_, x_C, w_C, Rw, angles=None):
    """(q1..q5, u1..u3) of a wheel pose and angular velocity; q4, q5 the lowest rim point
    (the angles and the lean frame computed once: what angles_from_wheel and speeds_from_wheel give).
    ``angles``: :func:`wheel_angles` of R_AC when the caller has it."""
    q1, q2, q3, RB = angles if angles is not None else wheel_angles(R_AC_)
    w = _a(w_C)
    u1, u2, u3 = (np.sum(w * RB[..., :, i], -1) for i in range(3))
    P = _a(x_C) - Rw * RB[..., :, 1]
    return q1, q2, q3, P[..., 0], P[..., 1], u1, u2, u3


def unwrap_like(angle, reference=None):
    """Unwrap a time series of angles; with ``reference`` (a scalar), the first sample is
    shifted by a multiple of 2 pi to lie within pi of it."""
    a = np.unwrap(_a(angle))
    if reference is not None and a.size:
        a = a - 2 * np.pi * np.round((a.flat[0] - reference) / (2 * np.pi))
    return a
