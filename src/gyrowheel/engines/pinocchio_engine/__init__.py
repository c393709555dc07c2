"""Pinocchio engine: the robot as a minimal-coordinate chain, rolling imposed by projection.

Model: ``urdf.py`` (generated from the scenario's Params, parsed from the string); state
conversion: ``mapping.py``; equations: ``dynamics.py`` (Pinocchio's crba and rnea, projected
onto the paper's speeds u, Eq. 18-20); integration: SciPy's error-controlled solvers, stepped
here so that samples come from each step's dense output. Why each default is what it is:
docs/engines/pinocchio.md (the convergence study, bench/pinocchio_study.py).
"""

from __future__ import annotations

import math

import numpy as np

from ...provenance import package_version
from ...trajectory import Stop
from ..base import EngineError, EngineUnavailable, RunResult, Setting, check_settings

NAME = "pinocchio"
PACKAGES = ("pin",)
KNOB = "rtol"

# method -> SciPy solver class ("dop853" is the engine's own stepping of the same algorithm)
METHODS = {"dop853": "DOP853", "scipy-dop853": "DOP853", "rk45": "RK45", "radau": "Radau", "lsoda": "LSODA"}

SETTINGS = {
    "rtol": Setting(1e-10, "relative tolerance of the integrator. 1e-10 keeps every coordinate of "
                    "paper_robot within ~1e-7 of the reference over 10 s; 1e-12 within ~1e-9 (study: "
                    "docs/engines/pinocchio.md)", float, positive=True),
    "atol": Setting(1e-12, "absolute tolerance of the integrator", float, positive=True),
    "method": Setting("dop853", "integrator: dop853 (SciPy's DOP853 algorithm, 8th order with error "
                      "control, stepped with numba kernels: ~3x less overhead) | scipy-dop853 (SciPy's own "
                      "class) | rk45 | radau | lsoda (SciPy)", str, choices=tuple(METHODS)),
    "max_step": Setting(math.inf, "largest step, s", float, positive=True),
    "path": Setting("kinematic", "how S(q) and Sdot u are obtained: kinematic (closed form, PHYSICS.md's "
                    "kinematic equations) | jacobian (from Pinocchio's world Jacobians and their time "
                    "variation); the same equations, a cross-check", str, choices=("kinematic", "jacobian")),
    "diagnostics": Setting(True, "compute the per-sample Pinocchio diagnostics (constraint_residual, "
                           "slip, penetration, engine_energy)", bool),
}


def _import():
    try:
        import pinocchio
    except ModuleNotFoundError:
        raise EngineUnavailable(
            "engine 'pinocchio' needs the Python package 'pin' (module pinocchio): pip install pin") from None
    return pinocchio


def versions() -> dict:
    pin = _import()
    return {"pin": package_version("pin") or getattr(pin, "__version__", "?")}


def build_model(params):
    """(model, urdf text): the chain for ``params``, parsed from the generated URDF string."""
    pin = _import()
    from .urdf import urdf

    text = urdf(params)
    model = pin.buildModelFromXML(text)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -params.g]), np.zeros(3))
    return model, text


