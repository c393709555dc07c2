"""The packed float64 array that compiled code reads a scenario from, with named accessors.

Compiled right-hand sides (the Kane reference's, Pinocchio's projection) and the energy
functions cannot take a Scenario object, so :func:`pack` flattens what they need into one
array. Only this module knows the offsets; everything else uses the accessors below
(:func:`inputs_at`, :func:`friction_at`, :func:`omega`, :func:`fall_angle`, ...).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .friction import friction_torques
from ...signals import signal_eval

__all__ = ["pack", "pack_free", "inputs_at", "q7_at", "friction_at", "omega", "fall_angle", "hold_inputs", "P_LEN",
           "DOMAIN_Q2"]

# layout (private: use the accessors)
G_, M_, RW, IC, IG, OMEGA, Q70 = 0, 1, 2, 3, 4, 5, 6
T1K, T1P = 7, 8  # tilt-rate signal: kind code, 4 params
T2K, T2P = 12, 13  # drive-torque signal
FRK, FRP = 17, 18  # friction model code, 4 params
FALL = 22  # fall angle, rad
T0_ = 23  # time origin of the input signals (s): a held input counts its time from here
P_LEN = 24
# |q2| at which the model's domain ends (cos q2 -> 0): 90 deg - 1e-6 rad
DOMAIN_Q2 = 0.5 * math.pi - 1e-6


def pack_free(params, Omega: float, q7: float = 0.0, fall_deg: float = 89.0) -> np.ndarray:
    """The packed array of the robot with ``params`` at rotor speed Omega (rad/s) and a constant
    tilt q7 (rad), without inputs or friction (linearisations, steady motions)."""
    p = np.zeros(P_LEN)
    p[G_], p[M_], p[RW], p[IC], p[IG] = params.g, params.M, params.Rw, params.I_C, params.I_G
    p[OMEGA] = Omega
    p[Q70] = q7
    p[FALL] = math.radians(fall_deg)
    return p


def pack(scenario) -> np.ndarray:
    """The packed array of a :class:`~gyrowheel.scenarios.Scenario`."""
    p = pack_free(scenario.params, scenario.initial.Omega, scenario.initial.q7, scenario.events.fall_angle_deg)
    p[T1K] = scenario.inputs.T1eq.code
    p[T1P:T1P + 4] = scenario.inputs.T1eq.packed()
    p[T2K] = scenario.inputs.T2.code
    p[T2P:T2P + 4] = scenario.inputs.T2.packed()
    p[FRK] = scenario.friction.code
    p[FRP:FRP + 4] = scenario.friction.packed()
    return p


def hold_inputs(p: np.ndarray, t: float, q7: float, T1eq: float, T2: float) -> None:
    """Replace the input signals in ``p`` (in place) by constants held from time ``t`` on:
    q7 = q7(t) + T1eq (t' - t), q7ddot = 0, T2 constant (a controller's zero-order hold)."""
    p[T1K], p[T1P:T1P + 4] = 0.0, (T1eq, 0.0, 0.0, 0.0)
    p[T2K], p[T2P:T2P + 4] = 0.0, (T2, 0.0, 0.0, 0.0)
    p[Q70] = q7
    p[T0_] = t


@numba.njit(cache=True)
def inputs_at(t, p):
    """(q7, q7dot = T1eq, q7ddot, T2) at time t (rad, rad/s, rad/s^2, N m)."""
    s = t - p[T0_]
    f1, F1, d1 = signal_eval(int(p[T1K]), p[T1P:T1P + 4], s)
    f2, _, _ = signal_eval(int(p[T2K]), p[T2P:T2P + 4], s)
    return p[Q70] + F1, f1, d1, f2


@numba.njit(cache=True)
def q7_at(t, p):
    """The tilt q7 (rad) at the times t (array)."""
    out = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        out[i] = inputs_at(t[i], p)[0]
    return out


@numba.njit(cache=True)
def friction_at(p, q2, u1, u2, u3):
    """(tau_b, tau_r, tau_y), N m: the scenario's friction torques at the state."""
    return friction_torques(int(p[FRK]), p[FRP:FRP + 4], q2, u1, u2, u3)


@numba.njit(cache=True)
def constants(p):
    """(g, M, Rw, I_C, I_G, Omega): SI."""
    return p[G_], p[M_], p[RW], p[IC], p[IG], p[OMEGA]


def omega(p) -> float:
    """The rotor's spin rate Omega = q8dot, rad/s."""
    return float(p[OMEGA])


def fall_angle(p) -> float:
    """The fall angle, rad."""
    return float(p[FALL])
