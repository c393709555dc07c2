"""A compiled DOP853 loop for the bicycle: the whole run in numba, calling ``dynamics.rhs`` directly.

The loop is the shared one of :mod:`gyrowheel.integrate.dop853_loop` (SciPy's DOP853: Hairer's
step-size control and initial step, the 7th-order dense output, the same coefficients), as the
one-wheel robot's reference integrator uses it; samples on a user grid come from the dense
output (no step is shortened to hit a sample). This module adds the bicycle's pieces: after
each accepted step the carried pitch is replaced by the solved one (a projection onto the
configuration constraint; the right-hand side solves the pitch anyway, so this only keeps the
Newton guess at rounding distance); there are no stop events.
A test checks it against ``scipy.integrate.solve_ivp(method="DOP853")``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from ...integrate.dop853_loop import solve as _solve
from ...integrate.dop853_loop import COEFFS, DONE, NOT_FINITE, STEP_TOO_SMALL
from .dynamics import N_STATE, pitch, rhs

__all__ = ["solve", "simulate", "Run", "COEFFS", "DONE", "STEP_TOO_SMALL", "NOT_FINITE"]


@numba.njit(cache=True)
def _project(x, p):
    """The pitch x[4] solved from the roll x[3] and the steer x[5] (x[4] the Newton guess)."""
    x[4] = pitch(x[3], x[5], x[4], p)


@numba.njit(cache=True)
def _no_events(x, p, aux, out):
    pass


@numba.njit(cache=True)
def solve(p, t0, x0, t_end, t_out, Y_out, rtol, atol, max_step, project, A, C, E3, E5, D):
    """Integrate from (t0, x0) to t_end, writing samples Y_out[k] at the sorted times t_out[k]
    (within [t0, t_end]). Returns (status, t, x, nfev, nsteps, nrejected)."""
    x = x0.copy()
    if project:
        _project(x, p)
    k_out = 0
    while k_out < t_out.shape[0] and t_out[k_out] <= t0:
        Y_out[k_out, :] = x
        k_out += 1
    r = _solve(rhs, _no_events, _project, N_STATE, 0, project, p, 0.0, t0, x, 0.0, t_end, t_out, Y_out, k_out,
                    0, rtol, atol, max_step, np.empty((7, N_STATE)), np.empty((5, N_STATE)), A, C, E3, E5, D)
    return r[0], r[1], r[2], r[5], r[6], r[7]


@dataclass(frozen=True)
class Run:
    t: np.ndarray  # sample times, s
    x: np.ndarray  # samples (len(t) x 11), dynamics.STATE_NAMES
    nfev: int
    nsteps: int
    nrejected: int
    wall_s: float  # wall time of the compiled loop alone


def simulate(p: np.ndarray, x0, t_end: float, t_out=None, rtol: float = 1e-12, atol: float = 1e-12,
             max_step: float = math.inf, project: bool = False) -> Run:
    """Integrate the packed bicycle ``p`` from ``x0`` (state of dynamics.STATE_NAMES) over
    [0, t_end]; samples at ``t_out`` (default: the end only)."""
    t_out = np.asarray([t_end] if t_out is None else t_out, dtype=float)
    Y = np.full((t_out.shape[0], N_STATE), np.nan)
    x0 = np.asarray(x0, dtype=float).copy()
    w0 = time.perf_counter()
    status, t, x, nfev, nsteps, nrej = solve(p, 0.0, x0, float(t_end), t_out, Y, rtol, atol, max_step, project,
                                             *COEFFS)
    wall = time.perf_counter() - w0
    if status != DONE:
        raise RuntimeError(f"DOP853 stopped at t = {t} s (status {status}: "
                           f"{'step too small' if status == STEP_TOO_SMALL else 'not finite'})")
    return Run(t_out, Y, nfev, nsteps, nrej, wall)
