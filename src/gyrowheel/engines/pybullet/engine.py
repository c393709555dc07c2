"""PyBullet (Bullet's Featherstone btMultiBody) as an engine: a fixed-base chain whose carrier is
the lean frame B, a thin contact cylinder on a ground plane, Bullet's velocity-level LCP contact.

The model, the settings study and the accuracy tables: docs/engines/pybullet.md. Every default
below is the best one measured by bench/pybullet_study.py (the reason for each is in the doc's
"Settings" table); ``preset="pybullet"`` instead leaves every setting that is not given at
PyBullet's own default (PYBULLET_DEFAULTS: damping 0.04, default velocity motors on,
maxJointVelocity 100 rad/s, inertia from the collision shapes, dt = 1/240 s, ...).

The Whipple bicycle (model ``whipple``): ``whipple/`` (URDF from the bicycle's Params, two rims,
the three input torques on their joints); its knobs and the study behind them:
docs/engines/pybullet.md "The bicycle".

This module does not import pybullet: ``sim.py`` does, when a stepper is built.
"""

from __future__ import annotations

from ...models.gyrover.scenario import FEATURES
from ...models.whipple.scenario import FEATURES as WHIPPLE_FEATURES
from ...contract import EngineError, EngineSpec
from ...settings import Setting
from .console import quiet_import
from .gyrover.build import BULLET_MARGIN

__all__ = ["ENGINE", "SETTINGS", "PYBULLET_DEFAULTS", "apply_preset", "build", "WHIPPLE_KNOBS"]

_DOC = "docs/engines/pybullet.md"


def _see(what: str) -> str:
    return f"{what} ({_DOC}#settings)"


# Defaults: the best measured by bench/pybullet_study.py; where a setting made no measurable
# difference it stays at PyBullet's own default. Why each: docs/engines/pybullet.md#settings.
SETTINGS = {
    "preset": Setting("gyrowheel", _see("gyrowheel: the defaults here; pybullet: PyBullet's own value for "
                                        "every setting not given"), str, choices=("gyrowheel", "pybullet")),
    "dt": Setting(1e-4, _see("time step, s"), float, positive=True),
    "substeps": Setting(0, _see("steps per stepSimulation call (numSubSteps); 0: a sample interval's steps "
                                "when the inputs are constant, else 1"), int, minimum=0),
    "solver_iterations": Setting(50, _see("numSolverIterations"), int, positive=True),
    "solver": Setting("si", _see("constraintSolverType"), str, choices=("si", "pgs", "dantzig")),
    "residual_threshold": Setting(1e-12, _see("solverResidualThreshold"), float, positive=True),
    "erp": Setting(0.2, _see("non-contact ERP"), float, minimum=0.0),
    "contact_erp": Setting(0.08, _see("contactERP"), float, minimum=0.0),
    "friction_erp": Setting(0.2, _see("frictionERP (only with friction anchors)"), float, minimum=0.0),
    "contact_slop": Setting(0.0, _see("contactSlop, m"), float, minimum=0.0),
    "friction": Setting(10.0, _see("lateral friction of the contact (wheel x ground, Bullet clamps at 10)"), float,
                        minimum=0.0),
    "spinning_friction": Setting(0.0, _see("spinning friction of the wheel"), float, minimum=0.0),
    "rolling_friction": Setting(0.0, _see("rolling friction of the wheel"), float, minimum=0.0),
    "restitution": Setting(0.0, _see("restitution of wheel and ground"), float, minimum=0.0),
    "friction_anchor": Setting(False, _see("Bullet friction anchors"), bool),
    "cone_friction": Setting(True, _see("enableConeFriction"), bool),
    "split_impulse": Setting(True, _see("useSplitImpulse"), bool),
    "contact_breaking_threshold": Setting(0.02, _see("contactBreakingThreshold (process-global: set on every "
                                                     "build)"), float, positive=True),
    "damping": Setting(0.0, _see("btMultiBody linear and angular damping"), float, minimum=0.0),
    "joint_damping": Setting(0.0, _see("joint damping, N m s"), float, minimum=0.0),
    "motors_off": Setting(True, _see("disable PyBullet's default velocity motors on every joint"), bool),
    "max_joint_velocity": Setting(1e4, _see("btMultiBody maxCoordinateVelocity, rad/s"), float, positive=True),
    "inertia_from_file": Setting(True, _see("URDF_USE_INERTIA_FROM_FILE"), bool),
    "implicit_cylinder": Setting(True, _see("URDF_USE_IMPLICIT_CYLINDER"), bool),
    "contact": Setting("cylinder", _see("contact shape"), str, choices=("cylinder", "mesh", "capsules")),
    "half_height": Setting(1e-3, _see("half-height of the contact cylinder, m (>= the 1 mm collision margin)"),
                           float, positive=True),
    "rim_offset": Setting(0.0, _see("contact cylinder radius - Rw, m"), float),
    "mesh_vertices": Setting(256, _see("vertices of the mesh or capsules polygon"), int, minimum=3),
    "rotor": Setting("motor", _see("rotor spin: motor (held at Omega), reset (velocity reset before each step), "
                                   "free (T + V conserved)"), str, choices=("motor", "reset", "free")),
    "motor_force": Setting(1e3, _see("max torque of the rotor and tilt motors, N m"), float, positive=True),
    "model": Setting("chain", _see("chain (fixed base, carrier = lean frame) or floating (carrier free to pitch)"),
                     str, choices=("chain", "floating")),
    "carrier_inertia": Setting(0.0, _see("carrier inertia about each axis, kg m^2 (floating needs > 0)"), float,
                               minimum=0.0),
}

