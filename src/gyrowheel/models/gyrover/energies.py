"""Energy T + V and the Jacobi integral h = K2 - K0 + V along any trajectory (paper coordinates).

Both come from the generated expressions of the Kane derivation, so that every engine's
trajectory is judged by the same formula. h is conserved when friction is off, T2 = 0 and q7
is constant (the rotor speed held by its motor, which does work, so T + V is not); otherwise
dh/dt equals the power of T2 on q3dot (tests/test_kane_symbolic.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import equations as gen
from .packed import constants, friction_at, inputs_at, omega, pack

__all__ = ["energies", "input_power"]


@numba.njit(cache=True)
def _energies(t, q, u, Om, p, E, H):
    for i in range(t.shape[0]):
        _, q7d, _, _ = inputs_at(t[i], p)
        g, M, Rw, I_C, I_G, _ = constants(p)
        T, V, h = gen.energy(q[i, 1], q[i, 5], u[i, 0], u[i, 1], u[i, 2], q7d, g, M, Rw, I_C, I_G, Om[i])
        E[i] = T + V
        H[i] = h


def energies(scenario, t, q, u, q8dot=None):
    """(T + V, h) in J at the samples; q is (N, 6) with q7 in column 5, u is (N, 3).

    ``q8dot``: the rotor's spin rate per sample (rad/s) for a run whose rotor was left free;
    by default the scenario's constant Omega (the rotor held, docs/conventions.md, assumption 5).
    """
    t = np.ascontiguousarray(t, dtype=float)
    q = np.ascontiguousarray(q, dtype=float)
    u = np.ascontiguousarray(u, dtype=float)
    p = pack(scenario)
    Om = np.full(t.shape[0], omega(p)) if q8dot is None else np.ascontiguousarray(q8dot, dtype=float)
    E = np.empty(t.shape[0])
    H = np.empty(t.shape[0])
    _energies(t, q, u, Om, p, E, H)
    return E, H


@numba.njit(cache=True)
def input_power(t, q2, q7, u1, u2, u3, om, p, energy_invariant, loads, tilt):
    """The power (W) the inputs and friction feed into the run's invariant at the samples, into
    ``loads`` ((T2 + tau_b) q3dot + tau_r u3 + tau_y q1dot) and ``tilt`` (-dL/dt at fixed (q, u),
    L = T - V, by a central difference of 1e-5 s along (q7dot, q7ddot); NaN for the energy
    invariant where q7 moves). gyrowheel.metrics.input_power documents the formulas."""
    g, M, Rw, I_C, I_G, _ = constants(p)
    for i in range(t.shape[0]):
        _, q7d, q7dd, T2 = inputs_at(t[i], p)
        tau_b, tau_r, tau_y = friction_at(p, q2[i], u1[i], u2[i], u3[i])
        q1d = u2[i] / math.cos(q2[i])
        q3d = u3[i] - u2[i] * math.tan(q2[i])
        loads[i] = (T2 + tau_b) * q3d + tau_r * u3[i] + tau_y * q1d
        tilt[i] = 0.0
        if q7d == 0.0 and q7dd == 0.0:
            continue
        if energy_invariant:
            tilt[i] = math.nan
            continue
        d = 1e-5
        Tp, Vp, _ = gen.energy(q2[i], q7[i] + d * q7d, u1[i], u2[i], u3[i], q7d + d * q7dd, g, M, Rw, I_C, I_G, om[i])
        Tm, Vm, _ = gen.energy(q2[i], q7[i] - d * q7d, u1[i], u2[i], u3[i], q7d - d * q7dd, g, M, Rw, I_C, I_G, om[i])
        tilt[i] = -((Tp - Vp) - (Tm - Vm)) / (2 * d)
