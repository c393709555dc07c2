"""The Drake stepper of the bicycle: ``Simulator.AdvanceTo`` on the diagram of ``build.build_diagram``.

As the robot's (``gyrover/sim.py``): the discrete plant (``plant = discrete``) goes a chunk of
fixed steps in one AdvanceTo and reads every step's state from a VectorLogSink (all steps in
C++); the continuous plant's error-controlled integrator stops at every wanted sample time. The
three input torques (T_phi, T_delta, T_theta) are the plant's actuation input, fixed in its
context (``FixValue``): the scenario's constants, replaced by ``set_inputs`` from a controller's
tick on (the run loop calls it at the time the stepper stands at: a zero-order hold). The rows
are mapped all at once (``mapping.from_engine``) with the contact diagnostics. The run loop
locates the model's events (the fall angle, the steer's domain) on the rows; each advance stops
after the chunk in which one is passed. A Drake exception ends the run with ``failure``
("Drake: <its first line>"); the time inside AdvanceTo is ``stats()["engine_s"]``, what Drake
logs ``stats()["engine_log"]`` (engines/drake/log.py), never printed by the engine itself.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ....contract import EngineError, Segment
from ....runloop import end_row
from ..log import capture
from . import build, mapping

__all__ = ["DrakeWhippleStepper"]

N_ROW = 11


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


class DrakeWhippleStepper:
    """One run of the Drake bicycle on a scenario (settings: the engine's and WHIPPLE_KNOBS, checked)."""

    def __init__(self, scenario, settings: dict, opts: dict):
        """``opts``: the SDF options of the settings (engine.whipple_options)."""
        self.engine_log: list = []
        with capture(self.engine_log):
            self._init(scenario, settings, opts)

    def _init(self, scenario, settings: dict, opts: dict):
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

        self.scenario = scenario
        self.settings = s = settings
        self.opts = opts
        par = self.params = scenario.params
        self.discrete = s["plant"] == "discrete"
        self.dt = float(s["dt"]) if self.discrete else None
        cfg = build.plant_config(self.dt or 0.0, s["approximation"], s["contact_model"], s["stiction_tolerance"],
                                 s["penetration_allowance"], s["near_rigid_threshold"])
        try:
            self.b = build.build_diagram(par, opts, cfg, log_period=self.dt)
        except RuntimeError as e:
            raise EngineError(f"engine 'drake': the bicycle does not build: {_first_line(e)}") from None
        b = self.b
        self.plant = b.plant
        self.perm_q, self.perm_v = mapping.permutation(b.plant, b.joints)
        self.inv_q, self.inv_v = np.argsort(self.perm_q), np.argsort(self.perm_v)
        self.nq = b.plant.num_positions()
        if self.discrete:
            self.per_chunk = max(1, int(round(s["chunk"] / self.dt)))
            self.chunk = self.per_chunk * self.dt
        else:
            self.chunk = float(s["chunk"])
        self.sim = Simulator(b.diagram)
        self.ctx = self.sim.get_mutable_context()
        self.pctx = b.plant.GetMyMutableContextFromRoot(self.ctx)
        if not self.discrete:
            self.integrator = ResetIntegratorFromFlags(self.sim, s["integrator"], s["max_step"])
            self.integrator.set_target_accuracy(s["accuracy"])
        self.fall = math.radians(scenario.events.fall_angle_deg)
        self.steer_limit = 0.5 * math.pi  # the model's domain event (models/whipple/spec.py)
        i = scenario.inputs
        self.set_inputs(0.0, i.T_phi, i.T_delta, i.T_theta)
        from ....models.whipple.reference import initial_state

        row = initial_state(scenario)
        height = None
        if s["height"] == "rest" and opts["stiffness"] is not None:  # C_R pressed in by its share of the weight
            height = float(mapping.to_engine(row, par)[0][2] - par.rR) + _rear_load(par) / opts["stiffness"]
        c, r = mapping.to_engine(row, par, height=height)
        x = np.concatenate([c[self.perm_q], r[self.perm_v]])
        b.plant.SetPositionsAndVelocities(self.pctx, x)
        self.x0 = x
        self.k = 0
        self.t = 0.0
        self.last = None
        self._stats = {"engine_s": 0.0, "steps": 0, "dt": self.dt}
        try:
            self.sim.Initialize()
        except RuntimeError as e:
            raise EngineError(f"engine 'drake': the simulation does not start: {_first_line(e)}") from None

    # ------------------------------------------------------------------------- inputs and rows

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        u = np.zeros(self.plant.num_actuators())
        acts = self.b.actuators
        u[acts["roll"]], u[acts["steer"]], u[acts["rear_axle"]] = float(T_phi), float(T_delta), float(T_theta)
        self.plant.get_actuation_input_port().FixValue(self.pctx, u)

    def rows(self, X: np.ndarray):
        """State rows (n, 11) and diagnostics of n Drake states X (n, nq + nv)."""
        c = X[:, :self.nq][:, self.inv_q]
        r = X[:, self.nq:][:, self.inv_v]
        return mapping.from_engine(c, r, self.params), mapping.contact_diagnostics(c, r, self.params)

    def _state(self) -> np.ndarray:
        return np.array(self.plant.GetPositionsAndVelocities(self.pctx))

    def start(self) -> Segment:
        x, extra = self.rows(self.x0[None])
        self.last = (0.0, x[0], {k: v[0] for k, v in extra.items()})
        return Segment(t=np.array([0.0]), x=x, extra=extra)

    # ------------------------------------------------------------------------- stepping

    def _advance_to(self, t: float):
        t0 = time.perf_counter()
        try:
            with capture(self.engine_log):
                self.sim.AdvanceTo(t)
            return None
        except RuntimeError as e:
            return _first_line(e)
        finally:
            self._stats["engine_s"] += time.perf_counter() - t0

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        if self.discrete:
            return self._advance_discrete(t_target)
        return self._advance_continuous(t_target, t_want)

    def _advance_continuous(self, t_target: float, t_want) -> Segment:
        times = [float(t) for t in np.asarray(t_want if t_want is not None else [], dtype=float)
                 if self.t + 1e-12 < t < t_target - 1e-12] + [t_target]
        T, X = [], []
        why = None
        for tt in times:
            why = self._advance_to(tt)
            if why is not None:
                t_now = float(self.ctx.get_time())
                if t_now > (T[-1] if T else self.t):
                    T.append(t_now)
                    X.append(self._state())
                break
            T.append(tt)
            X.append(self._state())
        st = self._stats
        st["steps"] = self.integrator.get_num_steps_taken()
        st["evaluations"] = self.integrator.get_num_derivative_evaluations()
        failure = ("error", f"Drake: {why}") if why is not None else None
        if not T:
            return Segment(t=np.zeros(0), x=np.zeros((0, N_ROW)), failure=failure)
        t = np.array(T)
        x, extra = self.rows(np.array(X))
        self.t = float(t[-1])
        self.last = (self.t, x[-1], {k: v[-1] for k, v in extra.items()})
        return Segment(t=t, x=x, extra=extra, failure=failure)

    def _advance_discrete(self, t_target: float) -> Segment:
        dt, k = self.dt, self.k
        steps = (t_target - k * dt) / dt
        n = int(round(steps))
        on_grid = abs(steps - n) <= 1e-9
        if not on_grid:  # the run's end off the step grid: step past it, interpolate a row there
            n = int(math.ceil(steps))
        n = max(n, 1)
        why = self._advance_to((k + n) * dt)
        log = self.b.logger.FindMutableLog(self.ctx)
        T = np.array(log.sample_times())
        D = np.array(log.data()).T
        log.Clear()
        keep = T > k * dt + 0.5 * dt  # the rows after the previous advance (the log also holds t = 0)
        D = D[keep]
        n_rows = len(D)
        self.k = k + n_rows
        self._stats["steps"] = self.k
        failure = ("error", f"Drake: {why}") if why is not None else None
        if n_rows == 0:
            return Segment(t=np.zeros(0), x=np.zeros((0, N_ROW)), failure=failure)
        t = (k + 1 + np.arange(n_rows)) * dt
        if on_grid and n_rows == n:
            t[-1] = t_target
        x, extra = self.rows(D)
        if not np.all(np.isfinite(x)):
            j = int(np.argmax(~np.isfinite(x).all(axis=1)))
            t, x, extra = t[:j], x[:j], {key: v[:j] for key, v in extra.items()}
            failure = ("error", "Drake: the state became non-finite")
            if j == 0:
                return Segment(t=np.zeros(0), x=np.zeros((0, N_ROW)), failure=failure)
        elif not on_grid and n_rows == n:
            t, x, extra = end_row(t, x, extra, t_target, self.last, self.scenario)
        self.last = (float(t[-1]), x[-1], {key: v[-1] for key, v in extra.items()})
        return Segment(t=t, x=x, extra=extra, failure=failure)

    def stats(self) -> dict:
        out = dict(self._stats)
        if self.engine_log:
            out["engine_log"] = list(self.engine_log)
        return out


def _rear_load(params) -> float:
    """The rear wheel's static share of the weight (N): the moments of the four masses about the
    front contact, upright (Meijaard's reference configuration)."""
    from ....models.whipple.bodies import bodies

    m_x = sum(b.mass * b.centre[0] for b in bodies(params))
    m = sum(b.mass for b in bodies(params))
    return params.g * (m * params.w - m_x) / params.w
