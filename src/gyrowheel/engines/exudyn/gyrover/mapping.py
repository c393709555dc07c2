"""Paper coordinates <-> the coordinates of the Exudyn kinematic tree: the only place that converts.

The tree (``model.py``) is a chain of joints whose coordinates are, in order (docs/conventions.md's
q1..q8; the signs follow the joint axes, see ``model.py``):

root ``contact``::

    xP, yP      PrismaticX, PrismaticY      the contact point P on the ground: q4, q5
    psi         RevoluteZ                   heading: q1
    theta       RevoluteX after R_HB0       lean: -q2 (B = R_z(q1) R_HB0 R_x(-q2)); the carrier link
    phi         RevoluteZ, offset Rw b2     wheel: q3 (C = B R_z(q3)), centre at P + Rw b2
    tilt        RevoluteX, offset Rw b2     gimbal: -q7 (F = B R_x(-q7)); only with a rotor
    spin        RevoluteZ                   rotor: q8 (G = F R_z(q8)); only with a rotor

root ``centre`` (the default): ``xC, yC, zC`` (PrismaticX/Y/Z, the wheel centre C*) instead of
``xP, yP``, then the same rotations with no offsets.

Every rate is the time derivative of its coordinate, so the paper's speeds come from the
kinematic relations of docs/conventions.md (``kinematics.body_velocities``) and their inverse
``u1 = -q2dot, u2 = q1dot cos q2, u3 = q3dot + q1dot sin q2``. All functions take scalars or
arrays (a leading sample axis) and return arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ....models.gyrover import kinematics as K
from ....models.gyrover.packed import inputs_at, pack

__all__ = ["Layout", "layout", "coordinates_from_paper", "paper_from_coordinates", "initial_coordinates",
           "contact_kinematics", "wheel_from_coordinates", "speeds_from_rates", "speeds_from_tree_rates",
           "roundtrip_error"]

ROOTS = ("contact", "centre")


@dataclass(frozen=True)
class Layout:
    """Which coordinate of the tree's node is which (see the module docstring)."""

    root: str
    rotor: bool

    @property
    def names(self) -> tuple:
        base = ("xP", "yP") if self.root == "contact" else ("xC", "yC", "zC")
        rot = ("tilt", "spin") if self.rotor else ()
        return base + ("psi", "theta", "phi") + rot

    @property
    def n(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    @property
    def i_psi(self) -> int:
        return self.index("psi")

    @property
    def i_theta(self) -> int:
        return self.index("theta")

    @property
    def i_phi(self) -> int:
        return self.index("phi")

    @property
    def i_tilt(self) -> int:
        return self.index("tilt")

    @property
    def i_spin(self) -> int:
        return self.index("spin")


def layout(root: str, rotor: bool) -> Layout:
    if root not in ROOTS:
        raise ValueError(f"root must be one of {', '.join(ROOTS)}, got {root!r}")
    return Layout(root, bool(rotor))


def _a(x):
    return np.asarray(x, dtype=float)


def coordinates_from_paper(lay: Layout, q, u, q7dot=0.0, q8=0.0, q8dot=0.0, Rw=1.0):
    """Tree coordinates and rates from the paper's state.

    ``q`` (..., 6): q1..q5, q7; ``u`` (..., 3): u1..u3; ``q7dot`` the tilt rate, ``q8`` and
    ``q8dot`` (= Omega) the rotor angle and its rate relative to the gimbal; ``Rw`` the wheel
    radius. Rolling without slip is built in: the rates of xP, yP (or of C*) are the paper's
    q4dot, q5dot (or v(C*)). Returns (c, cdot), each (..., lay.n).
    """
    q, u = _a(q), _a(u)
    q1, q2, q3, q4, q5, q7 = (q[..., i] for i in range(6))
    u1, u2, u3 = (u[..., i] for i in range(3))
    bv = K.body_velocities(q1, q2, q7, u1, u2, u3, q7dot, q8dot, Rw)
    if lay.root == "contact":
        base = [q4, q5]
        base_d = [bv["q4d"], bv["q5d"]]
    else:
        xc = K.centre(q1, q2, q4, q5, Rw)
        base = [xc[..., 0], xc[..., 1], xc[..., 2]]
        base_d = [bv["v_C"][..., 0], bv["v_C"][..., 1], bv["v_C"][..., 2]]
    c = base + [q1, -q2, q3]
    cd = base_d + [bv["q1d"], -bv["q2d"], bv["q3d"]]
    if lay.rotor:
        c += [-q7, _a(q8) + 0.0 * q1]
        cd += [-_a(q7dot) + 0.0 * q1, _a(q8dot) + 0.0 * q1]
    return np.stack(np.broadcast_arrays(*c), -1), np.stack(np.broadcast_arrays(*cd), -1)


def speeds_from_rates(q2, q1dot, q2dot, q3dot):
    """(u1, u2, u3): the inverse of body_velocities' q1d, q2d, q3d."""
    q2, q1dot, q2dot, q3dot = (_a(x) for x in (q2, q1dot, q2dot, q3dot))
    u1 = -q2dot
    u2 = q1dot * np.cos(q2)
    u3 = q3dot + q1dot * np.sin(q2)  # = q3dot + u2 tan q2
    return u1, u2, u3


def speeds_from_tree_rates(theta, psi_dot, theta_dot, phi_dot):
    """(q2, u1, u2, u3) of one state from the lean coordinate and the tree rates (floats; fast
    enough for a user function called inside Newton's iteration)."""
    q2 = -float(theta)
    return q2, float(theta_dot), psi_dot * math.cos(q2), phi_dot + psi_dot * math.sin(q2)


def paper_from_coordinates(lay: Layout, c, cdot, Rw):
    """The paper's state from tree coordinates and rates (each (..., lay.n)).

    Returns dict: ``q`` (..., 6) q1..q5, q7 (q7 = the engine's tilt coordinate, or 0 without a
    rotor), ``u`` (..., 3), ``q8`` and ``q8dot`` (rotor angle and rate, 0 without a rotor).
    """
    c, cd = _a(c), _a(cdot)
    q1 = c[..., lay.i_psi]
    q2 = -c[..., lay.i_theta]
    q3 = c[..., lay.i_phi]
    if lay.root == "contact":
        q4, q5 = c[..., 0], c[..., 1]
    else:
        P = c[..., 0:3] - Rw * K.R_AB(q1, q2)[..., :, 1]
        q4, q5 = P[..., 0], P[..., 1]
    u1, u2, u3 = speeds_from_rates(q2, cd[..., lay.i_psi], -cd[..., lay.i_theta], cd[..., lay.i_phi])
    if lay.rotor:
        q7 = -c[..., lay.i_tilt]
        q8, q8d = c[..., lay.i_spin], cd[..., lay.i_spin]
    else:
        q7 = q8 = q8d = np.zeros_like(q1)
    return {"q": np.stack([q1, q2, q3, q4, q5, q7], -1), "u": np.stack([u1, u2, u3], -1),
            "q8": q8, "q8dot": q8d}


def wheel_from_coordinates(lay: Layout, c, cdot, Rw):
    """(R_AC, x_C, v_C, w_C) of the wheel from tree coordinates and rates: the tree's forward
    kinematics written with ``kinematics``' frames (the engine computes the same; a test checks)."""
    c, cd = _a(c), _a(cdot)
    q1, q2, q3 = c[..., lay.i_psi], -c[..., lay.i_theta], c[..., lay.i_phi]
    RB = K.R_AB(q1, q2)
    b1, b2, b3 = RB[..., :, 0], RB[..., :, 1], RB[..., :, 2]
    az = np.zeros_like(b1)
    az[..., 2] = 1.0
    w_B = cd[..., lay.i_psi, None] * az + cd[..., lay.i_theta, None] * b1
    w_C = w_B + cd[..., lay.i_phi, None] * b3
    if lay.root == "centre":
        x_C, v_C = c[..., 0:3], cd[..., 0:3]
    else:
        P = np.stack([c[..., 0], c[..., 1], np.zeros_like(q1)], -1)
        vP = np.stack([cd[..., 0], cd[..., 1], np.zeros_like(q1)], -1)
        x_C = P + Rw * b2
        v_C = vP + Rw * np.cross(w_B, b2)
    return K.R_AC(q1, q2, q3), x_C, v_C, w_C


def initial_coordinates(scenario, lay: Layout):
    """(c0, cdot0) of a scenario's initial state; the tilt and its rate from the inputs at t = 0."""
    ini = scenario.initial
    q7, q7d, _, _ = inputs_at(0.0, pack(scenario))
    q = [ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, q7]
    u = [ini.u1, ini.u2, ini.u3]
    return coordinates_from_paper(lay, q, u, q7dot=q7d, q8=0.0, q8dot=ini.Omega, Rw=scenario.params.Rw)


def contact_kinematics(R_AC, x_C, v_C, w_C, Rw):
    """Contact diagnostics of a wheel pose and velocity read from the engine (A coordinates).

    Returns dict: ``vP`` (..., 3) the velocity of the wheel's material point at the contact
    (all three components: the rolling joint's constraint), ``slip`` its horizontal speed,
    ``penetration`` Rw cos q2 - z(C*) (m) -- via ``kinematics.contact_slip``.
    """
    cs = K.contact_slip(R_AC, x_C, v_C, w_C, Rw)
    return {"vP": cs["vP"], "slip": cs["slip_speed"], "penetration": cs["penetration"], "P": cs["P"]}


def roundtrip_error(scenario) -> float:
    """Max abs difference after paper -> tree -> paper for the scenario's initial state and two
    asymmetric states (heading past 90 deg, negative lean, nonzero u1, u2, q1, q3, q7), with
    both roots (the contract test)."""
    ini, Rw = scenario.initial, scenario.params.Rw
    states = [
        ([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7], [ini.u1, ini.u2, ini.u3], 0.0, ini.Omega, 0.0),
        ([2.1, 0.35, -1.3, 0.7, -0.4, 0.2], [0.31, -0.45, 12.0], 0.15, 1500.0, 0.8),
        ([-2.9, -0.6, 4.0, -3.0, 2.5, -0.5], [-1.2, 0.8, -7.5], -0.3, -900.0, -2.0),
    ]
    err = 0.0
    for root in ROOTS:
        lay = layout(root, scenario.params.has_rotor)
        for q, u, q7d, om, q8 in states:
            q, u = np.array(q, dtype=float), np.array(u, dtype=float)
            if not lay.rotor:
                q[5] = 0.0  # no tilt coordinate without a rotor
            c, cd = coordinates_from_paper(lay, q, u, q7dot=q7d, q8=q8, q8dot=om, Rw=Rw)
            back = paper_from_coordinates(lay, c, cd, Rw)
            err = max(err, float(np.max(np.abs(back["q"] - q))), float(np.max(np.abs(back["u"] - u))))
            if lay.rotor:
                err = max(err, abs(float(back["q8"]) - q8), abs(float(back["q8dot"]) - om))
    return err
