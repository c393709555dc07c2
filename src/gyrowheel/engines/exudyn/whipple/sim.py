"""The Exudyn stepper of the bicycle: one implicit solver, initialised once and advanced chunk by chunk.

The same step loop as the robot's (``gyrover/sim.py``, docs/engines/exudyn.md#stepping-chunk-by-chunk):
``InitializeSolver`` once (initial accelerations, h = duration / ceil(duration / dt)), then
``SolveSteps`` per chunk with the solver's ``it.endTime`` at the chunk's end; the post-step user
function puts the step index, step size and Jacobian flag back at the start of every
``SolveSteps`` (so the states are those of one long solve), and ends a chunk right after the
step where one of the model's events is passed (|roll| at the fall angle, |steer| at 90 deg).
The run loop then locates the event itself on the segment's dense output and stops there
(``ModelSpec.events``: the engine does not stop the run, it only stops integrating past it).

Rows are Exudyn's own steps (read from the in-memory sensors after each chunk) in the model's
state order (``mapping.row_from_coordinates``); between steps the dense output is the cubic
Hermite of the tree coordinates and rates (O(h^4)).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ....contract import EngineError, Segment
from ....models.whipple.packed import pack, set_torques
from ..gyrover.sim import _hermite, simulation_settings
from . import mapping
from .build import WhippleModel, exudyn_module

__all__ = ["WhippleStepper"]

N_STATE = 11


def first_step_error(msg: str, scenario, settings: dict) -> str:
    """One line in the project's terms for a solver that fails on its first step."""
    ini = scenario.initial
    return (f"engine 'exudyn': the implicit solver cannot take its first step from the bicycle's initial state "
            f"({' '.join(msg.split())}): Newton does not converge at dt = {settings['dt']:g} s for v = {ini.v:g} m/s, "
            f"roll {ini.roll:g} rad, steer {ini.steer:g} rad, roll rate {ini.roll_rate:g} rad/s, steer rate "
            f"{ini.steer_rate:g} rad/s; lower dt (--dt) or bring the scenario into the validated ranges "
            f"(docs/scenarios.md)")


