"""Run the Kane reference: the compiled integrator in chunks, with progress and a stop reason."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..trajectory import Stop
from . import integrator as integ
from .rhs import EVENT_NAMES, N_STATE, pack

__all__ = ["integrate", "initial_state"]


def initial_state(scenario) -> np.ndarray:
    ini = scenario.initial
    return np.array([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.u1, ini.u2, ini.u3], dtype=float)


def integrate(scenario, t_samples: np.ndarray, *, method: str = "dop853", rtol: float = 1e-10,
              atol: float = 1e-12, h: float | None = None, max_step: float = math.inf,
              chunk: float = 1.0, progress: Callable[[float], None] | None = None):
    """Integrate ``scenario`` and sample it at ``t_samples`` (s, increasing, from 0).

    ``method``: ``dop853`` (error control with rtol/atol), ``dop853-fixed`` or ``rk4`` (fixed
    step ``h``). Returns (t, X, stop, stats): X rows are [q1..q5, u1..u3]; after an early stop
    the rows end at the stop time, with the stop state appended.
    """
    if method not in integ.METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(integ.METHODS)}")
    m = integ.METHODS[method]
    if m != 0 and not (h and h > 0):
        raise ValueError(f"method {method!r} needs a fixed step h > 0")
    t_samples = np.ascontiguousarray(t_samples, dtype=float)
    t_end = float(t_samples[-1])
    p = pack(scenario)
    x = initial_state(scenario)
    Y = np.full((t_samples.shape[0], N_STATE), np.nan)
    k = 0
    t = 0.0
    hh = float(h) if m != 0 else 0.0
    stats = {"nfev": 0, "steps": 0, "rejected": 0}
    stop = Stop("end", t_end)
    n_chunks = max(1, int(math.ceil(t_end / chunk - 1e-9)))
    for c in range(n_chunks):
        t_stop = t_end if c == n_chunks - 1 else (c + 1) * chunk
        status, t, x, k, hh, nfev, nsteps, nrej, ev, t_ev = integ.solve(
            p, t, x, hh, t_stop, t_samples, Y, k, m, rtol, atol, max_step, *integ.COEFFS)
        stats["nfev"] += int(nfev)
        stats["steps"] += int(nsteps)
        stats["rejected"] += int(nrej)
        if progress is not None:
            progress(float(t))
        if status == integ.EVENT:
            name = EVENT_NAMES[ev]
            if name == "fall":
                msg = (f"the robot fell: |q2| reached {scenario.events.fall_angle_deg:g} deg "
                       f"at t = {t_ev:.6g} s")
            else:
                msg = f"left the model's domain (cos q2 -> 0) at t = {t_ev:.6g} s"
            stop = Stop(name, float(t_ev), msg)
            break
        if status in (integ.STEP_TOO_SMALL, integ.NOT_FINITE):
            what = "step size underflow" if status == integ.STEP_TOO_SMALL else "non-finite state"
            stop = Stop("domain", float(t), f"integration stopped at t = {t:.6g} s: {what}")
            break
    tt = t_samples[:k]
    XX = Y[:k]
    if stop.reason != "end" and (len(tt) == 0 or tt[-1] < stop.t):
        tt = np.append(tt, stop.t)
        XX = np.vstack([XX, x[None, :]])
    return tt, XX, stop, stats
