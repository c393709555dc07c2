"""MuJoCo engine: the robot as a kinematic chain with one soft frictional contact at the rim; the
Whipple bicycle as a chain with two (model ``whipple``).

Per model (``gyrover/``, ``whipple/``): ``build.py`` (MJCF generated from the model's Params);
state conversion: ``mapping.py``; the stepper (``mujoco.rollout`` in chunks, all steps in C):
``sim.py``. Every default below was chosen by measurement (bench/mujoco_study.py for the robot);
the reasons are in docs/engines/mujoco.md ("Settings"; the bicycle's in "The bicycle"), which each
help line points to.
"""

from __future__ import annotations

import math

from ...contract import EngineSpec, SettingsError
from ...settings import Setting

__all__ = ["ENGINE", "SETTINGS", "model_options", "whipple_options", "parse_solref", "parse_solimp",
           "AUTO_TIMECONST", "AUTO_TIMECONST_OTHER", "INTEGRATORS", "WHIPPLE_KNOBS"]

DOC = "docs/engines/mujoco.md"
INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler", "discrete")
# solref "auto": the contact time constant as a multiple of dt (RK4: 1 dt, its friction rows'
# stability limit is 0.72 dt; the single-step integrators need MuJoCo's floor, 2 dt; docs "Settings")
AUTO_TIMECONST = {"RK4": 1.0}
AUTO_TIMECONST_OTHER = 2.0
SOLIMP_DEFAULT = (0.9999, 0.9999, 0.001, 0.5, 2.0)
# the bicycle's solimp (auto): d = 0.99 (its leak keeps both heavily loaded rims on the floor; docs
# "The bicycle"); the robot's is SOLIMP_DEFAULT
WHIPPLE_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)


def _numbers(value, n_max: int) -> tuple:
    """1 to n_max finite numbers from "a,b" / "a b" or a sequence of numbers."""
    if isinstance(value, str):
        parts = [p for p in value.replace(",", " ").split() if p]
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        parts = [value]
    elif isinstance(value, (tuple, list)):
        parts = list(value)
    else:
        raise ValueError("expected numbers")
    try:
        vals = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        raise ValueError("expected numbers") from None
    if not 1 <= len(vals) <= n_max or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"expected 1 to {n_max} finite numbers")
    return vals


def parse_solref(value) -> tuple:
    """(timeconst, dampratio) or MuJoCo's direct (-stiffness, -damping); one number: dampratio 1."""
    v = _numbers(value, 2)
    solref = v if len(v) == 2 else (v[0], 1.0)
    if (solref[0] > 0) != (solref[1] > 0) or 0.0 in solref:
        raise ValueError("both positive (timeconst, dampratio) or both negative (-stiffness, -damping)")
    return solref


def _solref_or(word: str):
    """A parser for ``word`` (auto / same) or a solref."""

    def parse(value):
        if isinstance(value, str) and value.strip().lower() == word:
            return word
        return parse_solref(value)

    return parse


def parse_solimp(value) -> tuple:
    """d0, dwidth, width, midpoint, power; the missing trailing ones at the defaults."""
    si = _numbers(value, 5)
    solimp = si + SOLIMP_DEFAULT[len(si):]
    if not (0 < solimp[0] < 1 and 0 < solimp[1] < 1):
        raise ValueError("d0 and dwidth must lie in (0, 1)")
    return solimp


def _solimp_or_auto(value):
    """auto (the model's own default: SOLIMP_DEFAULT for the robot, WHIPPLE_SOLIMP for the bicycle)
    or a solimp."""
    if isinstance(value, str) and value.strip().lower() == "auto":
        return "auto"
    return parse_solimp(value)


def _h(text: str, anchor: str) -> str:
    return f"{text} (study: {DOC}#{anchor})"


