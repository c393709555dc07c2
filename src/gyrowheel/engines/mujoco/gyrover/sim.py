"""The MuJoCo stepper: ``mujoco.rollout`` in chunks (all steps in C, no Python per step).

Each advance rolls the model out over the chunk's steps with one ctrl row per step (the inputs
at mid-step, second order), maps every step's state to the paper's coordinates at once
(``mapping.from_engine``) and returns them as rows, with the contact and energy diagnostics
of MuJoCo's own sensors. A rollout that becomes unstable (MuJoCo resets the time, or the state
is non-finite) ends the run with ``failure``; the time spent inside rollout is
``stats()["engine_s"]``.
"""

from __future__ import annotations

import math

import numpy as np

from ....contract import EngineError, Segment
from ....models.gyrover.packed import hold_inputs, inputs_at, pack
from ....runloop import end_row
from ...batched import member
from ..common import rollout
from . import build, mapping

__all__ = ["MujocoStepper", "Inputs"]


# MuJoCo's compiler message "Element name 'X'" -> the parameters that set body X's mass and inertia
_BODY_PARAMS = {"wheel": "params.Mw, params.Rw (I_C = Mw Rw^2 / 4)",
                "rotor": "params.Mg, params.Rg (I_G = Mg Rg^2 / 4)",
                "carrier": "params.Mp (and the carrier's inertia, from Mp and Rw)",
                "centre": "params.Mp (the translation stage takes part of it)"}


def compile_error(msg: str, par) -> str:
    """One line in the project's terms for MuJoCo's compiler error ``msg`` (which may span lines)."""
    import re

    flat = " ".join(msg.split())
    m = re.search(r"Element name '([^']*)'", flat)
    body = m.group(1) if m else ""
    if "mjMINVAL" in flat and "mass and inertia" in flat:
        what = _BODY_PARAMS.get(body, "the masses and radii in [params]")
        return (f"engine 'mujoco': body {body or '?'!r}: its mass or inertia is below MuJoCo's minimum for a "
                f"moving body (mjMINVAL = 1e-15); raise {what} (now Mw {par.Mw:g} kg, Mp {par.Mp:g} kg, "
                f"Mg {par.Mg:g} kg, Rw {par.Rw:g} m, Rg {par.Rg:g} m)")
    return f"engine 'mujoco': the model does not compile ({body or 'model'}): {flat}"


class Inputs:
    """(q7, q7dot, q7ddot, T2) at many times: the scenario's signals, or from a controller's
    tick on the held values (q7 = q7(t) + T1eq (t' - t), q7ddot = 0, T2 constant)."""

    def __init__(self, scenario):
        self.p = pack(scenario)
        T1, T2 = scenario.inputs.T1eq, scenario.inputs.T2
        # (t0, q7(t0), T1eq, T2) while both are constant: closed form, no per-time call
        self.const = None
        if T1.kind == "constant" and T2.kind == "constant":
            self.const = (0.0, scenario.initial.q7, T1.values["value"], T2.values["value"])

    def table(self, t: np.ndarray):
        t = np.asarray(t, dtype=float)
        if self.const is not None:
            t0, q70, r, T2 = self.const
            return q70 + r * (t - t0), np.full_like(t, r), np.zeros_like(t), np.full_like(t, T2)
        out = np.array([inputs_at(float(ti), self.p) for ti in t]).reshape(-1, 4)
        return out[:, 0], out[:, 1], out[:, 2], out[:, 3]

    def hold(self, t: float, T1eq: float, T2: float) -> None:
        if self.const is not None and self.const[2] == T1eq:
            # the same tilt rate: keep the ramp's origin, so that q7 is bit-for-bit the same
            # function of time (MuJoCo's solver tolerance turns ulp-level differences in ctrl
            # into 1e-8-level differences in the state)
            t0, q70 = self.const[0], self.const[1]
        else:
            t0, q70 = t, float(self.table(np.array([t]))[0][0])
        hold_inputs(self.p, t0, q70, T1eq, T2)
        self.const = (t0, q70, T1eq, T2)


