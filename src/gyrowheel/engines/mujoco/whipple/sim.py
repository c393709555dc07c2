"""The MuJoCo stepper of the bicycle: ``mujoco.rollout`` in chunks (all steps in C, no Python per step).

As the robot's (``gyrover/sim.py``): each advance rolls the model out over the chunk's steps with
one ctrl row per step (the three torques, held between a controller's ticks), maps every step's
state to the model's state row at once (``mapping.from_engine``) and returns them as rows with
the contact and energy diagnostics of MuJoCo's own sensors. The rollout stops at the first step
past one of the model's events (the fall angle, the steer's domain), which the run loop then
locates; a rollout that becomes unstable (MuJoCo resets the time, or the state is non-finite)
ends the run with ``failure``; the time spent inside rollout is ``stats()["engine_s"]``.
"""

from __future__ import annotations

import math

import numpy as np

from ....contract import EngineError, Segment
from ....runloop import end_row
from ...batched import member
from ..common import rollout
from . import build, mapping

__all__ = ["MujocoWhippleStepper", "compile_error", "SENSORS"]

N_ROW = 11
# sensordata layout (build.bicycle_xml): kinetic, potential, then per wheel found, force (3), dist, linvel (3)
SENSORS = {"kinetic": 0, "potential": 1, "rear": 2, "front": 10}

# MuJoCo's compiler message "Element name 'X'" -> the parameters that set body X's mass and inertia
_BODY_PARAMS = {"rear_wheel": "params.mR, params.IRxx, params.IRyy", "rear_frame": "params.mB, params.IB*",
                "front_frame": "params.mH, params.IH*", "front_wheel": "params.mF, params.IFxx, params.IFyy"}


def compile_error(msg: str) -> str:
    """One line in the project's terms for MuJoCo's compiler error ``msg`` (which may span lines)."""
    import re

    flat = " ".join(msg.split())
    m = re.search(r"Element name '([^']*)'", flat)
    body = m.group(1) if m else ""
    if "mjMINVAL" in flat and "mass and inertia" in flat:
        what = _BODY_PARAMS.get(body, "the masses and inertias in [params]")
        return (f"engine 'mujoco': body {body or '?'!r}: its mass or inertia is below MuJoCo's minimum for a "
                f"moving body (mjMINVAL = 1e-15); raise {what}")
    return f"engine 'mujoco': the bicycle does not compile ({body or 'model'}): {flat}"


class Inputs:
    """The three torques (T_phi, T_delta, T_theta) as a function of time: the scenario's constants,
    replaced from a controller's tick on (a zero-order hold)."""

    def __init__(self, scenario):
        i = scenario.inputs
        self.t = [0.0]
        self.values = [(float(i.T_phi), float(i.T_delta), float(i.T_theta))]

    def table(self, t: np.ndarray) -> np.ndarray:
        """(n, 3) torques at the times t."""
        k = np.searchsorted(np.array(self.t), np.asarray(t, dtype=float), side="right") - 1
        return np.array(self.values)[np.maximum(k, 0)]

    def hold(self, t: float, values) -> None:
        """``values`` from t on (any later change forgotten)."""
        values = tuple(float(v) for v in values)
        while len(self.t) > 1 and self.t[-1] >= t:
            self.t.pop()
            self.values.pop()
        if t <= self.t[0]:
            self.values[0] = values
        else:
            self.t.append(float(t))
            self.values.append(values)


