"""DART (dartpy) as an engine: a skeleton whose carrier is the lean frame B (a translational and a
universal joint), a thin contact cylinder on a ground plane, DART's velocity-level boxed-LCP
contact with Coulomb friction (a friction pyramid), semi-implicit Euler.

The Whipple bicycle (model ``whipple``): ``whipple/`` (a skeleton on a translational joint and
Meijaard's yaw, roll, pitch revolutes, the front frame on the steering head, two thin contact
cylinders on the same ground plane, the same settings; docs/engines/dart.md "The bicycle").

The model, the settings study and the accuracy tables: docs/engines/dart.md. Every default below
is the one chosen by bench/dart_study.py (the reason for each is in the doc's "Settings"); the
bicycle's by bench/dart_whipple_study.py (the doc's "The bicycle").

This module does not import dartpy: ``gyrover/sim.py`` does, when a stepper is built.
"""

from __future__ import annotations

from ...contract import EngineError, EngineSpec
from ...models.gyrover.scenario import FEATURES
from ...models.whipple.scenario import FEATURES as WHIPPLE_FEATURES
from ...settings import Setting
from .gyrover.build import DEFAULT_HALF_HEIGHT, DETECTORS
from .whipple.build import WHIPPLE_HALF_HEIGHT


__all__ = ["ENGINE", "SETTINGS", "build"]

_DOC = "docs/engines/dart.md"


def _see(what: str) -> str:
    return f"{what} ({_DOC}#settings)"


SETTINGS = {
    "dt": Setting(1e-4, _see("time step, s"), float, positive=True),
    "collision": Setting("fcl", _see("collision detector: fcl (primitive shapes), dart, bullet or ode"), str,
                         choices=DETECTORS),
    "lcp": Setting("dantzig", _see("boxed LCP solver of the contact: dantzig (PGS as DART's fallback) or pgs"), str,
                   choices=("dantzig", "pgs")),
    "pgs_iterations": Setting(30, _see("PGS iterations (lcp = pgs)"), int, positive=True),
    "split_impulse": Setting(False, _see("DART's split impulse (position correction apart from the velocities)"),
                             bool),
    "friction": Setting(10.0, _see("Coulomb friction coefficient of wheel and ground (DART takes the smaller; "
                                   "the falling disk needs > 1)"), float,
                        minimum=0.0),
    "restitution": Setting(0.0, _see("restitution of wheel and ground"), float, minimum=0.0),
}

# how the engine builds the one-wheel robot: the model's build knobs (EngineSpec.model_settings)
GYROVER_KNOBS = {
    "half_height": Setting(DEFAULT_HALF_HEIGHT, _see("half-height of the contact cylinder, m"), float, positive=True),
    "rim_offset": Setting(0.0, _see("contact cylinder radius - Rw, m"), float),
    "rotor": Setting("motor", _see("rotor spin: motor (a VELOCITY actuator holding Omega) or free (T + V "
                                   "conserved)"), str, choices=("motor", "free")),
}


# how the engine builds the bicycle (docs/engines/dart.md "The bicycle"): the rims' cylinders, the
# robot's knobs by name; the half-height's default is the bicycle's own (the band's edge is the
# bicycle's largest error, linear in it: 25x thinner than the robot's), rim_offset the robot's
# Setting. model_settings lists the robot last, so that a model-less schema (every model's knobs
# merged) keeps the robot's default. The robot's rotor is refused in a bicycle run as unknown.
WHIPPLE_KNOBS = {
    "half_height": Setting(WHIPPLE_HALF_HEIGHT, "half-height of both rims' contact cylinders, m "
                           "(docs/engines/dart.md#the-bicycle)", float, positive=True),
    "rim_offset": GYROVER_KNOBS["rim_offset"],
}


def build(scenario, settings: dict):
    """The stepper for ``scenario``; ``settings`` resolved and checked (EngineSpec.make)."""
    s = settings
    if getattr(scenario, "model", "gyrover") == "whipple":
        return _build_whipple(scenario, s)
    Rc = scenario.params.Rw + s["rim_offset"]
    if Rc <= 2.0 * s["half_height"]:
        raise EngineError(f"engine 'dart': the contact cylinder's radius Rw + rim_offset = {Rc:g} m is not above its "
                          f"height 2 half_height = {2.0 * s['half_height']:g} m; give a thinner rim")
    if s["collision"] == "dart" and s["half_height"] <= 0.0:
        raise EngineError("engine 'dart': half_height must be positive")
    from .gyrover.sim import DartStepper

    return DartStepper(scenario, s)


def _build_whipple(scenario, s: dict):
    """The bicycle's stepper (whipple/sim.py)."""
    small = min(scenario.params.rR, scenario.params.rF) + s["rim_offset"]
    if small <= 2.0 * s["half_height"]:
        raise EngineError(f"engine 'dart': a rim of radius {small:g} m (params.rR, params.rF plus rim_offset) is not "
                          f"above its height 2 half_height = {2.0 * s['half_height']:g} m; give a thinner rim")
    from .whipple.sim import DartWhippleStepper

    return DartWhippleStepper(scenario, s)


ENGINE = EngineSpec(
    name="dart",
    error_source="Its contact model's: a velocity-level LCP contact (no compliance, a first-order position correction), semi-implicit Euler with explicit gyroscopic terms (docs/engines/dart.md). On the bicycle, with 1 um rims, the time step's first-order error; the rims' band edge adds an error linear in their half-height.",
    summary="contact: a thin cylinder on a plane, DART's velocity-level boxed LCP with friction (no constraint)",
    packages=(("dartpy", "dartpy"),),
    knob="dt",
    settings=SETTINGS,
    model_settings={"whipple": WHIPPLE_KNOBS, "gyrover": GYROVER_KNOBS},
    models=("gyrover", "whipple"),
    build=build,
    doc=_DOC,
    style={"color": "C9", "linestyle": (0, (3, 1, 1, 1)), "marker": "P"},
    sweep=(("default", {}, "dt", (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)),),
    shown=("collision", "lcp"),
    free_rotor=lambda settings: settings.get("rotor") == "free",
    supports=frozenset(FEATURES) | frozenset(WHIPPLE_FEATURES),
    description_files={},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.dart.gyrover.mapping:roundtrip_error",
                       "whipple": "gyrowheel.engines.dart.whipple.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.dart.gyrover.bodies:read_bodies",
            "whipple": "gyrowheel.engines.dart.whipple.bodies:read_bodies"},
)
