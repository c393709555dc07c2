"""The DART bicycle's stepper: one ``dartpy.simulation.World`` per build, the skeleton of
``build.py`` on the plane z = 0, stepped one ``World.step`` at a time with the inputs set before
each step (the robot's stepper, gyrover/sim.py, in structure).

Each advance (``chunk`` simulated seconds) steps to every sample time inside and returns the
state there, mapped to the model's rows (``mapping.from_engine``) with the contact and energy
diagnostics. Per step: the three torques (T_phi, T_delta, T_theta; constant between a
controller's ticks) are the roll, steer and rear wheel joints' force commands (``World.step``
clears commands after each step, so they are given again before every step). A sample time off
the dt grid is reached by one shorter step (the world's time step is set for it and put back).
The advance stops at the first sample past one of the model's events (the fall angle, the steer's
domain), which the run loop then locates; a non-finite state ends the run with ``failure``.
"""

from __future__ import annotations

import math

import numpy as np

import dartpy as dart

from ....contract import Segment
from ..stepping import GridSteps
from . import mapping
from .build import RIMS, build_world, detector_margin

__all__ = ["DartWhippleStepper"]

N_ROW = 11
INPUT_DOFS = (mapping.J["roll"], mapping.J["steer"], mapping.J["rear_wheel"])  # T_phi, T_delta, T_theta


class DartWhippleStepper(GridSteps):
    """One run of the DART bicycle on a scenario (settings: the engine's and the bicycle's, checked)."""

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
        self.world, self.sk, self.ground = build_world(par, s)
        self.wheels = {w: self.sk.getBodyNode(n) for w, n in RIMS.items()}
        self.rims = tuple(mapping.Rim.cylinder(r + s["rim_offset"], s["half_height"],
                                               detector_margin(s["collision"], r + s["rim_offset"], s["half_height"]))
                          for r in (par.rR, par.rF))
        self.n = 0  # the last grid step reached (self.t = n dt on the grid)
        self.t = 0.0  # the engine's time (s): n dt except after an off-grid step
        self._place()
        self._stats = {"steps": 0, "engine_s": 0.0, "dt": self.dt, "off_grid_steps": 0,
                       "rear_initial_contact_depth": self.initial_depth["rear"],
                       "front_initial_contact_depth": self.initial_depth["front"],
                       "rear_contact_lost_samples": 0, "front_contact_lost_samples": 0}

    # state --------------------------------------------------------------------------------
    def _place(self):
        from ....models.whipple.reference import initial_state

        jpos, jvel = mapping.to_engine(initial_state(self.scenario), self.params, self.rims[0])
        self.set_state(jpos, jvel)
        self.jpos0, self.jvel0 = jpos, jvel
        self.initial_depth = self.contact_depths(check=True)

    def contact_depths(self, check: bool = False) -> dict:
        """{rear, front}: the deepest penetration of DART's contacts of each rim with the ground
        (m, > 0 inside; nan: none), the last step's (``check``: of a collision check now)."""
        if check:
            det = self.world.getCollisionDetector()
            group = det.createCollisionGroup()
            for b in self.wheels.values():
                group.addShapeFramesOf(b)
            group.addShapeFramesOf(self.ground.getBodyNode(0))
            opt = dart.collision.CollisionOption()
            opt.enableContact = True
            r = dart.collision.CollisionResult()
            group.collide(opt, r)
        else:
            r = self.world.getLastCollisionResult()
        out = {w: math.nan for w in self.wheels}
        names = {b.getName(): w for w, b in self.wheels.items()}
        for i in range(r.getNumContacts()):
            c = r.getContact(i)
            for sf in (c.collisionObject1.getShapeFrame(), c.collisionObject2.getShapeFrame()):
                w = names.get(sf.getName().removesuffix("_rim"))
                if w is not None:
                    d = float(c.penetrationDepth)
                    out[w] = d if math.isnan(out[w]) else max(out[w], d)
        return out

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
    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        self.torques = (float(T_phi), float(T_delta), float(T_theta))

    def _commands(self, t: float, h: float) -> None:
        """The held input torques of the step from t to t + h (GridSteps)."""
        if any(self.torques):
            for dof, tau in zip(INPUT_DOFS, self.torques):
                self.sk.setCommand(dof, tau)

    def rows(self, jp, jv, depths):
        """(rows (N, 11), extra) of N joint states and their contact depths ({rear, front}: (N,))."""
        par = self.params
        x = mapping.from_engine(jp, jv, par)
        extra = mapping.contact_diagnostics(jp, jv, par, *self.rims)
        for w in self.wheels:
            d = np.asarray(depths[w], dtype=float)
            extra[f"{w}_contact_depth"] = d
            extra[f"{w}_contact_found"] = np.isfinite(d).astype(float)
        return x, extra

    # run ----------------------------------------------------------------------------------
    def start(self) -> Segment:
        x, extra = self.rows(self.jpos0[None], self.jvel0[None], {w: [d] for w, d in self.initial_depth.items()})
        extra["engine_energy"] = np.array([self.engine_energy()])
        return Segment(t=np.array([0.0]), x=x, extra=extra)

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        """Step to every wanted sample time up to t_target, a state at each."""
        goals = [float(t) for t in t_want if self.t + 1e-12 < t < t_target - 1e-12 * max(1.0, t_target)] + [t_target]
        times, JP, JV, E = [], [], [], []
        D = {w: [] for w in self.wheels}
        failure = None
        for g in goals:
            self._step_to(g)
            jp, jv = self.joint_state()
            if not (np.all(np.isfinite(jp)) and np.all(np.isfinite(jv))):
                failure = ("error", "DART became unstable: non-finite state")
                break
            times.append(g)
            JP.append(jp)
            JV.append(jv)
            E.append(self.engine_energy())
            for w, d in self.contact_depths().items():
                D[w].append(d)
            if abs(jp[mapping.J["roll"]]) >= self.fall or abs(jp[mapping.J["steer"]]) >= self.steer_limit:
                break  # past an event: the run loop locates it
        for w in self.wheels:
            self._stats[f"{w}_contact_lost_samples"] += int(np.sum(~np.isfinite(np.asarray(D[w], dtype=float))))
        if not times:
            return Segment(t=np.zeros(0), x=np.zeros((0, N_ROW)), failure=failure)
        x, extra = self.rows(np.array(JP), np.array(JV), D)
        extra["engine_energy"] = np.array(E)
        return Segment(t=np.array(times), x=x, extra=extra, failure=failure)

    def stats(self) -> dict:
        return dict(self._stats)
