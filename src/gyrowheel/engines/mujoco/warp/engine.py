"""MuJoCo Warp engine: the ``mujoco`` engine's models (the same MJCF, compiled by C MuJoCo from the
model's parameters), stepped by MuJoCo Warp (``mujoco_warp.step``) on a Warp device: a CUDA GPU
where there is one, else Warp's CPU device. Same settings as ``mujoco`` (the integrators and
solvers MuJoCo Warp has), plus ``device``. Everything on the device is float32.

The study (docs/engines/mujoco_warp.md, bench/mujoco_warp_study.py): its difference from C MuJoCo
on the same model and integrator, step by step, and against the reference.
"""

from __future__ import annotations

from ....contract import EngineSpec
from ....settings import Setting
from .. import engine as mj

__all__ = ["ENGINE", "SETTINGS", "INTEGRATORS"]

DOC = "docs/engines/mujoco_warp.md"
# MuJoCo Warp 4.0's integrators and solvers (mujoco_warp.IntegratorType, SolverType) for these
# models; no PGS (the engine's "discrete" is C MuJoCo's; refused here)
INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler")


def _h(text: str, anchor: str) -> str:
    return f"{text} (study: {DOC}#{anchor})"


SETTINGS = {
    **mj.SETTINGS,
    "integrator": Setting("RK4", _h("MuJoCo Warp integrator", "integrators"), str, choices=INTEGRATORS),
    "solver": Setting("Newton", "constraint solver", str, choices=("Newton", "CG")),
    "device": Setting("auto", _h("Warp device: auto (a CUDA GPU when Warp finds one, else the CPU) | cpu | cuda",
                                 "device"), str, choices=("auto", "cpu", "cuda")),
}
ENGINE_KNOBS, GYROVER_KNOBS = mj.split_knobs(SETTINGS)


def _import(module: str):
    from .rollout import quiet_import

    return quiet_import(module)


build = mj.build_with("mujoco_warp", ".warp.gyrover.sim:WarpStepper", ".warp.whipple.sim:WarpWhippleStepper")


ENGINE = EngineSpec(
    **mj.FLAVOUR,
    name="mujoco_warp",
    error_source="MuJoCo's contact model (a knife-edge rim's soft frictional contact, first order in the contact "
                 "time constant) in float32 arithmetic.",
    summary="MuJoCo Warp (float32, on a Warp device): the mujoco engine's model and soft frictional contact",
    packages=(("mujoco-warp", "mujoco_warp"), ("warp-lang", "warp"), ("mujoco", "mujoco")),
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS, "whipple": mj.WHIPPLE_KNOBS},
    build=build,
    doc=DOC,
    style={"color": "C8", "linestyle": (0, (5, 1)), "marker": "P"},
    sweep=tuple((name, {"integrator": name}, "dt", (2e-3, 1e-3, 5e-4)) for name in INTEGRATORS),
    shown=("integrator", "solver", "device"),
    bodies={"gyrover": "gyrowheel.engines.mujoco.warp.bodies:gyrover",
            "whipple": "gyrowheel.engines.mujoco.warp.bodies:whipple"},
    precision="float32",
    importer=_import,
    in_default_set=False,
    batch="gyrowheel.engines.mujoco.batch:warp",
)
