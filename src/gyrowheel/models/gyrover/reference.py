"""The Kane reference's stepper: the compiled integrator (kane.integrator), run by the run loop.

Each advance integrates to the run loop's target in one compiled call, writing the requested
samples from the dense output. After a step across a stop-event margin it returns that step's
ends and its dense output, on which the run loop locates the event (to 1e-13 s).
"""

from __future__ import annotations

import numpy as np

from ...segment import Segment
from .dynamics import N_STATE
from .packed import fall_angle, hold_inputs, inputs_at, pack, q7_at
from . import integrator as integ

__all__ = ["KaneStepper", "initial_state"]


def initial_state(scenario) -> np.ndarray:
    """[q1..q5, u1..u3] at t = 0."""
    ini = scenario.initial
    return np.array([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.u1, ini.u2, ini.u3], dtype=float)


class KaneStepper:
    """``method``: dop853 (rtol, atol, max_step) or a fixed-step method (h)."""

    chunk = 1.0  # simulated s per compiled call (progress between calls; results do not depend on it)

    def __init__(self, scenario, settings: dict):
        self.scenario = scenario
        self.settings = settings
        self.m = integ.METHODS[settings["method"]]
        self.h = float(settings["h"]) if self.m != 0 else 0.0
        self.dt = self.h or None
        self.p = pack(scenario)
        self.fall = fall_angle(self.p)
        self.x = initial_state(scenario)
        self.t = 0.0
        self.h_next = self.h
        self._stats = {"nfev": 0, "steps": 0, "rejected": 0}
        self.Fd = np.empty((7, N_STATE))
        self.W = np.empty((5, N_STATE))
        self._coeffs = integ.COEFFS
        # compile (or load from the numba cache) before the timed run
        self._solve(np.array([0.0, 1e-6]), 1e-6, self.x.copy(), 0.0, 0)

    def _solve(self, t_out, t_stop, x, t, m):
        s = self.settings
        Y = np.empty((t_out.shape[0], N_STATE))  # rows 0..k-1 written (k returned); the rest unused
        r = integ.solve(self.p, t, x, self.h_next if m == self.m else 0.0, t_stop, t_out, Y, 0, m,
                        s["rtol"], s["atol"], s["max_step"], self.fall, self.Fd, self.W, *self._coeffs)
        return r, Y

    def row(self, t: float, x8: np.ndarray) -> np.ndarray:
        """[q1..q5, q7, u1..u3] from the integrator's state at t."""
        return np.concatenate([x8[:5], [inputs_at(t, self.p)[0]], x8[5:]])

    def rows(self, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Rows for many times at once."""
        X = np.empty((Y.shape[0], N_STATE + 1))
        X[:, :5] = Y[:, :5]
        X[:, 5] = q7_at(t, self.p)
        X[:, 6:] = Y[:, 5:]
        return X

    def start(self) -> Segment:
        return Segment(t=np.array([0.0]), x=self.row(0.0, self.x)[None, :])

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        t_out = np.ascontiguousarray(t_want, dtype=float)
        (status, t, x, k, hh, nfev, nsteps, nrej, t_old), Y = self._solve(t_out, t_target, self.x, self.t, self.m)
        st = self._stats
        st["nfev"] += int(nfev)
        st["steps"] += int(nsteps)
        st["rejected"] += int(nrej)
        self.h_next = hh
        k = int(k)
        dense = span = failure = None
        extra_t, extra_x = [], []  # rows after the samples (the step's ends at a stop, the end state)
        if status == integ.EVENT:
            W, Fd, m, p = self.W.copy(), self.Fd.copy(), self.m, self.p
            hs = float(W[4, 0])
            if not k or t_out[k - 1] < t_old:
                extra_t.append(t_old)
                extra_x.append(self.row(t_old, W[0]))
            extra_t.append(t)
            extra_x.append(self.row(t, x))

            def on_step(tt, W=W, Fd=Fd, t_old=t_old, hs=hs):
                out = np.empty(N_STATE)
                integ.interp(m, Fd, W, (tt - t_old) / hs, out)
                return np.concatenate([out[:5], [inputs_at(tt, p)[0]], out[5:]])

            dense, span = on_step, (t_old, t)
        elif status in (integ.STEP_TOO_SMALL, integ.NOT_FINITE):
            what = "step size underflow" if status == integ.STEP_TOO_SMALL else "non-finite state"
            failure = ("domain", f"the integration stopped: {what}")
            if not k or t_out[k - 1] < t:
                extra_t.append(t)
                extra_x.append(self.row(t, x))
        elif not k or t_out[k - 1] < t_target:
            extra_t.append(t)
            extra_x.append(self.row(t, x))
        self.t, self.x = float(t), np.asarray(x, dtype=float).copy()
        X = np.empty((k + len(extra_t), N_STATE + 1))
        X[:k] = self.rows(t_out[:k], Y[:k])
        for i, r in enumerate(extra_x):
            X[k + i] = r
        T = np.empty(k + len(extra_t))
        T[:k] = t_out[:k]
        T[k:] = extra_t
        return Segment(t=T, x=X, dense=dense, dense_span=span, failure=failure)

    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        hold_inputs(self.p, t, inputs_at(t, self.p)[0], T1eq, T2)

    def stats(self) -> dict:
        return dict(self._stats)


def build(scenario, settings: dict) -> KaneStepper:
    """The reference stepper of a scenario (the engine ``kane``; settings checked there)."""
    return KaneStepper(scenario, settings)
