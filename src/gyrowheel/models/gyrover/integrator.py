"""Compiled integrators for the Kane reference: DOP853 with error control, fixed-step options.

The whole time loop runs in numba, calling the compiled right-hand side ``model.dynamics.rhs``
directly, so one 10-s run costs milliseconds instead of the ~100 us of Python overhead per step
that ``scipy.integrate.solve_ivp`` spends. The algorithm is SciPy's DOP853 (Hairer's step-size
control, the 7th-order dense output, the same coefficients), with

* sampling on a user grid from the dense output (no step is shortened to hit a sample);
* a stop after the first step across a stop-event margin (``model.dynamics.margins``), with
  that step's dense output handed back so that the run loop can locate the event on it;
* methods: 0 ``dop853`` (adaptive, rtol/atol), 1 ``dop853-fixed`` (fixed step h, no error
  control), 2 ``rk4`` (classical 4th order, fixed step h, cubic Hermite dense output).

A test checks the adaptive method against ``scipy.integrate.solve_ivp(method="DOP853")``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ...integrate import dop853_coefficients as _dc
from ...integrate.dop853_kernels import dense_coeffs, dense_point, error_norm, stage
from .dynamics import N_EVENTS, N_STATE, margins, rhs

__all__ = ["METHODS", "solve", "COEFFS", "interp"]

METHODS = {"dop853": 0, "dop853-fixed": 1, "rk4": 2}
COEFFS = (
    np.ascontiguousarray(_dc.A), np.ascontiguousarray(_dc.C),
    np.ascontiguousarray(_dc.E3), np.ascontiguousarray(_dc.E5), np.ascontiguousarray(_dc.D),
)

# status codes returned by solve()
DONE, EVENT, STEP_TOO_SMALL, NOT_FINITE = 0, 1, -1, -2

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
def _hermite_eval(x_old, f_old, x_new, f_new, h, theta, out):
    """Cubic Hermite interpolation between two steps (used by the RK4 method)."""
    t2 = theta * theta
    t3 = t2 * theta
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + theta
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    for j in range(x_old.shape[0]):
        out[j] = h00 * x_old[j] + h10 * h * f_old[j] + h01 * x_new[j] + h11 * h * f_new[j]


@numba.njit(cache=True)
def _interp(method, Fd, x_old, f_old, x_new, f_new, h, theta, out):
    if method == 2:
        _hermite_eval(x_old, f_old, x_new, f_new, h, theta, out)
    else:
        dense_point(Fd, x_old, theta, out)


@numba.njit(cache=True)
def interp(method, Fd, W, theta, out):
    """The state at theta in [0, 1] of the step whose ends and rates are W = [x_old, f_old,
    x_new, f_new] and whose DOP853 dense coefficients are Fd (as :func:`solve` returns them)."""
    _interp(method, Fd, W[0], W[1], W[2], W[3], W[4, 0], theta, out)


@numba.njit(cache=True)
def solve(p, t0, x0, h_in, t_end, t_out, Y_out, k_out, method, rtol, atol, max_step, fall,
          Fd_out, W_out, A, C, E3, E5, D):
    """Integrate from (t0, x0) to t_end, writing samples Y_out[k] at t_out[k] for k >= k_out.

    Returns (status, t, x, k_out, h_next, nfev, nsteps, nrejected, t_old). ``h_in`` is the step
    to start with (0: choose one; for fixed-step methods: the step). On EVENT the run ends
    after the step from t_old to t that crossed a margin of ``model.dynamics.margins`` (fall
    angle ``fall``, rad); the samples inside that step are not written; its dense output is
    in Fd_out and W_out (see :func:`interp`).
    """
    n = N_STATE
    nfev = 0
    nsteps = 0
    nrej = 0
    t = t0
    x = x0.copy()
    f = np.empty(n)
    rhs(t, x, p, f)
    nfev += 1
    K = np.empty((16, n))
    Fd = np.empty((7, n))
    x_new = np.empty(n)
    f_new = np.empty(n)
    tmp = np.empty(n)
    g_old = np.empty(N_EVENTS)
    g_new = np.empty(N_EVENTS)
    margins(x[1], fall, g_old)
    # samples at exactly t0
    while k_out < t_out.shape[0] and t_out[k_out] <= t:
        if t_out[k_out] == t:
            Y_out[k_out, :] = x
        k_out += 1
    fixed = method != 0
    if fixed:
        h = h_in
    elif h_in > 0.0:
        h = h_in
    else:
        h = _initial_step(t, x, f, p, t_end, rtol, atol, max_step)
        nfev += 1
    status = DONE
    while t < t_end:
        if not fixed:
            h = min(h, max_step)
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        accepted = False
        rejected = False
        while not accepted:
            if h < min_step:
                return STEP_TOO_SMALL, t, x, k_out, h, nfev, nsteps, nrej, t
            hs = min(h, t_end - t)
            if t + hs > t_end or (t_end - (t + hs)) < min_step:
                hs = t_end - t
            if method == 2:  # classical RK4
                K[0, :] = f
                for j in range(n):
                    tmp[j] = x[j] + 0.5 * hs * K[0, j]
                rhs(t + 0.5 * hs, tmp, p, K[1])
                for j in range(n):
                    tmp[j] = x[j] + 0.5 * hs * K[1, j]
                rhs(t + 0.5 * hs, tmp, p, K[2])
                for j in range(n):
                    tmp[j] = x[j] + hs * K[2, j]
                rhs(t + hs, tmp, p, K[3])
                for j in range(n):
                    x_new[j] = x[j] + hs / 6.0 * (K[0, j] + 2.0 * K[1, j] + 2.0 * K[2, j] + K[3, j])
                rhs(t + hs, x_new, p, f_new)
                nfev += 4
                err = 0.0
            else:  # DOP853 step
                K[0, :] = f
                for s in range(1, 12):
                    stage(K, s, A, x, hs, tmp)
                    rhs(t + C[s] * hs, tmp, p, K[s])
                stage(K, 12, A, x, hs, x_new)  # A[12, :12] = B
                rhs(t + hs, x_new, p, f_new)
                K[12, :] = f_new
                nfev += 12
                err = 0.0 if fixed else error_norm(K, E3, E5, x, x_new, hs, rtol, atol)
            finite = True
            for j in range(n):
                if not math.isfinite(x_new[j]) or not math.isfinite(f_new[j]):
                    finite = False
            if not finite:
                if fixed:
                    return NOT_FINITE, t, x, k_out, h, nfev, nsteps, nrej, t
                h *= MIN_FACTOR
                nrej += 1
                rejected = True
                continue
            if fixed:
                accepted = True
            elif err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** (-1.0 / 8.0))
                if rejected:
                    factor = min(1.0, factor)
                # a step shortened to land on t_end keeps the proposal it was cut from
                h_next = hs * factor if hs >= h else h
                accepted = True
            else:
                h *= max(MIN_FACTOR, SAFETY * err ** (-1.0 / 8.0))
                nrej += 1
                rejected = True
        nsteps += 1
        t_new = t + hs
        # events on the new state
        margins(x_new[1], fall, g_new)
        crossed = False
        for i in range(N_EVENTS):
            if g_old[i] > 0.0 and g_new[i] <= 0.0:
                crossed = True
        need_dense = crossed or (k_out < t_out.shape[0] and t_out[k_out] <= t_new)
        if need_dense and method != 2:
            for s in range(13, 16):
                stage(K, s, A, x, hs, tmp)
                rhs(t + C[s] * hs, tmp, p, K[s])
            nfev += 3
            dense_coeffs(K, D, x, x_new, f_new, hs, Fd)
        if crossed:
            Fd_out[:, :] = Fd
            W_out[0, :] = x
            W_out[1, :] = f
            W_out[2, :] = x_new
            W_out[3, :] = f_new
            W_out[4, 0] = hs
            return EVENT, t_new, x_new.copy(), k_out, h, nfev, nsteps, nrej, t
        # samples inside (t, t_new]
        while k_out < t_out.shape[0] and t_out[k_out] <= t_new:
            theta = (t_out[k_out] - t) / hs
            _interp(method, Fd, x, f, x_new, f_new, hs, theta, tmp)
            Y_out[k_out, :] = tmp
            k_out += 1
        t = t_new
        x[:] = x_new
        f[:] = f_new
        g_old[:] = g_new
        if not fixed:
            h = h_next
    return status, t, x, k_out, h, nfev, nsteps, nrej, t
