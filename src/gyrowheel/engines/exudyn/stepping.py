"""Exudyn's step loop, shared by every model: one implicit solver, initialised once and advanced
chunk by chunk (docs/engines/exudyn.md#stepping-chunk-by-chunk).

``InitializeSolver`` once (initial accelerations, h = duration / ceil(duration / dt)), then
``SolveSteps`` per chunk with the solver's ``it.endTime`` at the chunk's end. The post-step user
function puts the step index, step size and Jacobian flag back at the start of every later
``SolveSteps`` (so the states are those of one long solve) and ends a chunk right after the step
where the model's event is passed; the run loop then locates the event on the segment's dense
output. Rows are Exudyn's own steps, read from the in-memory sensors after each chunk; between
steps the dense output is the cubic Hermite of the tree coordinates and rates (O(h^4)).

A model's stepper (``gyrover/sim.py``, ``whipple/sim.py``) subclasses :class:`ChunkedStepper` and
gives its rows, diagnostics, events and first-step message.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...contract import EngineError, Segment

__all__ = ["simulation_settings", "hermite", "ChunkedStepper"]


def simulation_settings(exu, s: dict, duration: float, nsteps: int):
    """Exudyn's SimulationSettings for ``nsteps`` equal steps over ``duration``, silent."""
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.startTime, ti.endTime, ti.numberOfSteps = 0.0, float(duration), int(nsteps)
    ti.verboseMode = ti.verboseModeFile = 0
    ti.adaptiveStep = bool(s["adaptive_step"])
    ss.show.statistics = False
    ss.show.computationTime = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.0  # every step (kept in memory: storeInternal, no files)
    nw = ti.newton
    nw.relativeTolerance = s["newton_rtol"]
    nw.absoluteTolerance = s["newton_atol"]
    nw.maxIterations = s["newton_max_iterations"]
    nw.useModifiedNewton = bool(s["modified_newton"])
    ga = ti.generalizedAlpha
    integ = s["integrator"]
    if integ == "trapezoidal_index2":  # = Newmark beta 1/4, gamma 1/2 with index-2 constraints
        ga.useNewmark, ga.useIndex2Constraints = True, True
        ga.newmarkBeta, ga.newmarkGamma = 0.25, 0.5
    elif integ == "newmark_index2":
        ga.useNewmark, ga.useIndex2Constraints = True, True
        ga.newmarkBeta, ga.newmarkGamma = s["newmark_beta"], s["newmark_gamma"]
    else:  # generalized_alpha: index 3 (Exudyn allows index 2 only with Newmark)
        ga.useNewmark, ga.useIndex2Constraints = False, False
        ga.spectralRadius = s["spectral_radius"]
    ga.computeInitialAccelerations = True
    return ss


def hermite(ts, C, CD, t):
    """Tree coordinates and rates at time t inside [ts[0], ts[-1]]: the step's values on a step,
    else the cubic Hermite between the two steps around it."""
    k = int(np.clip(np.searchsorted(ts, t, side="left"), 1, len(ts) - 1))
    for j in (k - 1, k):
        if abs(ts[j] - t) <= 1e-9 * max(1.0, abs(t)):
            return C[j], CD[j]
    t0, t1 = ts[k - 1], ts[k]
    hh = t1 - t0
    s = (t - t0) / hh
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    c = h00 * C[k - 1] + h10 * hh * CD[k - 1] + h01 * C[k] + h11 * hh * CD[k]
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    cd = (d00 * C[k - 1] + d01 * C[k]) / hh + d10 * CD[k - 1] + d11 * CD[k]
    return c, cd


class ChunkedStepper:
    """The step loop of an Exudyn model (the module docstring). A subclass sets ``n_state``,
    ``constraint_name`` and, before calling :meth:`_init_stepping`, ``scenario``, ``settings``,
    ``exu`` and ``model`` (with ``mbs``, ``sensors``, ``lay``, ``mass_matrix``); it gives
    ``_segment(t, C, CD, links)``, ``_dense_row(t, c, cd)``, ``_past_event_sys(q)`` (the system
    coordinates past an event), ``_past_event(seg, C)`` (the chunk's last row past one) and
    ``first_step_error(msg)``."""

    n_state = 0
    constraint_name = "the rolling constraint does not hold"

    def _init_stepping(self) -> None:
        settings = self.settings
        duration = float(self.scenario.duration)
        self.nsteps = max(1, int(math.ceil(duration / settings["dt"] - 1e-9)))
        self.h = duration / self.nsteps
        self.duration = duration
        self.dt = self.h
        self.chunk = max(1, int(round(settings["chunk"] / self.h))) * self.h
        self.ss = simulation_settings(self.exu, settings, duration, self.nsteps)
        self.solver = None
        self.k = 0  # steps done
        self._taken = 0  # sensor rows read
        self._restore = None  # solver state to put back at the start of the next SolveSteps
        self._wall = 0.0
        self._done = False
        self._last = None  # (t, c, cd) of the last row

    def _solver(self, ss):
        """The Exudyn solver object (all implicit integrators share this class)."""
        return self.exu.MainSolverImplicitSecondOrder()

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
        return not self._past_event_sys(self._getq())  # False: stop after this step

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

    def _empty(self, failure=None) -> Segment:
        return Segment(t=np.zeros(0), x=np.zeros((0, self.n_state)), failure=failure)

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        k1 = min(self.nsteps, int(round(t_target / self.h)))
        if abs(k1 * self.h - t_target) > 1e-6 * self.h and not (k1 == self.nsteps and t_target >= self.duration):
            return self._empty(("error", f"t = {t_target:.9g} s is not on the engine's step grid "
                                         f"(h = {self.h:.6g} s)"))
        if self._done:
            return self._empty(("error", "Exudyn: the solver has stopped"))
        w0 = time.perf_counter()
        if self.solver is None:
            self._initialize()
        k0 = self.k
        msg = self._solve_to(k1)
        t, C, CD, links = self._read()
        self._wall += time.perf_counter() - w0
        if msg and k0 == 0 and not len(t):  # not one step from the initial state: a set-up refusal
            raise EngineError(self.first_step_error(msg))
        if not len(t):
            seg = self._empty()
        else:
            self.k = int(round(t[-1] / self.h))
            seg = self._segment(t, C, CD, links)
            t0, c0, cd0 = self._last
            ts, Cs, CDs = np.r_[t0, t], np.vstack([c0, C]), np.vstack([cd0, CD])
            seg.dense = lambda tt: self._dense_row(tt, *hermite(ts, Cs, CDs, tt))
            seg.dense_span = (float(ts[0]), float(ts[-1]))
            self._last = (float(t[-1]), C[-1], CD[-1])
        passed = bool(len(t)) and self._past_event(seg, C)
        if msg and not passed:
            seg.failure = ("error", msg)
        elif len(t) and "constraint_residual" in seg.extra:
            worst = float(np.max(seg.extra["constraint_residual"]))
            if not worst <= self.settings["residual_limit"]:
                seg.failure = ("error", f"{self.constraint_name}: contact point speed {worst:.3g} "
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
