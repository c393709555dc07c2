"""Paper state <-> Pinocchio (q, v), both ways: the only place where the engine converts.

The chain (``model.py``) has seven one-coordinate joints; their angles against the paper's
coordinates (docs/conventions.md) are

    contact_x = q4   contact_y = q5   heading = q1   lean = -q2   wheel = q3   tilt = -q7   rotor = q8

Pinocchio orders the joints of a tree depth first, not in file order (here ``tilt`` and
``rotor`` come before ``wheel``), so every index goes through :class:`Layout`, made from the
model's own ``idx_q`` / ``idx_v``.

Velocities: Pinocchio's v is the joint rates. Rolling ties five of them to the paper's
independent speeds u = (u1, u2, u3) (the wheel's angular velocity in the lean frame B), and
the prescribed tilt rate and rotor speed add a known part:

    v = S(q) u + k(t),    k = -q7dot e_tilt + Omega e_rotor

:func:`kinematic_S` writes S(q) and the drift Sdot u + kdot from docs/conventions.md's kinematic
equations (q1dot = u2 / cos q2, q2dot = -u1, q3dot = u3 - u2 tan q2, q4dot, q5dot = the
rolling condition) rewritten in the joint angles. The ``jacobian`` path (``dynamics.py``)
derives the same S from Pinocchio's Jacobians instead; a test checks that both agree.

The integrator's state is ``y = [contact_x, contact_y, heading, lean, wheel, u1, u2, u3]``:
the free joint coordinates of the chain and the paper's speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ....models.gyrover import kinematics as kin

__all__ = ["Layout", "JOINT_ORDER", "SIGN", "to_pin", "from_pin", "y_from_pin", "paper_from_y",
           "kinematic_S", "N_Y", "roundtrip_error"]

# joint names, in the order used by the index arrays below, and the sign of each joint angle
# against the paper's coordinate: joint = SIGN * (q4, q5, q1, q2, q3, q7, q8)
JOINT_ORDER = ("contact_x", "contact_y", "heading", "lean", "wheel", "tilt", "rotor")
PAPER_NAME = ("q4", "q5", "q1", "q2", "q3", "q7", "q8")
SIGN = (1.0, 1.0, 1.0, -1.0, 1.0, -1.0, 1.0)
N_Y = 8
JX, JY, JH, JL, JW, JT, JR = range(7)  # positions in JOINT_ORDER


@dataclass(frozen=True)
class Layout:
    """Where each joint of JOINT_ORDER sits in Pinocchio's q and v (the same here: nq = nv = 7)."""

    iq: np.ndarray  # (7,) int64: idx_q of JOINT_ORDER[k]
    jid: tuple  # Pinocchio joint ids of JOINT_ORDER
    nq: int

    @classmethod
    def of(cls, model) -> "Layout":
        if model.nq != 7 or model.nv != 7:
            raise ValueError(f"pinocchio model: expected nq = nv = 7, got {model.nq}, {model.nv}")
        jid, iq = [], []
        for name in JOINT_ORDER:
            if not model.existJointName(name):
                raise ValueError(f"pinocchio model: no joint {name!r}")
            j = model.getJointId(name)
            if model.nqs[j] != 1 or model.nvs[j] != 1 or model.idx_qs[j] != model.idx_vs[j]:
                raise ValueError(f"pinocchio model: joint {name!r} must have one coordinate")
            jid.append(j)
            iq.append(model.idx_qs[j])
        return cls(iq=np.array(iq, dtype=np.int64), jid=tuple(jid), nq=7)


def to_pin(layout: Layout, q_paper, u, q7d: float, Omega: float, q8: float, Rw: float):
    """(q, v) of the chain for the paper's state.

    ``q_paper`` = (q1, q2, q3, q4, q5, q7), ``u`` = (u1, u2, u3), ``q7d`` the tilt rate, ``Omega``
    the rotor speed and ``q8`` the rotor angle. Rates from :func:`gyrowheel.models.gyrover.kinematics.body_velocities`.
    """
    q1, q2, q3, q4, q5, q7 = (float(x) for x in q_paper)
    u1, u2, u3 = (float(x) for x in u)
    bv = kin.body_velocities(q1, q2, q7, u1, u2, u3, q7d, Omega, Rw)
    paper_q = (q4, q5, q1, q2, q3, q7, q8)
    paper_v = (bv["q4d"], bv["q5d"], bv["q1d"], bv["q2d"], bv["q3d"], q7d, Omega)
    q = np.empty(7)
    v = np.empty(7)
    for k in range(7):
        q[layout.iq[k]] = SIGN[k] * paper_q[k]
        v[layout.iq[k]] = SIGN[k] * float(paper_v[k])
    return q, v


