"""The bicycle's reference stepper: the compiled DOP853 (``integrator.solve``), run by the run loop.

Each advance integrates from the last state to the run loop's target in one compiled call,
writing the requested samples from the dense output, with the carried pitch projected onto
the contact constraint after every step. Stop events (the fall) are located by the run loop
on the cubic Hermite through the rows, with the exact coordinate rates (``spec._rates``).
"""

from __future__ import annotations

import math

import numpy as np

from ...segment import Segment
from . import integrator as integ
from .dynamics import N_STATE, pitch
from .packed import pack, set_torques

__all__ = ["WhippleStepper", "initial_state", "build"]


def initial_state(sc) -> np.ndarray:
    """The state row at t = 0 (dynamics.STATE_NAMES): the pitch solved from the contact
    constraint, the rear wheel rate -v / rR, the wheel angles 0."""
    i, p = sc.initial, pack(sc.params)
    th = pitch(i.roll, i.steer, 0.0, p)
    return np.array([i.x, i.y, i.yaw, i.roll, th, i.steer, 0.0, 0.0, i.roll_rate, -i.v / sc.params.rR,
                     i.steer_rate], dtype=float)


class WhippleStepper:
    """The reference engine's settings: ``method`` dop853 (rtol, atol, max_step)."""

    chunk = 1.0  # simulated s per compiled call (progress between calls; results do not depend on it)

    def __init__(self, sc, settings: dict):
        if settings.get("method", "dop853") != "dop853":  # a ValueError: the CLI's exit 2, one line
            raise ValueError(f"engine 'kane': model 'whipple' runs method 'dop853' only, got {settings['method']!r}")
        self.settings = settings
        self.dt = None
        u = sc.inputs
        self.p = pack(sc.params, u.T_phi, u.T_delta, u.T_theta)
        self.x = initial_state(sc)
        self.t = 0.0
        self._stats = {"nfev": 0, "steps": 0, "rejected": 0}
        # compile (or load from the numba cache) before the timed run
        self._solve(np.array([1e-6]), 1e-6, self.x.copy(), 0.0)

    def _solve(self, t_out, t_stop, x, t):
        s = self.settings
        Y = np.full((t_out.shape[0], N_STATE), np.nan)
        r = integ.solve(self.p, t, x, t_stop, t_out, Y, s["rtol"], s["atol"], s["max_step"], True, *integ.COEFFS)
        return r, Y

    def start(self) -> Segment:
        return Segment(t=np.array([0.0]), x=self.x[None, :].copy())

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        t_out = np.ascontiguousarray(t_want, dtype=float)
        (status, t, x, nfev, nsteps, nrej), Y = self._solve(t_out, t_target, self.x, self.t)
        st = self._stats
        st["nfev"] += int(nfev)
        st["steps"] += int(nsteps)
        st["rejected"] += int(nrej)
        k = int(np.searchsorted(t_out, t + 1e-12 * max(1.0, abs(t)), side="right"))
        k = min(k, int(np.argmin(np.all(np.isfinite(Y), axis=1))) if not np.all(np.isfinite(Y[:k])) else k)
        rows_t, rows_x = list(t_out[:k]), [Y[:k]]
        failure = None
        if status != integ.DONE:
            what = "step size underflow" if status == integ.STEP_TOO_SMALL else "non-finite state"
            failure = ("domain", f"the integration stopped: {what} (the pitch has no solution: the bicycle "
                                 "left the model's domain)")
        if math.isfinite(t) and np.all(np.isfinite(x)) and (not rows_t or rows_t[-1] < t - 1e-12 * max(1.0, t)):
            rows_t.append(t)
            rows_x.append(np.asarray(x, dtype=float)[None, :])
        self.t, self.x = float(t), np.asarray(x, dtype=float).copy()
        return Segment(t=np.array(rows_t), x=np.vstack(rows_x) if rows_x else np.zeros((0, N_STATE)),
                       failure=failure)

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        set_torques(self.p, T_phi, T_delta, T_theta)

    def stats(self) -> dict:
        return dict(self._stats)


def build(sc, settings: dict) -> WhippleStepper:
    return WhippleStepper(sc, settings)