class WhippleStepper:
    """A run of the Exudyn bicycle of one scenario (the module docstring; engine.SETTINGS)."""

    def __init__(self, scenario, settings: dict):
        self.scenario, self.settings = scenario, settings
        self.exu = exudyn_module()
        u = scenario.inputs
        self.p = pack(scenario.params, u.T_phi, u.T_delta, u.T_theta)
        self.model = WhippleModel(scenario, settings, self.p)
        self.lay = self.model.lay
        self.rR = float(scenario.params.rR)
        # the model's events (ModelSpec.events): the chunk ends right after the step that passes one
        self.limits = [(self.lay.index(ev.column), float(ev.limit(scenario))) for ev in scenario.spec.events
                       if ev.column in self.lay.names]
        duration = float(scenario.duration)
        self.nsteps = max(1, int(math.ceil(duration / settings["dt"] - 1e-9)))
        self.h = duration / self.nsteps
        self.duration = duration
        self.dt = self.h
        self.chunk = max(1, int(round(settings["chunk"] / self.h))) * self.h
        self.ss = simulation_settings(self.exu, settings, duration, self.nsteps)
        # the bicycle's stale Jacobian costs 7.3 Newton iterations per step instead of 2.4 (the study)
        self.ss.timeIntegration.newton.modifiedNewtonJacUpdatePerStep = settings["newton_jacobian"] == "per_step"
        self.solver = None
        self.k = 0  # steps done
        self._taken = 0  # sensor rows read
        self._restore = None  # solver state to put back at the start of the next SolveSteps
        self._wall = 0.0
        self._done = False
        self._last = None  # (t, c, cd) of the last row

    def _solver(self, ss):
        return self.exu.MainSolverImplicitSecondOrder()

    # --- rows -----------------------------------------------------------------------------------
    def rows(self, C, CD) -> np.ndarray:
        return mapping.row_from_coordinates(self.lay, C, CD, self.rR)

    def _passed(self, x) -> bool:
        """Whether the tree coordinates ``x`` are past one of the model's events."""
        return any(abs(x[i]) >= lim for i, lim in self.limits)

    def diagnostics(self, C, CD, links: dict) -> dict:
        """Per-row diagnostics: the rolling constraints' residual (the larger contact material point
        speed of the two wheels, from Exudyn's link outputs; from the coordinates without
        ``diagnostics``), slip, penetration (the contact point's z of larger size) and Exudyn's T + V."""
        par = self.scenario.params
        if self.settings["diagnostics"]:
            ck = self.model.contacts(links)
            out = {"engine_energy": self.model.engine_energy(links)}
        else:
            kin = mapping.tree_kinematics(self.lay, C, CD, par)
            ck = {"rear_wheel": mapping.contact_points(kin["R_R"], kin["C_R"], kin["v_CR"], kin["w_R"], par.rR),
                  "front_wheel": mapping.contact_points(kin["R_F"], kin["C_F"], kin["v_CF"], kin["w_F"], par.rF)}
            out = {}
        r, f = ck["rear_wheel"], ck["front_wheel"]
        out["constraint_residual"] = np.maximum(np.linalg.norm(r["vP"], axis=-1), np.linalg.norm(f["vP"], axis=-1))
        if self.settings["diagnostics"]:
            out["slip"] = np.maximum(r["slip"], f["slip"])
            out["penetration"] = np.where(np.abs(r["penetration"]) >= np.abs(f["penetration"]), r["penetration"],
                                          f["penetration"])
        return out

    def _segment(self, t, C, CD, links) -> Segment:
        return Segment(t=t, x=self.rows(C, CD), extra=self.diagnostics(C, CD, links))

    def start(self) -> Segment:
        mbs, model = self.model.mbs, self.model
        vals = {k: np.atleast_1d(np.asarray(mbs.GetSensorValues(s), dtype=float))[None, :]
                for k, s in model.sensors.items()}  # at the initial state
        C, CD = vals.pop("c"), vals.pop("cd")
        self._last = (0.0, C[0], CD[0])
        return self._segment(np.array([0.0]), C, CD, vals)

    # --- stepping -------------------------------------------------------------------------------
    def _post_step(self, mbs_, t) -> bool:
        it = self.solver.it
        if it.currentStepIndex == 0 and self._restore is not None:
            # the start of a later SolveSteps: continue the one run's step count and Newton state
            it.currentStepIndex, it.currentStepSize, self.solver.conv.jacobianUpdateRequested = self._restore
            self._restore = None
            return True
        q = self._getq()
        return not any(abs(q[self.model.i_sys + i]) >= lim for i, lim in self.limits)  # False: stop after this step

    def _initialize(self) -> None:
        mbs = self.model.mbs
        self.solver = self._solver(self.ss)
        self._getq = mbs.systemData.GetODE2Coordinates
        mbs.SetPostStepUserFunction(self._post_step)
        self.solver.InitializeSolver(mbs, self.ss)

    def _solve_to(self, k1: int) -> str:
        """SolveSteps up to step k1; '' or the failure message."""
        solver, mbs = self.solver, self.model.mbs
        solver.it.endTime = k1 * self.h if k1 < self.nsteps else self.duration
        try:
            ok = solver.SolveSteps(mbs, self.ss)
            msg = "" if ok else "Exudyn: " + (solver.GetErrorString() or "the solver stopped")
        except Exception as e:  # Newton failure, singular system, ...
            first = str(e).splitlines()[0] if str(e) else ""
            msg = f"Exudyn: {type(e).__name__}: {first}"
        it = solver.it
        self._restore = (it.currentStepIndex - 1, it.currentStepSize, solver.conv.jacobianUpdateRequested)
        return msg

    def _read(self):
        """The steps taken since the last read: times, coordinates, rates, link outputs."""
        mbs = self.model.mbs
        data = {k: np.asarray(mbs.GetSensorStoredData(s), dtype=float) for k, s in self.model.sensors.items()}
        n0 = self._taken
        c = data["c"]
        n1 = len(c) if c.ndim == 2 else 0
        self._taken = n1
        new = {k: v[n0:n1] for k, v in data.items()} if n1 > n0 else None
        if new is None:
            return np.zeros(0), np.zeros((0, self.lay.n)), np.zeros((0, self.lay.n)), {}
        keep = new["c"][:, 0] > self._last[0]  # each SolveSteps repeats its start state first
        t = new["c"][keep, 0]
        links = {k: v[keep, 1:] for k, v in new.items() if k not in ("c", "cd")}
        return t, new["c"][keep, 1:], new["cd"][keep, 1:], links

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        k1 = min(self.nsteps, int(round(t_target / self.h)))
        if abs(k1 * self.h - t_target) > 1e-6 * self.h and not (k1 == self.nsteps and t_target >= self.duration):
            return Segment(t=np.zeros(0), x=np.zeros((0, N_STATE)), failure=(
                "error", f"t = {t_target:.9g} s is not on the engine's step grid (h = {self.h:.6g} s)"))
        if self._done:
            return Segment(t=np.zeros(0), x=np.zeros((0, N_STATE)),
                           failure=("error", "Exudyn: the solver has stopped"))
        w0 = time.perf_counter()
        if self.solver is None:
            self._initialize()
        k0 = self.k
        msg = self._solve_to(k1)
        t, C, CD, links = self._read()
        self._wall += time.perf_counter() - w0
        if msg and k0 == 0 and not len(t):  # not one step from the initial state: a set-up refusal
            raise EngineError(first_step_error(msg, self.scenario, self.settings))
        if len(t):
            self.k = int(round(t[-1] / self.h))
        seg = self._segment(t, C, CD, links) if len(t) else Segment(t=t, x=np.zeros((0, N_STATE)))
        if len(t):
            t0, c0, cd0 = self._last
            ts, Cs, CDs = np.r_[t0, t], np.vstack([c0, C]), np.vstack([cd0, CD])
            seg.dense = lambda tt: self.rows(*_hermite(ts, Cs, CDs, tt))
            seg.dense_span = (float(ts[0]), float(ts[-1]))
            self._last = (float(t[-1]), C[-1], CD[-1])
        passed = bool(len(t)) and self._passed(C[-1])
        if msg and not passed:
            seg.failure = ("error", msg)
        elif len(t) and "constraint_residual" in seg.extra:
            worst = float(np.max(seg.extra["constraint_residual"]))
            if not worst <= self.settings["residual_limit"]:
                seg.failure = ("error", f"the rolling constraints do not hold: contact point speed {worst:.3g} "
                                        f"m/s > residual_limit {self.settings['residual_limit']:g}")
        if seg.failure is not None or passed or self.k >= self.nsteps:
            self._finish()
        return seg

    def _finish(self) -> None:
        if not self._done and self.solver is not None:
            self._done = True
            self.model.mbs.SetPostStepUserFunction(0)
            try:
                self.solver.FinalizeSolver(self.model.mbs, self.ss)
            except Exception:  # nothing left to report: the rows are read
                pass

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        """Hold the roll, steer and rear wheel torques (N m) from t on (the tree's joint forces)."""
        self.model.set_inputs(T_phi, T_delta, T_theta)
        set_torques(self.p, T_phi, T_delta, T_theta)

    def stats(self) -> dict:
        it = self.solver.it if self.solver is not None else None
        n_newton = int(it.newtonStepsCount) if it is not None else 0
        return {
            "steps": self.k, "h": self.h, "newton_iterations": n_newton,
            "newton_per_step": n_newton / max(1, self.k),
            "jacobians": int(it.newtonJacobiCount) if it is not None else 0,
            "rejected_modified_newton": int(it.rejectedModifiedNewtonSteps) if it is not None else 0,
            "solver": self.settings["integrator"], "engine_s": self._wall,
        }

    # --- model checks (tests) -------------------------------------------------------------------
    def mass_matrix(self, c):
        """The system mass matrix (ODE2 part) that Exudyn assembles at tree coordinates ``c``."""
        return self.model.mass_matrix(c, simulation_settings(self.exu, self.settings, 1e-3, 1))
