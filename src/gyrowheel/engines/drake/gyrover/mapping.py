"""Paper coordinates <-> Drake's joint coordinates: the only place where this engine converts states.

The chain (``model.py``) has one coordinate per joint, in the order of ``model.JOINTS``::

    joint coordinates  [x, y, z, q1, q2, q3, q7, q8]     (bare disk: [x, y, z, q1, q2, q3])
    joint rates        their time derivatives            (every joint is prismatic or revolute)

(x, y, z) is the wheel centre C* in A, q1 the heading (about a_z), q2 the lean (about -b1),
q3 the wheel (about b3), q7 the tilt (about -b1), q8 the rotor (about f3): the paper's angles
themselves (tests/test_engine_drake.py compares Drake's body poses and spatial velocities with
``gyrowheel.models.gyrover.kinematics``). Drake orders its generalized positions and velocities by its own
forest; :func:`permutation` reads each joint's position_start / velocity_start from the plant,
so Drake's q = coords[:, perm_q], v = rates[:, perm_v].

The contact point (q4, q5) = C* - Rw b2, the centre's velocity under rolling without slip and
the generalized speeds u (the wheel's angular velocity in B: u1 = -q2dot, u2 = q1dot cos q2,
u3 = q3dot + q1dot sin q2) all come from :mod:`gyrowheel.models.gyrover.kinematics`.
"""

from __future__ import annotations

import numpy as np

from ....contract import roundtrip_states
from ....models.gyrover import kinematics as kin

__all__ = ["to_engine", "from_engine", "contact_diagnostics", "permutation", "roundtrip_error", "n_coords"]


def n_coords(rotor: bool) -> int:
    return 8 if rotor else 6


def to_engine(q, u, q7dot, Omega, Rw, rotor: bool, *, height=None, q8=0.0):
    """(coords, rates) in ``model.JOINTS`` order of the paper state q = (q1, q2, q3, q4, q5, q7),
    u = (u1, u2, u3); ``height`` = z(C*) (default Rw cos q2, the knife edge touching)."""
    q = np.asarray(q, dtype=float)
    u = np.asarray(u, dtype=float)
    q1, q2, q3, q4, q5, q7 = np.moveaxis(q, -1, 0)
    u1, u2, u3 = np.moveaxis(u, -1, 0)
    bv = kin.body_velocities(q1, q2, q7, u1, u2, u3, q7dot, Omega, Rw)
    xc = kin.centre(q1, q2, q4, q5, Rw)
    n = n_coords(rotor)
    c = np.zeros(np.shape(q1) + (n,))
    r = np.zeros(np.shape(q1) + (n,))
    c[..., 0], c[..., 1] = xc[..., 0], xc[..., 1]
    c[..., 2] = xc[..., 2] if height is None else height
    for i in range(3):
        r[..., i] = bv["v_C"][..., i]
    c[..., 3], c[..., 4], c[..., 5] = q1, q2, q3
    r[..., 3], r[..., 4], r[..., 5] = bv["q1d"], bv["q2d"], bv["q3d"]
    if rotor:
        c[..., 6], c[..., 7] = q7, q8
        r[..., 6], r[..., 7] = q7dot, Omega
    return c, r


def wheel_motion(coords, rates):
    """(R_AC, x_C, v_C, w_C) of (N, n) joint coordinates and rates, in A."""
    c = np.atleast_2d(coords)
    r = np.atleast_2d(rates)
    q1, q2, q3 = c[:, 3], c[:, 4], c[:, 5]
    RB = kin.R_AB(q1, q2)
    az = np.array([0.0, 0.0, 1.0])
    w_C = r[:, 3, None] * az - r[:, 4, None] * RB[:, :, 0] + r[:, 5, None] * RB[:, :, 2]
    return kin.R_AC(q1, q2, q3), c[:, 0:3], r[:, 0:3], w_C


def from_engine(coords, rates, Rw, rotor: bool, *, q7=None):
    """Paper state (q (N, 6), u (N, 3)) of N joint states; for the bare disk ``q7`` (N,) gives
    the tilt (it has no tilt joint)."""
    c = np.atleast_2d(coords)
    r = np.atleast_2d(rates)
    q1, q2, q3 = c[:, 3], c[:, 4], c[:, 5]
    q1d, q2d, q3d = r[:, 3], r[:, 4], r[:, 5]
    b2 = kin.R_AB(q1, q2)[:, :, 1]
    P = c[:, 0:3] - Rw * b2
    u1 = -q2d
    u2 = q1d * np.cos(q2)
    u3 = q3d + q1d * np.sin(q2)
    if rotor:
        q7 = c[:, 6]
    elif q7 is None:
        q7 = np.zeros(len(c))
    q = np.column_stack([q1, q2, q3, P[:, 0], P[:, 1], q7])
    return q, np.column_stack([u1, u2, u3])


def contact_diagnostics(coords, rates, Rw):
    """``slip`` (m/s, horizontal speed of the wheel's material point at the ideal contact) and
    ``penetration`` (m, Rw cos q2 - z(C*))."""
    R_AC, x_C, v_C, w_C = wheel_motion(coords, rates)
    cs = kin.contact_slip(R_AC, x_C, v_C, w_C, Rw)
    return {"slip": cs["slip_speed"], "penetration": cs["penetration"]}


def permutation(plant, joints: dict):
    """(perm_q, perm_v): Drake's q = coords[perm_q], v = rates[perm_v] (coords in JOINTS order)."""
    from .build import JOINTS

    names = [j for j in JOINTS if j in joints]
    perm_q = np.empty(plant.num_positions(), dtype=int)
    perm_v = np.empty(plant.num_velocities(), dtype=int)
    for i, name in enumerate(names):
        perm_q[joints[name].position_start()] = i
        perm_v[joints[name].velocity_start()] = i
    return perm_q, perm_v


def roundtrip_error(scenario) -> float:
    """Max abs difference of paper states mapped to joint coordinates and back: the scenario's
    initial state and two asymmetric ones (every coordinate and speed nonzero, q2 of both signs);
    the bare disk has no tilt joint, so its q7 is passed through."""
    ini = scenario.initial
    q, u = roundtrip_states(scenario)
    rotor = scenario.params.has_rotor
    Rw = scenario.params.Rw
    err = 0.0
    for i in range(len(q)):
        c, r = to_engine(q[i], u[i], 0.3, ini.Omega, Rw, rotor)
        qb, ub = from_engine(c, r, Rw, rotor, q7=None if rotor else q[i:i + 1, 5])
        err = max(err, float(np.abs(qb[0] - q[i]).max()), float(np.abs(ub[0] - u[i]).max()))
    return err
