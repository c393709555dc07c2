"""MuJoCo MJX engine: the ``mujoco`` engine's models (the same MJCF, compiled by C MuJoCo from the
model's parameters), put into JAX (``mujoco.mjx.put_model``) and stepped by MJX's forward pass and
integrators, one jitted ``jax.lax.scan`` per chunk of steps, on JAX's CPU backend here. Same
settings as ``mujoco`` (the integrators and solvers MJX has), plus ``precision`` (float64 through
JAX's x64 mode, scoped to the run's MJX calls with ``jax.enable_x64``; or float32). The robot's
``preload`` defaults to 0: MJX has no body transmission, and a preload is refused in one line.

The study (docs/engines/mjx.md, bench/mjx_study.py): its difference from C MuJoCo on the same
model and integrator, step by step and per precision, and against the reference.
"""

from __future__ import annotations

from ....contract import EngineSpec, SettingsError
from ....settings import Setting
from .. import engine as mj

__all__ = ["ENGINE", "SETTINGS", "INTEGRATORS"]

DOC = "docs/engines/mjx.md"
# MJX 3.17's integrators (mjx IntegratorType: its `implicit` is implicitfast; DISCRETE is in the enum
# but mjx.step does not integrate it) and solvers (CG, Newton) for these models
INTEGRATORS = ("RK4", "implicitfast", "Euler")


def _h(text: str, anchor: str) -> str:
    return f"{text} (study: {DOC}#{anchor})"


SETTINGS = {
    **mj.SETTINGS,
    "integrator": Setting("RK4", _h("MJX integrator", "settings"), str, choices=INTEGRATORS),
    "solver": Setting("Newton", "constraint solver", str, choices=("Newton", "CG")),
    "preload": Setting(0.0, _h("N pressing the rim into the floor: MJX has no body transmission, only 0",
                               "what-mjx-cannot-take"), float, minimum=0.0),
    "precision": Setting("float64", _h("float64 (JAX's x64 mode, scoped to the run) | float32", "precision"), str,
                         choices=("float64", "float32")),
}
ENGINE_KNOBS, GYROVER_KNOBS = mj.split_knobs(SETTINGS)


def _no_preload(scenario, settings: dict) -> None:
    if settings["preload"] > 0:
        raise SettingsError("engine 'mjx': preload must be 0 (MJX 3.17 has no body transmission, which the "
                            f"mujoco engine's preload actuator is; {DOC}#what-mjx-cannot-take)")


build = mj.build_with("mjx", ".mjx.gyrover.sim:MjxStepper", ".mjx.whipple.sim:MjxWhippleStepper", check=_no_preload)


ENGINE = EngineSpec(
    **mj.FLAVOUR,
    name="mjx",
    error_source="MuJoCo's contact model (a knife-edge rim's soft frictional contact, first order in the contact "
                 "time constant), here without the preload MJX cannot carry.",
    summary="MuJoCo MJX (JAX, float64 or float32): the mujoco engine's model and soft frictional contact, "
            "no preload",
    packages=(("mujoco-mjx", "mujoco.mjx"), ("jax", "jax"), ("mujoco", "mujoco")),
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS, "whipple": mj.WHIPPLE_KNOBS},
    build=build,
    doc=DOC,
    style={"color": "C9", "linestyle": (0, (3, 1, 1, 1)), "marker": "X"},
    sweep=tuple((name, {"integrator": name}, "dt", (2e-3, 1e-3, 5e-4)) for name in INTEGRATORS),
    shown=("integrator", "solver", "precision"),
    bodies={"gyrover": "gyrowheel.engines.mujoco.mjx.bodies:gyrover",
            "whipple": "gyrowheel.engines.mujoco.mjx.bodies:whipple"},
    precision="float64",
    in_default_set=False,
    batch="gyrowheel.engines.mujoco.batch:mjx",
)
