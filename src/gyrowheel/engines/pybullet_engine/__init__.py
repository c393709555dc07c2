"""PyBullet (Bullet's Featherstone btMultiBody) engine: a fixed-base chain whose carrier is the lean
frame B, a thin contact cylinder on a ground plane, Bullet's velocity-level LCP contact.

The model, the settings study and the accuracy tables: docs/engines/pybullet.md. Every default
below is the best one measured by bench/pybullet_study.py; ``preset="pybullet"`` instead leaves
every knob that is not given explicitly at PyBullet's own default (what a user of the defaults
would get: damping 0.04, default velocity motors on, maxJointVelocity 100 rad/s, inertia from
the collision shapes, dt = 1/240 s, ...).
"""

from __future__ import annotations

from ..base import EngineError, EngineUnavailable, Setting, check_settings

NAME = "pybullet"
PACKAGES = ("pybullet",)
KNOB = "dt"

# Defaults: the best measured by bench/pybullet_study.py (docs/engines/pybullet.md, settings study);
# where a knob made no measurable difference it stays at PyBullet's own default.
SETTINGS = {
    "preset": Setting("gyrowheel", "gyrowheel: the defaults below; pybullet: every setting not given explicitly "
                      "at PyBullet's own default (PYBULLET_DEFAULTS: what a user of the defaults gets)", str,
                      choices=("gyrowheel", "pybullet")),
    "dt": Setting(1e-4, "time step, s. First order; the lean error comes from the nutation growing at "
                  "omega_n^2 dt / 2 per s (explicit gyroscopic terms): 0.22/0.065/0.053 deg at 1e-3/2.5e-4/1e-4 s "
                  "(paper_robot, 3 s), 0.2 s wall per simulated s at 1e-4", float, positive=True),
    "substeps": Setting(0, "steps per stepSimulation call (numSubSteps); 0: all the steps of a sample interval "
                        "when the inputs are constant (identical results, 10x fewer Python calls), else 1", int),
    "solver_iterations": Setting(50, "numSolverIterations (PyBullet's 50; converged by 20: same errors)", int,
                                 positive=True),
    "solver": Setting("si", "constraintSolverType: si (PyBullet's), pgs (the same), dantzig (10-20 % faster, the "
                      "same errors, but the Jacobi integral drifts 17x more)", str, choices=("si", "pgs", "dantzig")),
    "residual_threshold": Setting(1e-12, "solverResidualThreshold (PyBullet's 1e-7 stops the sweeps early: lean "
                                  "0.062 instead of 0.053 deg)", float, positive=True),
    "erp": Setting(0.2, "non-contact ERP (PyBullet's; the joint motors here use their own gains)", float),
    "contact_erp": Setting(0.08, "contactERP (PyBullet's; 0 to 0.8 change nothing: the contact depth stays ~1 nm)",
                           float),
    "friction_erp": Setting(0.2, "frictionERP (PyBullet's; used only with friction anchors)", float),
    "contact_slop": Setting(0.0, "contactSlop, m: a contact pushes only beyond this depth (PyBullet's 1e-5 lets "
                            "the wheel free-fall for the first 1.4 ms)", float),
    "friction": Setting(10.0, "lateral friction of the wheel; the ground's is 1 and Bullet multiplies them, "
                        "clamped at 10 (PyBullet's 0.5 x 0.5 = 0.25 slides: lean 0.071 deg)", float),
    "spinning_friction": Setting(0.0, "spinning friction (the analytic model has none)", float),
    "rolling_friction": Setting(0.0, "rolling friction (the analytic model has none; 0.01 fells the robot)", float),
    "restitution": Setting(0.0, "restitution of wheel and ground", float),
    "friction_anchor": Setting(False, "Bullet friction anchors (drift correction: slip 34 mm/s, heading 1.7 deg)",
                               bool),
    "cone_friction": Setting(True, "enableConeFriction (PyBullet's; pyramid the same: friction never saturates)",
                             bool),
    "split_impulse": Setting(True, "useSplitImpulse (PyBullet's; no effect on multibody contacts)", bool),
    "contact_breaking_threshold": Setting(0.02, "contactBreakingThreshold (PyBullet's; x shape size, 3.4 mm for the "
                                          "wheel; 1e-4 the same; process-global, so set on every build)", float,
                                          positive=True),
    "damping": Setting(0.0, "btMultiBody linear and angular damping (PyBullet's 0.04 costs the rotor 98 % "
                       "and the wheel 40 % of their spin in 1 s)", float),
    "joint_damping": Setting(0.0, "joint damping (URDF and PyBullet: 0; an explicit torque -d qdot)", float),
    "motors_off": Setting(True, "disable PyBullet's default velocity motors (target 0) on every joint; left on "
                          "they lock the robot", bool),
    "max_joint_velocity": Setting(1e4, "btMultiBody maxCoordinateVelocity, rad/s (PyBullet's 100 clamps the "
                                  "1500 rad/s rotor)", float, positive=True),
    "inertia_from_file": Setting(True, "URDF_USE_INERTIA_FROM_FILE (else from the collision shapes: the shapeless "
                                 "rotor gets 1.6e-6 instead of 1.5e-3 kg m^2)", bool),
    "implicit_cylinder": Setting(True, "URDF_USE_IMPLICIT_CYLINDER (else PyBullet makes the cylinder a 32-gon "
                                 "hull: 0.77 mm bumps, heading 27 deg off in 3 s)", bool),
    "contact": Setting("cylinder", "contact shape: cylinder; mesh (a thin polygon prism, convex hull); capsules "
                       "(a sphere-swept polygon: capsules of radius half_height on the chords); both polygons bump: "
                       "heading 2.5-4 deg, capsules 7-30x slower", str,
                       choices=("cylinder", "mesh", "capsules")),
    "half_height": Setting(1e-3, "half-height of the contact cylinder, m; >= PyBullet's fixed 1 mm collision "
                           "margin, which rounds the rim into a torus of tube radius 1 mm (2 mm: heading 2.5 deg, "
                           "5 mm: 7.7 deg in 3 s)", float, positive=True),
    "rim_offset": Setting(0.0, "contact cylinder radius - Rw, m (+-0.5 mm: worse for the robot)", float),
    "mesh_vertices": Setting(256, "vertices of the mesh or capsules polygon", int, positive=True),
    "rotor": Setting("motor", "rotor spin: motor (velocity motor holds q8dot = Omega, the paper's assumption), "
                     "reset (joint velocity set to Omega before each step), free (no motor: T + V conserved)", str,
                     choices=("motor", "reset", "free")),
    "motor_force": Setting(1e3, "max torque of the rotor and tilt motors, N m (1 is too weak against the "
                           "solver's transient impulses; 10 and above all the same)", float, positive=True),
    "model": Setting("chain", "chain: fixed-base x, y, z, heading, lean chain, the carrier is the lean frame B; "
                     "floating: the carrier a floating base, its pitch about the axle free (measured alternative)",
                     str, choices=("chain", "floating")),
    "carrier_inertia": Setting(0.0, "carrier inertia about each axis, kg m^2 (the model's is 0; model=floating "
                               "needs > 0: a point mass free to pitch makes the mass matrix singular)", float),
}

