"""The reference through the run loop, as arrays (benchmarks and tests)."""

from __future__ import annotations

import math

import numpy as np

from ..models.gyrover import integrator as integ
from ..models.gyrover.reference import KaneStepper, initial_state
from ..runloop import run

__all__ = ["integrate", "initial_state"]


def integrate(scenario, t_samples, *, method: str = "dop853", rtol: float = 1e-10, atol: float = 1e-12,
              h: float | None = None, max_step: float = math.inf, progress=None):
    """The reference through the run loop, as arrays: (t, X, stop, stats) with X rows
    [q1..q5, u1..u3] on ``t_samples`` (after an early stop: up to it, the stop state appended)."""
    if method not in integ.METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(integ.METHODS)}")
    if method != "dop853" and not (h and h > 0):
        raise ValueError(f"method {method!r} needs a fixed step h > 0")
    st = dict(method=method, rtol=rtol, atol=atol, h=h, max_step=max_step)
    res = run(KaneStepper(scenario, st), scenario, np.asarray(t_samples, dtype=float), progress=progress)
    return res.t, np.column_stack([res.q[:, :5], res.u]), res.stop, res.stats
