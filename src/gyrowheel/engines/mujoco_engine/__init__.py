"""MuJoCo engine: the robot as a kinematic chain with one soft frictional contact at the rim.

Model: ``mjcf.py`` (generated from Params); state conversion: ``mapping.py``. Every default
below was chosen by measurement (bench/mujoco_study.py; the table is in docs/engines/mujoco.md)
and its help text says why. The run goes through ``mujoco.rollout`` (all steps in C, no Python
per step); the time spent inside it is ``stats["engine_s"]``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...provenance import package_version
from ...trajectory import Stop
from ..base import EngineError, EngineUnavailable, RunResult, Setting, SettingsError, check_settings

NAME = "mujoco"
PACKAGES = ("mujoco",)
KNOB = "dt"

INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler", "discrete")
# solref "auto": the contact time constant as a multiple of dt. With RK4 the friction rows'
# damping b = 2 / timeconst must stay inside RK4's stability interval (b dt < 2.785, timeconst >
# 0.72 dt); the errors grow in proportion to the time constant (creep), so 1 dt keeps a 28 %
# margin to the instability at the smallest errors that margin allows (study: solref,
# robustness). The single-step integrators integrate the constraint forces explicitly and need
# MuJoCo's own floor, 2 dt (implicit fails below 1.5 dt).
AUTO_TIMECONST = {"RK4": 1.0}
AUTO_TIMECONST_OTHER = 2.0

SETTINGS = {
    "chain": Setting("ball", "ball | hinge. ball: the wheel turns on a ball joint under a translating centre, "
                     "the carrier (frame B) on a hinge about the axle, its pitch held by a tendon equality; "
                     "MuJoCo's contact rows leave out Jdot*qdot; with the wheel's angular velocity as a "
                     "coordinate that term is 7x smaller than in the hinge chain (heading, lean and wheel "
                     "hinges: the Coriolis term Rw q1dot q3dot cos^2 q2), the sideways creep 9x and the "
                     "nutation's growth 11x smaller: 0.038 vs 0.062 deg lean, 0.38 vs 1.3 mm path on "
                     "paper_robot, 0.10 vs 0.71 deg on paper_disk (study: chain, creep, growth)", str,
                     choices=("ball", "hinge")),
    "dt": Setting(1e-3, "time step, s. 1 ms with RK4: within 30 ms of wall time per simulated second and "
                  "every accuracy goal on paper_robot; the errors fall in proportion to dt (study: timestep)",
                  float, positive=True),
    "integrator": Setting("RK4", "RK4 | implicitfast | implicit | Euler | discrete. RK4: Euler, implicitfast "
                          "and discrete integrate the gyroscopic coupling explicitly (1 deg of lean error at 1 "
                          "ms, 0.43 deg with Euler at 0.25 ms); implicit damps the 19 Hz nutation out (0.76 deg; "
                          "study: integrator, nutation)", str, choices=INTEGRATORS),
    "cone": Setting("elliptic", "elliptic | pyramidal friction cone. elliptic: pyramidal creeps 10x more "
                    "(1.6 mm path, 0.054 deg lean) and with MuJoCo's solimp the robot slides away (study: "
                    "cone)", str, choices=("elliptic", "pyramidal")),
    "impratio": Setting(1.0, "frictional-to-normal impedance ratio (elliptic cone). 1 (MuJoCo's): friction as "
                        "hard as the normal direction, no tuning (100 changes nothing). 1e-3 softens friction "
                        "until its compliance cancels the nutation's residual growth on the robots (0.010 deg "
                        "lean on paper_robot, path 0.60 mm) but makes the disks creep twice as much (study: "
                        "impratio, growth)", float, positive=True),
    "noslip_iterations": Setting(0, "noslip post-processing iterations. 0: 3 iterations change nothing (the "
                                 "creep is the friction rows' reference, which noslip keeps) and cost 10 % "
                                 "(study: noslip)", int),
    "solver": Setting("Newton", "constraint solver: Newton | CG | PGS", str, choices=("Newton", "CG", "PGS")),
    "warmstart": Setting(False, "MuJoCo's solver warm start. Off: Newton converges in one iteration from "
                         "the unconstrained acceleration anyway, the results agree to the last digit shown and "
                         "a step costs 2.0 us less (study: cost)", bool),
    "island": Setting(False, "MuJoCo's island discovery. Off: there is one island (one body tree, one "
                      "contact); the results agree and a step costs 1.5 us less (study: cost)", bool),
    "tolerance": Setting(1e-8, "solver tolerance. 1e-8: Newton converges in one iteration either way; "
                         "against 1e-10 the lean differs by 4e-8 deg and a step costs 2.0 us less (study: "
                         "cost)", float, positive=True),
    "iterations": Setting(100, "solver iteration cap", int, positive=True),
    "solref": Setting("auto", "contact solref 'timeconst,dampratio' (one number: dampratio 1; negative: "
                      "MuJoCo's direct -stiffness,-damping) of the rim-floor pair. auto = 1 dt, 1 with RK4 "
                      "(needs refsafe off), 2 dt, 1 otherwise (study: solref)", str),
    "solreffriction": Setting("same", "the pair's solref of the friction directions: same (as solref) or "
                              "numbers. Friction has no stiffness; its damping 2 / timeconst drives the slip "
                              "to zero and the wheel creeps by (missing acceleration) / damping (study: solref)",
                              str),
    "pitch_solref": Setting("same", "ball chain: solref of the carrier's pitch constraint (tendon equality): "
                            "same (as solref) or numbers", str),
    "preload": Setting(3e4, "N pressing the rim into the floor along the contact normal at the contact point "
                       "(a body-transmission actuator, like adhesion; the contact carries it back, so the net "
                       "force is zero). 0 = off. MuJoCo's normal row leaves out the rim's centripetal term, "
                       "which lifts the rim off the floor every few steps; the preload times the impedance's "
                       "(1 - d) leak pushes back (ball chain: no step without contact from 3e4 N on; study: "
                       "preload)", float),
    "solimp": Setting("0.9999,0.9999,0.001,0.5,2", "contact (and pitch constraint) solimp d0,dwidth,width,"
                      "midpoint,power. d = 0.9999 (MuJoCo's maximum): a softer contact lets (1 - d) of the "
                      "unconstrained acceleration through; the friction rows then creep (d = 0.99: path 0.55 "
                      "mm, d = 0.9: 3.9 mm; study: solimp)", str),
    "refsafe": Setting(False, "MuJoCo's refsafe flag (timeconst >= 2 dt); off so that solref auto can use "
                       "1 dt with RK4 (2 dt: 0.083 deg lean, 0.82 mm path)", bool),
    "condim": Setting(3, "contact dimension 3 | 4 | 6. 3: condim 4 and 6 add torsional/rolling friction "
                      "that MuJoCo cannot make zero (0 becomes 1e-5; study: condim)", int, choices=(3, 4, 6)),
    "friction": Setting(5.0, "sliding friction coefficient of the pair. 5: rolling without slip is the "
                        "reference's assumption. The preload adds mu * preload to the friction budget, so "
                        "with the preload on the wheel cannot slide and 0.5, 1, 2 give the same results "
                        "(study: friction)", float, positive=True),
    "rim": Setting("ellipsoid", "contact geom: ellipsoid (radii Rw, Rw, rim_halfwidth: a knife edge) | "
                   "cylinder (half-height rim_halfwidth). A thick cylinder touches at the rim's edge, "
                   "off the wheel plane, when leaning (study: rim)", str, choices=("ellipsoid", "cylinder")),
    "rim_halfwidth": Setting(1e-3, "half-width of the rim geom, m. 1 mm: the ellipsoid's contact is "
                             "w^2 tan(q2) / Rw = 2 um off the wheel plane at 20 deg (study: rim)", float,
                             positive=True),
    "rotor": Setting("held", "held: q8dot held at Omega by a large spin armature and a speed servo (the "
                     "paper's assumption 5: the motor does work, the Jacobi integral is the invariant) | "
                     "servo: a plain speed servo rotor_kv, no armature (chain = hinge only: in the ball "
                     "chain its damping acts on the carrier's pitch, which has only the carrier's inertia "
                     "and the soft pitch constraint, and RK4 blows up) | free: no motor (T + V is the "
                     "invariant; a different machine; study: rotor)", str, choices=("held", "servo", "free")),
    "rotor_kv": Setting(1.0, "gain of the plain speed servo (rotor = servo), N m s; RK4 needs kv dt / (2 I_G) "
                        "< 2.8", float, positive=True),
    "rotor_armature": Setting(1e3, "armature of the spin joint when held, kg m^2 (3e5 times the rotor's "
                              "2 I_G: q8ddot ~ 1e-6 rad/s^2; study: rotor)", float, positive=True),
    "rotor_rate": Setting(10.0, "speed servo of the held rotor: kv = rotor_armature * rate, 1/s (removes "
                          "the remaining drift of q8dot)", float),
    "tilt_armature": Setting(1e3, "armature of the tilt joint, kg m^2: q7 is prescribed, its motor is "
                             "stiff; the gyroscopic reaction moves it by ~1e-6 rad (study: motors)", float,
                             positive=True),
    "tilt_omega": Setting(50.0, "tilt servo natural frequency, rad/s (kp = A w^2, kv = 2 A w, plus the "
                          "feed-forward A q7ddot)", float, positive=True),
    "carrier_inertia": Setting(1e-9, "inertia given to the carrier's point mass, kg m^2 (MuJoCo rejects "
                               "zero; 1e-9 vs I_C = 9e-3: no measurable effect, study: tiny)", float,
                               positive=True),
    "height": Setting("knife", "initial centre height: knife = Rw cos q2, the analytic model's (the 1 mm "
                      "ellipsoid overlaps the floor by 0.37 um at 20 deg, so the contact carries its load "
                      "from the first step) | touch = the rim geom just touching (the same errors to three "
                      "digits with the preload; study: tiny)", str, choices=("knife", "touch")),
    "chunk": Setting(0.25, "simulated seconds per rollout call (progress and fall checks between calls; "
                     "results do not depend on it)", float, positive=True),
}


def versions() -> dict:
    try:
        import mujoco
    except ModuleNotFoundError:
        raise EngineUnavailable("engine 'mujoco' needs the Python package 'mujoco': pip install mujoco") from None
    return {"mujoco": getattr(mujoco, "__version__", None) or package_version("mujoco")}


def _numbers(text, n_max: int, name: str) -> tuple:
    parts = [p for p in str(text).replace(",", " ").split() if p]
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise SettingsError(f"engine 'mujoco': setting {name}={text!r}: expected numbers") from None
    if not 1 <= len(vals) <= n_max or not all(math.isfinite(v) for v in vals):
        raise SettingsError(f"engine 'mujoco': setting {name}={text!r}: expected 1 to {n_max} finite numbers")
    return vals


def _solref(text, name: str) -> tuple:
    v = _numbers(text, 2, name)
    solref = v if len(v) == 2 else (v[0], 1.0)
    if (solref[0] > 0) != (solref[1] > 0) or 0.0 in solref:
        raise SettingsError(f"engine 'mujoco': setting {name}={text!r}: both positive (timeconst, "
                            "dampratio) or both negative (-stiffness, -damping)")
    return solref


def _solimp(text, name: str) -> tuple:
    si = _numbers(text, 5, name)
    solimp = si + (0.9999, 0.9999, 0.001, 0.5, 2.0)[len(si):]
    if not (0 < solimp[0] < 1 and 0 < solimp[1] < 1):
        raise SettingsError(f"engine 'mujoco': setting {name}={text!r}: d0 and dwidth must lie in (0, 1)")
    return solimp


def model_options(settings: dict) -> dict:
    """The mjcf options of the effective settings (the one place where settings become MJCF)."""
    s = settings
    dt = s["dt"]
    if str(s["solref"]).strip().lower() == "auto":
        solref = (AUTO_TIMECONST.get(s["integrator"], AUTO_TIMECONST_OTHER) * dt, 1.0)
    else:
        solref = _solref(s["solref"], "solref")
    solimp = _solimp(s["solimp"], "solimp")

    def same_or(name):
        return None if str(s[name]).strip().lower() == "same" else _solref(s[name], name)

    if s["rim_halfwidth"] <= 0:
        raise SettingsError("engine 'mujoco': setting rim_halfwidth must be positive")
    if not (math.isfinite(s["preload"]) and s["preload"] >= 0):
        raise SettingsError("engine 'mujoco': setting preload must be >= 0 (N)")
    return {
        "chain": s["chain"], "timestep": dt, "integrator": s["integrator"], "cone": s["cone"],
        "impratio": s["impratio"], "noslip_iterations": s["noslip_iterations"], "tolerance": s["tolerance"],
        "iterations": s["iterations"], "solver": s["solver"], "refsafe": bool(s["refsafe"]),
        "warmstart": bool(s["warmstart"]), "island": bool(s["island"]),
        "rim": s["rim"], "rim_halfwidth": s["rim_halfwidth"], "condim": s["condim"],
        "friction": s["friction"], "solref": solref, "solreffriction": same_or("solreffriction"),
        "solimp": solimp, "pitch_solref": same_or("pitch_solref"), "preload": float(s["preload"]),
        "rotor": s["rotor"], "rotor_kv": s["rotor_kv"],
        "rotor_armature": s["rotor_armature"], "rotor_rate": s["rotor_rate"],
        "tilt_armature": s["tilt_armature"], "tilt_omega": s["tilt_omega"],
        "carrier_inertia": s["carrier_inertia"],
    }


def input_table(scenario, t):
    """(q7, q7dot, q7ddot, T2) at the times t (N,): four arrays (kane.rhs.inputs_at)."""
    from ...kane.rhs import inputs_at, pack

    t = np.asarray(t, dtype=float)
    T1, T2 = scenario.inputs.T1eq, scenario.inputs.T2
    if T1.kind == "constant" and T2.kind == "constant":
        r = T1.values["value"]
        return (scenario.initial.q7 + r * t, np.full_like(t, r), np.zeros_like(t),
                np.full_like(t, T2.values["value"]))
    p = pack(scenario)
    out = np.array([inputs_at(float(ti), p) for ti in t]).reshape(-1, 4)
    return out[:, 0], out[:, 1], out[:, 2], out[:, 3]


class MujocoSimulation:
    def __init__(self, scenario, settings: dict):
        import mujoco

        from . import mapping, mjcf

        self.scenario = scenario
        self.settings = settings
        if scenario.friction.active:
            raise EngineError(f"engine 'mujoco': friction model {scenario.friction.model!r} is not "
                              "implemented (only 'none')")
        par = scenario.params
        self.opts = model_options(settings)
        if self.opts["chain"] == "ball" and self.opts["rotor"] == "servo" and scenario.has_rotor:
            raise SettingsError("engine 'mujoco': rotor = servo needs chain = hinge (in the ball chain the "
                                "servo's damping acts on the carrier's pitch, which only the carrier's tiny "
                                "inertia and the soft pitch constraint hold, and RK4 blows up)")
        try:
            self.model = mjcf.compile_model(par, **self.opts)
        except ValueError as e:
            raise EngineError(f"engine 'mujoco': the model does not compile: {e}") from None
        m = self.model
        self.data = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        self.lay = mapping.layout(scenario.has_rotor, self.opts["chain"])
        ini = scenario.initial
        q0 = np.array([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7])
        u0 = np.array([ini.u1, ini.u2, ini.u3])
        q7d0 = input_table(scenario, np.array([0.0]))[1][0]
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
        # the input sequence over the scenario's duration is set-up, like the compilation
        self._ctrl = None
        self._controls(int(math.ceil(scenario.duration / self.dt - 1e-9)))

    def _controls(self, nstep: int) -> np.ndarray:
        """ctrl rows of steps 0..nstep-1, the inputs sampled at mid-step (second order)."""
        if self._ctrl is not None and len(self._ctrl) >= nstep:
            return self._ctrl[:nstep]
        t_mid = (np.arange(nstep) + 0.5) * self.dt
        q7, q7d, q7dd, T2 = input_table(self.scenario, t_mid)
        ctrl = np.zeros((nstep, self.model.nu))
        ctrl[:, 0] = T2
        if self.lay.rotor:
            A, w = self.opts["tilt_armature"], self.opts["tilt_omega"]
            kp, kv = A * w * w, 2.0 * A * w
            ctrl[:, 1] = q7 + (kv * q7d + A * q7dd) / kp
            if self.opts["rotor"] in ("held", "servo"):
                ctrl[:, 2] = self.scenario.initial.Omega
        self._ctrl = ctrl
        return ctrl

    def run(self, t_samples, progress=None) -> RunResult:
        import mujoco
        from mujoco import rollout

        m, d = self.model, self.data
        t_samples = np.asarray(t_samples, dtype=float)
        dt = self.dt
        nstep = int(math.ceil(float(t_samples[-1]) / dt - 1e-9))
        ctrl = self._controls(nstep)
        per_chunk = max(1, int(round(self.settings["chunk"] / dt)))
        states = np.empty((nstep + 1, self.nstate))
        sens = np.empty((nstep + 1, m.nsensordata))
        states[0] = self.state0
        mujoco.mj_resetData(m, d)
        mujoco.mj_setState(m, d, self.state0, self.spec)
        warm = np.zeros((1, m.nv))
        warnings: list[str] = []
        previous = mujoco.get_mju_user_warning()
        # MuJoCo's warnings (an unstable run) go to the Stop message, not to MUJOCO_LOG.TXT
        mujoco.set_mju_user_warning(lambda msg: warnings.append(str(msg).strip()))
        try:
            k, stop, engine_s = self._roll(rollout, m, d, states, sens, ctrl, nstep, per_chunk, warm,
                                           warnings, progress, float(t_samples[-1]))
        finally:
            mujoco.set_mju_user_warning(previous)
        # the sensors of the last state
        mujoco.mj_setState(m, d, states[k], self.spec)
        mujoco.mj_forward(m, d)
        sens[k] = d.sensordata
        return self._result(t_samples, states[:k + 1], sens[:k + 1], k, stop, engine_s)

    def _roll(self, rollout, m, d, states, sens, ctrl, nstep, per_chunk, warm, warnings, progress, t_end):
        from . import mapping

        dt = self.dt
        fall = math.radians(self.scenario.events.fall_angle_deg)
        stop = Stop("end", t_end)
        k = 0
        engine_s = 0.0
        with rollout.Rollout(nthread=0) as ro:
            while k < nstep:
                n = min(per_chunk, nstep - k)
                t0 = time.perf_counter()
                st, sd = ro.rollout(m, d, states[k][None], ctrl[k:k + n][None], initial_warmstart=warm, nstep=n)
                engine_s += time.perf_counter() - t0
                warm = np.array(d.qacc_warmstart)[None]
                states[k + 1:k + n + 1] = st[0]
                sens[k:k + n] = sd[0]  # sensors of the state at the start of each step
                block = states[k + 1:k + n + 1]
                # after an instability MuJoCo resets the state (time back to 0): treat it as non-finite
                bad = ~np.isfinite(block).all(axis=1) | (np.abs(block[:, 0] - (k + 1 + np.arange(n)) * dt)
                                                         > 0.5 * dt)
                over = np.abs(mapping.lean(block[:, self.i_qpos:self.i_qpos + m.nq], self.lay)) >= fall
                if bad.any() or over.any():
                    j_bad = int(np.argmax(bad)) if bad.any() else n
                    j_over = int(np.argmax(over)) if over.any() else n
                    if j_over < j_bad:
                        k += j_over + 1
                        stop = Stop("fall", k * dt, f"the robot fell: |q2| reached "
                                    f"{self.scenario.events.fall_angle_deg:g} deg at t = {k * dt:.6g} s")
                    else:
                        k += j_bad
                        why = warnings[0] if warnings else "non-finite state"
                        stop = Stop("error", k * dt, f"MuJoCo became unstable after t = {k * dt:.6g} s: {why}")
                    break
                k += n
                if progress is not None:
                    progress(k * dt)
        return k, stop, engine_s

    def _result(self, t_samples, states, sens, k, stop, engine_s):
        from . import mapping

        if stop.reason == "end":
            ts = t_samples
        else:
            ts = np.append(t_samples[t_samples < stop.t - 1e-9 * max(1.0, stop.t)], stop.t)
        qpos, qvel, sd = self._resample(ts, states, sens)
        q7 = None if self.lay.rotor else input_table(self.scenario, ts)[0]
        Rw = self.scenario.params.Rw
        ini = self.scenario.initial
        q, u = mapping.from_engine(qpos, qvel, Rw, self.lay, q7=q7, like=(ini.q1, ini.q3))
        extra = mapping.contact_diagnostics(qpos, qvel, Rw, self.lay)
        # MuJoCo's own T + V (sensors), less the armatures' kinetic energy (no physical body)
        extra["engine_energy"] = sd[:, 0] + sd[:, 1] - 0.5 * np.sum(self.arm * qvel**2, axis=1)
        # MuJoCo's own contact (sensor rim_contact: found, force (3), dist, linvel (3))
        extra["contact_found"] = (sd[:, 2] > 0).astype(float)
        # the contact's normal force less the preload it carries back (the net load, the reference's)
        extra["normal_force"] = np.where(sd[:, 2] > 0, sd[:, 3] - self.opts["preload"], 0.0)
        extra["contact_slip"] = np.hypot(sd[:, 8], sd[:, 9])
        if self.lay.rotor:
            # q8dot (rad/s): Omega for the held rotor, free otherwise (the analytic energy assumes Omega)
            extra["q8dot"] = qvel[:, self.lay.spin_dof]  # the harness uses it when rotor = "free"
        stats = {"engine_s": engine_s, "steps": int(k), "dt": self.dt,
                 "contact_lost_steps": int(np.sum(sens[:k, 2] <= 0))}
        return RunResult(t=ts, q=q, u=u, stop=stop, extra=extra, stats=stats)

    def _resample(self, ts, states, sens):
        """qpos, qvel, sensordata at the sample times: the step rows where the samples lie on the
        step grid, else cubic Hermite in qpos (its time derivative from qvel as slopes; the ball
        joint's quaternion renormalized) and linear in qvel and sensors."""
        from . import mapping

        dt = self.dt
        nq, nv = self.model.nq, self.model.nv
        P = states[:, self.i_qpos:self.i_qpos + nq]
        V = states[:, self.i_qvel:self.i_qvel + nv]
        x = ts / dt
        i = np.rint(x).astype(int)
        if np.all(np.abs(x - i) < 1e-6) and i.max() < len(states):
            return P[i], V[i], sens[i]
        i0 = np.clip(np.floor(x).astype(int), 0, max(len(states) - 2, 0))
        i1 = np.minimum(i0 + 1, len(states) - 1)
        s = np.clip(x - i0, 0.0, 1.0)[:, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        Pd = mapping.qpos_rate(P, V, self.lay)
        qp = mapping.normalize(h00 * P[i0] + h10 * dt * Pd[i0] + h01 * P[i1] + h11 * dt * Pd[i1], self.lay)
        qv = (1 - s) * V[i0] + s * V[i1]
        sd = (1 - s) * sens[i0] + s * sens[i1]
        return qp, qv, sd


def build(scenario, **settings) -> MujocoSimulation:
    versions()
    return MujocoSimulation(scenario, check_settings(NAME, SETTINGS, settings))
