"""Compiled integrators for the Kane reference: DOP853 with error control, fixed-step options.

The whole time loop runs in numba, calling the compiled right-hand side ``model.dynamics.rhs``
directly, so one 10-s run costs milliseconds instead of the ~100 us of Python overhead per step
that ``scipy.integrate.solve_ivp`` spends. The loop is the shared one of
:mod:`gyrowheel.integrate.dop853_loop` (SciPy's DOP853: Hairer's step-size control, the
7th-order dense output, the same coefficients), with

* sampling on a user grid from the dense output (no step is shortened to hit a sample);
* a stop after the first step across a stop-event margin (``model.dynamics.margins``), with
  that step's dense output handed back so that the run loop can locate the event on it;
* methods: 0 ``dop853`` (adaptive, rtol/atol), 1 ``dop853-fixed`` (fixed step h, no error
  control), 2 ``rk4`` (classical 4th order, fixed step h, cubic Hermite dense output).

This module adds only the robot's pieces: its right-hand side and its stop events.
A test checks the adaptive method against ``scipy.integrate.solve_ivp(method="DOP853")``.
"""

from __future__ import annotations

import numba

from ...integrate.dop853_loop import solve as _solve
from ...integrate.dop853_loop import COEFFS, DONE, EVENT, METHODS, NOT_FINITE, STEP_TOO_SMALL, interp
from .dynamics import N_EVENTS, N_STATE, margins, rhs

__all__ = ["METHODS", "solve", "COEFFS", "interp", "DONE", "EVENT", "STEP_TOO_SMALL", "NOT_FINITE"]


@numba.njit(cache=True)
def _events(x, p, fall, out):
    """The stop-event margins of state x (fall angle ``fall``, rad)."""
    margins(x[1], fall, out)


@numba.njit(cache=True)
def _no_projection(x, p):
    pass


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
    # samples at exactly t0
    while k_out < t_out.shape[0] and t_out[k_out] <= t0:
        if t_out[k_out] == t0:
            for j in range(N_STATE):  # a loop, not a slice assignment (see dop853_loop: compile time)
                Y_out[k_out, j] = x0[j]
        k_out += 1
    return _solve(rhs, _events, _no_projection, N_STATE, N_EVENTS, False, p, fall, t0, x0, h_in, t_end, t_out,
                       Y_out, k_out, method, rtol, atol, max_step, Fd_out, W_out, A, C, E3, E5, D)
