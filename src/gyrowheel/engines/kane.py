"""The analytic reference as an engine: Kane's equations, compiled, integrated by DOP853."""

from __future__ import annotations

import numpy as np

from ..provenance import package_version
from ..kane import simulate as ksim
from ..kane.rhs import inputs_at, pack
from .base import RunResult, Setting, check_settings

NAME = "kane"
PACKAGES = ()
KNOB = "rtol"
SETTINGS = {
    "method": Setting("dop853", "integrator: dop853 (error control), dop853-fixed or rk4 (fixed step h)",
                      str, choices=("dop853", "dop853-fixed", "rk4")),
    "rtol": Setting(1e-10, "relative tolerance (dop853). 1e-10: lean error 2.5e-11 rad over 10 s of "
                    "paper_robot in 14 ms; the error scales with rtol down to ~1e-11 (docs/kane.md)",
                    float, positive=True),
    "atol": Setting(1e-12, "absolute tolerance (dop853); 1e-12 keeps it below rtol times every state "
                    "component of the built-ins", float, positive=True),
    "h": Setting(None, "fixed step, s (dop853-fixed, rk4)", float, positive=True),
    "max_step": Setting(np.inf, "largest step, s (dop853)", float, positive=True),
}


def versions() -> dict:
    return {"sympy": package_version("sympy"), "numba": package_version("numba")}


class KaneSimulation:
    def __init__(self, scenario, settings: dict):
        self.scenario = scenario
        self.settings = settings
        if settings["method"] != "dop853" and settings["h"] is None:
            from .base import SettingsError

            raise SettingsError(f"engine 'kane': method {settings['method']!r} needs the fixed step h")
        # compile (or load from the numba cache) before the timed run
        ksim.integrate(scenario, np.array([0.0, 1e-6]), method="dop853")

    def run(self, t_samples, progress=None) -> RunResult:
        s = self.settings
        t, X, stop, stats = ksim.integrate(
            self.scenario, t_samples, method=s["method"], rtol=s["rtol"], atol=s["atol"],
            h=s["h"], max_step=s["max_step"], progress=progress)
        p = pack(self.scenario)
        q7 = np.array([inputs_at(ti, p)[0] for ti in t])
        q = np.column_stack([X[:, :5], q7])
        return RunResult(t=t, q=q, u=X[:, 5:8], stop=stop, stats=stats)


def build(scenario, **settings) -> KaneSimulation:
    return KaneSimulation(scenario, check_settings(NAME, SETTINGS, settings))
