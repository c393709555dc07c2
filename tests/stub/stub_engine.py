"""A minimal engine written by following docs/engine_contract.md's checklist, for the contract test.

It integrates the model's own equations (gyrowheel.models.gyrover.dynamics) with classical RK4 at a
fixed step: an honest, tiny engine, so the shared contract test can show that adding an engine
takes exactly the checklist (this module + one registry line).
"""

import numpy as np

from gyrowheel.contract import BodyPart, EngineSpec, Segment
from gyrowheel.models.gyrover.bodies import bodies
from gyrowheel.models.gyrover.scenario import FEATURES
from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.packed import hold_inputs, inputs_at, pack
from gyrowheel.settings import Setting


class StubStepper:
    chunk = 0.1

    def __init__(self, scenario, settings):
        self.scenario = scenario
        self.settings = settings
        self.dt = settings["dt"]
        self.p = pack(scenario)
        ini = scenario.initial
        self.t, self.x = 0.0, np.array([*ini.q, *ini.u], dtype=float)
        self.n = 0

    def _row(self, t, x):
        return np.concatenate([x[:5], [inputs_at(t, self.p)[0]], x[5:]])

    def start(self):
        return Segment(t=np.array([0.0]), x=self._row(0.0, self.x)[None, :])

    def advance(self, t_target, t_want):
        ts, xs = [], []
        while self.t < t_target - 1e-9 * self.dt:
            h, t, x, p = self.dt, self.t, self.x, self.p
            k1 = rhs_py(t, x, p)
            k2 = rhs_py(t + h / 2, x + h / 2 * k1, p)
            k3 = rhs_py(t + h / 2, x + h / 2 * k2, p)
            k4 = rhs_py(t + h, x + h * k3, p)
            self.x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self.n += 1
            self.t = self.n * h
            ts.append(self.t)
            xs.append(self._row(self.t, self.x))
        return Segment(t=np.array(ts), x=np.array(xs).reshape(-1, 9))

    def set_inputs(self, t, T1eq, T2):
        hold_inputs(self.p, t, inputs_at(t, self.p)[0], T1eq, T2)

    def stats(self):
        return {"steps": self.n}


def roundtrip_error(scenario):
    return 0.0  # the engine's state is the paper's


def read_bodies(stepper):
    """The stub integrates the model's own equations: its bodies are the model's table."""
    return [BodyPart(b.name, (b.name,), b.mass, np.array(b.inertia)) for b in bodies(stepper.scenario.params)]


ENGINE = EngineSpec(
    name="stub",
    summary="the model's equations, RK4 at a fixed step (contract test)",
    packages=(),  # a real engine names its (pip distribution, import module) pairs here
    knob="dt",
    settings={"dt": Setting(1e-3, "time step, s", float, positive=True)},
    build=StubStepper,
    doc="tests/stub/stub_engine.py",
    style={"color": "C9", "linestyle": "-", "marker": "+"},
    sweep=(("rk4", {}, "dt", (2e-3, 1e-3)),),
    shown=(),
    supports=frozenset(FEATURES) - {"rotor.free"},
    mapping_roundtrip={"gyrover": "stub_engine:roundtrip_error"},
    bodies={"gyrover": "stub_engine:read_bodies"},
)
