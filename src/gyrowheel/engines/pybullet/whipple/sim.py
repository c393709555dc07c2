"""The PyBullet stepper of the bicycle: one DIRECT physics client per build, the chain of ``build.py``
on a ground plane, stepped in as few Python calls as the inputs allow (numSubSteps).

As the robot's (``gyrover/sim.py``): each advance (at most ``chunk`` simulated seconds) steps to
every sample time the run loop wants, one ``stepSimulation`` call per sample interval (its steps
as Bullet's substeps; the three torques, constant between a controller's ticks, given again
before every call, since Bullet clears joint torques after each call), reads the joint state
there and maps the chunk's states to the model's rows at once (``mapping.from_engine``) with the
contact and energy diagnostics. A sample time off the step grid gets the state of the step after
it (the run loop interpolates), the run's end off the grid a Hermite row (``runloop.end_row``).
The advance stops at the first sample past one of the model's events (the fall angle, the steer's
domain), which the run loop then locates; a non-finite state ends the run with ``failure``.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import weakref

import numpy as np

from ....contract import Segment
from ....runloop import end_row
from ..console import quiet
from . import build, mapping

pb = quiet(__import__, "pybullet")

__all__ = ["PyBulletWhippleStepper", "SOLVERS"]

N_ROW = 11
SOLVERS = {"si": pb.CONSTRAINT_SOLVER_LCP_SI, "pgs": pb.CONSTRAINT_SOLVER_LCP_PGS,
           "dantzig": pb.CONSTRAINT_SOLVER_LCP_DANTZIG}
GROUND_FRICTION = 1.0  # the rims' coefficient is the contact's: Bullet multiplies the two
RIM_LINKS = {"rear": mapping.J["rear_wheel"], "front": mapping.J["front_wheel"]}
# the joints the three inputs act on (T_phi, T_delta, T_theta)
INPUT_JOINTS = [mapping.J["roll"], mapping.J["steer"], mapping.J["rear_wheel"]]


def _disconnect(cid):
    try:
        if pb.isConnected(cid):
            pb.disconnect(cid)
    except Exception:  # interpreter shutdown
        pass


def _substep_count(total: float, n: int, calls: int) -> list[int]:
    """How many internal steps btDiscreteDynamicsWorld::stepSimulation(total, n, total / n) takes on
    each of ``calls`` consecutive calls (its time accumulator; gyrover/sim.py's)."""
    from ..gyrover.sim import bullet_substep_count

    return bullet_substep_count(total, n, calls)


class PyBulletWhippleStepper:
    """One run of the PyBullet bicycle on a scenario (settings: the engine's and the bicycle's, checked)."""

    chunk = 0.05  # simulated s per advance: a state at every sample time inside

    def __init__(self, scenario, settings: dict):
        self.scenario = scenario
        self.settings = s = settings
        self.params = par = scenario.params
        self.dt = float(s["dt"])
        i = scenario.inputs
        self.torques = (float(i.T_phi), float(i.T_delta), float(i.T_theta))
        self.fall = math.radians(scenario.events.fall_angle_deg)
        self.steer_limit = 0.5 * math.pi  # the model's domain event (models/whipple/spec.py)
        self.opts = {"half_height": float(s["half_height"]), "rim_offset": float(s["rim_offset"]),
                     "contact": s["contact"], "mesh_vertices": int(s["mesh_vertices"])}
        if s["contact"] == "capsules":  # a capsule's margin is its radius (half_height): vertices at r + offset - it
            self.rims = tuple(mapping.Rim(r + s["rim_offset"] - s["half_height"], 0.0, s["half_height"])
                              for r in (par.rR, par.rF))
        elif s["implicit_cylinder"]:
            self.rims = mapping.rims(par, s["half_height"], s["rim_offset"], build.BULLET_MARGIN)
        else:  # PyBullet's default: a 32-gon hull plus the margin; the rim model ignores the facets
            self.rims = tuple(mapping.Rim(r + s["rim_offset"], s["half_height"], build.BULLET_MARGIN)
                              for r in (par.rR, par.rF))
        self.cid = pb.connect(pb.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self.cid)
        self._tmp = tempfile.TemporaryDirectory(prefix="gyrowheel_pybullet_whipple_")
        self._load(s)
        self._configure(s)
        self._place()
        self.n = 0  # steps taken
        self.current_k = None  # steps per stepSimulation call now set in Bullet
        self.last = None  # (t, row, extra) of the last row returned
        self._stats = {"steps": 0, "step_calls": 0, "engine_s": 0.0, "dt": self.dt, "times_on_sample_grid": True,
                       "rear_initial_contact_distance": self.initial_distance["rear"],
                       "front_initial_contact_distance": self.initial_distance["front"],
                       "rear_contact_lost_samples": 0, "front_contact_lost_samples": 0}

    # build --------------------------------------------------------------------------------
    def _load(self, s):
        c = self.cid
        path = os.path.join(self._tmp.name, "bicycle_pybullet.urdf")
        self.urdf_text = build.urdf(self.params, **self.opts)
        with open(path, "w") as fh:
            fh.write(self.urdf_text)
        # contactBreakingThreshold is process-global in Bullet and survives reconnects: set on every build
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
        self.body = pb.loadURDF(path, useFixedBase=True, flags=flags, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0.0, plane, physicsClientId=c)

    def _configure(self, s):
        """Friction, damping, joint speed limits and PyBullet's default motors."""
        c, b = self.cid, self.body
        pb.changeDynamics(self.ground, -1, lateralFriction=GROUND_FRICTION, spinningFriction=0.0,
                          rollingFriction=0.0, restitution=s["restitution"], physicsClientId=c)
        self.nj = pb.getNumJoints(b, physicsClientId=c)
        self.joints = list(range(self.nj))
        d = s["damping"]
        for j in range(-1, self.nj):  # damping and maxJointVelocity are per multibody (set through each link)
            pb.changeDynamics(b, j, linearDamping=d, angularDamping=d, maxJointVelocity=s["max_joint_velocity"],
                              activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
            if j >= 0:
                pb.changeDynamics(b, j, jointDamping=s["joint_damping"], physicsClientId=c)
        for j in RIM_LINKS.values():
            pb.changeDynamics(b, j, lateralFriction=s["friction"] / GROUND_FRICTION,
                              spinningFriction=s["spinning_friction"], rollingFriction=s["rolling_friction"],
                              restitution=s["restitution"], frictionAnchor=int(s["friction_anchor"]),
                              physicsClientId=c)
        if s["motors_off"]:  # PyBullet creates a velocity motor (target 0) on every joint
            pb.setJointMotorControlArray(b, self.joints, pb.VELOCITY_CONTROL, targetVelocities=[0.0] * self.nj,
                                         forces=[0.0] * self.nj, physicsClientId=c)
        self.masses = np.array([pb.getDynamicsInfo(b, j, physicsClientId=c)[0] for j in range(-1, self.nj)])
        from ....models.whipple.bodies import bodies as body_table

        ref = build.frame_offsets(self.params)
        # each body's mass centre in its own frame's reference configuration (the potential energy)
        self._pe = [(bd.mass, np.asarray(bd.centre, dtype=float) - (ref["S"] if bd.name in "HF" else ref["C_R"]),
                     bd.name) for bd in body_table(self.params)]
        self._S0 = ref["S"] - ref["C_R"]

    def _place(self):
        """The scenario's initial state."""
        from ....models.whipple.reference import initial_state

        jpos, jvel = mapping.to_engine(initial_state(self.scenario), self.params, self.rims[0])
        self.set_state(jpos, jvel)
        self.jpos0, self.jvel0 = jpos, jvel
        pb.performCollisionDetection(physicsClientId=self.cid)
        self.initial_distance = {w: self.contact_distance(w) for w in RIM_LINKS}

    # state --------------------------------------------------------------------------------
    def set_state(self, jpos, jvel):
        for j in self.joints:
            pb.resetJointState(self.body, j, float(jpos[j]), float(jvel[j]), physicsClientId=self.cid)

    def joint_state(self):
        st = pb.getJointStates(self.body, self.joints, physicsClientId=self.cid)
        return np.array([x[0] for x in st]), np.array([x[1] for x in st])

    def contact_distance(self, wheel: str) -> float:
        """The smallest distance of Bullet's contact points between the ground and a rim (m, < 0
        inside; nan: none)."""
        cps = pb.getContactPoints(self.ground, self.body, -1, RIM_LINKS[wheel], physicsClientId=self.cid)
        return min((cp[8] for cp in cps), default=float("nan"))

    def contact_force(self, wheel: str) -> float:
        """The sum of Bullet's normal forces (N) on a rim's contact points, the last step's."""
        cps = pb.getContactPoints(self.ground, self.body, -1, RIM_LINKS[wheel], physicsClientId=self.cid)
        return float(sum(cp[9] for cp in cps))

    def mass_matrix(self, jpos) -> np.ndarray:
        return np.array(pb.calculateMassMatrix(self.body, [float(x) for x in jpos], physicsClientId=self.cid))

    def potential(self, P) -> np.ndarray:
        """g sum m h of N states' poses (mapping.poses): the mass centres' heights (Meijaard's z down)."""
        S = P["C_R"] + np.einsum("nij,j->ni", P["R_B"], self._S0)
        z = 0.0
        for m, arm, name in self._pe:
            origin, R = (S, P["R_H"]) if name in ("H", "F") else (P["C_R"], P["R_B"])
            z = z + m * (origin[:, 2] + np.einsum("nij,j->ni", R, arm)[:, 2])
        return -self.params.g * z

    def close(self):
        self._finalizer()
        self._tmp.cleanup()

    # inputs -------------------------------------------------------------------------------
    def _apply_torques(self):
        pb.setJointMotorControlArray(self.body, INPUT_JOINTS, pb.TORQUE_CONTROL, forces=list(self.torques),
                                     physicsClientId=self.cid)

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        self.torques = (float(T_phi), float(T_delta), float(T_theta))

    # run ----------------------------------------------------------------------------------
    def _step_to(self, n_goal: int) -> None:
        k = n_goal - self.n
        if k <= 0:
            return
        c, dt, st = self.cid, self.dt, self._stats
        kk = self.settings["substeps"] or k
        if k % kk:
            kk = 1
        if kk != self.current_k:
            if kk > 1 and _substep_count(kk * dt, kk, 4) != [kk] * 4:
                kk = 1  # Bullet's accumulator would drop or add a step: one step per call
            pb.setPhysicsEngineParameter(fixedTimeStep=kk * dt, numSubSteps=kk if kk > 1 else 0, physicsClientId=c)
            self.current_k = kk
        push = any(self.torques)
        t0 = time.perf_counter()
        for _ in range(k // kk):
            if push:
                self._apply_torques()
            pb.stepSimulation(physicsClientId=c)
        st["engine_s"] += time.perf_counter() - t0
        st["step_calls"] += k // kk
        st["steps"] += k
        self.n = n_goal

    def _sample(self):
        jp, jv = self.joint_state()
        forces = [self.contact_force(w) for w in RIM_LINKS]
        return jp, jv, forces

    def rows(self, jp, jv, forces):
        """(rows (N, 11), extra) of N joint states (and the rims' normal forces, N x 2)."""
        par = self.params
        x = mapping.from_engine(jp, jv, par)
        extra = mapping.contact_diagnostics(jp, jv, par, *self.rims)
        P = mapping.poses(jp, jv, par)
        T = np.array([0.5 * v @ self.mass_matrix(q) @ v for q, v in zip(np.atleast_2d(jp), np.atleast_2d(jv))])
        extra["engine_energy"] = T + self.potential(P)
        f = np.atleast_2d(forces)
        for i, w in enumerate(RIM_LINKS):
            extra[f"{w}_normal_force"] = f[:, i]
            extra[f"{w}_contact_found"] = (f[:, i] > 0).astype(float)
        return x, extra

    def start(self) -> Segment:
        jp, jv, f = self.jpos0, self.jvel0, [self.contact_force(w) for w in RIM_LINKS]
        x, extra = self.rows(jp[None], jv[None], [f])
        self.last = (0.0, x[0], {k: v[0] for k, v in extra.items()})
        return Segment(t=np.array([0.0]), x=x, extra=extra)

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        dt = self.dt
        goals = [float(t) for t in t_want if t < t_target - 1e-12 * max(1.0, t_target)] + [float(t_target)]
        times, JP, JV, F = [], [], [], []
        failure = None
        end_off_grid = False
        for g in goals:
            x = g / dt
            n = int(round(x))
            on_grid = abs(n - x) <= 1e-9 * max(1.0, x)
            if not on_grid:
                n = int(math.ceil(x))
                self._stats["times_on_sample_grid"] = False
                end_off_grid = g == goals[-1]
            if n <= self.n:
                continue  # already past it (an off-grid sample's step): the run loop interpolates
            self._step_to(n)
            jp, jv, f = self._sample()
            if not (np.all(np.isfinite(jp)) and np.all(np.isfinite(jv))):
                failure = ("error", "PyBullet became unstable: non-finite state")
                break
            times.append(g if on_grid else n * dt)
            JP.append(jp)
            JV.append(jv)
            F.append(f)
            if abs(jp[mapping.J["roll"]]) >= self.fall or abs(jp[mapping.J["steer"]]) >= self.steer_limit:
                end_off_grid = False
                break  # past an event: the run loop locates it
        self._stats["rear_contact_lost_samples"] += sum(1 for f in F if f[0] <= 0)
        self._stats["front_contact_lost_samples"] += sum(1 for f in F if f[1] <= 0)
        if not times:
            return Segment(t=np.zeros(0), x=np.zeros((0, N_ROW)), failure=failure)
        t = np.array(times)
        x, extra = self.rows(np.array(JP), np.array(JV), np.array(F))
        if end_off_grid and failure is None:
            t, x, extra = end_row(t, x, extra, t_target, self.last, self.scenario)
        self.last = (float(t[-1]), x[-1], {k: v[-1] for k, v in extra.items()})
        return Segment(t=t, x=x, extra=extra, failure=failure)

    def stats(self) -> dict:
        return dict(self._stats)
