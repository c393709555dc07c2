"""The Exudyn engine's declaration: settings, build, and what the harness needs to know.

Models: the robot (``gyrover/``) and the Whipple bicycle (``whipple/``), each built in Python
from the scenario's Params (there is no model file): ``build.py``; state conversion:
``mapping.py``; the stepper: ``sim.py``; the masses read back: ``bodies.py``. Integration:
Exudyn's implicit trapezoidal rule with index-2 constraints (Newmark beta 1/4, gamma 1/2), fixed
steps. Why each default is what it is: docs/engines/exudyn.md (the study, bench/exudyn_study.py;
the bicycle's: its section "The bicycle", tests/test_engine_exudyn_whipple.py).
"""

from __future__ import annotations

from ...models.gyrover.scenario import FEATURES
from ...models.whipple.scenario import FEATURES as WHIPPLE_FEATURES
from ...contract import EngineError, EngineSpec
from ...settings import Setting

__all__ = ["ENGINE", "SETTINGS", "IMPLICIT", "EXPLICIT"]

IMPLICIT = ("trapezoidal_index2", "generalized_alpha", "newmark_index2")
# explicit solvers: accepted by name only to be refused with the reason (build())
EXPLICIT = ("explicit_euler", "explicit_midpoint", "rk33", "rk44", "rk67", "ode23", "dopri5", "dverk6",
            "velocity_verlet")

DOC = "docs/engines/exudyn.md"

SETTINGS = {
    "dt": Setting(1e-3, f"time step h, s: ceil(duration/dt) equal steps; error ~ h^2 (study: {DOC}#settings)",
                  float, positive=True),
    "integrator": Setting("trapezoidal_index2", f"Exudyn solver: trapezoidal_index2 | generalized_alpha | "
                          f"newmark_index2; explicit solvers are refused ({DOC}#solver)", str,
                          choices=IMPLICIT + EXPLICIT),
    "spectral_radius": Setting(0.9, f"generalized_alpha: spectral radius at infinity, (0, 1] ({DOC}#solver)",
                               float, positive=True, maximum=1.0),
    "newmark_beta": Setting(0.25, f"newmark_index2: beta (0.25 = trapezoidal; {DOC}#solver)", float,
                            positive=True),
    "newmark_gamma": Setting(0.5, f"newmark_index2: gamma, >= 0.5 (0.5 = second order; {DOC}#solver)", float,
                             minimum=0.5),
    "newton_rtol": Setting(1e-10, f"Newton relative tolerance (study: {DOC}#newton)", float, positive=True),
    "newton_atol": Setting(1e-10, f"Newton absolute tolerance, residual norm ({DOC}#newton)", float,
                           positive=True),
    "newton_max_iterations": Setting(25, "Newton iterations per step before the step fails", int, minimum=1),
    "modified_newton": Setting(True, f"modified Newton (Jacobian kept while it converges) ({DOC}#newton)", bool),
    "adaptive_step": Setting(False, f"let Exudyn shorten a step whose Newton iteration fails ({DOC}#settings)",
                             bool),
    "rotor": Setting("held", "held: the rotor held at Omega relative to the gimbal | free: no motor",
                     str, choices=("held", "free")),
    "root": Setting("centre", f"where the tree is rooted: centre | contact ({DOC}#where-the-tree-is-rooted)",
                    str, choices=("centre", "contact")),
    "diagnostics": Setting(True, f"record Exudyn's link outputs for the residual, slip, penetration and "
                           f"engine_energy ({DOC}#settings)", bool),
    "residual_limit": Setting(1e-4, f"stop with reason 'error' above this contact-point speed, m/s "
                              f"({DOC}#pitfalls-and-how-they-are-guarded)", float, positive=True),
    "chunk": Setting(0.25, f"simulated seconds per Exudyn SolveSteps call; results do not depend on it "
                     f"({DOC}#settings)", float, positive=True),
}


def build(scenario, settings: dict):
    """An :class:`~.sim.ExudynStepper` of ``scenario`` (settings resolved and checked)."""
    integ = settings["integrator"]
    if integ in EXPLICIT:
        raise EngineError(
            f"engine 'exudyn': integrator {integ!r} is explicit: Exudyn's explicit solvers reject the "
            f"rolling joint, or, with constraints not eliminated, silently ignore it (the wheel falls "
            f"through the ground while reporting success); use {', '.join(IMPLICIT)}")
    if getattr(scenario, "model", "gyrover") == "whipple":
        from .whipple.sim import WhippleStepper

        return WhippleStepper(scenario, settings)
    from .gyrover.sim import ExudynStepper

    return ExudynStepper(scenario, settings)


# how the engine builds the one-wheel robot (joints, rim geometry, motors, rotor): the model's build
# knobs; the rest are the engine's own (EngineSpec.settings / model_settings)
GYROVER_BUILD = ('rotor', 'root')
ENGINE_KNOBS = {k: v for k, v in SETTINGS.items() if k not in GYROVER_BUILD}
GYROVER_KNOBS = {k: v for k, v in SETTINGS.items() if k in GYROVER_BUILD}
# how the engine builds the bicycle: where its tree is rooted, and its Newton Jacobian (the stale one
# costs the bicycle 3x the iterations; the robot's stepper keeps Exudyn's default) (docs/engines/exudyn.md#the-bicycle)
WHIPPLE_KNOBS = {
    "root": Setting("contact", f"bicycle: where the tree is rooted: contact (x, y of the rear contact; the rear "
                    f"wheel's height exact) | centre (the rear wheel centre) ({DOC}#the-bicycle)", str,
                    choices=("contact", "centre")),
    "newton_jacobian": Setting("per_step", f"bicycle, modified Newton: per_step (a new Jacobian at the start of "
                               f"every step) | kept (Exudyn's default: kept while Newton contracts) "
                               f"({DOC}#the-bicycle)", str, choices=("per_step", "kept")),
}


ENGINE = EngineSpec(
    name="exudyn",
    error_source="Exact rolling constraints (ObjectJointRollingDisc); its error is its trapezoidal rule's, O(h^2) (the same rule on the Kane equations gives the same numbers).",
    summary="kinematic tree in minimal coordinates on an ObjectJointRollingDisc (velocity-level rolling "
            "constraint), implicit trapezoidal rule at index 2",
    packages=(("exudyn", "exudyn"),),
    knob="dt",
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS, "whipple": WHIPPLE_KNOBS},
    build=build,
    doc=DOC,
    style={"color": "C4", "linestyle": (0, (5, 1, 1, 1)), "marker": "d"},
    sweep=(("default", {}, "dt", (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4)),),
    shown=("integrator", "rotor"),
    free_rotor=lambda settings: settings.get("rotor") == "free",  # the bicycle has no rotor
    supports=frozenset(FEATURES) | frozenset(WHIPPLE_FEATURES),
    models=("gyrover", "whipple"),
    description_files={},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.exudyn.gyrover.mapping:roundtrip_error",
                       "whipple": "gyrowheel.engines.exudyn.whipple.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.exudyn.gyrover.bodies:read_bodies",
            "whipple": "gyrowheel.engines.exudyn.whipple.bodies:read_bodies"},
)
