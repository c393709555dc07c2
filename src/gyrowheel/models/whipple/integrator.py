"""A compiled DOP853 loop for the bicycle: the whole run in numba, calling ``dynamics.rhs`` directly.

The algorithm is SciPy's DOP853 (Hairer's step-size control and initial step, the 7th-order
dense output, the same coefficients), built from the shared kernels of ``gyrowheel.integrate``
as the one-wheel robot's reference integrator does; samples on a user grid come from the
dense output (no step is shortened to hit a sample). After each accepted step the carried pitch
is replaced by the solved one (a projection onto the configuration constraint; the right-hand
side solves the pitch anyway, so this only keeps the Newton guess at rounding distance).
A test checks it against ``scipy.integrate.solve_ivp(method="DOP853")``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from ...integrate import dop853_coefficients as _dc
from ...integrate.dop853_kernels import dense_coeffs, dense_point, error_norm, stage
from .dynamics import N_STATE, pitch, rhs

__all__ = ["solve", "simulate", "Run", "COEFFS"]

COEFFS = (
    np.ascontiguousarray(_dc.A), np.ascontiguousarray(_dc.C),
    np.ascontiguousarray(_dc.E3), np.ascontiguousarray(_dc.E5), np.ascontiguousarray(_dc.D),
)
DONE, STEP_TOO_SMALL, NOT_FINITE = 0, -1, -2
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0


@numba.njit(cache=True)
def _rms(v, scale):
    s = 0.0
    for i in range(v.shape[0]):
        r = v[i] / scale[i]
        s += r * r
    return math.sqrt(s / v.shape[0])


@numba.njit(cache=True)
def _initial_step(t0, x0, f0, p, t_end, rtol, atol, max_step):
    """Hairer, Norsett, Wanner, Sec. II.4 (as SciPy's select_initial_step), order 7."""
    n = x0.shape[0]
    scale = atol + np.abs(x0) * rtol
    d0 = _rms(x0, scale)
    d1 = _rms(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end - t0)
    x1 = x0 + h0 * f0
    f1 = np.empty(n)
    rhs(t0 + h0, x1, p, f1)
    d2 = _rms(f1 - f0, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, t_end - t0, max_step)


@numba.njit(cache=True)
def solve(p, t0, x0, t_end, t_out, Y_out, rtol, atol, max_step, project, A, C, E3, E5, D):
    """Integrate from (t0, x0) to t_end, writing samples Y_out[k] at the sorted times t_out[k]
    (within [t0, t_end]). Returns (status, t, x, nfev, nsteps, nrejected)."""
    n = N_STATE
    nfev = 0
    nsteps = 0
    nrej = 0
    t = t0
    x = x0.copy()
    if project:
        x[4] = pitch(x[3], x[5], x[4], p)
    f = np.empty(n)
    rhs(t, x, p, f)
    nfev += 1
    K = np.empty((16, n))
    Fd = np.empty((7, n))
    x_new = np.empty(n)
    f_new = np.empty(n)
    tmp = np.empty(n)
    k_out = 0
    while k_out < t_out.shape[0] and t_out[k_out] <= t:
        Y_out[k_out, :] = x
        k_out += 1
    h = _initial_step(t, x, f, p, t_end, rtol, atol, max_step)
    nfev += 1
    while t < t_end:
        h = min(h, max_step)
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        accepted = False
        rejected = False
        h_next = h
        hs = h
        while not accepted:
            if h < min_step:
                return STEP_TOO_SMALL, t, x, nfev, nsteps, nrej
            hs = min(h, t_end - t)
            if t + hs > t_end or (t_end - (t + hs)) < min_step:
                hs = t_end - t
            K[0, :] = f
            for s in range(1, 12):
                stage(K, s, A, x, hs, tmp)
                rhs(t + C[s] * hs, tmp, p, K[s])
            stage(K, 12, A, x, hs, x_new)  # A[12, :12] = B
            rhs(t + hs, x_new, p, f_new)
            K[12, :] = f_new
            nfev += 12
            finite = True
            for j in range(n):
                if not math.isfinite(x_new[j]) or not math.isfinite(f_new[j]):
                    finite = False
            if not finite:
                h *= MIN_FACTOR
                nrej += 1
                rejected = True
                continue
            err = error_norm(K, E3, E5, x, x_new, hs, rtol, atol)
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** (-1.0 / 8.0))
                if rejected:
                    factor = min(1.0, factor)
                h_next = hs * factor if hs >= h else h
                accepted = True
            else:
                h *= max(MIN_FACTOR, SAFETY * err ** (-1.0 / 8.0))
                nrej += 1
                rejected = True
        nsteps += 1
        t_new = t + hs
        if k_out < t_out.shape[0] and t_out[k_out] <= t_new:
            for s in range(13, 16):
                stage(K, s, A, x, hs, tmp)
                rhs(t + C[s] * hs, tmp, p, K[s])
            nfev += 3
            dense_coeffs(K, D, x, x_new, f_new, hs, Fd)
            while k_out < t_out.shape[0] and t_out[k_out] <= t_new:
                theta = (t_out[k_out] - t) / hs
                dense_point(Fd, x, theta, tmp)
                Y_out[k_out, :] = tmp
                k_out += 1
        if project:  # (f_new does not depend on the carried pitch beyond the Newton guess)
            x_new[4] = pitch(x_new[3], x_new[5], x_new[4], p)
        t = t_new
        x[:] = x_new
        f[:] = f_new
        h = h_next
    return DONE, t, x, nfev, nsteps, nrej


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
