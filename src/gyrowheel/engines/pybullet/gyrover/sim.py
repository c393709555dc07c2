"""The PyBullet stepper: one DIRECT physics client per build, the chain of ``model.py`` on a
ground plane, stepped in as few Python calls as the inputs allow (numSubSteps).

Each advance (one sample interval, ``chunk = None``) steps to the sample time and returns the
state there. With constant inputs the interval's steps are one ``stepSimulation`` call
(``numSubSteps``); with varying inputs, a friction law or the rotor reset, one call per step,
the inputs applied before each. Off the dt grid (dt not dividing the sample interval, e.g. the
"pybullet" preset's 1/240 s) the stepper returns its states at its own steps and the state at
the sample time by the run loop's cubic Hermite between the two steps around it (it keeps the
step beyond as a look-ahead for the next advance). On the dt grid (the default) an advance reads
only the joint states and contact points after each sample's steps and maps them, with the
diagnostics and the engine's energy, once for the whole advance (:meth:`PyBulletStepper._advance_on_grid`).
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import weakref

import numpy as np

from ....contract import Segment
from ....models.gyrover import kinematics as kin
from ....models.gyrover.packed import friction_at, hold_inputs, inputs_at, pack, q7_at
from ....runloop import hermite
from . import mapping
from ..console import quiet
from .build import BULLET_MARGIN, ROTOR, TILT, WHEEL, mesh_obj, urdf

pb = quiet(__import__, "pybullet")

__all__ = ["PyBulletStepper", "SOLVERS", "bullet_substep_count"]

SOLVERS = {"si": pb.CONSTRAINT_SOLVER_LCP_SI, "pgs": pb.CONSTRAINT_SOLVER_LCP_PGS,
           "dantzig": pb.CONSTRAINT_SOLVER_LCP_DANTZIG}
GROUND_FRICTION = 1.0  # the wheel's coefficient is the contact's: Bullet multiplies the two
HEADING, LEAN = 3, 4  # chain joints of q1, q2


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


class PyBulletStepper:
    """See the module docstring; ``settings`` are the effective ones (the preset applied)."""

    chunk = 0.05  # simulated s per advance: a state at every sample time inside

    def __init__(self, scenario, settings: dict):
        self.scenario = scenario
        self.settings = s = settings
        self.params = scenario.params
        self.dt = float(s["dt"])
        self.p = pack(scenario)
        self.bare = self.params.I_G == 0.0
        self.floating = s["model"] == "floating"
        self.n_dof = 6 if self.bare else 8
        self.jw, self.jt, self.jr = (0, 1, 2) if self.floating else (WHEEL, TILT, ROTOR)
        self.cid = pb.connect(pb.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self.cid)
        self._tmp = tempfile.TemporaryDirectory(prefix="gyrowheel_pybullet_")
        self._load(s)
        self._configure(s)
        self._links = self._link_inertia()
        self.Omega = float(scenario.initial.Omega)
        self.friction = scenario.friction.active
        self.t1_zero = scenario.inputs.T1eq.is_zero
        self.t2_const = scenario.inputs.T2.kind == "constant"
        self._place()
        self.n = 0  # steps taken
        self.n_emitted = 0  # the step of the last state returned at a step time
        self.cur = self.prev = None  # (step, row, extra) of the last two states read
        self.current_k = None  # steps per stepSimulation call now set in Bullet
        self._stats = {"steps": 0, "step_calls": 0, "engine_s": 0.0, "dt": self.dt, "times_on_sample_grid": True,
                       "initial_contact_distance": self.initial_contact_distance}

    # build --------------------------------------------------------------------------------
    def _load(self, s):
        """The contact rim, the URDF and the ground (docs/engines/pybullet.md: PyBullet rounds every
        convex shape by 1 mm)."""
        c = self.cid
        mesh_path = None
        Rw, m = self.params.Rw, BULLET_MARGIN
        if s["contact"] == "mesh":  # hull vertices inside by the margin: the rounded hull has radius Rw
            mesh_path = os.path.join(self._tmp.name, "rim.obj")
            with open(mesh_path, "w") as fh:
                fh.write(mesh_obj(self.params, max(s["half_height"] - m, 1e-6), s["mesh_vertices"],
                                  radius=Rw + s["rim_offset"] - m))
            self.rim = mapping.Rim(Rw + s["rim_offset"] - m, max(s["half_height"] - m, 0.0), m)
        elif s["contact"] == "capsules":  # swept radius = half_height (a capsule's margin is its radius)
            self.rim = mapping.Rim(Rw + s["rim_offset"] - s["half_height"], 0.0, s["half_height"])
        elif s["implicit_cylinder"]:  # half_height >= the margin: engine.build checks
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
        self.body = pb.loadURDF(path, useFixedBase=not self.floating, flags=flags, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0.0, plane, physicsClientId=c)

    def _configure(self, s):
        """Friction, damping, joint speed limits and PyBullet's default motors."""
        c, b = self.cid, self.body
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
        self.masses = np.array([pb.getDynamicsInfo(b, j, physicsClientId=c)[0] for j in range(-1, self.nj)])

    def _link_inertia(self):
        """(masses (nj,), principal inertias (nj, 3)) of the chain's links as Bullet holds them, for
        :meth:`engine_energies`; None (the energy then comes from calculateMassMatrix) for the
        floating variant or where a link's inertial frame is not its link frame."""
        if self.floating or self.nj != 8:
            return None
        m, inertia = [], []
        for j in range(self.nj):
            d = pb.getDynamicsInfo(self.body, j, physicsClientId=self.cid)
            if any(v != 0.0 for v in d[3]) or tuple(d[4]) != (0.0, 0.0, 0.0, 1.0):
                return None
            m.append(d[0])
            inertia.append(d[2])
        return np.array(m), np.array(inertia)

    def _place(self):
        """The scenario's initial state, the rotor motor, the tilt target and T2."""
        c, b, s = self.cid, self.body, self.settings
        ini = self.scenario.initial
        q7d = inputs_at(0.0, self.p)[1]
        jpos, jvel = mapping.to_engine((*ini.q, ini.q7), ini.u, self.params.Rw, rim=self.rim, Omega=self.Omega,
                                       q7d=q7d, n_dof=self.n_dof)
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

    # inputs -------------------------------------------------------------------------------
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
        Bullet adds every torque given and clears them after each stepSimulation call (all its
        substeps): so once before every call.

        With a friction model, the scenario's friction torques (gyrowheel.models.gyrover.friction, the
        reference's law) are evaluated from the joint state at the start of the step and applied
        for it: the bearing torque joins T2 on the wheel joint, tau_r acts on the wheel about b3
        and tau_y on the carrier about a_z (external torques, world frame, cleared by Bullet
        after each step)."""
        T2 = inputs_at(t, self.p)[3]
        c, b = self.cid, self.body
        if self.friction:
            (q1, q1d), (q2, q2d), (_, q3d) = ((x[0], x[1]) for x in pb.getJointStates(
                b, [HEADING, LEAN, self.jw], physicsClientId=c))
            u1, u2, u3 = -q2d, q1d * math.cos(q2), q1d * math.sin(q2) + q3d
            tau_b, tau_r, tau_y = friction_at(self.p, q2, u1, u2, u3)
            T2 += tau_b
            if tau_r != 0.0:
                b3 = kin.R_AB(q1, q2)[:, 2]
                pb.applyExternalTorque(b, self.jw, [tau_r * x for x in b3], pb.WORLD_FRAME, physicsClientId=c)
            if tau_y != 0.0:
                pb.applyExternalTorque(b, LEAN, [0.0, 0.0, tau_y], pb.WORLD_FRAME, physicsClientId=c)
        pb.setJointMotorControl2(b, self.jw, pb.TORQUE_CONTROL, force=T2, physicsClientId=c)

    def _const_inputs(self) -> bool:
        """Nothing to set between steps: several steps per stepSimulation call."""
        return (self.t2_const and (self.t1_zero or self.bare) and self.settings["rotor"] != "reset"
                and not self.friction)

    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        q7 = inputs_at(t, self.p)[0]
        hold_inputs(self.p, t, q7, T1eq, T2)
        self.t1_zero, self.t2_const = T1eq == 0.0, True
        if self.n == 0 and not self.bare:  # the initial state's tilt rate is the held one, as the reference's
            pb.resetJointState(self.body, self.jt, q7, T1eq, physicsClientId=self.cid)
            self.jvel0[6] = T1eq
        if self._const_inputs():  # else every step sets the tilt target itself
            self._hold_tilt(t + self.dt)

    # state --------------------------------------------------------------------------------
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

    def engine_energies(self, jpos: np.ndarray, jvel: np.ndarray) -> np.ndarray:
        """:meth:`engine_energy` of many joint states (N, n_dof) at once, from the chain's own link
        masses and inertias (:meth:`_link_inertia`): every link's origin and centre of mass is C*
        (docs: build.py), so T = 1/2 sum_links (m |v_link|^2 + w^T I w) with each link's angular
        velocity in its own frame: the same quadratic form as 1/2 qdot^T M(q) qdot of Bullet's mass
        matrix (to roundoff; tests/test_engine_pybullet.py compares them), without a
        calculateMassMatrix call per sample."""
        jpos = np.asarray(jpos, dtype=float).reshape(-1, self.n_dof)
        jvel = np.asarray(jvel, dtype=float).reshape(-1, self.n_dof)
        if self._links is None:
            return np.array([self.engine_energy(a, b) for a, b in zip(jpos, jvel)])
        m, inertia = self._links
        vx, vy, vz = jvel[:, 0], jvel[:, 1], jvel[:, 2]
        v2 = vx * vx + vy * vy
        T = m[0] * vx * vx + m[1] * v2 + m[2:].sum() * (v2 + vz * vz)
        q1d, q2, q2d, q3, q3d = jvel[:, 3], jpos[:, 4], jvel[:, 4], jpos[:, 5], jvel[:, 5]

        def rot(I, w1, w2, w3):
            return I[0] * w1 * w1 + I[1] * w2 * w2 + I[2] * w3 * w3

        T = T + rot(inertia[3], 0.0, 0.0, q1d)  # heading link H: q1dot about h3 = a_z
        # the carrier B: q1dot a_z - q2dot b1, in B (a_z = (0, cos q2, sin q2) there)
        w1, w2, w3 = -q2d, q1d * np.cos(q2), q1d * np.sin(q2)
        T = T + rot(inertia[4], w1, w2, w3)
        c3, s3 = np.cos(q3), np.sin(q3)  # the wheel C: B turned by q3 about b3
        T = T + rot(inertia[5], c3 * w1 + s3 * w2, -s3 * w1 + c3 * w2, w3 + q3d)
        if self.n_dof == 8:  # the gimbal F: B turned by -q7 about b1; the rotor G: F turned by q8 about f3
            q7, q7d, q8, q8d = jpos[:, 6], jvel[:, 6], jpos[:, 7], jvel[:, 7]
            c7, s7 = np.cos(q7), np.sin(q7)
            f1, f2, f3 = w1 - q7d, c7 * w2 - s7 * w3, s7 * w2 + c7 * w3
            T = T + rot(inertia[6], f1, f2, f3)
            c8, s8 = np.cos(q8), np.sin(q8)
            T = T + rot(inertia[7], c8 * f1 + s8 * f2, -s8 * f1 + c8 * f2, f3 + q8d)
        else:  # bare disk: gimbal and rotor fixed to the carrier
            T = T + rot(inertia[6], w1, w2, w3) + rot(inertia[7], w1, w2, w3)
        return 0.5 * T + self.params.g * jpos[:, 2] * self.masses.sum()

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

    def _read(self, step: int, t: float):
        """(step, paper row (9,), extra) of the engine's state now, at time t."""
        jp, jv, pitch = self.joint_state()
        if self.floating:  # angles from the wheel's orientation are wrapped: unwrap against the last row
            ref = self.cur[1] if self.cur is not None else None
            for i, j in ((0, 3), (2, 5)):
                jp[j] = kin.unwrap_like([self.jpos0[j] if ref is None else ref[i], jp[j]])[1]
        q7 = inputs_at(t, self.p)[0] if self.bare else None
        q, u, extra = mapping.from_engine(jp, jv, self.params.Rw, rim=self.rim, q7=q7)
        extra = {k: float(v) for k, v in extra.items()}
        extra["contact_depth"] = self.contact_depth()
        extra["engine_energy"] = self.engine_energy(jp, jv)
        if not self.bare:
            extra["q8dot"] = float(jv[7])  # the rotor's spin rate (the run uses it when rotor = "free")
        if self.floating:
            extra["carrier_pitch"] = float(pitch)
        return step, np.concatenate([q, u]), extra

    # run ----------------------------------------------------------------------------------
    def start(self) -> Segment:
        self.cur = self._read(0, 0.0)
        return _segment([0.0], [self.cur])

    def _step_to(self, n_goal: int) -> None:
        """Step the engine from step self.n to n_goal."""
        s, c, dt = self.settings, self.cid, self.dt
        k = n_goal - self.n
        step = pb.stepSimulation
        st = self._stats
        if self._const_inputs():
            kk = s["substeps"] or k
            if k % kk:
                kk = 1
            if kk != self.current_k:
                if kk > 1 and bullet_substep_count(kk * dt, kk, 4) != [kk] * 4:
                    kk = 1  # Bullet's accumulator would drop or add a step: one step per call
                pb.setPhysicsEngineParameter(fixedTimeStep=kk * dt, numSubSteps=kk if kk > 1 else 0,
                                             physicsClientId=c)
                self.current_k = kk
            ncalls = k // kk
            T2 = inputs_at(self.n * dt, self.p)[3]  # constant
            t0 = time.perf_counter()
            for _ in range(ncalls):
                if T2 != 0.0:
                    self._apply_T2(self.n * dt)
                step(physicsClientId=c)
            st["engine_s"] += time.perf_counter() - t0
            st["step_calls"] += ncalls
        else:
            if self.current_k != 1:
                pb.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=0, physicsClientId=c)
                self.current_k = 1
            reset = s["rotor"] == "reset" and not self.bare
            for m in range(self.n, n_goal):
                t_now = m * dt
                self._apply_T2(t_now)
                self._hold_tilt(t_now + dt)
                if reset:
                    pb.resetJointState(self.body, self.jr, self.Omega * t_now, self.Omega, physicsClientId=c)
                t0 = time.perf_counter()
                step(physicsClientId=c)
                st["engine_s"] += time.perf_counter() - t0
            st["step_calls"] += k
        st["steps"] += k
        self.n = n_goal

    def _go(self, n_goal: int) -> None:
        self._step_to(n_goal)
        self.prev, self.cur = self.cur, self._read(n_goal, n_goal * self.dt)

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        """Step to every wanted sample time up to t_target, a state at each (one call per sample
        interval keeps the run loop's per-advance work out of the per-sample cost)."""
        goals = [float(t) for t in t_want if t < t_target - 1e-12 * max(1.0, t_target)] + [t_target]
        steps = self._grid_steps(goals)
        if steps is not None:
            return self._advance_on_grid(goals, steps)
        times, rows = [], []
        for g in goals:
            ts, rs = self._advance_to(g)
            times += ts
            rows += rs
            if not ts or ts[-1] < g - 1e-12 * max(1.0, g) or not _ok(rs[-1][1], self.scenario):
                break  # fell or not finite: the run loop stops here
        return _segment(times, rows)

    def _grid_steps(self, goals) -> list[int] | None:
        """The step of every goal when all lie on the dt grid past the current step and nothing is
        pending from an earlier advance (no look-ahead step), for the chain: else None (then
        :meth:`_advance_to` takes them one by one)."""
        if self.floating or self.n_emitted != self.n:
            return None
        out, last, dt = [], self.n, self.dt
        for g in goals:
            x = g / dt
            n = int(round(x))
            if abs(n - x) > 1e-9 or n <= last:
                return None
            out.append(n)
            last = n
        return out

    def _advance_on_grid(self, goals, steps) -> Segment:
        """:meth:`advance` with every goal on the step grid: the engine's joint state and contact
        points are read after each goal's steps, and mapped, diagnosed and given their energy once
        for the whole advance, vectorised (the same formulas as :meth:`_read`, to roundoff)."""
        c, b, mov, ground, jw = self.cid, self.body, self.moving, self.ground, self.jw
        get_states, get_contacts = pb.getJointStates, pb.getContactPoints
        fall = math.radians(self.scenario.events.fall_angle_deg)
        nan, isfinite = math.nan, math.isfinite
        states, depth = [], []
        # constant inputs with T2 = 0 and the steps per call already set in Bullet: the steps of
        # _step_to's first branch, without its per-call set-up (the same calls, the same stats)
        fast = self._const_inputs() and inputs_at(self.n * self.dt, self.p)[3] == 0.0
        sub = self.settings["substeps"]
        st, step, clock = self._stats, pb.stepSimulation, time.perf_counter
        for n_goal in steps:
            k = n_goal - self.n
            kk = self.current_k
            if fast and kk and (sub or k) == kk and k % kk == 0:
                ncalls = k // kk
                t0 = clock()
                for _ in range(ncalls):
                    step(physicsClientId=c)
                st["engine_s"] += clock() - t0
                st["step_calls"] += ncalls
                st["steps"] += k
                self.n = n_goal
            else:
                self._step_to(n_goal)
            js = get_states(b, mov, physicsClientId=c)
            states.append(js)
            depth.append(-min((cp[8] for cp in get_contacts(ground, b, -1, jw, physicsClientId=c)), default=nan))
            q2 = js[4][0]
            if not (abs(q2) < fall) or not all(isfinite(x[0]) and isfinite(x[1]) for x in js):
                break  # fell or not finite: the run loop stops here
        m = len(states)
        jp = np.array([[x[0] for x in js] for js in states])
        jv = np.array([[x[1] for x in js] for js in states])
        t = np.array(goals[:m])
        q7 = q7_at(t, self.p) if self.bare else None
        q, u, ext = mapping.from_engine(jp, jv, self.params.Rw, rim=self.rim, q7=q7)
        X = np.hstack([q, u])
        extra = {"slip": ext["slip"], "penetration": ext["penetration"], "contact_depth": np.array(depth),
                 "engine_energy": self.engine_energies(jp, jv)}
        if not self.bare:
            extra["q8dot"] = jv[:, 7].copy()
        ok = np.all(np.isfinite(X), axis=1) & (np.abs(X[:, 1]) < fall)
        if not ok.all():  # the first row that fell or is not finite ends the segment
            m = int(np.argmin(ok)) + 1
            t, X, extra = t[:m], X[:m], {k: v[:m] for k, v in extra.items()}
        # the last two states, as _read leaves them (for the advances that go one by one)
        last = [(steps[i], X[i], {k: float(v[i]) for k, v in extra.items()}) for i in range(max(0, m - 2), m)]
        self.prev, self.cur = (last[0], last[1]) if len(last) == 2 else (self.cur, last[0])
        self.n_emitted = self.n
        return Segment(t=t, x=X, extra=extra)

    def _advance_to(self, t_target: float):
        """(times, rows) of the states up to t_target; rows are (step, paper row, extra)."""
        dt = self.dt
        x = t_target / dt
        n_goal = int(round(x))
        on_grid = abs(n_goal - x) <= 1e-9
        if not on_grid:
            n_goal = int(math.floor(x))
            self._stats["times_on_sample_grid"] = False
        times, rows = [], []
        if self.n_emitted < self.n <= n_goal:  # the look-ahead step of the last advance is inside
            times.append(t_target if self.n == n_goal and on_grid else self.n * dt)
            rows.append(self.cur)
            self.n_emitted = self.n
            if not _ok(self.cur[1], self.scenario):
                return times, rows  # fell or not finite: the run loop stops here
        if n_goal > self.n:
            self._go(n_goal)
            times.append(t_target if on_grid else n_goal * dt)
            rows.append(self.cur)
            self.n_emitted = n_goal
        if not on_grid:  # the state at t_target between the steps n_goal and n_goal + 1
            if self.n == n_goal:
                if not _ok(self.cur[1], self.scenario):
                    return times, rows  # fell or not finite: the run loop stops here
                self._go(n_goal + 1)
            a, b = self.prev, self.cur
            row = hermite(a[0] * dt, a[1], b[0] * dt, b[1], t_target, self.scenario)[0]
            w = (t_target - a[0] * dt) / dt
            extra = {k: (1 - w) * a[2][k] + w * b[2].get(k, math.nan) for k in a[2]}
            times.append(t_target)
            rows.append((None, row, extra))
        return times, rows

    def stats(self) -> dict:
        return dict(self._stats)


def _ok(row: np.ndarray, scenario) -> bool:
    """A finite state before the fall angle."""
    return bool(np.all(np.isfinite(row))) and abs(row[1]) < math.radians(scenario.events.fall_angle_deg)


def _segment(times, rows) -> Segment:
    if not rows:
        return Segment(t=np.zeros(0), x=np.zeros((0, 9)))
    keys = rows[0][2].keys()
    return Segment(t=np.asarray(times, dtype=float), x=np.vstack([r[1] for r in rows]),
                   extra={k: np.array([r[2].get(k, math.nan) for r in rows]) for k in keys})
