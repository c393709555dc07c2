"""Newton (NVIDIA's GPU physics engine on Warp) as an engine: the robot built with Newton's own
``ModelBuilder`` (a D6 root joint whose link is the lean frame B, the wheel on a revolute, the
rotor on a two-axis D6 gimbal; ``gyrover/build.py``), a thin contact rim on Newton's ground plane,
stepped by one of Newton's solvers (the setting ``solver``): its MuJoCo-based solver (MuJoCo
Warp, or C MuJoCo), Featherstone (reduced coordinates, penalty contact), XPBD or the
semi-implicit one (maximal coordinates). On a Warp device: a CUDA GPU where Warp finds one, else
Warp's CPU device; everything on the device is float32.

The model, the study of each solver (which hold a rolling contact at all, with what slip and
sink) and the accuracy: docs/engines/newton.md, bench/newton_study.py. Every default below is the
one the study chose (the doc's "Settings" says why).

This module does not import newton or warp: ``gyrover/sim.py`` does, when a stepper is built.
"""

from __future__ import annotations

from ...contract import EngineError, EngineSpec, EngineUnavailable, SettingsError
from ...models.gyrover.scenario import FEATURES
from ...settings import Setting
from .gyrover.build import DEFAULT_HALF_WIDTH, PLACEHOLDER_INERTIA, RIMS

__all__ = ["ENGINE", "SETTINGS", "SOLVERS", "build"]

_DOC = "docs/engines/newton.md"
SOLVERS = ("mujoco", "featherstone", "xpbd", "semi_implicit")


def _see(what: str, anchor: str = "settings") -> str:
    return f"{what} ({_DOC}#{anchor})"


SETTINGS = {
    "solver": Setting("mujoco", _see("Newton solver: mujoco (SolverMuJoCo) | featherstone | xpbd | semi_implicit",
                                     "solvers"), str, choices=SOLVERS),
    "dt": Setting(1e-3, _see("time step, s"), float, positive=True),
    "device": Setting("auto", _see("Warp device: auto (a CUDA GPU when Warp finds one, else the CPU) | cpu | cuda",
                                   "cost"), str, choices=("auto", "cpu", "cuda")),
    "friction": Setting(1.0, _see("Coulomb friction coefficient of rim and ground"), float, minimum=0.0),
    "ke": Setting(1e6, _see("contact stiffness, N/m: the penalty law (featherstone, semi_implicit); with kd "
                            "MuJoCo's solref (timeconst 2/kd, dampratio kd/(2 sqrt ke))"), float, positive=True),
    "kd": Setting(1e3, _see("contact damping, N s/m (featherstone, semi_implicit; mujoco: with ke, above)"), float,
                  minimum=0.0),
    "kf": Setting(1e3, _see("contact friction gain, N s/m (featherstone, semi_implicit: viscous friction "
                            "below the Coulomb bound)"), float, minimum=0.0),
    "iterations": Setting(100, _see("solver iterations (mujoco: Newton-solver cap; xpbd: XPBD iterations)"), int,
                          positive=True),
    "mujoco_backend": Setting("auto", _see("solver = mujoco: auto (warp on a CUDA device, cpu on the CPU) | warp "
                                           "(MuJoCo Warp) | cpu (C MuJoCo, Newton's use_mujoco_cpu)", "cost"), str,
                              choices=("auto", "warp", "cpu")),
    "mujoco_contacts": Setting("mujoco", _see("solver = mujoco: the collision detector: mujoco (MuJoCo's own) | "
                                              "newton (Newton's CollisionPipeline; warp backend only)"), str,
                               choices=("mujoco", "newton")),
    "mujoco_integrator": Setting("implicitfast", _see("solver = mujoco: MuJoCo integrator"), str,
                                 choices=("implicitfast", "euler", "implicit", "rk4")),
    "mujoco_cone": Setting("elliptic", _see("solver = mujoco: friction cone"), str,
                           choices=("elliptic", "pyramidal")),
    "joint_ke": Setting(1e4, _see("solver = semi_implicit: joint attachment stiffness"), float, positive=True),
    "joint_kd": Setting(1e2, _see("solver = semi_implicit: joint attachment damping"), float, minimum=0.0),
}