class MujocoWhippleStepper:
    """One run of the MuJoCo bicycle on a scenario (settings: the engine's and WHIPPLE_KNOBS, checked)."""

    def __init__(self, scenario, settings: dict, opts: dict):
        """``opts``: the MJCF options of the settings (engine.whipple_options)."""
        import mujoco

        self._mj = mujoco
        self.scenario = scenario
        self.settings = settings
        self.opts = opts
        par = scenario.params
        self.params = par
        try:
            self.model = build.compile_model(par, **opts)
        except ValueError as e:
            raise EngineError(compile_error(str(e))) from None
        m = self.model
        self.data = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        self.per_chunk = max(1, int(round(settings["chunk"] / self.dt)))
        self.chunk = self.per_chunk * self.dt
        self.inputs = Inputs(scenario)
        self.fall = math.radians(scenario.events.fall_angle_deg)
        self.steer_limit = 0.5 * math.pi  # the model's domain event (models/whipple/spec.py)
        from ....models.whipple.reference import initial_state

        qpos, qvel = mapping.to_engine(initial_state(scenario), par)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.nstate = mujoco.mj_stateSize(m, self.spec)
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        self.state0 = np.empty(self.nstate)
        mujoco.mj_getState(m, d, self.state0, self.spec)
        self.i_qpos = 1  # FULLPHYSICS state: [time, qpos, qvel, ...]
        self.i_qvel = 1 + m.nq
        self.k = 0
        self.state = self.state0.copy()
        self.warm = np.zeros((1, m.nv))
        # the chunk's steps: C MuJoCo's rollout, or a device flavour's (OnWarp, OnMjx), or the
        # batch this run belongs to (engines/batched.py), which steps it with the others
        self.roll = rollout
        self.member = member()
        self.last = None
        self._stats = {"engine_s": 0.0, "steps": 0, "dt": self.dt, "rear_contact_lost_steps": 0,
                       "front_contact_lost_steps": 0}

    # ------------------------------------------------------------------ inputs and rows

    def controls(self, k0: int, n: int) -> np.ndarray:
        """ctrl rows of steps k0 .. k0+n-1: the torques at mid-step (then the preloads' unused ctrl)."""
        ctrl = np.zeros((n, self.model.nu))
        ctrl[:, :3] = self.inputs.table((k0 + np.arange(n) + 0.5) * self.dt)
        return ctrl

    def sensors(self, state: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        mj, m, d = self._mj, self.model, self.data
        mj.mj_setState(m, d, state, self.spec)
        d.ctrl[:] = ctrl
        mj.mj_forward(m, d)
        # twice: MuJoCo 4.0's e_kinetic sensor reads the kinetic energy of the data's previous
        # forward pass (its value after one pass depends on what the data computed before; the
        # second pass reads this state's: docs/engines/mujoco.md "The energy sensor lags")
        mj.mj_forward(m, d)
        return np.array(d.sensordata)

    def rows(self, states: np.ndarray, sens: np.ndarray):
        m = self.model
        qpos = states[:, self.i_qpos:self.i_qpos + m.nq]
        qvel = states[:, self.i_qvel:self.i_qvel + m.nv]
        x = mapping.from_engine(qpos, qvel, self.params)
        extra = mapping.contact_diagnostics(qpos, qvel, self.params)
        extra["engine_energy"] = sens[:, SENSORS["kinetic"]] + sens[:, SENSORS["potential"]]
        pre = self.opts.get("preload", build.OPTIONS["preload"])  # a build option, not a setting
        for w in build.WHEELS:
            i = SENSORS[w]
            found = sens[:, i] > 0
            extra[f"{w}_contact_found"] = found.astype(float)
            # the contact's normal force less the preload it carries back (the net load)
            extra[f"{w}_normal_force"] = np.where(found, sens[:, i + 1] - pre, 0.0)
            extra[f"{w}_contact_slip"] = np.hypot(sens[:, i + 6], sens[:, i + 7])
        return x, extra

    # -------------------------------------------------------------------------- stepper

    def start(self) -> Segment:
        x, extra = self.rows(self.state0[None], self.sensors(self.state0, self.controls(0, 1)[0])[None])
        self.last = (0.0, x[0], {k: v[0] for k, v in extra.items()})
        return Segment(t=np.array([0.0]), x=x, extra=extra)

    def _rollout(self, n: int, ctrl: np.ndarray):
        roll = self.roll if self.member is None else self.member
        st, sd, why, self.warm, elapsed = roll(self.model, self.data, self.state, ctrl, self.warm, n)
        self._stats["engine_s"] += elapsed
        return st, sd, why

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        dt, k = self.dt, self.k
        steps = (t_target - k * dt) / dt
        n = int(round(steps))
        on_grid = abs(steps - n) <= 1e-9
        if not on_grid:  # the run's end off the step grid: step past it, interpolate a row there
            n = int(math.ceil(steps))
        n = max(n, 1)
        block, sens, why = self._rollout(n, self.controls(k, n))
        bad = ~np.isfinite(block).all(axis=1) | (np.abs(block[:, 0] - (k + 1 + np.arange(n)) * dt) > 0.5 * dt)
        qp = block[:, self.i_qpos:self.i_qpos + self.model.nq]
        over = (np.abs(mapping.roll(qp)) >= self.fall) | (np.abs(mapping.steer(qp)) >= self.steer_limit)
        j_bad = int(np.argmax(bad)) if bad.any() else n
        j_over = int(np.argmax(over)) if over.any() else n
        failure = None
        if j_over < j_bad:
            n_rows = j_over + 1  # the step that crossed an event, then stop (the run loop locates it)
        else:
            n_rows = j_bad
            if j_bad < n:
                failure = ("error", f"MuJoCo became unstable: {why or 'non-finite state'}")
        st = self._stats
        st["steps"] += n_rows
        for w in build.WHEELS:
            st[f"{w}_contact_lost_steps"] += int(np.sum(sens[:n_rows, SENSORS[w]] <= 0))
        self.k = k + n_rows
        if n_rows == 0:
            return Segment(t=np.zeros(0), x=np.zeros((0, N_ROW)), failure=failure)
        self.state = block[n_rows - 1].copy()
        # each state's sensors: those of the next step's start; the chunk's last state's computed
        s_rows = np.empty((n_rows, sens.shape[1]))
        s_rows[:n_rows - 1] = sens[1:n_rows]
        s_rows[n_rows - 1] = sens[n_rows] if n_rows < n else self.sensors(self.state, self.controls(self.k, 1)[0])
        t = (k + 1 + np.arange(n_rows)) * dt
        if on_grid and n_rows == n:
            t[-1] = t_target
        x, extra = self.rows(block[:n_rows], s_rows)
        if not on_grid and n_rows == n:
            t, x, extra = end_row(t, x, extra, t_target, self.last, self.scenario)
        self.last = (float(t[-1]), x[-1], {key: v[-1] for key, v in extra.items()})
        return Segment(t=t, x=x, extra=extra, failure=failure)

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        self.inputs.hold(t, (T_phi, T_delta, T_theta))

    def stats(self) -> dict:
        return dict(self._stats)

