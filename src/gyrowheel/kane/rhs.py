"""The Kane reference as a first-order system, compiled: x = [q1..q5, u1..u3], xdot = f(t, x).

Paper Eq. 22: qdot = S(q) u and udot = Mtilde^-1 (Etilde tau + Ftilde tau_f - Ntilde - Gtilde),
with the generated terms of ``kane.generated``. The tilt q7(t) = q7(0) + int T1eq, its rate and
acceleration, the torque T2(t) and the friction torques are evaluated inside, from one packed
float64 array ``p`` (layout below, built by :func:`pack`), so that the integrator's inner loop
never returns to Python.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..scenarios.friction import friction_torques
from ..scenarios.signals import signal_eval
from . import generated as gen

__all__ = ["pack", "rhs", "events", "inputs_at", "P_LEN", "N_STATE", "N_EVENTS", "EVENT_NAMES"]

# layout of the packed parameter array
G_, M_, RW, IC, IG, OMEGA, Q70 = 0, 1, 2, 3, 4, 5, 6
T1K, T1P = 7, 8  # tilt-rate signal: kind code, 4 params
T2K, T2P = 12, 13  # drive-torque signal
FRK, FRP = 17, 18  # friction model code, 4 params
FALL = 22  # fall angle, rad
P_LEN = 23
N_STATE = 8
N_EVENTS = 2
EVENT_NAMES = ("fall", "domain")
# |q2| at which the model's domain ends for the integrator (cos q2 -> 0): 90 deg - 1e-6 rad
DOMAIN_Q2 = 0.5 * math.pi - 1e-6


def pack(scenario) -> np.ndarray:
    """The packed parameter array of a :class:`~gyrowheel.scenarios.Scenario`."""
    par = scenario.params
    p = np.zeros(P_LEN)
    p[G_], p[M_], p[RW], p[IC], p[IG] = par.g, par.M, par.Rw, par.I_C, par.I_G
    p[OMEGA] = scenario.initial.Omega
    p[Q70] = scenario.initial.q7
    p[T1K] = scenario.inputs.T1eq.code
    p[T1P:T1P + 4] = scenario.inputs.T1eq.packed()
    p[T2K] = scenario.inputs.T2.code
    p[T2P:T2P + 4] = scenario.inputs.T2.packed()
    p[FRK] = scenario.friction.code
    p[FRP:FRP + 4] = scenario.friction.packed()
    p[FALL] = math.radians(scenario.events.fall_angle_deg)
    return p


@numba.njit(cache=True)
def inputs_at(t, p):
    """(q7, q7dot = T1eq, q7ddot, T2) at time t."""
    f1, F1, d1 = signal_eval(int(p[T1K]), p[T1P:T1P + 4], t)
    f2, _, _ = signal_eval(int(p[T2K]), p[T2P:T2P + 4], t)
    return p[Q70] + F1, f1, d1, f2


@numba.njit(cache=True)
def rhs(t, x, p, out):
    """Write xdot into ``out`` (length 8)."""
    q1, q2 = x[0], x[1]
    u1, u2, u3 = x[5], x[6], x[7]
    q7, q7d, q7dd, T2 = inputs_at(t, p)
    tau_b, tau_r, tau_y = friction_torques(int(p[FRK]), p[FRP:FRP + 4], q2, u1, u2, u3)
    qd = gen.qdot(q1, q2, u1, u2, u3, p[RW])
    ud = gen.udot(q2, q7, u1, u2, u3, q7d, q7dd, T2 + tau_b, tau_r, tau_y,
                  p[G_], p[M_], p[RW], p[IC], p[IG], p[OMEGA])
    out[0], out[1], out[2], out[3], out[4] = qd
    out[5], out[6], out[7] = ud


@numba.njit(cache=True)
def events(t, x, p, out):
    """Event margins, positive inside: [fall angle - |q2|, domain limit - |q2|]."""
    a = abs(x[1])
    out[0] = p[FALL] - a
    out[1] = DOMAIN_Q2 - a


def rhs_py(t: float, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Convenience wrapper returning a new array (for SciPy and tests)."""
    out = np.empty(N_STATE)
    rhs(t, np.asarray(x, dtype=float), p, out)
    return out