# how the engine builds the robot (EngineSpec.model_settings)
GYROVER_KNOBS = {
    "rim": Setting("ellipsoid", _see("contact rim: ellipsoid (Rw, Rw, half_width) | cylinder (half-height "
                                     "half_width)", "rim"), str, choices=RIMS),
    "half_width": Setting(DEFAULT_HALF_WIDTH, _see("the rim's half-width along the axle, m", "rim"), float,
                          positive=True),
    "rim_offset": Setting(0.0, _see("rim radius - Rw, m", "rim"), float),
    "rotor": Setting("motor", _see("rotor spin: motor (a velocity drive holding Omega) or free (T + V conserved)",
                                   "rotor"), str, choices=("motor", "free")),
    "rotor_kd": Setting(10.0, _see("the rotor's velocity drive gain, N m s", "rotor"), float, positive=True),
    "tilt_ke": Setting(1e4, _see("the tilt's PD drive stiffness onto q7(t), N m", "rotor"), float, positive=True),
    "placeholder_inertia": Setting(PLACEHOLDER_INERTIA, _see("kg m^2 per axis on the carrier (and the bare disk's "
                                                             "rotor) for mujoco, xpbd, semi_implicit (featherstone: 0)",
                                                             "solvers"), float, positive=True),
    "tilt_kd": Setting(1e2, _see("the tilt's PD drive damping onto q7dot(t), N m s", "rotor"), float, minimum=0.0),
}


def build(scenario, settings: dict):
    """The stepper for ``scenario``; ``settings`` resolved and checked (EngineSpec.make)."""
    s = settings
    R = scenario.params.Rw + s["rim_offset"]
    if R <= 2.0 * s["half_width"]:
        raise EngineError(f"engine 'newton': the rim's radius Rw + rim_offset = {R:g} m is not above its width "
                          f"2 half_width = {2.0 * s['half_width']:g} m; give a thinner rim")
    if s["solver"] == "mujoco" and s["mujoco_backend"] == "cpu" and s["mujoco_contacts"] == "newton":
        raise SettingsError("engine 'newton': mujoco_contacts = newton needs mujoco_backend = warp (Newton's "
                            "SolverMuJoCo with C MuJoCo collides with MuJoCo's own detector)")
    if s["solver"] == "mujoco":
        _need_mujoco()
    from .gyrover.sim import NewtonStepper

    return NewtonStepper(scenario, s)


def _need_mujoco() -> None:
    """Newton's SolverMuJoCo imports mujoco and mujoco_warp (either backend); the newton
    distribution does not require them: a missing one is one line naming what to install."""
    import importlib.util

    missing = [d for d, m in (("mujoco", "mujoco"), ("mujoco-warp", "mujoco_warp"))
               if importlib.util.find_spec(m) is None]
    if missing:
        raise EngineUnavailable(f"engine 'newton': solver = mujoco needs the Python package(s) {', '.join(missing)}: "
                                f"pip install {' '.join(missing)} (or solver = featherstone)")


def _import(module: str):
    """Import ``module`` with Warp initialised quietly first (EngineSpec.importer): no banner, no
    per-kernel lines, no native line about a missing CUDA driver."""
    import importlib

    try:
        import warp as wp
    except ModuleNotFoundError:
        return importlib.import_module(module)
    if not _INITIALISED:
        from ..console import quiet

        wp.config.log_level = wp.LOG_WARNING
        wp.config.quiet = True
        quiet(wp.init)
        _INITIALISED.append(True)
    return importlib.import_module(module)


_INITIALISED: list = []


ENGINE = EngineSpec(
    name="newton",
    error_source="The solver's contact model (MuJoCo's soft constraint, Featherstone's and the semi-implicit "
                 "solver's penalty springs, XPBD's position projection) on a thin rim, in float32 "
                 "arithmetic (docs/engines/newton.md).",
    summary="Newton (float32, on a Warp device): a thin rim on a plane, one of Newton's solvers (MuJoCo, "
            "Featherstone, XPBD, semi-implicit)",
    packages=(("newton", "newton"), ("warp-lang", "warp")),
    knob="dt",
    settings=SETTINGS,
    model_settings={"gyrover": GYROVER_KNOBS},
    models=("gyrover",),
    build=build,
    doc=_DOC,
    style={"color": "C7", "linestyle": (0, (1, 1)), "marker": "h"},
    sweep=(("default", {}, "dt", (1e-3, 5e-4, 2.5e-4)),),
    shown=("solver", "rim"),
    free_rotor=lambda settings: settings.get("rotor") == "free",
    supports=frozenset(FEATURES),
    description_files={},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.newton.gyrover.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.newton.gyrover.bodies:read_bodies"},
    precision="float32",
    importer=_import,
    in_default_set=False,
)