SETTINGS = {
    "chain": Setting("ball", _h("kinematic chain: ball (the wheel on a ball joint) | hinge (heading, lean, "
                                "wheel hinges)", "chain"), str, choices=("ball", "hinge")),
    "dt": Setting(1e-3, _h("time step, s", "timestep"), float, positive=True),
    "integrator": Setting("RK4", _h("MuJoCo integrator", "integrator"), str, choices=INTEGRATORS),
    "cone": Setting("elliptic", _h("friction cone", "cone"), str, choices=("elliptic", "pyramidal")),
    "impratio": Setting(1.0, _h("frictional-to-normal impedance ratio (elliptic cone)", "impratio"), float,
                        positive=True),
    "noslip_iterations": Setting(0, _h("noslip post-processing iterations", "noslip"), int, minimum=0),
    "solver": Setting("Newton", "constraint solver", str, choices=("Newton", "CG", "PGS")),
    "warmstart": Setting(False, _h("MuJoCo's solver warm start", "cost"), bool),
    "island": Setting(False, _h("MuJoCo's island discovery", "cost"), bool),
    "tolerance": Setting(1e-8, _h("solver tolerance", "cost"), float, positive=True),
    "iterations": Setting(100, "solver iteration cap", int, positive=True),
    "solref": Setting("auto", _h("rim-floor solref 'timeconst,dampratio' (or '-stiffness,-damping'); auto: "
                                 "1 dt with RK4, else 2 dt", "solref"), str, parse_fn=_solref_or("auto")),
    "solreffriction": Setting("same", _h("solref of the friction directions: same (as solref) or numbers",
                                         "solref"), str, parse_fn=_solref_or("same")),
    "pitch_solref": Setting("same", _h("ball chain: solref of the carrier's pitch constraint: same (as "
                                       "solref) or numbers", "solref"), str, parse_fn=_solref_or("same")),
    "preload": Setting(3e4, _h("N pressing the rim into the floor along the contact normal (0 = off)",
                               "preload"), float, minimum=0.0),
    "solimp": Setting("auto", _h("contact (and pitch constraint) solimp d0,dwidth,width,midpoint,power (missing "
                                 "trailing values at 0.9999,0.9999,0.001,0.5,2); auto: the robot's 0.9999,0.9999, "
                                 f"the bicycle's 0.99,0.99 ({DOC}#the-bicycle)", "solimp"), str,
                      parse_fn=_solimp_or_auto),
    "refsafe": Setting(False, _h("MuJoCo's refsafe flag (timeconst >= 2 dt)", "solref"), bool),
    "condim": Setting(3, _h("contact dimension", "condim"), int, choices=(3, 4, 6)),
    "friction": Setting(5.0, _h("sliding friction coefficient of the pair", "friction"), float, positive=True),
    "rim": Setting("ellipsoid", _h("contact geom: ellipsoid (a knife edge) | cylinder", "rim"), str,
                   choices=("ellipsoid", "cylinder")),
    "rim_halfwidth": Setting(1e-3, _h("half-width of the rim geom, m", "rim"), float, positive=True),
    "rotor": Setting("held", _h("held (armature + speed servo at Omega) | servo (plain speed servo, hinge "
                                "chain only) | free (no motor)", "rotor"), str, choices=("held", "servo", "free")),
    "rotor_kv": Setting(1.0, _h("gain of the plain speed servo (rotor = servo), N m s", "rotor"), float,
                        positive=True),
    "rotor_armature": Setting(1e3, _h("armature of the held rotor's spin joint, kg m^2", "rotor"), float,
                              positive=True),
    "rotor_rate": Setting(10.0, _h("speed servo of the held rotor: kv = rotor_armature * rate, 1/s", "rotor"),
                          float, minimum=0.0),
    "tilt_armature": Setting(1e3, _h("armature of the tilt joint, kg m^2", "motors"), float, positive=True),
    "tilt_omega": Setting(50.0, _h("tilt servo natural frequency, rad/s", "motors"), float, positive=True),
    "carrier_inertia": Setting(1e-9, _h("inertia of the carrier's point mass, kg m^2 (MuJoCo rejects 0)",
                                        "tiny"), float, positive=True),
    "height": Setting("knife", _h("initial centre height: knife (Rw cos q2) | touch (the rim geom just "
                                  "touching)", "tiny"), str, choices=("knife", "touch")),
    "chunk": Setting(0.25, "simulated seconds per rollout call (results do not depend on it)", float,
                     positive=True),
}


