"""The pendulum's reference stepper: SciPy's DOP853 with its dense output, on the contract's Segment."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from gyrowheel.segment import Segment


class PendulumStepper:
    chunk = 0.5  # simulated s per advance: the solver steps freely, samples come from its dense output

    def __init__(self, sc, settings):
        self.settings = settings
        self.dt = None
        p = sc.params
        self.k = p.g / p.l
        self.tau = sc.inputs.tau / (p.m * p.l ** 2)
        self.t, self.x = 0.0, np.array([sc.initial.theta, sc.initial.omega], dtype=float)
        self.n = {"steps": 0, "nfev": 0}

    def _f(self, t, x):
        return np.array([x[1], -self.k * np.sin(x[0]) + self.tau])

    def start(self):
        return Segment(t=np.array([0.0]), x=self.x[None, :].copy())

    def advance(self, t_target, t_want):
        s = self.settings
        sol = solve_ivp(self._f, (self.t, t_target), self.x, method="DOP853", rtol=s["rtol"], atol=s["atol"],
                        dense_output=True)
        self.n["steps"] += int(sol.t.size - 1)
        self.n["nfev"] += int(sol.nfev)
        t0 = self.t
        self.t, self.x = float(sol.t[-1]), sol.y[:, -1].copy()
        return Segment(t=sol.t[1:].copy(), x=sol.y[:, 1:].T.copy(), dense=sol.sol, dense_span=(t0, self.t))

    def set_inputs(self, t, tau):
        self.tau = tau

    def stats(self):
        return dict(self.n)


def build(sc, settings):
    return PendulumStepper(sc, settings)