class PinocchioSimulation:
    def __init__(self, scenario, settings: dict):
        from ...kane.rhs import DOMAIN_Q2, inputs_at, pack
        from . import mapping
        from .dynamics import Dynamics

        self.pin = _import()
        self.scenario = scenario
        self.settings = settings
        try:
            self.model, self.urdf = build_model(scenario.params)
        except Exception as e:  # a model Pinocchio refuses is a scenario it cannot run
            raise EngineError(f"engine 'pinocchio': cannot build the model: {e}") from None
        self.dyn = Dynamics(self.model, scenario, settings["path"])
        self.layout = self.dyn.layout
        self.p = pack(scenario)
        self._inputs_at = inputs_at
        self.domain_q2 = DOMAIN_Q2
        ini = scenario.initial
        q7, q7d, _, _ = inputs_at(0.0, self.p)
        self.q0, self.v0 = mapping.to_pin(self.layout, (ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, q7),
                                          ini.u, q7d, ini.Omega, 0.0, scenario.params.Rw)
        self.y0 = mapping.y_from_pin(self.layout, self.q0, self.v0)
        self.dyn.rhs(0.0, self.y0)  # compile / load the numba kernels before the timed run
        if settings["method"] == "dop853":
            from .integrator import Dop853

            self._make_solver = lambda t_end, s: Dop853(self.dyn.rhs_into, 0.0, self.y0.copy(), t_end,
                                                        rtol=s["rtol"], atol=s["atol"], max_step=s["max_step"])
            warm = self._make_solver(1e-6, settings)  # load the integrator's numba kernels now
            warm.step()
            warm.dense_output()(5e-7)
        else:
            import scipy.integrate

            cls = getattr(scipy.integrate, METHODS[settings["method"]])
            self._make_solver = lambda t_end, s: cls(self.dyn.rhs, 0.0, self.y0.copy(), t_end, rtol=s["rtol"],
                                                     atol=s["atol"], max_step=s["max_step"])

    # -- the run --------------------------------------------------------------------------
    def run(self, t_samples, progress=None) -> RunResult:
        from . import mapping

        s = self.settings
        t_samples = np.ascontiguousarray(t_samples, dtype=float)
        t_end = float(t_samples[-1])
        n = t_samples.shape[0]
        Y = np.full((n, mapping.N_Y), np.nan)
        fall = math.radians(self.scenario.events.fall_angle_deg)
        il = mapping.JL
        k = 0
        while k < n and t_samples[k] <= 0.0:
            Y[k] = self.y0
            k += 1
        stop = Stop("end", t_end)
        steps = 0
        h_min, h_max = math.inf, 0.0
        t_stop_state = None
        if t_end > 0.0:
            solver = self._make_solver(t_end, s)
            y_good = self.y0.copy()
            next_progress = 0.1
            while solver.status == "running":
                msg = solver.step()
                if solver.status == "failed":
                    stop = Stop("domain", float(solver.t),
                                f"integration stopped at t = {solver.t:.6g} s: {msg}")
                    break
                steps += 1
                t_old, t_new = solver.t_old, solver.t
                h = t_new - t_old
                h_min, h_max = min(h_min, float(h)), max(h_max, float(h))
                y_new = solver.y
                if not np.all(np.isfinite(y_new)):
                    stop = Stop("domain", float(t_old), f"integration stopped at t = {t_old:.6g} s: "
                                "non-finite state")
                    t_stop_state = (float(t_old), y_good)
                    break
                y_good = y_new.copy()
                sol = None
                t_hi = t_new
                lean = abs(y_new[il])
                if lean >= fall or lean >= self.domain_q2:
                    sol = solver.dense_output()
                    lim = fall if lean >= fall else self.domain_q2
                    t_ev = _locate(lambda tt: abs(sol(tt)[il]) - lim, t_old, t_new)
                    t_hi = t_ev
                    if lim == fall:
                        stop = Stop("fall", t_ev, f"the robot fell: |q2| reached "
                                    f"{self.scenario.events.fall_angle_deg:g} deg at t = {t_ev:.6g} s")
                    else:
                        stop = Stop("domain", t_ev, f"left the model's domain (cos q2 -> 0) at "
                                    f"t = {t_ev:.6g} s")
                    t_stop_state = (t_ev, sol(t_ev))
                k2 = k
                while k2 < n and t_samples[k2] <= t_hi:
                    k2 += 1
                if k2 > k:
                    if sol is None:
                        sol = solver.dense_output()
                    Y[k:k2] = sol(t_samples[k:k2]).T
                    if t_samples[k2 - 1] == t_new:
                        Y[k2 - 1] = y_new
                    k = k2
                if progress is not None and t_new >= next_progress:
                    progress(float(t_new))
                    next_progress = t_new + 0.1 * max(t_end, 1.0)
                if stop.reason != "end":
                    break
            nfev = int(solver.nfev)
            njev = int(getattr(solver, "njev", 0))
            nlu = int(getattr(solver, "nlu", 0))
            if progress is not None:
                progress(float(solver.t if stop.reason == "end" else stop.t))
        else:
            nfev = njev = nlu = 0
        t = t_samples[:k]
        YY = Y[:k]
        if t_stop_state is not None and (len(t) == 0 or t[-1] < t_stop_state[0]):
            t = np.append(t, t_stop_state[0])
            YY = np.vstack([YY, t_stop_state[1][None, :]])
        elif stop.reason == "domain" and (len(t) == 0 or t[-1] < stop.t):
            t = np.append(t, stop.t)
            YY = np.vstack([YY, y_good[None, :]])
        q7 = np.array([self._inputs_at(ti, self.p)[0] for ti in t])
        q, u = mapping.paper_from_y(YY, q7)
        extra = self.diagnostics(t, YY) if s["diagnostics"] else {}
        stats = {"nfev": nfev, "steps": steps, "njev": njev, "nlu": nlu,
                 "h_min": h_min if steps else None, "h_max": h_max if steps else None,
                 "h_mean": (float(t[-1]) / steps) if steps and len(t) else None,
                 "path": s["path"], "method": s["method"]}
        return RunResult(t=t, q=q, u=u, stop=stop, extra=extra, stats=stats)

    # -- diagnostics from Pinocchio -------------------------------------------------------
    def diagnostics(self, t, Y) -> dict:
        """Per sample, from Pinocchio's forward kinematics of the chain's (q, v):

        ``constraint_residual`` |velocity| of the wheel's material point at the lowest rim point
        (m/s, 3-D), ``slip`` its horizontal part, ``penetration`` Rw cos q2 - z(C*) (m),
        ``engine_energy`` Pinocchio's kinetic + potential energy (J).
        """
        from ... import kinematics as kin

        pin = self.pin
        model = self.model
        data = model.createData()
        wid = self.layout.jid[4]
        n = len(t)
        R = np.empty((n, 3, 3))
        xC = np.empty((n, 3))
        vC = np.empty((n, 3))
        wC = np.empty((n, 3))
        E = np.empty(n)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i in range(n):
            q, v = self.dyn.state(float(t[i]), Y[i])
            pin.forwardKinematics(model, data, q, v)
            M = data.oMi[wid]
            R[i] = M.rotation
            xC[i] = M.translation
            vel = pin.getVelocity(model, data, wid, LWA)
            vC[i] = vel.linear
            wC[i] = vel.angular
            E[i] = pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
        Rw = self.scenario.params.Rw
        cs = kin.contact_slip(R, xC, vC, wC, Rw)
        vP = vC + np.cross(wC, cs["P"] - xC)
        return {"constraint_residual": np.linalg.norm(vP, axis=1), "slip": cs["slip_speed"],
                "penetration": cs["penetration"], "engine_energy": E}


def _locate(g, a, b, tol=1e-12):
    """The first root of g in [a, b] (g(a) < 0 <= g(b)) by bisection to tol seconds."""
    ga = g(a)
    if ga >= 0.0:
        return a
    while b - a > tol:
        m = 0.5 * (a + b)
        if g(m) >= 0.0:
            b = m
        else:
            a = m
    return b


def build(scenario, **settings) -> PinocchioSimulation:
    st = check_settings(NAME, SETTINGS, settings)
    _import()
    return PinocchioSimulation(scenario, st)
