"""The PyBullet simulation: one DIRECT physics client per build, the chain of ``urdf.py`` on a
ground plane, stepped in as few Python calls as the inputs allow (numSubSteps)."""

from __future__ import annotations

import math
import os
import tempfile
import time
import weakref

import numpy as np

from . import quiet

pb = quiet(__import__, "pybullet")

from ... import kinematics as kin  # noqa: E402
from ...kane.rhs import inputs_at, pack  # noqa: E402
from ...scenarios.friction import friction_torques  # noqa: E402
from ...trajectory import Stop  # noqa: E402
from ..base import EngineError, RunResult  # noqa: E402
from . import mapping  # noqa: E402
from .urdf import BULLET_MARGIN, ROTOR, TILT, WHEEL, mesh_obj, urdf  # noqa: E402

__all__ = ["PyBulletSimulation", "SOLVERS", "bullet_substep_count"]

SOLVERS = {"si": pb.CONSTRAINT_SOLVER_LCP_SI, "pgs": pb.CONSTRAINT_SOLVER_LCP_PGS,
           "dantzig": pb.CONSTRAINT_SOLVER_LCP_DANTZIG}
GROUND_FRICTION = 1.0  # the wheel's coefficient is the contact's: Bullet multiplies the two


def _disconnect(cid):
    try:
        if pb.isConnected(cid):
            pb.disconnect(cid)
    except Exception:  # interpreter shutdown
        pass


def bullet_substep_count(total: float, n: int, calls: int) -> list[int]:
    """How many internal steps btDiscreteDynamicsWorld::stepSimulation(total, n, total / n) takes on
    each of ``calls`` consecutive calls (its time accumulator, in the same IEEE double arithmetic)."""
    fixed = total / n
    local = 0.0
    out = []
    for _ in range(calls):
        local += total
        k = 0
        if local >= fixed:
            k = int(local / fixed)
            local -= k * fixed
        out.append(min(k, n))
    return out


