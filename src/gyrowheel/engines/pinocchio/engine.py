"""The Pinocchio engine's declaration: settings, build, and ENGINE (docs/engines/pinocchio.md).

Models: the robot (``gyrover/``) and the Whipple bicycle (``whipple/``; docs/engines/pinocchio.md,
"The bicycle"), each a URDF rendered from the scenario's Params, Pinocchio's crba/rnea, the
constraints imposed by projection onto the independent speeds, the engine's own DOP853.
"""

from __future__ import annotations

import math

from ...models.gyrover.scenario import FEATURES
from ...models.whipple.scenario import FEATURES as WHIPPLE_FEATURES
from ...contract import EngineSpec
from ...settings import Setting

__all__ = ["ENGINE", "SETTINGS", "METHODS", "build"]

# method -> SciPy solver class ("dop853" is the engine's own stepping of the same algorithm)
METHODS = {"dop853": "DOP853", "scipy-dop853": "DOP853", "rk45": "RK45", "radau": "Radau", "lsoda": "LSODA"}

_DOC = "docs/engines/pinocchio.md"

SETTINGS = {
    "rtol": Setting(1e-10, f"relative tolerance (study: {_DOC}#convergence-study)", float, positive=True),
    "atol": Setting(1e-12, "absolute tolerance", float, positive=True),
    "method": Setting("dop853", f"integrator: dop853 | scipy-dop853 | rk45 | radau | lsoda ({_DOC}#integrator)",
                      str, choices=tuple(METHODS)),
    "max_step": Setting(math.inf, "largest step, s", float, positive=True, finite=False),
    "path": Setting("kinematic", f"how S(q) and Sdot u are obtained: kinematic | jacobian "
                    f"({_DOC}#s-and-sdot-two-paths-setting-path)", str, choices=("kinematic", "jacobian")),
    "diagnostics": Setting(True, f"per-row Pinocchio diagnostics ({_DOC}#diagnostics)", bool),
}


def build(scenario, settings: dict):
    if getattr(scenario, "model", "gyrover") == "whipple":
        from .whipple.sim import WhippleStepper

        return WhippleStepper(scenario, settings, METHODS[settings["method"]])
    from .gyrover.sim import PinocchioStepper

    return PinocchioStepper(scenario, settings, METHODS[settings["method"]])


# how the engine builds the one-wheel robot (joints, rim geometry, motors, rotor): the model's build
# knobs; the rest are the engine's own (EngineSpec.settings / model_settings)
GYROVER_BUILD = ('path',)
ENGINE_KNOBS = {k: v for k, v in SETTINGS.items() if k not in GYROVER_BUILD}
GYROVER_KNOBS = {k: v for k, v in SETTINGS.items() if k in GYROVER_BUILD}


ENGINE = EngineSpec(
    name="pinocchio",
    error_source="A constraint engine (Lagrange, the rolling constraints projected onto the independent speeds: the paper's Eq. 18-20 for the robot, the same projection for the bicycle): it agrees with the reference to the integrator's tolerance.",
    summary="minimal-coordinate chain (Pinocchio crba/rnea), rolling imposed by projection onto u",
    packages=(("pin", "pinocchio"),),
    knob="rtol",
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS},  # the bicycle has no build knob of its own
    models=("gyrover", "whipple"),
    build=build,
    doc=_DOC,
    style={"color": "C3", "linestyle": ":", "marker": "x"},
    sweep=(("dop853", {}, "rtol", (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)),),
    shown=("method",),
    free_rotor=lambda settings: False,  # the rotor speed is prescribed (a joint rate)
    supports=(frozenset(FEATURES) - {"rotor.free"}) | frozenset(WHIPPLE_FEATURES),
    description_files={"models/gyrover/urdf/gyrowheel_pinocchio.urdf": "gyrowheel.engines.pinocchio.gyrover.build:urdf",
                       "models/whipple/urdf/bicycle_pinocchio.urdf": "gyrowheel.engines.pinocchio.whipple.build:urdf"},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.pinocchio.gyrover.mapping:roundtrip_error",
                       "whipple": "gyrowheel.engines.pinocchio.whipple.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.pinocchio.gyrover.bodies:read_bodies",
            "whipple": "gyrowheel.engines.pinocchio.whipple.bodies:read_bodies"},
)
