"""The analytic reference as an engine: Kane's equations, compiled, integrated by DOP853."""

from __future__ import annotations

import math

from ..contract import EngineSpec, SettingsError, load_ref
from ..settings import Setting

__all__ = ["ENGINE", "SETTINGS", "REFERENCE_SETTINGS"]

SETTINGS = {
    "method": Setting("dop853", "integrator: dop853 (error control), dop853-fixed or rk4 (fixed step h)",
                      str, choices=("dop853", "dop853-fixed", "rk4")),
    # lower bounds: below them the compiled loop's steps reach t + h == t and never return
    # (found by tests/test_fuzz_commands.py); the reference itself runs at 1e-12
    "rtol": Setting(1e-10, "relative tolerance (dop853), >= 1e-15; the error scales with it down to ~1e-11 "
                    "(docs/kane.md)", float, minimum=1e-15),
    "atol": Setting(1e-12, "absolute tolerance (dop853), >= 1e-15, below rtol times every state component of "
                    "the built-ins (docs/kane.md)", float, minimum=1e-15),
    "h": Setting(None, "fixed step, s (dop853-fixed, rk4), >= 1e-9", float, minimum=1e-9),
    "max_step": Setting(math.inf, "largest step, s (dop853), >= 1e-9", float, minimum=1e-9, finite=False),
}

# the tight reference every comparison is judged against (docs/kane.md: the error floor is ~1e-11)
REFERENCE_SETTINGS = {"rtol": 1e-12, "atol": 1e-12}


def build(scenario, settings: dict):
    """The scenario's model's reference stepper (``ModelSpec.reference``)."""
    if settings["method"] != "dop853" and settings["h"] is None:
        raise SettingsError(f"engine 'kane': method {settings['method']!r} needs the fixed step h")
    return load_ref(scenario.spec.reference)(scenario, settings)


def _supports() -> frozenset:
    """Every feature of every model, less the ones only a setting of another engine gives."""
    from .. import models

    return frozenset(f for m in models.names() for f in models.get(m).feature_names) - {"rotor.free"}


def _models() -> tuple:
    from .. import models

    return tuple(m for m in models.names() if models.get(m).reference)


ENGINE = EngineSpec(
    name="kane",
    error_source="The reference's own equations at its default rtol 1e-10: it agrees with the rtol 1e-12 reference to the integrator's tolerance (a self-check, not a verdict on another engine).",
    summary="nonholonomic constraints, Kane's method (the reference)",
    packages=(("numba", "numba"),),
    knob="rtol",
    settings=SETTINGS,
    build=build,
    doc="docs/kane.md",
    style={"color": "black", "linestyle": "-", "marker": "o", "zorder": 5},
    sweep=(("dop853", {}, "rtol", (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)),),
    shown=("method",),
    supports=_supports(),
    models=_models(),
    reference=True,
)