class PyBulletSimulation:
    def __init__(self, scenario, settings: dict):
        self.scenario = scenario
        self.settings = s = settings
        self.params = scenario.params
        self.p = pack(scenario)
        self.bare = self.params.I_G == 0.0
        self.floating = s["model"] == "floating"
        self.n_dof = 6 if self.bare else 8
        if self.floating:
            self.jw, self.jt, self.jr = 0, 1, 2
        else:
            self.jw, self.jt, self.jr = WHEEL, TILT, ROTOR
        self.cid = c = pb.connect(pb.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self.cid)
        self._tmp = tempfile.TemporaryDirectory(prefix="gyrowheel_pybullet_")

        # the contact rim (docs/engines/pybullet.md: PyBullet rounds every convex shape by 1 mm)
        mesh_path = None
        Rw, m = self.params.Rw, BULLET_MARGIN
        if s["contact"] == "mesh":  # hull vertices inside by the margin: the rounded hull has radius Rw
            mesh_path = os.path.join(self._tmp.name, "rim.obj")
            with open(mesh_path, "w") as fh:
                fh.write(mesh_obj(self.params, max(s["half_height"] - m, 1e-6), s["mesh_vertices"],
                                  radius=Rw + s["rim_offset"] - m))
            self.rim = mapping.Rim(Rw + s["rim_offset"] - m, max(s["half_height"] - m, 0.0), m)
        elif s["contact"] == "capsules":  # swept radius = half_height, no extra margin (a capsule's margin is its radius)
            self.rim = mapping.Rim(Rw + s["rim_offset"] - s["half_height"], 0.0, s["half_height"])
        elif s["implicit_cylinder"]:
            if s["half_height"] < m:
                raise EngineError(f"engine 'pybullet': half_height {s['half_height']!r} m is below PyBullet's "
                                  f"fixed {m:g} m collision margin, which turns the cylinder inside out")
            self.rim = mapping.Rim.cylinder(Rw + s["rim_offset"], s["half_height"], m)
        else:  # PyBullet's default: a 32-gon convex hull plus the margin; the rim model ignores the facets
            self.rim = mapping.Rim(Rw + s["rim_offset"], s["half_height"], m)
        path = os.path.join(self._tmp.name, "gyrowheel_pybullet.urdf")
        self.urdf_text = urdf(self.params, contact=s["contact"], half_height=s["half_height"],
                              rim_offset=s["rim_offset"], mesh_path=mesh_path, floating=self.floating,
                              carrier_inertia=s["carrier_inertia"], capsules=s["mesh_vertices"])
        with open(path, "w") as fh:
            fh.write(self.urdf_text)

        # engine parameters; contactBreakingThreshold is process-global in Bullet and survives
        # reconnects, so every build sets it
        pb.setGravity(0.0, 0.0, -self.params.g, physicsClientId=c)
        quiet(pb.setPhysicsEngineParameter,
            fixedTimeStep=s["dt"], numSubSteps=0, numSolverIterations=s["solver_iterations"],
            solverResidualThreshold=s["residual_threshold"], constraintSolverType=SOLVERS[s["solver"]],
            erp=s["erp"], contactERP=s["contact_erp"], frictionERP=s["friction_erp"],
            enableConeFriction=int(s["cone_friction"]), useSplitImpulse=int(s["split_impulse"]),
            contactBreakingThreshold=s["contact_breaking_threshold"], contactSlop=s["contact_slop"],
            restitutionVelocityThreshold=0.0, deterministicOverlappingPairs=1, physicsClientId=c)

        flags = (pb.URDF_USE_INERTIA_FROM_FILE if s["inertia_from_file"] else 0) | (
            pb.URDF_USE_IMPLICIT_CYLINDER if s["implicit_cylinder"] else 0)
        self.body = b = pb.loadURDF(path, useFixedBase=not self.floating, flags=flags, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0.0, plane, physicsClientId=c)
        pb.changeDynamics(self.ground, -1, lateralFriction=GROUND_FRICTION, spinningFriction=0.0,
                          rollingFriction=0.0, restitution=s["restitution"], physicsClientId=c)
        self.nj = pb.getNumJoints(b, physicsClientId=c)
        self.moving = [j for j in range(self.nj) if pb.getJointInfo(b, j, physicsClientId=c)[2] != pb.JOINT_FIXED]
        d = s["damping"]
        # linear/angular damping and maxJointVelocity are per multibody (set through the base, -1)
        for j in range(-1, self.nj):
            pb.changeDynamics(b, j, linearDamping=d, angularDamping=d, maxJointVelocity=s["max_joint_velocity"],
                              activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
            if j >= 0:
                pb.changeDynamics(b, j, jointDamping=s["joint_damping"], physicsClientId=c)
        pb.changeDynamics(b, self.jw, lateralFriction=s["friction"] / GROUND_FRICTION,
                          spinningFriction=s["spinning_friction"], rollingFriction=s["rolling_friction"],
                          restitution=s["restitution"], frictionAnchor=int(s["friction_anchor"]),
                          physicsClientId=c)
        if s["motors_off"]:  # PyBullet creates a velocity motor (target 0) on every joint
            for j in self.moving:
                pb.setJointMotorControl2(b, j, pb.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0,
                                         physicsClientId=c)

        # inputs: constant ones allow several steps per Python call
        inp = scenario.inputs
        self.t1_const_zero = inp.T1eq.kind == "constant" and inp.T1eq.values.get("value", 0.0) == 0.0
        self.t2_const = inp.T2.kind == "constant"
        ini = scenario.initial
        self.Omega = float(ini.Omega)
        _, q7d, _, _ = inputs_at(0.0, self.p)
        jpos, jvel = mapping.to_engine((*ini.q, ini.q7), ini.u, Rw, rim=self.rim, Omega=self.Omega, q7d=q7d,
                                       n_dof=self.n_dof)
        self.set_state(jpos, jvel)
        self.jpos0, self.jvel0 = jpos, jvel
        pb.performCollisionDetection(physicsClientId=c)
        self.initial_contact_distance = min((cp[8] for cp in pb.getContactPoints(
            self.ground, b, -1, self.jw, physicsClientId=c)), default=float("nan"))
        if not self.bare:
            self._hold_tilt(0.0)
            if s["rotor"] == "motor":
                pb.setJointMotorControl2(b, self.jr, pb.VELOCITY_CONTROL, targetVelocity=self.Omega,
                                         force=s["motor_force"], velocityGain=1.0, physicsClientId=c)
        self._apply_T2(0.0)
        self.masses = np.array([pb.getDynamicsInfo(b, j, physicsClientId=c)[0] for j in range(-1, self.nj)])

    # inputs -----------------------------------------------------------------------------
    def _hold_tilt(self, t_next: float):
        """The tilt lands on q7(t_next) at the end of the step: a position motor with kp = kd = 1
        asks the solver for the joint velocity (q7(t_next) - q7) / dt."""
        if self.bare:
            return
        pb.setJointMotorControl2(self.body, self.jt, pb.POSITION_CONTROL, targetPosition=inputs_at(t_next, self.p)[0],
                                 targetVelocity=0.0, positionGain=1.0, velocityGain=1.0,
                                 force=self.settings["motor_force"], physicsClientId=self.cid)

    def _apply_T2(self, t: float):
        """T2 on the wheel joint: +T2 about b3 on the wheel, -T2 on the carrier (a joint torque).

        With a friction model, the scenario's friction torques (scenarios.friction, the same law
        as the reference's) are evaluated from the joint state at the start of the step and
        applied for it: the bearing torque joins T2 on the wheel joint, tau_r acts on the wheel
        about b3 and tau_y on the carrier about a_z (external torques, world frame, cleared by
        Bullet after each step)."""
        T2 = inputs_at(t, self.p)[3]
        c, b = self.cid, self.body
        fr = self.scenario.friction
        if fr.active:
            (q1, q1d), (q2, q2d), (_, q3d) = ((x[0], x[1]) for x in pb.getJointStates(b, [3, 4, self.jw], physicsClientId=c))
            u1, u2, u3 = -q2d, q1d * math.cos(q2), q1d * math.sin(q2) + q3d
            tau_b, tau_r, tau_y = friction_torques(fr.code, fr.packed(), q2, u1, u2, u3)
            T2 += tau_b
            if tau_r != 0.0:
                b3 = (math.cos(q2) * math.sin(q1), -math.cos(q2) * math.cos(q1), math.sin(q2))
                pb.applyExternalTorque(b, self.jw, [tau_r * x for x in b3], pb.WORLD_FRAME, physicsClientId=c)
            if tau_y != 0.0:
                pb.applyExternalTorque(b, 4, [0.0, 0.0, tau_y], pb.WORLD_FRAME, physicsClientId=c)
        if T2 != 0.0 or not self.t2_const or fr.active:
            pb.setJointMotorControl2(b, self.jw, pb.TORQUE_CONTROL, force=T2, physicsClientId=c)

    # state ------------------------------------------------------------------------------
    def set_state(self, jpos, jvel):
        """Put the chain-coordinate state [xC, yC, zC, q1, q2, q3, (q7, q8)] into the engine."""
        c, b = self.cid, self.body
        if self.floating:
            pos, quat, lin, ang, jp, jv = mapping.chain_to_floating(jpos, jvel)
            pb.resetBasePositionAndOrientation(b, list(pos), list(quat), physicsClientId=c)
            pb.resetBaseVelocity(b, list(lin), list(ang), physicsClientId=c)
            for k, j in enumerate(self.moving):
                pb.resetJointState(b, j, jp[k], jv[k], physicsClientId=c)
        else:
            for k, j in enumerate(self.moving):
                pb.resetJointState(b, j, jpos[k], jvel[k], physicsClientId=c)

    def joint_state(self):
        """(positions, velocities) in chain coordinates [xC, yC, zC, q1, q2, q3, (q7, q8)], and the
        carrier's pitch about the axle (0 for the chain, whose carrier cannot pitch)."""
        c, b = self.cid, self.body
        st = pb.getJointStates(b, self.moving, physicsClientId=c)
        jp = np.array([x[0] for x in st])
        jv = np.array([x[1] for x in st])
        if not self.floating:
            return jp, jv, 0.0
        pos, quat = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(b, physicsClientId=c)
        return mapping.floating_to_chain(pos, quat, lin, ang, jp, jv)

    def engine_energy(self, jpos, jvel) -> float:
        """The engine's own T + V: 1/2 qdot^T M(q) qdot with PyBullet's mass matrix, + g zC sum(m)."""
        if self.floating:
            return float("nan")
        M = np.array(pb.calculateMassMatrix(self.body, list(jpos), physicsClientId=self.cid))
        return 0.5 * jvel @ M @ jvel + self.params.g * jpos[2] * self.masses.sum()

    def contact_depth(self) -> float:
        """The deepest penetration of Bullet's own contact points (m, > 0 inside; nan: none)."""
        cps = pb.getContactPoints(self.ground, self.body, -1, self.jw, physicsClientId=self.cid)
        return -min((cp[8] for cp in cps), default=float("nan"))

    def rim_depth_profile(self, span: float = 2 * np.pi / 32, n: int = 9) -> list[float]:
        """Bullet's contact depth (m) with the wheel at its initial pose turned by 0..span about
        the axle: constant for a round rim, rippled for a faceted hull."""
        d = []
        for q3 in np.linspace(0.0, span, n):
            jp = self.jpos0.copy()
            jp[5] = q3
            self.set_state(jp, self.jvel0)
            pb.performCollisionDetection(physicsClientId=self.cid)
            d.append(self.contact_depth())
        self.set_state(self.jpos0, self.jvel0)
        return d

    def close(self):
        self._finalizer()
        self._tmp.cleanup()

    # run --------------------------------------------------------------------------------
    def run(self, t_samples, progress=None) -> RunResult:
        s = self.settings
        c, b = self.cid, self.body
        dt = s["dt"]
        t_samples = np.asarray(t_samples, dtype=float)
        steps = np.rint(t_samples / dt).astype(np.int64)
        on_grid = bool(np.all(np.abs(steps * dt - t_samples) <= 1e-9 * dt))
        if on_grid:
            t_out = t_samples.copy()
        else:  # states exist only at multiples of dt: report those times, once each
            keep = np.concatenate([[True], np.diff(steps) > 0])
            steps = steps[keep]
            t_out = steps * dt
        n = len(steps)
        const_inputs = (self.t2_const and (self.t1_const_zero or self.bare) and s["rotor"] != "reset"
                        and not self.scenario.friction.active)
        fall = math.radians(self.scenario.events.fall_angle_deg)
        JP = np.empty((n, self.n_dof))
        JV = np.empty((n, self.n_dof))
        E = np.empty(n)
        depth = np.empty(n)
        pitch = np.empty(n)
        JP[0], JV[0], pitch[0] = self.joint_state()
        E[0] = self.engine_energy(JP[0], JV[0])
        depth[0] = self.contact_depth()
        engine_s = 0.0
        calls = 0
        n_steps = 0
        current_k = None
        stop = None
        n_rows = n
        last_prog = time.perf_counter()
        step = pb.stepSimulation
        for i in range(1, n):
            k = int(steps[i] - steps[i - 1])
            if const_inputs:
                kk = s["substeps"] or k
                if k % kk:
                    kk = 1
                if kk != current_k:
                    if kk > 1 and bullet_substep_count(kk * dt, kk, 4) != [kk] * 4:
                        kk = 1  # Bullet's accumulator would drop or add a step: one step per call
                    pb.setPhysicsEngineParameter(fixedTimeStep=kk * dt, numSubSteps=kk if kk > 1 else 0,
                                                 physicsClientId=c)
                    current_k = kk
                ncalls = k // kk
                t0 = time.perf_counter()
                for _ in range(ncalls):
                    step(physicsClientId=c)
                engine_s += time.perf_counter() - t0
                calls += ncalls
            else:
                if current_k != 1:
                    pb.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=0, physicsClientId=c)
                    current_k = 1
                for m in range(int(steps[i - 1]), int(steps[i])):
                    t_now = m * dt
                    self._apply_T2(t_now)
                    self._hold_tilt(t_now + dt)
                    if s["rotor"] == "reset" and not self.bare:
                        pb.resetJointState(b, self.jr, self.Omega * t_now, self.Omega, physicsClientId=c)
                    t0 = time.perf_counter()
                    step(physicsClientId=c)
                    engine_s += time.perf_counter() - t0
                calls += k
            n_steps += k
            JP[i], JV[i], pitch[i] = self.joint_state()
            E[i] = self.engine_energy(JP[i], JV[i])
            depth[i] = self.contact_depth()
            if not (np.all(np.isfinite(JP[i])) and np.all(np.isfinite(JV[i]))):
                stop = Stop("domain", float(t_out[i]), "non-finite engine state")
                n_rows = i  # the bad row is dropped
                break
            if abs(JP[i, 4]) >= fall:
                stop = Stop("fall", float(t_out[i]), f"|q2| reached {self.scenario.events.fall_angle_deg:g} deg")
                n_rows = i + 1
                break
            if progress is not None and time.perf_counter() - last_prog > 0.5:
                progress(float(t_out[i]))
                last_prog = time.perf_counter()
        if stop is None:
            stop = Stop("end", float(t_out[-1]))
        JP, JV, E, depth, pitch, t_out = (a[:n_rows] for a in (JP, JV, E, depth, pitch, t_out))
        if self.floating:  # angles from the wheel's orientation are wrapped
            JP[:, 3] = kin.unwrap_like(JP[:, 3], self.jpos0[3])
            JP[:, 5] = kin.unwrap_like(JP[:, 5], self.jpos0[5])
        q7 = np.array([inputs_at(t, self.p)[0] for t in t_out]) if self.bare else None
        q, u, extra = mapping.from_engine(JP, JV, self.params.Rw, rim=self.rim, q7=q7)
        extra["contact_depth"] = depth
        extra["engine_energy"] = E
        if not self.bare:
            extra["q8dot"] = JV[:, 7]  # the rotor's spin rate (the harness uses it when rotor = "free")
        if self.floating:
            extra["carrier_pitch"] = pitch
        stats = {"steps": int(n_steps), "step_calls": int(calls), "engine_s": engine_s, "dt": dt,
                 "times_on_sample_grid": on_grid, "initial_contact_distance": self.initial_contact_distance}
        return RunResult(t=t_out, q=q, u=u, stop=stop, extra=extra, stats=stats)
