"""The Pinocchio stepper: an OdeSolver (the engine's DOP853 or SciPy's) stepped towards each target.

The solver is made once, at the first advance, with ``t_bound`` = the run's duration, and
stepped until ``solver.t >= t_target``; rows at the wanted sample times come from each step's
dense output (the step's end where a sample falls on it). A step whose end has |q2| across the
fall angle (or the model's domain) ends the advance early with that row, the step's start and
its dense output, on which the run loop locates the event (to 1e-13 s). A controller's
``set_inputs`` holds the inputs in the packed array the right-hand side reads and restarts the
solver from the last row (the step that ran past it used the old inputs).
"""

from __future__ import annotations

import math

import numpy as np

from ....contract import EngineError, Segment
from ....models.gyrover import kinematics as kin
from ....models.gyrover.packed import DOMAIN_Q2, fall_angle, hold_inputs, inputs_at, q7_at
from . import mapping
from .dynamics import Dynamics
from .build import build_model

__all__ = ["PinocchioStepper"]

_JL = mapping.JL  # the lean joint's place in y (|y[JL]| = |q2|)


class PinocchioStepper:
    """One run of the Pinocchio engine for a scenario (contract.Stepper); ``solver_class``: the
    scipy.integrate class of a SciPy method (engine.METHODS), unused for the engine's own dop853."""

    dt = None  # error-controlled
    chunk = 1.0  # simulated s per advance (results do not depend on it; fewer is less overhead per row)
    N_Y, N_ROW = mapping.N_Y, 9  # the integrator's state, the model's row

    def __init__(self, scenario, settings: dict, solver_class: str = "DOP853"):
        import pinocchio

        self.pin = pinocchio
        self.scenario = scenario
        self.settings = settings
        self.solver_class = solver_class
        try:
            self.model, self.urdf = build_model(scenario.params)
        except Exception as e:  # a model Pinocchio refuses is a scenario it cannot run
            raise EngineError(f"engine 'pinocchio': cannot build the model: {e}") from None
        self.dyn = Dynamics(self.model, scenario, settings["path"])
        self.layout = self.dyn.layout
        self.p = self.dyn.p  # the packed array the right-hand side reads (set_inputs holds inputs in it)
        self.lim = min(fall_angle(self.p), DOMAIN_Q2)
        self.t_bound = float(scenario.duration)
        ini = scenario.initial
        q7, q7d, _, _ = inputs_at(0.0, self.p)
        self.q0, self.v0 = mapping.to_pin(self.layout, (ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, q7),
                                          ini.u, q7d, ini.Omega, 0.0, scenario.params.Rw)
        self.y0 = mapping.y_from_pin(self.layout, self.q0, self.v0)
        self.t_row, self.y_row = 0.0, self.y0.copy()  # the last row reported (a restart starts there)
        self.solver = None
        self._dense = None  # the dense output of the solver's last step (made when first needed)
        self._stats = {"nfev": 0, "steps": 0, "njev": 0, "nlu": 0}
        self._h = [math.inf, 0.0]
        self._diag_data = self.model.createData()  # the diagnostics' own (the right-hand side has one)
        self._check_initial(scenario)  # also compiles / loads the numba kernels before the timed run
        if settings["method"] == "dop853":
            warm = self._new_solver(0.0, self.y0, 1e-6)  # load the integrator's numba kernels now
            if warm.step() is None:  # a first step that fails is the timed run's to report (its stop)
                warm.dense_output()(5e-7)

    def _check_initial(self, scenario) -> None:
        """The right-hand side at t = 0, or EngineError in the project's terms: a singular mass
        matrix (a body whose mass or inertia rounds to zero) or a non-finite derivative."""
        par = scenario.params
        what = (f"params Mw {par.Mw:g} kg, Mp {par.Mp:g} kg, Mg {par.Mg:g} kg, Rw {par.Rw:g} m, Rg {par.Rg:g} m "
                f"(I_C = {par.I_C:.3g}, I_G = {par.I_G:.3g} kg m^2)")
        try:
            with np.errstate(all="ignore"):
                f = np.asarray(self.dyn.rhs(0.0, self.y0), dtype=float)
        except (ZeroDivisionError, np.linalg.LinAlgError) as e:
            raise EngineError(f"engine 'pinocchio': the chain's mass matrix is singular at t = 0 ({e}): "
                              f"a body's mass or inertia rounds to zero; {what}") from None
        if not np.all(np.isfinite(self.y0)):
            raise EngineError("engine 'pinocchio': the initial state overflows in Pinocchio's coordinates "
                              "(check [initial] against docs/scenarios.md)")
        if f.size and not np.all(np.isfinite(f)):
            raise EngineError(f"engine 'pinocchio': the accelerations at t = 0 are not finite (a singular or "
                              f"overflowing mass matrix); {what}")

    # -- solver ---------------------------------------------------------------------------
    def _new_solver(self, t0: float, y0: np.ndarray, t_bound: float):
        s = self.settings
        if s["method"] == "dop853":
            from .integrator import Dop853

            return Dop853(self.dyn.rhs_into, t0, y0.copy(), t_bound, rtol=s["rtol"], atol=s["atol"],
                          max_step=s["max_step"])
        import scipy.integrate

        cls = getattr(scipy.integrate, self.solver_class)
        return cls(self.dyn.rhs, t0, y0.copy(), t_bound, rtol=s["rtol"], atol=s["atol"], max_step=s["max_step"])

    def _retire(self) -> None:
        """Add the current solver's counters to the run's."""
        s = self.solver
        if s is not None:
            self._stats["nfev"] += int(s.nfev)
            self._stats["njev"] += int(getattr(s, "njev", 0))
            self._stats["nlu"] += int(getattr(s, "nlu", 0))
        self.solver = None
        self._dense = None

    def _step(self) -> str | None:
        """One accepted step; None, or the reason the solver cannot go on."""
        s = self.solver
        if s.status != "running":
            return f"the solver {s.status} at t = {s.t:.6g} s, before the target"
        self._before_step()
        msg = s.step()
        self._dense = None
        if s.status == "failed":
            return f"the integration stopped: {msg}"
        self._stats["steps"] += 1
        h = float(s.t - s.t_old)
        self._h = [min(self._h[0], h), max(self._h[1], h)]
        return None

    def _before_step(self) -> None:
        """Called before each step (the bicycle projects its carried pitch here)."""

    def _passed(self, y) -> bool:
        """Whether the state ``y`` is across the model's event (the fall angle or the domain's
        end), or not finite."""
        return not abs(y[_JL]) < self.lim

    def _step_dense(self):
        if self._dense is None:
            self._dense = self.solver.dense_output()
        return self._dense

    # -- rows -----------------------------------------------------------------------------
    def rows(self, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Paper rows [q1..q5, q7, u1..u3] of integrator states Y (n, 8) at times t."""
        q, u = mapping.paper_from_y(Y, q7_at(np.ascontiguousarray(t, dtype=float), self.p))
        return np.column_stack([q, u])

    def _segment(self, T: list, Y: list, dense=None, span=None, failure=None) -> Segment:
        t = np.array(T, dtype=float)
        Yn = np.array(Y, dtype=float).reshape(-1, self.N_Y)
        extra = self.diagnostics(t, Yn) if self.settings["diagnostics"] and len(t) else {}
        if len(t):
            self.t_row, self.y_row = float(t[-1]), Yn[-1].copy()
        return Segment(t=t, x=self.rows(t, Yn) if len(t) else np.zeros((0, self.N_ROW)), extra=extra, dense=dense,
                       dense_span=span, failure=failure)

    def _dense_rows(self):
        """(dense(t) -> paper row, span) of the solver's last step."""
        sol, p, s = self._step_dense(), self.p, self.solver

        def dense(tt):
            y = sol(float(tt))
            q, u = mapping.paper_from_y(y[None, :], [inputs_at(float(tt), p)[0]])
            return np.concatenate([q[0], u[0]])

        return dense, (float(s.t_old), float(s.t))

    def _with_step_start(self, T: list, Y: list) -> None:
        """Insert a row at the last step's start (so the step's dense output covers the rows
        around an event), where it is after the previous segment's end and not a row already."""
        s = self.solver
        t_old = float(s.t_old)
        i = int(np.searchsorted(np.asarray(T, dtype=float), t_old))
        before = T[i - 1] if i > 0 else self.t_row
        if t_old > before and (i == len(T) or T[i] > t_old):
            y_old = getattr(s, "y_old", None)  # LSODA keeps none: its dense output there
            T.insert(i, t_old)
            Y.insert(i, np.array(y_old, dtype=float) if y_old is not None else self._step_dense()(t_old))

    # -- the contract ---------------------------------------------------------------------
    def start(self) -> Segment:
        self.t_row, self.y_row = 0.0, self.y0.copy()
        return self._segment([0.0], [self.y0])

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        if self.solver is None:
            self.solver = self._new_solver(self.t_row, self.y_row, self.t_bound)
        s = self.solver
        want = np.asarray(t_want, dtype=float)
        want = want[want > self.t_row]
        T, Y = [], []
        k = 0
        while True:
            if s.t_old is not None:  # the solver's last step: its rows, then is it across an event?
                k = self._step_rows(want, k, t_target, T, Y)
                if s.t >= t_target:
                    if not T or T[-1] < t_target:
                        T.append(float(t_target))
                        Y.append(s.y.copy() if s.t == t_target else self._step_dense()(float(t_target)))
                    break
                if self._passed(s.y):  # across (or not finite): end here, with the step
                    if not T or T[-1] < s.t:
                        T.append(float(s.t))
                        Y.append(s.y.copy())
                    break
            why = self._step()
            if why is not None:
                if s.t > (T[-1] if T else self.t_row):
                    T.append(float(s.t))
                    Y.append(s.y.copy())
                return self._segment(T, Y, failure=("domain", why))
        if not self._passed(Y[-1]):
            return self._segment(T, Y)
        self._with_step_start(T, Y)
        if not np.all(np.isfinite(Y[-1])):  # the run loop ends at the last finite row
            return self._segment(T, Y)
        dense, span = self._dense_rows()
        return self._segment(T, Y, dense=dense, span=span)

    def _step_rows(self, want: np.ndarray, k: int, t_target: float, T: list, Y: list) -> int:
        """Rows at the wanted times in the solver's last step, up to t_target, from its dense
        output (its end's state where a time is its end); returns the next wanted index."""
        s = self.solver
        j = int(np.searchsorted(want, min(float(s.t), t_target), side="right"))
        if j > k:
            Yk = self._step_dense()(want[k:j]).T
            if want[j - 1] == s.t:
                Yk[-1] = s.y
            T.extend(want[k:j].tolist())
            Y.extend(Yk)
        return max(j, k)

    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        hold_inputs(self.p, t, inputs_at(t, self.p)[0], T1eq, T2)
        if self.solver is not None:  # its last step (and the state it holds) used the old inputs
            self._retire()
            if abs(t - self.t_row) > 1e-9 * max(1.0, abs(t)):
                raise EngineError(f"engine 'pinocchio': inputs set at t = {t:.6g} s, but the last state "
                                  f"is at t = {self.t_row:.6g} s")

    def stats(self) -> dict:
        st = dict(self._stats)
        s = self.solver
        if s is not None:
            st["nfev"] += int(s.nfev)
            st["njev"] += int(getattr(s, "njev", 0))
            st["nlu"] += int(getattr(s, "nlu", 0))
        n = st["steps"]
        st.update(h_min=self._h[0] if n else None, h_max=self._h[1] if n else None,
                  h_mean=self.t_row / n if n else None, path=self.settings["path"],
                  method=self.settings["method"])
        return st

    # -- diagnostics from Pinocchio -------------------------------------------------------
    def diagnostics(self, t, Y) -> dict:
        """Per row, from Pinocchio's forward kinematics of the chain's (q, v):

        ``constraint_residual`` |velocity| of the wheel's material point at the lowest rim point
        (m/s, 3-D), ``slip`` its horizontal part, ``penetration`` Rw cos q2 - z(C*) (m),
        ``engine_energy`` Pinocchio's kinetic + potential energy (J).
        """
        pin = self.pin
        model = self.model
        data = self._diag_data
        wid = self.layout.jid[4]
        n = len(t)
        H = np.empty((n, 4, 4))  # the wheel joint's placement (rotation, translation), homogeneous
        Vw = np.empty((n, 6))  # its velocity (linear, angular), LOCAL_WORLD_ALIGNED
        E = np.empty(n)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        finite = np.isfinite(Y).all(axis=1)
        # every row's (q, v) in one compiled call (the right-hand side's own kernel, bit for bit;
        # issue 22: a whole right-hand side per row was a third of the diagnostics' cost)
        Q, V = self.dyn.states(t, np.where(finite[:, None], Y, 0.0))
        KE, PE, velocity, oMi = pin.computeKineticEnergy, pin.computePotentialEnergy, pin.getVelocity, data.oMi
        for i in range(n):
            if not finite[i]:  # a state the run loop will cut
                H[i], Vw[i], E[i] = np.eye(4), np.nan, np.nan
                H[i, :3, 3] = np.nan
                continue
            # the kinetic energy runs the first-order forward kinematics (oMi and v of every joint),
            # which the potential energy and the wheel's velocity then read: three calls, not four
            # (the same numbers bit for bit; issue 22); one conversion each of the placement and
            # the velocity (homogeneous, vector), not two
            kin_e = KE(model, data, Q[i], V[i])
            E[i] = kin_e + PE(model, data)
            H[i] = oMi[wid].homogeneous
            Vw[i] = velocity(model, data, wid, LWA).vector
        cs = kin.contact_slip(H[:, :3, :3], H[:, :3, 3], Vw[:, :3], Vw[:, 3:], self.scenario.params.Rw)
        return {"constraint_residual": np.linalg.norm(cs["vP"], axis=1), "slip": cs["slip_speed"],
                "penetration": cs["penetration"], "engine_energy": E}
