"""The Newton stepper: one ``newton.Model`` per build (``build.py``) on a Warp device, stepped by the
solver of the setting ``solver``, one ``solver.step`` at a time with the inputs set before each.

Per step (from t to t + h): the drive torque T2 (plus the scenario's bearing friction) is the
wheel joint's generalized force ``control.joint_f``; the friction torques tau_r (about b3, on the
wheel) and tau_y (about a_z, on the carrier) are generalized forces too (their projections on the
root's q1 and the wheel's q3: the model's chain is the paper's coordinates); the tilt's drive
targets q7(t + h) and q7dot(t + h) (a stiff PD servo: ``tilt_ke``, ``tilt_kd``), the rotor's the
spin rate Omega (``rotor_kd``; ``rotor = "free"``: no drive). Collisions are Newton's
``CollisionPipeline`` (every solver but ``mujoco``, which collides with MuJoCo's own detector
unless ``mujoco_contacts = newton``), run before each step.

The state is read as generalized coordinates ``joint_q``/``joint_qd`` (float32 on the device,
float64 here): the reduced-coordinate solvers (``mujoco``, ``featherstone``) integrate them; the
maximal-coordinate ones (``xpbd``, ``semi_implicit``) integrate body poses, and Newton's
``eval_ik`` gives the joint coordinates back (angles wrapped to (-pi, pi]: unwrapped here against
the previous read). Each advance (``chunk``) steps to every sample time inside; a sample time off
the dt grid is reached by one shorter step.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from ....contract import EngineError, Segment
from ....models.gyrover.packed import friction_at, hold_inputs, inputs_at, pack
from ...sampled import StepsToSamples, rows_segment
from . import mapping
from .build import ROTOR_DOF, TILT_DOF, WHEEL_DOF, build_model, rim_dims

__all__ = ["NewtonStepper", "warp_device"]

HEADING, LEAN = 3, 4  # generalized coordinates of q1, q2
REDUCED = ("mujoco", "featherstone")  # solvers that integrate joint_q


def warp_device(choice: str) -> str:
    """The Warp device of the setting ``device``: auto (the first CUDA device, else the CPU), cpu, cuda."""
    import warp as wp

    if choice == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if choice == "cuda" and not wp.is_cuda_available():
        raise EngineError("engine 'newton': device = cuda, but Warp finds no CUDA device (device = cpu or auto)")
    return "cuda:0" if choice == "cuda" else "cpu"


def mujoco_backend(s: dict, device: str) -> str:
    """The MuJoCo backend of the settings: auto is MuJoCo Warp on a CUDA device, C MuJoCo on the CPU
    (Newton's ``use_mujoco_cpu``; 18x less per step there, docs/engines/newton.md#cost)."""
    b = s["mujoco_backend"]
    if b == "auto":
        b = "warp" if device.startswith("cuda") or s["mujoco_contacts"] == "newton" else "cpu"
    return b


def make_solver(model, s: dict, device: str = "cpu"):
    """The Newton solver of the settings ``s`` for ``model``."""
    import newton

    S = newton.solvers
    name = s["solver"]
    if name == "mujoco":
        return S.SolverMuJoCo(model, use_mujoco_cpu=mujoco_backend(s, device) == "cpu",
                              use_mujoco_contacts=s["mujoco_contacts"] == "mujoco",
                              integrator=s["mujoco_integrator"], solver="newton", cone=s["mujoco_cone"],
                              iterations=int(s["iterations"]), ls_iterations=50, tolerance=1e-8,
                              disable_sensors=True, kinematic_switchable_roots=False)
    if name == "featherstone":
        return S.SolverFeatherstone(model, angular_damping=0.0)
    if name == "xpbd":
        return S.SolverXPBD(model, iterations=int(s["iterations"]), angular_damping=0.0)
    return S.SolverSemiImplicit(model, angular_damping=0.0, joint_attach_ke=float(s["joint_ke"]),
                                joint_attach_kd=float(s["joint_kd"]))


class NewtonStepper(StepsToSamples):
    """See the module docstring; ``settings`` are the effective ones."""

    chunk = 0.05  # simulated s per advance: a state at every sample time inside

    def __init__(self, scenario, settings: dict):
        import newton
        import warp as wp

        self.wp, self.newton = wp, newton
        self.scenario = scenario
        self.settings = s = settings
        self.params = scenario.params
        self.dt = float(s["dt"])
        self.p = pack(scenario)
        self.bare = self.params.I_G == 0.0
        self.device = warp_device(s["device"])
        self.solver_name = s["solver"]
        self.reduced = self.solver_name in REDUCED
        with wp.ScopedDevice(self.device), warnings.catch_warnings():
            # Newton 1.8 warns that it declares mujoco ~= 3.17 (here 4.0: the study's runs use it)
            warnings.simplefilter("ignore", newton.NewtonWarning)
            self.model, self.placeholders = build_model(self.params, s, self.device)
            self.solver = make_solver(self.model, s, self.device)
            self.state0, self.state1 = self.model.state(), self.model.state()
            self.control = self.model.control()
            self.newton_contacts = not (self.solver_name == "mujoco" and s["mujoco_contacts"] == "mujoco")
            if self.newton_contacts:
                self.pipeline = newton.CollisionPipeline(self.model)
                self.contacts = self.pipeline.contacts()
            else:
                self.pipeline, self.contacts = None, None
        self.n_dof = int(self.model.joint_dof_count)
        kind, R, hw = rim_dims(self.params, s)
        self.rim = mapping.Rim(R, hw, kind)
        self.Omega = float(scenario.initial.Omega)
        self.motor = s["rotor"] == "motor" and not self.bare
        self.friction = scenario.friction.active
        self.fall = math.radians(scenario.events.fall_angle_deg)
        # host views of the device arrays (the CPU device shares memory; on CUDA: copies)
        self._f = np.zeros(self.n_dof, dtype=np.float32)
        self._tq = np.zeros(self.n_dof, dtype=np.float32)
        self._tqd = np.zeros(self.n_dof, dtype=np.float32)
        self.n = 0  # the last grid step reached (self.t = n dt on the grid)
        self.t = 0.0  # the engine's time (s): n dt except after an off-grid step
        self._last = None  # the last read (jpos, jvel), float64, for unwrapping eval_ik's angles
        self._place()
        self._stats = {"steps": 0, "engine_s": 0.0, "dt": self.dt, "off_grid_steps": 0, "device": self.device,
                       "solver": self.solver_name}
        if self.solver_name == "mujoco":
            self._stats["mujoco_backend"] = mujoco_backend(s, self.device)

    # state --------------------------------------------------------------------------------
    def _place(self):
        ini = self.scenario.initial
        q7d = inputs_at(0.0, self.p)[1]
        jpos, jvel = mapping.to_engine((*ini.q, ini.q7), ini.u, self.params.Rw, rim=self.rim, Omega=self.Omega,
                                       q7d=q7d, n_dof=self.n_dof)
        self.set_state(jpos, jvel)
        self.jpos0, self.jvel0 = jpos, jvel

    def set_state(self, jpos, jvel):
        """Put the generalized state [xC, yC, zC, q1, q2, q3, (q7, q8)] into the engine (rounded to
        float32) and the body poses by Newton's forward kinematics."""
        wp = self.wp
        for st in (self.state0, self.state1):
            st.joint_q.assign(np.asarray(jpos, dtype=np.float32))
            st.joint_qd.assign(np.asarray(jvel, dtype=np.float32))
            self.newton.eval_fk(self.model, st.joint_q, st.joint_qd, st)
        self.model.joint_q.assign(np.asarray(jpos, dtype=np.float32))
        self.model.joint_qd.assign(np.asarray(jvel, dtype=np.float32))
        self._last = (np.asarray(jpos, dtype=float), np.asarray(jvel, dtype=float))
        wp.synchronize_device(self.device)

    def joint_state(self):
        """(positions, velocities) [xC, yC, zC, q1, q2, q3, (q7, q8)] as Newton holds them (float64
        copies of float32 values; the maximal-coordinate solvers' through ``eval_ik``, unwrapped)."""
        st = self.state0
        if not self.reduced:
            self.newton.eval_ik(self.model, st, st.joint_q, st.joint_qd)
        jp = st.joint_q.numpy().astype(float)
        jv = st.joint_qd.numpy().astype(float)
        if not self.reduced and self._last is not None:
            prev = self._last[0]
            for k in range(3, jp.size):
                jp[k] += 2.0 * math.pi * round((prev[k] - jp[k]) / (2.0 * math.pi))
        self._last = (jp, jv)
        return jp, jv

    def mass_matrix(self, jpos) -> np.ndarray:
        """Newton's joint-space mass matrix at the coordinates ``jpos`` (Featherstone's composite
        rigid body algorithm on a scratch state: the model as built, whatever the solver)."""
        wp = self.wp
        with wp.ScopedDevice(self.device):
            fs = self.newton.solvers.SolverFeatherstone(self.model, angular_damping=0.0)
            a, b = self.model.state(), self.model.state()
            a.joint_q.assign(np.asarray(jpos, dtype=np.float32))
            a.joint_qd.zero_()
            self.newton.eval_fk(self.model, a.joint_q, a.joint_qd, a)
            c = self.model.control()
            fs.step(a, b, c, None, 0.0)  # dt = 0: evaluates H at the state, moves nothing
            n = self.n_dof
            H = fs.H.numpy()[:n * n].reshape(n, n).astype(float)
        return H

    def close(self):
        pass

    # inputs -------------------------------------------------------------------------------
    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        q7 = inputs_at(t, self.p)[0]
        hold_inputs(self.p, t, q7, T1eq, T2)
        if self.t == 0.0 and not self.bare:  # the initial state's tilt rate is the held one, as the reference's
            self.jvel0[TILT_DOF] = T1eq
            self.set_state(self.jpos0, self.jvel0)

    def _commands(self, t: float, h: float) -> None:
        """The controls of the step from t to t + h."""
        p = self.p
        f = self._f
        f[:] = 0.0
        f[WHEEL_DOF] = inputs_at(t, p)[3]
        if self.friction:
            jp, jv = self._last
            q2 = jp[LEAN]
            q1d, q2d, q3d = jv[HEADING], jv[LEAN], jv[WHEEL_DOF]
            u1, u2, u3 = -q2d, q1d * math.cos(q2), q1d * math.sin(q2) + q3d
            tau_b, tau_r, tau_y = friction_at(p, q2, u1, u2, u3)
            f[WHEEL_DOF] += tau_b + tau_r  # tau_r b3 on the wheel: q3's generalized force ...
            f[HEADING] += tau_r * math.sin(q2) + tau_y  # ... and q1's (a_z . b3 = sin q2); tau_y a_z on the carrier
        self.control.joint_f.assign(f)
        if not self.bare:
            q7n, q7dn = inputs_at(t + h, p)[:2]
            self._tq[TILT_DOF], self._tqd[TILT_DOF] = q7n, q7dn
            if self.motor:
                self._tqd[ROTOR_DOF] = self.Omega
            self.control.joint_target_q.assign(self._tq)
            self.control.joint_target_qd.assign(self._tqd)

    def _one(self, h: float) -> None:
        s0, s1 = self.state0, self.state1
        s0.clear_forces()
        if self.newton_contacts:
            self.pipeline.collide(s0, self.contacts)
        self.solver.step(s0, s1, self.control, self.contacts, h)
        self.state0, self.state1 = s1, s0

    def _step_to(self, t_goal: float) -> None:
        """Step from self.t to t_goal on the grid n dt: whole steps, and a shorter one onto
        t_goal when it is off the grid (the next step then goes back onto the grid)."""
        dt, st = self.dt, self._stats
        t0 = time.perf_counter()
        k = 0
        with self.wp.ScopedDevice(self.device):
            while t_goal - self.t > 1e-9 * dt:
                n_next = self.n + 1
                t_next = n_next * dt
                if t_next > t_goal + 1e-9 * dt:
                    t_next = t_goal
                h = t_next - self.t
                if self.friction:
                    self.joint_state()
                self._commands(self.t, h)
                self._one(h)
                if abs(h - dt) > 1e-9 * dt:
                    st["off_grid_steps"] += 1
                k += 1
                if abs(t_next - n_next * dt) <= 1e-9 * dt:
                    self.n, self.t = n_next, n_next * dt
                else:
                    self.t = t_next
            self.wp.synchronize_device(self.device)
        st["engine_s"] += time.perf_counter() - t0
        st["steps"] += k

    def _row(self, t: float, jp, jv):
        q7 = inputs_at(t, self.p)[0] if self.bare else None
        q, u, extra = mapping.from_engine(jp, jv, self.params.Rw, rim=self.rim, q7=q7)
        if not self.bare:
            extra["q8dot"] = float(jv[ROTOR_DOF])  # the rotor's spin rate (the run uses it when rotor = "free")
        return np.concatenate([q, u]), extra

    # run ----------------------------------------------------------------------------------
    def start(self) -> Segment:
        jp, jv = self.joint_state()
        x, extra = self._row(0.0, jp, jv)
        return rows_segment([0.0], [x], [extra])

    def stats(self) -> dict:
        return dict(self._stats)

