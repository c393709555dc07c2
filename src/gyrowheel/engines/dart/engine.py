"""DART (dartpy) as an engine: a skeleton whose carrier is the lean frame B (a translational and a
universal joint), a thin contact cylinder on a ground plane, DART's velocity-level boxed-LCP
contact with Coulomb friction (a friction pyramid), semi-implicit Euler.

The model, the settings study and the accuracy tables: docs/engines/dart.md. Every default below
is the one chosen by bench/dart_study.py (the reason for each is in the doc's "Settings").

This module does not import dartpy: ``gyrover/sim.py`` does, when a stepper is built.
"""

from __future__ import annotations

from ...contract import EngineError, EngineSpec
from ...models.gyrover.scenario import FEATURES
from ...settings import Setting
from .gyrover.build import DEFAULT_HALF_HEIGHT, DETECTORS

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


def build(scenario, settings: dict):
    """The stepper for ``scenario``; ``settings`` resolved and checked (EngineSpec.make)."""
    s = settings
    Rc = scenario.params.Rw + s["rim_offset"]
    if Rc <= 2.0 * s["half_height"]:
        raise EngineError(f"engine 'dart': the contact cylinder's radius Rw + rim_offset = {Rc:g} m is not above its "
                          f"height 2 half_height = {2.0 * s['half_height']:g} m; give a thinner rim")
    if s["collision"] == "dart" and s["half_height"] <= 0.0:
        raise EngineError("engine 'dart': half_height must be positive")
    from .gyrover.sim import DartStepper

    return DartStepper(scenario, s)


ENGINE = EngineSpec(
    name="dart",
    error_source="Its contact model's: a velocity-level LCP contact (no compliance, a first-order position correction), semi-implicit Euler with explicit gyroscopic terms (docs/engines/dart.md).",
    summary="contact: a thin cylinder on a plane, DART's velocity-level boxed LCP with friction (no constraint)",
    packages=(("dartpy", "dartpy"),),
    knob="dt",
    settings=SETTINGS,
    model_settings={"gyrover": GYROVER_KNOBS},
    models=("gyrover",),
    build=build,
    doc=_DOC,
    style={"color": "C9", "linestyle": (0, (3, 1, 1, 1)), "marker": "P"},
    sweep=(("default", {}, "dt", (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)),),
    shown=("collision", "lcp"),
    free_rotor=lambda settings: settings.get("rotor") == "free",
    supports=frozenset(FEATURES),
    description_files={},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.dart.gyrover.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.dart.gyrover.bodies:read_bodies"},
)
