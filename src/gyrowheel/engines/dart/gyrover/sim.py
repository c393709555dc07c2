"""The DART stepper: one ``dartpy.simulation.World`` per build, the skeleton of ``build.py`` on the
plane z = 0, stepped one ``World.step`` at a time with the inputs set before each step.

Each advance (``chunk`` simulated seconds) steps to every sample time inside and returns the
state there. Per step: T2 (plus the scenario's bearing friction) is the wheel joint's force
command; the tilt's velocity command lands it on q7(t + dt) (DART's VELOCITY actuator: the joint
velocity after the step is the command, its position advances by dt times that, so q7 is exact
at every step); the rotor's command holds it at Omega (``rotor = "motor"``) or it is passive
(``"free"``); the friction torques tau_r (about b3, on the wheel) and tau_y (about a_z, on the
carrier) are external torques. ``World.step`` clears commands and forces after each step. A
sample time off the dt grid is reached by one shorter step (the world's time step is set for
it and put back).
"""

from __future__ import annotations

import math

import numpy as np

import dartpy as dart

from ....contract import Segment
from ....models.gyrover import kinematics as kin
from ....models.gyrover.packed import friction_at, hold_inputs, inputs_at, pack
from ...sampled import StepsToSamples, rows_segment
from ..stepping import GridSteps
from . import mapping
from .build import ROTOR_DOF, TILT_DOF, WHEEL_DOF, build_world, detector_margin

__all__ = ["DartStepper"]

HEADING, LEAN = 3, 4  # generalized coordinates of q1, q2


class DartStepper(StepsToSamples, GridSteps):
    """See the module docstring; ``settings`` are the effective ones."""

    chunk = 0.05  # simulated s per advance: a state at every sample time inside

    def __init__(self, scenario, settings: dict):
        self.scenario = scenario
        self.settings = s = settings
        self.params = scenario.params
        self.dt = float(s["dt"])
        self.p = pack(scenario)
        self.bare = self.params.I_G == 0.0
        self.world, self.sk, self.ground = build_world(self.params, s)
        self.n_dof = int(self.sk.getNumDofs())
        self.wheel = self.sk.getBodyNode("wheel")
        self.carrier = self.sk.getBodyNode("carrier")
        Rc = self.params.Rw + s["rim_offset"]
        self.rim = mapping.Rim.cylinder(Rc, s["half_height"], detector_margin(s["collision"], Rc, s["half_height"]))
        self.Omega = float(scenario.initial.Omega)
        self.motor = s["rotor"] == "motor" and not self.bare
        self.friction = scenario.friction.active
        self.fall = math.radians(scenario.events.fall_angle_deg)
        self.n = 0  # the last grid step reached (self.t = n dt on the grid)
        self.t = 0.0  # the engine's time (s): n dt except after an off-grid step
        self._place()
        self._stats = {"steps": 0, "engine_s": 0.0, "dt": self.dt, "off_grid_steps": 0,
                       "initial_contact_depth": self.initial_contact_depth}

    # state --------------------------------------------------------------------------------
    def _place(self):
        ini = self.scenario.initial
        q7d = inputs_at(0.0, self.p)[1]
        jpos, jvel = mapping.to_engine((*ini.q, ini.q7), ini.u, self.params.Rw, rim=self.rim, Omega=self.Omega,
                                       q7d=q7d, n_dof=self.n_dof)
        self.set_state(jpos, jvel)
        self.jpos0, self.jvel0 = jpos, jvel
        self.initial_contact_depth = self.contact_depth(check=True)

    def contact_depth(self, check: bool = False) -> float:
        """The deepest penetration of DART's contacts (m, > 0 inside; nan: none) of the last step
        (``check``: of a collision check now)."""
        if check:
            det = self.world.getCollisionDetector()
            group = det.createCollisionGroup()
            group.addShapeFramesOf(self.wheel)
            group.addShapeFramesOf(self.ground.getBodyNode(0))
            opt = dart.collision.CollisionOption()
            opt.enableContact = True
            r = dart.collision.CollisionResult()
            group.collide(opt, r)
        else:
            r = self.world.getLastCollisionResult()
        n = r.getNumContacts()
        return max((r.getContact(i).penetrationDepth for i in range(n)), default=math.nan)

    def engine_energy(self) -> float:
        """The engine's own T + V (DART's kinetic and gravitational potential energy of the skeleton)."""
        return float(self.sk.computeKineticEnergy() + self.sk.computePotentialEnergy())

    def mass_matrix(self, jpos) -> np.ndarray:
        """DART's joint-space mass matrix at the coordinates ``jpos`` (the state is put back)."""
        keep = self.sk.getPositions()
        self.sk.setPositions(np.asarray(jpos, dtype=float))
        M = np.array(self.sk.getMassMatrix())
        self.sk.setPositions(keep)
        return M

    def close(self):
        self.world.removeAllSkeletons()

    # inputs -------------------------------------------------------------------------------
    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        q7 = inputs_at(t, self.p)[0]
        hold_inputs(self.p, t, q7, T1eq, T2)
        if self.t == 0.0 and not self.bare:  # the initial state's tilt rate is the held one, as the reference's
            self.sk.setVelocity(TILT_DOF, T1eq)
            self.jvel0[TILT_DOF] = T1eq

    def _commands(self, t: float, h: float) -> None:
        """The commands and external torques of the step from t to t + h."""
        sk, p = self.sk, self.p
        T2 = inputs_at(t, p)[3]
        if self.friction:
            q1, q2 = sk.getPosition(HEADING), sk.getPosition(LEAN)
            q1d, q2d, q3d = sk.getVelocity(HEADING), sk.getVelocity(LEAN), sk.getVelocity(WHEEL_DOF)
            u1, u2, u3 = -q2d, q1d * math.cos(q2), q1d * math.sin(q2) + q3d
            tau_b, tau_r, tau_y = friction_at(p, q2, u1, u2, u3)
            T2 += tau_b
            if tau_r != 0.0:
                self.wheel.addExtTorque(tau_r * kin.R_AB(q1, q2)[:, 2], False)
            if tau_y != 0.0:
                self.carrier.addExtTorque(np.array([0.0, 0.0, tau_y]), False)
        if T2 != 0.0:
            sk.setCommand(WHEEL_DOF, T2)
        if not self.bare:
            sk.setCommand(TILT_DOF, (inputs_at(t + h, p)[0] - sk.getPosition(TILT_DOF)) / h)
            if self.motor:
                sk.setCommand(ROTOR_DOF, self.Omega)

    def _row(self, t: float, jp, jv):
        q7 = inputs_at(t, self.p)[0] if self.bare else None
        q, u, extra = mapping.from_engine(jp, jv, self.params.Rw, rim=self.rim, q7=q7)
        extra["contact_depth"] = self.contact_depth()
        extra["engine_energy"] = self.engine_energy()
        if not self.bare:
            extra["q8dot"] = float(jv[ROTOR_DOF])  # the rotor's spin rate (the run uses it when rotor = "free")
        return np.concatenate([q, u]), extra

    # run ----------------------------------------------------------------------------------
    def start(self) -> Segment:
        jp, jv = self.joint_state()
        x, extra = self._row(0.0, jp, jv)
        extra["contact_depth"] = self.initial_contact_depth
        return rows_segment([0.0], [x], [extra])

    def stats(self) -> dict:
        return dict(self._stats)