# what PyBullet does when a setting is left alone (pybullet 3.2.7; PhysicsServerCommandProcessor,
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


def apply_preset(given: dict) -> dict:
    """The settings given, completed by the preset: with ``preset="pybullet"`` every setting in
    PYBULLET_DEFAULTS that was not given takes PyBullet's value (EngineSpec.preset)."""
    out = dict(given)
    if SETTINGS["preset"].parse(out.get("preset", SETTINGS["preset"].default), "preset") == "pybullet":
        for k, v in PYBULLET_DEFAULTS.items():
            out.setdefault(k, v)
    return out


# the smallest wheel PyBullet is given, in collision margins: at Rw = 10 mm the 1 mm margin is
# a tenth of the radius (the rim model, mapping.Rim, corrects for it; below, the rim is mostly margin)
MIN_RADIUS_MARGINS = 10


def build(scenario, settings: dict):
    """The stepper for ``scenario``; ``settings`` resolved, preset applied and checked (EngineSpec.make)."""
    s = settings
    if getattr(scenario, "model", "gyrover") == "whipple":
        return _build_whipple(scenario, s)
    if scenario.friction.active and s["model"] == "floating":
        raise EngineError(f"engine 'pybullet': friction model {scenario.friction.model!r} needs model = 'chain' "
                          "(the floating base has no heading joint to take the torques from)")
    if scenario.params.Rw <= MIN_RADIUS_MARGINS * BULLET_MARGIN:
        raise EngineError(f"engine 'pybullet': params.Rw = {scenario.params.Rw:g} m is not above "
                          f"{MIN_RADIUS_MARGINS} times PyBullet's fixed {BULLET_MARGIN:g} m collision margin: the "
                          f"contact rim (radius Rw - margin) would be {'inside out' if scenario.params.Rw <= BULLET_MARGIN else 'mostly margin'}; "
                          f"give Rw > {MIN_RADIUS_MARGINS * BULLET_MARGIN:g} m")
    if s["contact"] == "cylinder" and s["implicit_cylinder"] and s["half_height"] < BULLET_MARGIN:
        raise EngineError(f"engine 'pybullet': half_height {s['half_height']!r} m is below PyBullet's fixed "
                          f"{BULLET_MARGIN:g} m collision margin, which turns the cylinder inside out")
    from .gyrover.sim import PyBulletStepper

    return PyBulletStepper(scenario, s)