def model_options(settings: dict) -> dict:
    """The MJCF options of the effective settings (the one place where settings become MJCF)."""
    s = settings

    def same_or(name):
        return None if s[name] == "same" else s[name]

    return {
        "chain": s["chain"], "timestep": s["dt"], "integrator": s["integrator"], "cone": s["cone"],
        "impratio": s["impratio"], "noslip_iterations": s["noslip_iterations"], "tolerance": s["tolerance"],
        "iterations": s["iterations"], "solver": s["solver"], "refsafe": bool(s["refsafe"]),
        "warmstart": bool(s["warmstart"]), "island": bool(s["island"]),
        "rim": s["rim"], "rim_halfwidth": s["rim_halfwidth"], "condim": s["condim"],
        "friction": s["friction"], "solref": _solref(s), "solreffriction": same_or("solreffriction"),
        "solimp": SOLIMP_DEFAULT if s["solimp"] == "auto" else s["solimp"], "pitch_solref": same_or("pitch_solref"),
        "preload": float(s["preload"]),
        "rotor": s["rotor"], "rotor_kv": s["rotor_kv"],
        "rotor_armature": s["rotor_armature"], "rotor_rate": s["rotor_rate"],
        "tilt_armature": s["tilt_armature"], "tilt_omega": s["tilt_omega"],
        "carrier_inertia": s["carrier_inertia"],
    }


def _solref(s: dict):
    """The contact's solref: auto = 1 dt with RK4, 2 dt otherwise; or the numbers given."""
    if s["solref"] == "auto":
        return (AUTO_TIMECONST.get(s["integrator"], AUTO_TIMECONST_OTHER) * s["dt"], 1.0)
    return s["solref"]


def whipple_options(settings: dict) -> dict:
    """The bicycle's MJCF options of the effective settings (whipple/build.py: OPTIONS)."""
    s = settings
    return {
        "timestep": s["dt"], "integrator": s["integrator"], "cone": s["cone"], "impratio": s["impratio"],
        "noslip_iterations": s["noslip_iterations"], "tolerance": s["tolerance"], "iterations": s["iterations"],
        "solver": s["solver"], "refsafe": bool(s["refsafe"]), "warmstart": bool(s["warmstart"]),
        "island": bool(s["island"]), "rim": s["rim"], "rim_halfwidth": s["rim_halfwidth"], "condim": s["condim"],
        "friction": s["friction"], "solref": _solref(s),
        "solreffriction": None if s["solreffriction"] == "same" else s["solreffriction"],
        "solimp": WHIPPLE_SOLIMP if s["solimp"] == "auto" else s["solimp"],
    }


def check_robot(name: str, scenario, settings: dict) -> None:
    """The robot's cross-setting checks, shared by every MuJoCo flavour (mujoco, mjx, mujoco_warp)."""
    if settings["chain"] == "ball" and settings["rotor"] == "servo" and scenario.params.has_rotor:
        raise SettingsError(f"engine '{name}': rotor = servo needs chain = hinge (in the ball chain the servo's "
                            f"damping acts on the carrier's pitch and RK4 blows up; {DOC}#rotor)")


def build_with(name: str, robot: str, bicycle: str, check=None):
    """A flavour's ``build``: the stepper classes ``robot`` and ``bicycle`` ("module:Class", imported
    on first use so that the engine's package is not imported with the registry) on this engine's
    MJCF options; ``check(scenario, settings)`` adds the flavour's own refusals for the robot."""
    from importlib import import_module

    def load(path: str):
        module, cls = path.split(":")
        return getattr(import_module(module, __package__), cls)

    def build(scenario, settings: dict):
        if getattr(scenario, "model", "gyrover") == "whipple":
            return load(bicycle)(scenario, settings, whipple_options(settings))
        if check is not None:
            check(scenario, settings)
        check_robot(name, scenario, settings)
        return load(robot)(scenario, settings, model_options(settings))

    return build


build = build_with("mujoco", ".gyrover.sim:MujocoStepper", ".whipple.sim:MujocoWhippleStepper")