# what PyBullet does when a knob is left alone (pybullet 3.2.7; PhysicsServerCommandProcessor,
# btContactSolverInfo, btMultiBody): the "pybullet" preset
PYBULLET_DEFAULTS = {
    "dt": 1.0 / 240.0,
    "substeps": 1,
    "solver_iterations": 50,
    "solver": "si",
    "residual_threshold": 1e-7,
    "erp": 0.2,
    "contact_erp": 0.08,
    "friction_erp": 0.2,
    "friction": 0.25,  # 0.5 x 0.5
    "spinning_friction": 0.0,
    "rolling_friction": 0.0,
    "restitution": 0.0,
    "friction_anchor": False,
    "split_impulse": True,
    "cone_friction": True,
    "contact_breaking_threshold": 0.02,
    "contact_slop": 1e-5,
    "damping": 0.04,
    "joint_damping": 0.0,
    "motors_off": False,
    "max_joint_velocity": 100.0,
    "inertia_from_file": False,
    "implicit_cylinder": False,
}


def quiet(fn, *args, **kwargs):
    """Call ``fn`` with the process's stdout and stderr (fds 1, 2) sent to /dev/null: PyBullet's C
    code prints its build time on import and two lines when the constraint solver is switched.
    Used only around those two calls, never around loading or stepping."""
    import os
    import sys

    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError, AttributeError):  # no real stdout/stderr
        return fn(*args, **kwargs)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            try:
                return fn(*args, **kwargs)
            finally:
                _c_fflush()  # C's stdio buffers, before the fds are restored
    finally:
        for fd, sv in zip((1, 2), saved):
            os.dup2(sv, fd)
            os.close(sv)


def _c_fflush():
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def versions() -> dict:
    import importlib

    try:
        quiet(importlib.import_module, "pybullet")
    except ModuleNotFoundError:
        raise EngineUnavailable(f"engine {NAME!r} needs the Python package 'pybullet': pip install pybullet") from None
    from ...provenance import package_version

    return {"pybullet": package_version("pybullet")}


def effective_settings(settings: dict) -> dict:
    """The settings after the preset (``preset="pybullet"`` fills PyBullet's defaults), validated."""
    given = dict(settings)
    if given.get("preset", SETTINGS["preset"].default) == "pybullet":
        for k, v in PYBULLET_DEFAULTS.items():
            given.setdefault(k, v)
    return check_settings(NAME, SETTINGS, given)


def build(scenario, **settings):
    versions()
    s = effective_settings(settings)
    if scenario.friction.active and s["model"] == "floating":
        raise EngineError(f"engine {NAME!r}: friction model {scenario.friction.model!r} needs model = 'chain' "
                          "(the floating base has no heading joint to take the torques from)")
    from .sim import PyBulletSimulation

    return PyBulletSimulation(scenario, s)