def _build_whipple(scenario, s: dict):
    """The bicycle's stepper (whipple/sim.py)."""
    if s["contact"] not in ("cylinder", "capsules"):
        raise EngineError(f"engine 'pybullet': the bicycle's rims are contact = cylinder or capsules, "
                          f"got {s['contact']!r}")
    if s["contact"] == "cylinder" and s["implicit_cylinder"] and s["half_height"] < BULLET_MARGIN:
        raise EngineError(f"engine 'pybullet': half_height {s['half_height']!r} m is below PyBullet's fixed "
                          f"{BULLET_MARGIN:g} m collision margin, which turns the rims' cylinders inside out")
    small = min(scenario.params.rR, scenario.params.rF) + s["rim_offset"]
    if small <= MIN_RADIUS_MARGINS * BULLET_MARGIN:
        raise EngineError(f"engine 'pybullet': a rim of radius {small:g} m (params.rR, params.rF plus rim_offset) is "
                          f"not above {MIN_RADIUS_MARGINS} times PyBullet's fixed {BULLET_MARGIN:g} m collision margin")
    from .whipple.sim import PyBulletWhippleStepper

    return PyBulletWhippleStepper(scenario, s)


# how the engine builds the one-wheel robot (joints, rim geometry, motors, rotor): the model's build
# knobs; the rest are the engine's own (EngineSpec.settings / model_settings)
GYROVER_BUILD = ('contact', 'half_height', 'rim_offset', 'mesh_vertices', 'rotor', 'motor_force', 'model', 'carrier_inertia', 'inertia_from_file', 'implicit_cylinder', 'motors_off')
ENGINE_KNOBS = {k: v for k, v in SETTINGS.items() if k not in GYROVER_BUILD}
GYROVER_KNOBS = {k: v for k, v in SETTINGS.items() if k in GYROVER_BUILD}
# how the engine builds the bicycle (docs/engines/pybullet.md "The bicycle"): the rims' cylinders and
# the three URDF loading pitfalls, the robot's Setting objects (the same defaults, so that a
# model-less schema, every model's knobs merged, is the same for both; contact = mesh is refused
# for the bicycle); the robot's rotor, motor and floating base are refused in a bicycle run as unknown
WHIPPLE_BUILD = ('contact', 'half_height', 'rim_offset', 'mesh_vertices', 'inertia_from_file', 'implicit_cylinder',
                 'motors_off')
WHIPPLE_KNOBS = {k: SETTINGS[k] for k in WHIPPLE_BUILD}


ENGINE = EngineSpec(
    name="pybullet",
    error_source="Its contact model's: frictional contact with a 1 mm collision margin, first order in the contact time constant, with a floor from its explicit gyroscopic terms and the margin. On the bicycle the margin alone: it rounds both rims into tori of 1 mm tube radius (errors first order in rho / r; the solver and the contact settings change nothing, dt below 2.5e-4 s a few per cent).",
    summary="contact: a thin cylinder on a plane, Bullet's velocity-level LCP with friction (no constraint)",
    packages=(("pybullet", "pybullet"),),
    knob="dt",
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS, "whipple": WHIPPLE_KNOBS},
    models=("gyrover", "whipple"),
    build=build,
    doc=_DOC,
    style={"color": "C2", "linestyle": "-.", "marker": "^"},
    sweep=(("default", {}, "dt", (2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)),),
    shown=("solver", "rotor"),
    free_rotor=lambda settings: settings.get("rotor") == "free",
    supports=frozenset(FEATURES) | frozenset(WHIPPLE_FEATURES),
    description_files={"models/gyrover/urdf/gyrowheel_pybullet.urdf": "gyrowheel.engines.pybullet.gyrover.build:urdf",
                       "models/whipple/urdf/bicycle_pybullet.urdf": "gyrowheel.engines.pybullet.whipple.build:urdf"},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.pybullet.gyrover.mapping:roundtrip_error",
                       "whipple": "gyrowheel.engines.pybullet.whipple.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.pybullet.gyrover.bodies:read_bodies",
            "whipple": "gyrowheel.engines.pybullet.whipple.bodies:read_bodies"},
    preset=apply_preset,
    importer=quiet_import,
)
