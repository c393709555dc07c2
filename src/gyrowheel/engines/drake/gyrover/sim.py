"""The Drake stepper: ``Simulator.AdvanceTo`` on the diagram of ``build.build_diagram``.

Discrete plant (``plant = discrete``): fixed steps of dt; each advance goes a chunk of steps in
one AdvanceTo and reads every step's state from a VectorLogSink (all steps in C++). Continuous
plant: each advance covers a chunk, the error-controlled integrator stopping at every wanted
sample time in it (AdvanceTo each), and those states are the rows (mapped all at once).
The inputs (T2, the tilt's q7(t), the rotor's Omega) are a feed-forward trajectory u_ff(t) in a
TrajectorySource plus either the armature servos' feedback -K x or, with SAP, the desired states
of Drake's PD-controlled actuators (a second TrajectorySource), all inside the diagram;
``set_inputs`` replaces the trajectories from a controller's tick on. A Drake
exception ends the run with ``failure`` ("Drake: <its first line>"); the time inside AdvanceTo is
``stats()["engine_s"]``. What Drake logs while it builds and runs is ``stats()["engine_log"]``
(engines/drake/log.py), never printed by the engine itself.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ....contract import EngineError, Segment
from ....models.gyrover.packed import hold_inputs, inputs_at, pack
from ....runloop import end_row
from ..log import capture
from . import build, mapping
from .build import model_options, motors

__all__ = ["DrakeStepper"]

HORIZON_MARGIN = 10.0  # s: the input trajectory reaches this far past the scenario's duration


class DrakeStepper:
    """One run of the Drake model of a scenario (settings: engine.SETTINGS, already checked)."""

    def __init__(self, scenario, settings: dict):
        self.engine_log: list = []  # what Drake logged (engines/drake/log.py)
        with capture(self.engine_log):
            self._init(scenario, settings)

    def _init(self, scenario, settings: dict):
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

        self.scenario = scenario
        self.settings = s = settings
        par = scenario.params
        self.rotor = scenario.params.has_rotor
        self.discrete = s["plant"] == "discrete"
        self.dt = float(s["dt"]) if self.discrete else None
        self.opts = model_options(s)
        cfg = build.plant_config(self.dt or 0.0, s["approximation"], s["contact_model"], s["stiction_tolerance"],
                                 s["penetration_allowance"], s["near_rigid_threshold"])
        A, w = s["tilt_armature"], s["tilt_omega"]
        self.kp, self.kd = A * w * w, 2.0 * A * w
        self.kd_spin = s["rotor_armature"] * s["rotor_rate"]
        self.pd = motors(s) == "pd"
        pd_gains = (s["pd_kp"], s["pd_kd"], s["pd_kd"]) if self.pd else None
        try:
            self.b = build.build_diagram(par, self.opts, cfg, gains=(self.kp, self.kd, self.kd_spin),
                                         log_period=self.dt, pd_gains=pd_gains)
        except RuntimeError as e:
            raise EngineError(f"engine 'drake': the model does not build: {_first_line(e)}") from None
        b = self.b
        self.plant = b.plant
        self.perm_q, self.perm_v = mapping.permutation(b.plant, b.joints)
        self.nq = b.plant.num_positions()
        self.p = pack(scenario)
        self.Omega = scenario.initial.Omega
        self.t_end = float(scenario.duration) + HORIZON_MARGIN
        if self.discrete:
            self.per_chunk = max(1, int(round(s["chunk"] / self.dt)))
            self.chunk = self.per_chunk * self.dt
        else:  # the integrator stops at each wanted sample inside the chunk; rows mapped at once
            self.chunk = float(s["chunk"])
        self.sim = Simulator(b.diagram)
        self.ctx = self.sim.get_mutable_context()
        self.pctx = b.plant.GetMyMutableContextFromRoot(self.ctx)
        if not self.discrete:
            self.integrator = ResetIntegratorFromFlags(self.sim, s["integrator"], s["max_step"])
            self.integrator.set_target_accuracy(s["accuracy"])
        self._set_trajectory(0.0, None)
        ini = scenario.initial
        q0 = np.array([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7])
        u0 = np.array([ini.u1, ini.u2, ini.u3])
        q7d0 = float(inputs_at(0.0, self.p)[1])
        height = par.Rw * math.cos(ini.q2)
        if s["height"] == "rest" and self.opts["stiffness"] is not None:
            height -= par.M * par.g / self.opts["stiffness"]
        c, r = mapping.to_engine(q0, u0, q7d0, self.Omega, par.Rw, self.rotor, height=height)
        x = np.concatenate([c[self.perm_q], r[self.perm_v]])
        b.plant.SetPositionsAndVelocities(self.pctx, x)
        self.x0 = x
        self.k = 0  # discrete steps taken
        self.t = 0.0
        self.last = None
        self._stats = {"engine_s": 0.0, "steps": 0, "dt": self.dt}
        try:
            self.sim.Initialize()
        except RuntimeError as e:
            raise EngineError(f"engine 'drake': the simulation does not start: {_first_line(e)}") from None

    # ------------------------------------------------------------------------- inputs

    def _u_ff(self, t: np.ndarray) -> np.ndarray:
        """(nu, len(t)) feed-forward actuation at times t: T2 on the wheel; the tilt servo's
        kp q7 + kd q7dot + A q7ddot; the rotor servo's kd Omega."""
        t = np.asarray(t, dtype=float)
        vals = np.array([inputs_at(float(ti), self.p) for ti in t]).reshape(-1, 4)
        q7, q7d, q7dd, T2 = vals.T
        acts = self.b.actuators
        u = np.zeros((self.plant.num_actuators(), len(t)))
        u[acts["axle"]] = T2
        if self.rotor and not self.pd:
            A = self.settings["tilt_armature"]
            u[acts["tilt"]] = self.kp * q7 + self.kd * q7d + A * q7dd
            u[acts["spin"]] = self.kd_spin * self.Omega
        elif self.rotor:  # PD-controlled actuators: the feed-forward is the tilt's own inertia I_G q7ddot
            u[acts["tilt"]] = self.scenario.params.I_G * q7dd
        return u

    def _desired(self, t: np.ndarray) -> np.ndarray:
        """(2 nu, len(t)) desired states [qd, vd] of the PD-controlled actuators (the axle's unused)."""
        t = np.asarray(t, dtype=float)
        vals = np.array([inputs_at(float(ti), self.p) for ti in t]).reshape(-1, 4)
        nu = self.plant.num_actuators()
        acts = self.b.actuators
        xd = np.zeros((2 * nu, len(t)))
        xd[acts["tilt"]] = vals[:, 0]
        xd[nu + acts["tilt"]] = vals[:, 1]
        xd[acts["spin"]] = self.Omega * t
        xd[nu + acts["spin"]] = self.Omega
        return xd

    def _set_trajectory(self, t0: float, held) -> None:
        """u_ff from t0 on: linear (exact) while the inputs are constant or held, else sampled on a
        grid (the discrete plant: at every step's mid-point, where a step samples its input at
        its start, so the knots are shifted by dt / 2)."""
        from pydrake.trajectories import PiecewisePolynomial

        sc = self.scenario
        T1, T2 = sc.inputs.T1eq, sc.inputs.T2
        linear = held is not None or (T1.kind == "constant" and T2.kind == "constant")
        if linear:
            tk = np.array([t0, self.t_end])
            shift = 0.0
        else:
            h = self.dt if self.discrete else 5e-4
            n = int(math.ceil((self.t_end - t0) / h)) + 1
            tk = t0 + h * np.arange(n)
            shift = 0.5 * h if self.discrete else 0.0
        u = self._u_ff(tk + shift)
        self.b.inputs.UpdateTrajectory(PiecewisePolynomial.FirstOrderHold(tk, u))
        if self.b.desired is not None:  # SAP's implicit PD acts at the step's end: desired state there
            self.b.desired.UpdateTrajectory(PiecewisePolynomial.FirstOrderHold(tk, self._desired(tk + 2 * shift)))

    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        q7 = float(inputs_at(t, self.p)[0])
        hold_inputs(self.p, t, q7, T1eq, T2)
        self._set_trajectory(t, (T1eq, T2))

    # ------------------------------------------------------------------------- rows

    def rows(self, t: np.ndarray, X: np.ndarray):
        """Paper rows (n, 9) and diagnostics of n Drake states X (n, nq + nv)."""
        Rw = self.scenario.params.Rw
        c = X[:, :self.nq][:, np.argsort(self.perm_q)]
        r = X[:, self.nq:][:, np.argsort(self.perm_v)]
        q7 = None if self.rotor else np.array([inputs_at(float(ti), self.p)[0] for ti in t])
        q, u = mapping.from_engine(c, r, Rw, self.rotor, q7=q7)
        extra = mapping.contact_diagnostics(c, r, Rw)
        if self.rotor:
            extra["q8dot"] = r[:, 7]
        return np.hstack([q, u]), extra

    def _state(self) -> np.ndarray:
        return np.array(self.plant.GetPositionsAndVelocities(self.pctx))

    def start(self) -> Segment:
        t = np.array([0.0])
        x, extra = self.rows(t, self.x0[None])
        self.last = (0.0, x[0], {k: v[0] for k, v in extra.items()})
        return Segment(t=t, x=x, extra=extra)

    # ------------------------------------------------------------------------- stepping

    def _advance_to(self, t: float):
        """AdvanceTo(t); the first line of a Drake exception, or None."""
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
        """AdvanceTo each wanted sample time, then t_target; the rows there (the integrator
        ends its step on each, so the rows are its own states, not interpolants)."""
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
            return Segment(t=np.zeros(0), x=np.zeros((0, 9)), failure=failure)
        t = np.array(T)
        x, extra = self.rows(t, np.array(X))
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
        T, D = T[keep], D[keep]
        n_rows = len(T)
        self.k = k + n_rows
        self._stats["steps"] = self.k
        failure = ("error", f"Drake: {why}") if why is not None else None
        if n_rows == 0:
            return Segment(t=np.zeros(0), x=np.zeros((0, 9)), failure=failure)
        t = (k + 1 + np.arange(n_rows)) * dt
        if on_grid and n_rows == n:
            t[-1] = t_target
        x, extra = self.rows(t, D)
        if not on_grid and n_rows == n:
            t, x, extra = self._end_row(t, x, extra, t_target)
        self.last = (float(t[-1]), x[-1], {key: v[-1] for key, v in extra.items()})
        return Segment(t=t, x=x, extra=extra, failure=failure)

    def _end_row(self, t, x, extra, t_target):
        """The rows with the last (past t_target) replaced by the Hermite row at t_target."""
        return end_row(t, x, extra, t_target, self.last, self.scenario)

    def stats(self) -> dict:
        out = dict(self._stats)
        if self.engine_log:
            out["engine_log"] = list(self.engine_log)
        return out


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__
