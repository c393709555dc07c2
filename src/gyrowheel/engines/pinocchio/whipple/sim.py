"""The Pinocchio stepper of the bicycle: the robot's stepper (``gyrover/sim.py``) on the bicycle's equations.

The same solver loop: one OdeSolver (the engine's DOP853 or SciPy's), made at the first advance
with ``t_bound`` = the run's duration and stepped until ``solver.t >= t_target``; rows at the
wanted sample times from each step's dense output. The bicycle's own parts:

* the state is the model's row (``dynamics.N_Y`` = 11), so the rows are the integrator's states;
* before each step, the carried pitch is replaced by the one solved from the roll and steer
  (Pinocchio's kinematics, ``Dynamics.pitch``): the reference's projection after every accepted
  step (``models/whipple/integrator.py``). The right-hand side solves the pitch anyway, so this
  only keeps the Newton guess (and the rows' pitch) at rounding distance from the constraint.
  Done for the explicit Runge-Kutta methods (dop853, scipy-dop853, rk45), whose state is the
  array the next step starts from; radau and lsoda carry the integrated pitch;
* a step whose end is past one of the model's events (|roll| at the fall angle, |steer| at 90
  deg; ``ModelSpec.events``) ends the advance there, with the step's start row and its dense
  output, on which the run loop locates the event;
* ``set_inputs(t, T_phi, T_delta, T_theta)`` holds the three torques in the packed array the
  right-hand side reads and restarts the solver from the last row;
* the diagnostics come from Pinocchio's forward kinematics of each row's (q, v).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ....contract import EngineError
from ....models.whipple.packed import set_torques
from ..gyrover.sim import PinocchioStepper
from . import mapping
from .build import build_model
from .dynamics import N_Y, PITCH, Dynamics

__all__ = ["WhippleStepper", "PROJECTED"]

PROJECTED = ("dop853", "scipy-dop853", "rk45")  # methods whose carried pitch is projected before each step


class WhippleStepper(PinocchioStepper):
    """One run of the Pinocchio bicycle for a scenario (contract.Stepper); ``solver_class``: the
    scipy.integrate class of a SciPy method (engine.METHODS), unused for the engine's own dop853."""

    N_Y = N_ROW = N_Y

    def __init__(self, scenario, settings: dict, solver_class: str = "DOP853"):
        import pinocchio

        self.pin = pinocchio
        self.scenario = scenario
        self.settings = settings
        self.solver_class = solver_class
        try:
            self.model, self.urdf = build_model(scenario.params)
        except Exception as e:  # a model Pinocchio refuses is a scenario it cannot run
            raise EngineError(f"engine 'pinocchio': cannot build the bicycle: {e}") from None
        self.dyn = Dynamics(self.model, scenario)
        self.layout = self.dyn.layout
        self.p = self.dyn.p  # the packed array the right-hand side reads (set_inputs holds the torques in it)
        names = list(scenario.spec.coordinates) + list(scenario.spec.speeds)
        self.limits = [(names.index(ev.column), float(ev.limit(scenario))) for ev in scenario.spec.events]
        self.t_bound = float(scenario.duration)
        self.y0 = np.asarray(scenario.spec.initial_row(scenario), dtype=float).copy()
        self.t_row, self.y_row = 0.0, self.y0.copy()
        self.solver = None
        self._dense = None
        self._stats = {"nfev": 0, "steps": 0, "njev": 0, "nlu": 0}
        self._h = [math.inf, 0.0]
        self._project = settings["method"] in PROJECTED
        self._diag_data = self.model.createData()
        self._diag_views = None
        self._check_initial(scenario)  # also compiles / loads the numba kernels before the timed run
        if settings["method"] == "dop853":
            warm = self._new_solver(0.0, self.y0, 1e-6)  # load the integrator's numba kernels now
            if warm.step() is None:
                warm.dense_output()(5e-7)

    def _check_initial(self, scenario) -> None:
        """The right-hand side at t = 0, or EngineError in the project's terms."""
        ini = scenario.initial
        if not math.isfinite(self.dyn.pitch(self.y0)):
            raise EngineError(f"engine 'pinocchio': no pitch puts the front wheel on the ground at roll "
                              f"{ini.roll:g} rad, steer {ini.steer:g} rad")
        with np.errstate(all="ignore"):
            f = self.dyn.rhs(0.0, self.y0)
        if not np.all(np.isfinite(f)):
            raise EngineError(f"engine 'pinocchio': the bicycle's accelerations at t = 0 are not finite (a singular "
                              f"mass matrix: a body whose mass or inertia rounds to zero?); v = {ini.v:g} m/s, "
                              f"roll {ini.roll:g} rad, steer {ini.steer:g} rad")

    # -- the bicycle's hooks --------------------------------------------------------------
    def _before_step(self) -> None:
        if self._project:
            y = self.solver.y
            if np.all(np.isfinite(y)):
                th = self.dyn.pitch(y)
                if math.isfinite(th):
                    y[PITCH] = th

    def _passed(self, y) -> bool:
        return not all(abs(y[i]) < lim for i, lim in self.limits)

    def rows(self, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """The model's rows of integrator states Y (n, 11): the states themselves."""
        return np.array(Y, dtype=float).reshape(-1, N_Y)

    def _dense_rows(self):
        sol, s = self._step_dense(), self.solver

        def dense(tt):
            return np.asarray(sol(float(tt)), dtype=float)

        return dense, (float(s.t_old), float(s.t))

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        """Hold the roll, steer and rear wheel torques (N m) from t on."""
        set_torques(self.p, T_phi, T_delta, T_theta)
        if self.solver is not None:  # its last step (and the state it holds) used the old torques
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
                  h_mean=self.t_row / n if n else None, method=self.settings["method"],
                  pitch_kinematics=self.dyn.newton_iterations)
        return st

    # -- diagnostics from Pinocchio -------------------------------------------------------
    def _views(self) -> tuple:
        """The diagnostics data's live views: each wheel's placement (origin, rotation) and its
        velocity in its own frame (linear, angular), which the forward kinematics write into."""
        data, lay = self._diag_data, self.layout
        self.pin.forwardKinematics(self.model, data, np.zeros(8), np.zeros(8))
        out = []
        for name in ("rear_wheel", "front_wheel"):
            j = lay.jid[name]
            out += [data.oMi[j].translation, data.oMi[j].rotation, data.v[j].linear, data.v[j].angular]
        return tuple(out)

    def diagnostics(self, t, Y) -> dict:
        """Per row, from Pinocchio's forward kinematics of the row's coordinates (its own pitch) and
        the engine's rates there (v = S u at the solved pitch):

        ``constraint_residual`` the larger of the two wheels' contact material point speeds (m/s,
        3-D), ``slip`` the larger horizontal part, ``penetration`` the z of the contact point of
        larger size (m, positive below the ground), ``engine_energy`` Pinocchio's kinetic +
        potential energy (J).
        """
        pin, model, data, lay = self.pin, self.model, self._diag_data, self.layout
        par = self.scenario.params
        if self._diag_views is None:
            self._diag_views = self._views()
        views = self._diag_views
        Y = np.ascontiguousarray(Y, dtype=float).reshape(-1, N_Y)
        n = Y.shape[0]
        out = np.full((n, 37), np.nan)  # per wheel: R (9), C (3), v and omega in its frame (3 + 3); then T + V
        KE, PE, velocity, q_of = pin.computeKineticEnergy, pin.computePotentialEnergy, self.dyn.velocity, lay.q_of
        finite = np.isfinite(Y).all(axis=1)
        for i in range(n):
            if finite[i]:  # (a state that is not is one the run loop will cut)
                # the kinetic energy runs the first-order forward kinematics that _record reads
                e = KE(model, data, q_of(Y[i, :8]), velocity(Y[i])) + PE(model, data)
                _record(out[i], e, *views)
        ck = []
        with np.errstate(invalid="ignore"):
            for o, r in ((0, par.rR), (18, par.rF)):
                R = out[:, o:o + 9].reshape(n, 3, 3)
                w = np.einsum("nij,nj->ni", R, out[:, o + 15:o + 18])  # to the ground's axes
                vC = np.einsum("nij,nj->ni", R, out[:, o + 12:o + 15])
                ck.append(mapping.contact_points(R, out[:, o + 9:o + 12], vC, w, r))
            rr, ff = ck
            res = np.maximum(np.linalg.norm(rr["vP"], axis=-1), np.linalg.norm(ff["vP"], axis=-1))
            pen = np.where(np.abs(rr["penetration"]) >= np.abs(ff["penetration"]), rr["penetration"],
                           ff["penetration"])
        return {"constraint_residual": res, "slip": np.maximum(rr["slip"], ff["slip"]), "penetration": pen,
                "engine_energy": out[:, 36].copy()}


@numba.njit(cache=True)
def _record(row, e, tR, RR, lR, aR, tF, RF, lF, aF):
    """Copy both wheels' placements and frame velocities (the live views) and T + V into ``row``."""
    for w in range(2):
        o = 18 * w
        t, R, lin, ang = (tR, RR, lR, aR) if w == 0 else (tF, RF, lF, aF)
        for i in range(3):
            for j in range(3):
                row[o + 3 * i + j] = R[i, j]
            row[o + 9 + i] = t[i]
            row[o + 12 + i] = lin[i]
            row[o + 15 + i] = ang[i]
    row[36] = e