def from_pin(layout: Layout, q, v):
    """The paper's state of the chain's (q, v): ((q1, q2, q3, q4, q5, q7), (u1, u2, u3), q7dot, Omega, q8).

    Angles are the joint angles with their signs; u is the wheel's angular velocity in B
    (inverting q1dot = u2 / cos q2, q2dot = -u1, q3dot = u3 - u2 tan q2). The rolling rows
    (q4dot, q5dot) are not read: they are what the constraint makes of the others.
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    j = [layout.iq[k] for k in range(7)]
    pq = [SIGN[k] * q[j[k]] for k in range(7)]
    pv = [SIGN[k] * v[j[k]] for k in range(7)]
    q4, q5, q1, q2, q3, q7, q8 = pq
    _, _, q1d, q2d, q3d, q7d, Omega = pv
    u1 = -q2d
    u2 = q1d * math.cos(q2)
    u3 = q3d + u2 * math.tan(q2)
    return (q1, q2, q3, q4, q5, q7), (u1, u2, u3), q7d, Omega, q8


def y_from_pin(layout: Layout, q, v) -> np.ndarray:
    """The integrator's state [contact_x, contact_y, heading, lean, wheel, u1, u2, u3]."""
    _, u, _, _, _ = from_pin(layout, q, v)
    q = np.asarray(q, dtype=float)
    return np.array([q[layout.iq[k]] for k in range(5)] + list(u))


def paper_from_y(Y: np.ndarray, q7: np.ndarray):
    """(N, 6) q1..q5, q7 and (N, 3) u of integrator states ``Y`` (N, 8) and the tilt ``q7``."""
    Y = np.atleast_2d(Y)
    q = np.column_stack([SIGN[JH] * Y[:, JH], SIGN[JL] * Y[:, JL], SIGN[JW] * Y[:, JW],
                         SIGN[JX] * Y[:, JX], SIGN[JY] * Y[:, JY], np.asarray(q7, dtype=float)])
    return q, Y[:, 5:8].copy()


def roundtrip_error(scenario) -> float:
    """Max |difference| after paper state -> (q, v) -> paper state, and through the integrator's
    state y, for the scenario's initial state and two asymmetric ones (nonzero u1, u2, q1, q3, q7)."""
    from .build import build_model

    model, _ = build_model(scenario.params)
    lay = Layout.of(model)
    ini = scenario.initial
    Rw = scenario.params.Rw
    states = [((ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7), tuple(ini.u), 0.0, ini.Omega, 0.0),
              ((0.3, 0.25, -1.1, 0.7, -0.4, 0.15), (0.2, -0.7, 12.0), 0.3, 1500.0, 0.9),
              ((-2.2, -0.6, 4.0, -1.3, 2.1, -0.4), (-1.1, 2.3, -7.5), -0.8, -900.0, -2.0)]
    err = 0.0
    for qp, u, q7d, Om, q8 in states:
        q, v = to_pin(lay, qp, u, q7d, Om, q8, Rw)
        qp2, u2, q7d2, Om2, q82 = from_pin(lay, q, v)
        qq, uu = paper_from_y(y_from_pin(lay, q, v)[None, :], [qp[5]])
        a = np.concatenate([qp, u, [q7d, Om, q8], qp, u])
        b = np.concatenate([qp2, u2, [q7d2, Om2, q82], qq[0], uu[0]])
        err = max(err, float(np.max(np.abs(a - b))))
    return err


@numba.njit(cache=True)
def set_q(y, q7, q8, iq, q):
    """Pinocchio's q from the integrator state and the prescribed tilt and rotor angles."""
    for k in range(5):
        q[iq[k]] = y[k]
    q[iq[5]] = -q7
    q[iq[6]] = q8


@numba.njit(cache=True)
def kinematic_S(y, q7d, q7dd, Omega, Rw, iq, S, v, a0):
    """S(q) (7x3), v = S u + k and the drift a0 = Sdot u + kdot, from docs/conventions.md's equations.

    In the joint angles (heading psi = q1, lean theta = -q2):
        contact_x' = -Rw cos psi (u2 tan theta + u3)   contact_y' = -Rw sin psi (u2 tan theta + u3)
        psi' = u2 / cos theta   theta' = u1   wheel' = u3 + u2 tan theta
    """
    psi, th = y[2], y[3]
    u1, u2, u3 = y[5], y[6], y[7]
    cps, sps = math.cos(psi), math.sin(psi)
    cth, sth = math.cos(th), math.sin(th)
    tth = sth / cth
    sec = 1.0 / cth
    for i in range(7):
        for j in range(3):
            S[i, j] = 0.0
    ix, iy, ih, il, iw, it, ir = iq[0], iq[1], iq[2], iq[3], iq[4], iq[5], iq[6]
    S[ix, 1] = -Rw * cps * tth
    S[ix, 2] = -Rw * cps
    S[iy, 1] = -Rw * sps * tth
    S[iy, 2] = -Rw * sps
    S[ih, 1] = sec
    S[il, 0] = 1.0
    S[iw, 1] = tth
    S[iw, 2] = 1.0
    roll = u2 * tth + u3
    psid = u2 * sec
    v[ix] = -Rw * cps * roll
    v[iy] = -Rw * sps * roll
    v[ih] = psid
    v[il] = u1
    v[iw] = roll
    v[it] = -q7d
    v[ir] = Omega
    # d/dt tan(theta) = u1 sec^2, d/dt sec(theta) = u1 sec tan
    rolld = u2 * u1 * sec * sec  # Sdot u of the "roll" combination (u2 tan theta + u3)
    a0[ix] = -Rw * (-sps * psid * roll + cps * rolld)
    a0[iy] = -Rw * (cps * psid * roll + sps * rolld)
    a0[ih] = u2 * u1 * sec * tth
    a0[il] = 0.0
    a0[iw] = rolld
    a0[it] = -q7dd
    a0[ir] = 0.0