# how the engine builds the one-wheel robot (joints, rim geometry, motors, rotor): the model's build
# knobs; the rest are the engine's own (EngineSpec.settings / model_settings)
GYROVER_BUILD = ('chain', 'rim', 'rim_halfwidth', 'rotor', 'rotor_kv', 'rotor_armature', 'rotor_rate', 'tilt_armature', 'tilt_omega', 'carrier_inertia', 'pitch_solref', 'preload', 'height')


def split_knobs(settings: dict) -> tuple[dict, dict]:
    """(the engine's own knobs, the robot's build knobs) of a flavour's settings (GYROVER_BUILD)."""
    return ({k: v for k, v in settings.items() if k not in GYROVER_BUILD},
            {k: v for k, v in settings.items() if k in GYROVER_BUILD})


ENGINE_KNOBS, GYROVER_KNOBS = split_knobs(SETTINGS)

# how the engine builds the bicycle (docs/engines/mujoco.md "The bicycle"); the contact's own
# parameters (solref, solimp, friction, condim, cone, ...) are the engine's knobs, shared (solimp
# auto: the bicycle's WHIPPLE_SOLIMP). The two rim knobs have the robot's defaults, so that a
# model-less schema (EngineSpec.schema(), every model's knobs merged) is the same for both.
B = "the-bicycle"
WHIPPLE_KNOBS = {
    "rim": Setting("ellipsoid", _h("both wheels' contact geom: ellipsoid (a knife edge) | cylinder", B), str,
                   choices=("ellipsoid", "cylinder")),
    "rim_halfwidth": Setting(1e-3, _h("half-width of the rim geoms, m", B), float, positive=True),
}


ENGINE = EngineSpec(
    name="mujoco",
    error_source="Its contact model's: frictional contact on a knife-edge rim, first order in the contact time constant, not its integrator's.",
    summary="soft frictional contact of a knife-edge rim (rolling comes from friction, not a constraint)",
    packages=(("mujoco", "mujoco"),),
    knob="dt",
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS, "whipple": WHIPPLE_KNOBS},
    models=("gyrover", "whipple"),
    build=build,
    doc=DOC,
    style={"color": "C1", "linestyle": "--", "marker": "s"},
    sweep=tuple((name, {"integrator": name}, "dt", (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4))
                for name in ("RK4", "implicitfast", "implicit", "Euler")),
    shown=("integrator", "solver", "cone", "rotor"),
    free_rotor=lambda settings: settings.get("rotor") == "free",
    supports=frozenset({"inputs.T1eq", "inputs.T2", "rotor.free", "inputs.T_phi", "inputs.T_delta",
                        "inputs.T_theta"}),
    description_files={
        "models/gyrover/mjcf/gyrowheel.xml": "gyrowheel.engines.mujoco.gyrover.build:robot_xml",
        "models/gyrover/mjcf/scene.xml": "gyrowheel.engines.mujoco.gyrover.build:scene_xml",
        "models/whipple/mjcf/bicycle.xml": "gyrowheel.engines.mujoco.whipple.build:bicycle_xml",
        "models/whipple/mjcf/scene.xml": "gyrowheel.engines.mujoco.whipple.build:scene_xml",
    },
    mapping_roundtrip={"gyrover": "gyrowheel.engines.mujoco.gyrover.mapping:roundtrip_error",
                       "whipple": "gyrowheel.engines.mujoco.whipple.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.mujoco.gyrover.bodies:read_bodies",
            "whipple": "gyrowheel.engines.mujoco.whipple.bodies:read_bodies"},
    batch="gyrowheel.engines.mujoco.batch:c_mujoco",
)

# what every flavour that steps this engine's MJCF elsewhere (mjx, mujoco_warp) shares with it: the
# models, the mapping, the features; its MJCF files are this engine's (description_files here)
FLAVOUR = {
    "knob": "dt", "models": ENGINE.models, "supports": ENGINE.supports, "description_files": {},
    "free_rotor": ENGINE.free_rotor, "mapping_roundtrip": ENGINE.mapping_roundtrip,
}
