"""The whole DOP853 time loop, compiled, for any model's right-hand side (the benchmark models'
reference integrators are thin wrappers around :func:`solve`).

The algorithm is SciPy's DOP853 (Hairer's step-size control and initial step, the 7th-order
dense output, the same coefficients), built from the kernels of :mod:`.dop853_kernels`, with

* sampling on a user grid from the dense output (no step is shortened to hit a sample);
* a stop after the first step across a stop-event margin, with that step's dense output handed
  back so that the caller can locate the event on it;
* an optional projection of each accepted state (onto a configuration constraint, say);
* methods (:data:`METHODS`): 0 ``dop853`` (adaptive, rtol/atol), 1 ``dop853-fixed`` (fixed
  step h, no error control), 2 ``rk4`` (classical 4th order, fixed step h, cubic Hermite dense
  output).

A model supplies three compiled functions, passed to :func:`solve` as arguments:
``rhs(t, x, p, out)`` (writes xdot), ``events(x, p, aux, out)`` (writes the ``n_events`` stop
margins of state x: a step from g > 0 to g <= 0 crosses one; ``aux`` is one float for them,
such as a fall angle) and ``project(x, p)`` (changes x in place; called when ``do_project``).

Caching: :func:`solve` takes those functions as arguments and is inlined (``inline="always"``,
at numba's IR level) into each caller, a model's ``@numba.njit(cache=True)`` wrapper, where
they are plain calls of module globals, so the wrapper's cache holds the whole loop. Not
inlined, a compiled function passed as an argument is a pointer to a Python object in the
machine code ("dynamic globals": numba then refuses to cache the caller), and a cache entry of
:func:`solve` itself would be keyed on the identity of the functions passed, which never matches
in a new process. As for any function compiled into another module's cached one, an edit here
does not invalidate those caches by itself (numba checks the caller's file only): delete the
models' ``__pycache__/integrator.*.nb[ci]`` after one (``gyrowheel._numba_cache`` does it on
import). The arithmetic that takes no function (:func:`rms`, the initial step, the step-size
control, :func:`interp`) is cached as usual; the step's kernels (stages, error norm, dense
output) are the ``*_inline`` ones of :mod:`.dop853_kernels`, inlined here too, so that their loops
over the state have the constant trip count ``n`` (unrolled: the same operations in the same
order, the same bits).

Compile time: :func:`solve` copies arrays with explicit loops, never with slice assignments
(``a[:] = b``, ``K[0, :] = f``): each of those makes numba compile its shape-mismatch error path,
string formatting included, about 4 of the 13 s that the first run of a model's reference spent
compiling (docs/kane.md, "The reference's speed"). The copies are the same bits either way.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import dop853_coefficients as _dc
from .dop853_kernels import dense_coeffs_inline as dense_coeffs
from .dop853_kernels import dense_point, dense_point_inline
from .dop853_kernels import error_norm_inline as error_norm
from .dop853_kernels import stage_inline as stage

__all__ = [
    "METHODS", "COEFFS", "DONE", "EVENT", "STEP_TOO_SMALL", "NOT_FINITE", "SAFETY", "MIN_FACTOR",
    "MAX_FACTOR", "rms", "initial_step_trial", "initial_step_select", "min_step_at", "step_to_take",
    "accept_factor", "reject_factor", "hermite_eval", "interp", "solve",
]

METHODS = {"dop853": 0, "dop853-fixed": 1, "rk4": 2}
# (A, C, E3, E5, D), contiguous: the last arguments of solve()
COEFFS = (
    np.ascontiguousarray(_dc.A), np.ascontiguousarray(_dc.C),
    np.ascontiguousarray(_dc.E3), np.ascontiguousarray(_dc.E5), np.ascontiguousarray(_dc.D),
)

# status codes returned by solve()
DONE, EVENT, STEP_TOO_SMALL, NOT_FINITE = 0, 1, -1, -2

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0


@numba.njit(cache=True)
def rms(v, scale):
    """The root mean square of v / scale."""
    s = 0.0
    for i in range(v.shape[0]):
        r = v[i] / scale[i]
        s += r * r
    return math.sqrt(s / v.shape[0])


@numba.njit(cache=True)
def initial_step_trial(t0, x0, f0, t_end, rtol, atol):
    """The first half of Hairer's initial step (Hairer, Norsett, Wanner, Sec. II.4, as SciPy's
    select_initial_step): returns (h0, x1, scale, d1); the caller evaluates f1 = rhs(t0 + h0, x1)
    and passes it to :func:`initial_step_select` with the rest."""
    n = x0.shape[0]
    scale = np.empty(n)  # loops, not array expressions: the same bits, less to compile
    for j in range(n):
        scale[j] = atol + abs(x0[j]) * rtol
    d0 = rms(x0, scale)
    d1 = rms(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end - t0)
    x1 = np.empty(n)
    for j in range(n):
        x1[j] = x0[j] + h0 * f0[j]
    return h0, x1, scale, d1


@numba.njit(cache=True)
def initial_step_select(f0, f1, scale, d1, h0, t0, t_end, max_step):
    """The second half of the initial step (order 7), from :func:`initial_step_trial`'s values
    and f1 = rhs(t0 + h0, x1)."""
    df = np.empty(f0.shape[0])
    for j in range(f0.shape[0]):
        df[j] = f1[j] - f0[j]
    d2 = rms(df, scale) / h0
    if not math.isfinite(d2):  # the trial state left the model's domain (a NaN right-hand side)
        h1 = h0 * 1e-3
    elif d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, t_end - t0, max_step)


@numba.njit(cache=True)
def min_step_at(t):
    """The smallest step allowed at t: 10 ulp."""
    return 10.0 * abs(np.nextafter(t, np.inf) - t)


@numba.njit(cache=True)
def step_to_take(t, h, t_end, min_step):
    """The step h, cut to end at t_end, or stretched to it when less than min_step would be left."""
    hs = min(h, t_end - t)
    if t + hs > t_end or (t_end - (t + hs)) < min_step:
        hs = t_end - t
    return hs


@numba.njit(cache=True)
def accept_factor(err, rejected):
    """The factor on an accepted step (err < 1) for the next one; at most 1 after a rejection."""
    if err == 0.0:
        factor = MAX_FACTOR
    else:
        factor = min(MAX_FACTOR, SAFETY * err ** (-1.0 / 8.0))
    if rejected:
        factor = min(1.0, factor)
    return factor


@numba.njit(cache=True)
def reject_factor(err):
    """The factor on a rejected step (err >= 1) for its retry."""
    return max(MIN_FACTOR, SAFETY * err ** (-1.0 / 8.0))


@numba.njit(cache=True)
def hermite_eval(x_old, f_old, x_new, f_new, h, theta, out):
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
        hermite_eval(x_old, f_old, x_new, f_new, h, theta, out)
    else:
        dense_point(Fd, x_old, theta, out)


@numba.njit(cache=True)
def interp(method, Fd, W, theta, out):
    """The state at theta in [0, 1] of the step whose ends and rates are W = [x_old, f_old,
    x_new, f_new] and whose DOP853 dense coefficients are Fd (as :func:`solve` returns them)."""
    _interp(method, Fd, W[0], W[1], W[2], W[3], W[4, 0], theta, out)


@numba.njit(inline="always")
def solve(rhs, events, project, n, n_events, do_project, p, aux, t0, x0, h_in, t_end, t_out, Y_out, k_out,
          method, rtol, atol, max_step, Fd_out, W_out, A, C, E3, E5, D):
    """Integrate xdot = rhs(t, x, p) from (t0, x0) to t_end, writing samples Y_out[k] at t_out[k]
    for the k >= k_out with t0 < t_out[k] (the caller writes those at t0).

    Returns (status, t, x, k_out, h_next, nfev, nsteps, nrejected, t_old). ``h_in`` is the step
    to start with (0: choose one; for fixed-step methods: the step). On EVENT the run ends
    after the step from t_old to t that crossed a margin of ``events``; the samples inside that
    step are not written; its dense output is in Fd_out (7 x n) and W_out (5 x n, see
    :func:`interp`). With ``do_project``, ``project`` is applied to each accepted state (after
    its samples are written; the caller projects x0). ``n`` is the size of the state and
    ``n_events`` the number of margins: pass the model's module constants, so that, with this
    function inlined into the caller, the loops over the state have constant trip counts.
    """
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
    g_old = np.empty(n_events)
    g_new = np.empty(n_events)
    events(x, p, aux, g_old)
    fixed = method != 0
    if fixed:
        h = h_in
    elif h_in > 0.0:
        h = h_in
    elif t_end <= t:  # nothing to integrate (an advance to where the run already is): no step,
        h = 0.0       # and no initial-step estimate, whose h0 = t_end - t0 = 0 divided by zero
    else:
        h0, x1, scale, d1 = initial_step_trial(t, x, f, t_end, rtol, atol)
        f1 = np.empty(n)
        rhs(t + h0, x1, p, f1)
        h = initial_step_select(f, f1, scale, d1, h0, t, t_end, max_step)
        nfev += 1
    while t < t_end:
        if not fixed:
            h = min(h, max_step)
        min_step = min_step_at(t)
        accepted = False
        rejected = False
        h_next = h
        hs = h
        while not accepted:
            if h < min_step:
                return STEP_TOO_SMALL, t, x, k_out, h, nfev, nsteps, nrej, t
            hs = step_to_take(t, h, t_end, min_step)
            if method == 2:  # classical RK4
                for j in range(n):
                    K[0, j] = f[j]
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
            else:  # DOP853 step
                for j in range(n):
                    K[0, j] = f[j]
                for s in range(1, 12):
                    stage(K, s, A, x, hs, tmp)
                    rhs(t + C[s] * hs, tmp, p, K[s])
                stage(K, 12, A, x, hs, x_new)  # A[12, :12] = B
                rhs(t + hs, x_new, p, f_new)
                for j in range(n):
                    K[12, j] = f_new[j]
                nfev += 12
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
                continue
            err = error_norm(K, E3, E5, x, x_new, hs, rtol, atol)
            if err < 1.0:
                # a step shortened to land on t_end keeps the proposal it was cut from
                h_next = hs * accept_factor(err, rejected) if hs >= h else h
                accepted = True
            else:
                h *= reject_factor(err)
                nrej += 1
                rejected = True
        nsteps += 1
        t_new = t + hs
        events(x_new, p, aux, g_new)
        crossed = False
        for i in range(n_events):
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
            for j in range(n):
                for r in range(7):
                    Fd_out[r, j] = Fd[r, j]
                W_out[0, j] = x[j]
                W_out[1, j] = f[j]
                W_out[2, j] = x_new[j]
                W_out[3, j] = f_new[j]
            W_out[4, 0] = hs
            return EVENT, t_new, x_new.copy(), k_out, h, nfev, nsteps, nrej, t
        # samples inside (t, t_new]
        while k_out < t_out.shape[0] and t_out[k_out] <= t_new:
            theta = (t_out[k_out] - t) / hs
            if method == 2:
                hermite_eval(x, f, x_new, f_new, hs, theta, tmp)
            else:
                dense_point_inline(Fd, x, theta, tmp)
            for j in range(n):
                Y_out[k_out, j] = tmp[j]
            k_out += 1
        if do_project:
            project(x_new, p)
        t = t_new
        for j in range(n):
            x[j] = x_new[j]
            f[j] = f_new[j]
        for i in range(n_events):
            g_old[i] = g_new[i]
        if not fixed:
            h = h_next
    return DONE, t, x, k_out, h, nfev, nsteps, nrej, t