class MujocoStepper:
    """One run of the MuJoCo model of a scenario (settings: engine.SETTINGS, already checked)."""

    def __init__(self, scenario, settings: dict, opts: dict):
        """``opts``: the MJCF options of the settings (engine.model_options)."""
        import mujoco

        self._mj = mujoco
        self.scenario = scenario
        self.settings = settings
        par = scenario.params
        self.opts = opts
        try:
            self.model = build.compile_model(par, **self.opts)
        except ValueError as e:
            raise EngineError(compile_error(str(e), par)) from None
        m = self.model
        self.data = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        self.per_chunk = max(1, int(round(settings["chunk"] / self.dt)))
        self.chunk = self.per_chunk * self.dt
        self.lay = mapping.layout(scenario.params.has_rotor, self.opts["chain"])
        self.inputs = Inputs(scenario)
        self.fall = math.radians(scenario.events.fall_angle_deg)
        ini = scenario.initial
        q0 = np.array([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7])
        u0 = np.array([ini.u1, ini.u2, ini.u3])
        q7d0 = self.inputs.table(np.array([0.0]))[1][0]
        if settings["height"] == "touch":
            height = float(mapping.rim_height(ini.q2, par.Rw, self.opts["rim"], self.opts["rim_halfwidth"]))
        else:
            height = par.Rw * math.cos(ini.q2)
        qpos, qvel = mapping.to_engine(q0, u0, q7d0, ini.Omega, par.Rw, self.lay, height=height)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.nstate = mujoco.mj_stateSize(m, self.spec)
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        self.state0 = np.empty(self.nstate)
        mujoco.mj_getState(m, d, self.state0, self.spec)
        self.i_qpos = 1  # FULLPHYSICS state: [time, qpos, qvel, ...]
        self.i_qvel = 1 + m.nq
        self.arm = np.array(m.dof_armature)
        self.k = 0  # steps taken
        self.state = self.state0.copy()
        self.warm = np.zeros((1, m.nv))
        # the chunk's steps: C MuJoCo's rollout, or a device flavour's (OnWarp, OnMjx), or the
        # batch this run belongs to (engines/batched.py), which steps it with the others
        self.roll = rollout
        self.member = member()
        self.like = (ini.q1, ini.q3)
        self.last = None  # (t, row, extra) of the last state returned
        self._stats = {"engine_s": 0.0, "steps": 0, "dt": self.dt, "contact_lost_steps": 0}

    # ------------------------------------------------------------------ inputs and rows

    def controls(self, k0: int, n: int) -> np.ndarray:
        """ctrl rows of steps k0 .. k0+n-1: the inputs at mid-step (second order)."""
        t_mid = (k0 + np.arange(n) + 0.5) * self.dt
        q7, q7d, q7dd, T2 = self.inputs.table(t_mid)
        ctrl = np.zeros((n, self.model.nu))
        ctrl[:, 0] = T2
        if self.lay.rotor:
            A, w = self.opts["tilt_armature"], self.opts["tilt_omega"]
            kp, kv = A * w * w, 2.0 * A * w
            ctrl[:, 1] = q7 + (kv * q7d + A * q7dd) / kp
            if self.opts["rotor"] in ("held", "servo"):
                ctrl[:, 2] = self.scenario.initial.Omega
        return ctrl

    def sensors(self, state: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        """MuJoCo's sensors of one state under one ctrl row (as rollout sees them at a step's start)."""
        mj, m, d = self._mj, self.model, self.data
        mj.mj_setState(m, d, state, self.spec)
        d.ctrl[:] = ctrl
        mj.mj_forward(m, d)
        # twice: MuJoCo 4.0's e_kinetic sensor reads the kinetic energy of the data's previous
        # forward pass (its value after one pass depends on what the data computed before; the
        # second pass reads this state's: docs/engines/mujoco.md "The energy sensor lags")
        mj.mj_forward(m, d)
        return np.array(d.sensordata)

    def rows(self, t: np.ndarray, states: np.ndarray, sens: np.ndarray):
        """Paper rows (n, 9) and diagnostics of n engine states (FULLPHYSICS) with their sensors."""
        m, lay = self.model, self.lay
        qpos = states[:, self.i_qpos:self.i_qpos + m.nq]
        qvel = states[:, self.i_qvel:self.i_qvel + m.nv]
        Rw = self.scenario.params.Rw
        q7 = None if lay.rotor else self.inputs.table(t)[0]
        motion = mapping.wheel_motion(qpos, qvel, lay)  # once, for the rows and the diagnostics
        q, u = mapping.from_engine(qpos, qvel, Rw, lay, q7=q7, like=self.like, motion=motion)
        self.like = (float(q[-1, 0]), float(q[-1, 2]))
        extra = mapping.contact_diagnostics(qpos, qvel, Rw, lay, motion=motion)
        # MuJoCo's own T + V (sensors), less the armatures' kinetic energy (no physical body)
        extra["engine_energy"] = sens[:, 0] + sens[:, 1] - 0.5 * np.sum(self.arm * qvel**2, axis=1)
        # MuJoCo's own contact (sensor rim_contact: found, force (3), dist, linvel (3))
        extra["contact_found"] = (sens[:, 2] > 0).astype(float)
        # the contact's normal force less the preload it carries back (the net load, the reference's)
        extra["normal_force"] = np.where(sens[:, 2] > 0, sens[:, 3] - self.opts["preload"], 0.0)
        extra["contact_slip"] = np.hypot(sens[:, 8], sens[:, 9])
        if lay.rotor:
            # q8dot (rad/s): Omega for the held rotor, free otherwise (the run's energy uses it when free)
            extra["q8dot"] = qvel[:, lay.spin_dof]
        return np.hstack([q, u]), extra

    # -------------------------------------------------------------------------- stepper

    def start(self) -> Segment:
        t = np.array([0.0])
        x, extra = self.rows(t, self.state0[None], self.sensors(self.state0, self.controls(0, 1)[0])[None])
        self.last = (0.0, x[0], {k: v[0] for k, v in extra.items()})
        return Segment(t=t, x=x, extra=extra)

    def _rollout(self, n: int, ctrl: np.ndarray):
        """n steps from the current state: (states (n, nstate), sensors at each step's start (n, ns),
        the first MuJoCo warning or "") (common.rollout)."""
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
        ctrl = self.controls(k, n)
        block, sens, why = self._rollout(n, ctrl)
        # after an instability MuJoCo resets the state (time back to 0): treat it as non-finite
        bad = ~np.isfinite(block).all(axis=1) | (np.abs(block[:, 0] - (k + 1 + np.arange(n)) * dt) > 0.5 * dt)
        over = np.abs(mapping.lean(block[:, self.i_qpos:self.i_qpos + self.model.nq], self.lay)) >= self.fall
        j_bad = int(np.argmax(bad)) if bad.any() else n
        j_over = int(np.argmax(over)) if over.any() else n
        failure = None
        if j_over < j_bad:
            n_rows = j_over + 1  # the step that crossed the fall angle, then stop
        else:
            n_rows = j_bad
            if j_bad < n:
                failure = ("error", f"MuJoCo became unstable: {why or 'non-finite state'}")
        st = self._stats
        st["steps"] += n_rows
        st["contact_lost_steps"] += int(np.sum(sens[:n_rows, 2] <= 0))
        self.k = k + n_rows
        if n_rows == 0:
            return Segment(t=np.zeros(0), x=np.zeros((0, 9)), failure=failure)
        self.state = block[n_rows - 1].copy()
        # sensors of each state: those of the next step's start; the chunk's last state's computed
        s_rows = np.empty((n_rows, sens.shape[1]))
        s_rows[:n_rows - 1] = sens[1:n_rows]
        s_rows[n_rows - 1] = sens[n_rows] if n_rows < n else self.sensors(self.state, self.controls(self.k, 1)[0])
        t = (k + 1 + np.arange(n_rows)) * dt
        if on_grid and n_rows == n:
            t[-1] = t_target
        x, extra = self.rows(t, block[:n_rows], s_rows)
        if not on_grid and n_rows == n:
            t, x, extra = self._end_row(t, x, extra, t_target)
        self.last = (float(t[-1]), x[-1], {key: v[-1] for key, v in extra.items()})
        return Segment(t=t, x=x, extra=extra, failure=failure)

    def _end_row(self, t, x, extra, t_target):
        """The rows with the last (past t_target) replaced by the Hermite row at t_target."""
        return end_row(t, x, extra, t_target, self.last, self.scenario)

    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        self.inputs.hold(t, T1eq, T2)

    def stats(self) -> dict:
        return dict(self._stats)
