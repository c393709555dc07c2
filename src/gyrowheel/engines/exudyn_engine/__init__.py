"""Exudyn engine: the robot as one ObjectKinematicTree rolling on an ObjectJointRollingDisc.

Model: ``model.py`` (built in Python from the scenario's Params: there is no model file);
state conversion: ``mapping.py``. Integration: Exudyn's implicit trapezoidal rule with index-2
constraints (Newmark beta 1/4, gamma 1/2), fixed steps. Why each default is what it is:
docs/engines/exudyn.md (the convergence study, bench/exudyn_study.py).
"""

from __future__ import annotations

from ...provenance import package_version
from ..base import EngineError, EngineUnavailable, Setting, SettingsError, check_settings

NAME = "exudyn"
PACKAGES = ("exudyn",)
KNOB = "dt"

_INTEGRATORS = ("trapezoidal_index2", "generalized_alpha", "newmark_index2",
                # explicit solvers: accepted by name only to be refused with the reason (build())
                "explicit_euler", "explicit_midpoint", "rk33", "rk44", "rk67", "ode23", "dopri5", "dverk6",
                "velocity_verlet")

SETTINGS = {
    "dt": Setting(1e-3, "time step h, s: the run is split into ceil(duration/dt) equal steps. Error "
                  "~ h^2: paper_robot over 3 s, lean 5.6e-4 rad at 1e-3, 5.7e-6 at 1e-4 (study: "
                  "docs/engines/exudyn.md)", float, positive=True),
    "integrator": Setting("trapezoidal_index2", "Exudyn solver: trapezoidal_index2 (Newmark 1/4, 1/2, "
                          "index-2 constraints) | generalized_alpha (index 3, spectral_radius) | "
                          "newmark_index2 (newmark_beta, newmark_gamma); explicit solvers are refused "
                          "(they cannot hold the rolling joint)", str, choices=_INTEGRATORS),
    "spectral_radius": Setting(0.9, "generalized_alpha: spectral radius at infinity (1 = no numerical "
                               "damping)", float, positive=True),
    "newmark_beta": Setting(0.25, "newmark_index2: beta (0.25 = trapezoidal; < 0.25 is only "
                            "conditionally stable)", float, positive=True),
    "newmark_gamma": Setting(0.5, "newmark_index2: gamma (0.5 = second order, no damping)", float,
                             positive=True),
    "newton_rtol": Setting(1e-10, "Newton relative tolerance (Exudyn's default is 1e-8; at h = 1e-4, 1e-6 "
                           "quintuples the path error and 1e-8 adds 1 %; 1e-10 is below every error of the "
                           "study)", float, positive=True),
    "newton_atol": Setting(1e-10, "Newton absolute tolerance (residual norm)", float, positive=True),
    "newton_max_iterations": Setting(25, "Newton iterations per step before the step fails", int,
                                     positive=True),
    "modified_newton": Setting(True, "modified Newton (Jacobian kept while it converges) instead of a "
                               "full Newton step each iteration", bool),
    "adaptive_step": Setting(False, "let Exudyn halve a step whose Newton iteration fails (off: fixed "
                             "steps, a failure stops the run with reason 'error')", bool),
    "rotor": Setting("held", "held: a velocity-level constraint holds the rotor at Omega relative to the "
                     "gimbal (PHYSICS.md, assumption 5) | free: no motor, the rotor spins freely", str,
                     choices=("held", "free")),
    "root": Setting("centre", "where the tree is rooted: centre (xC, yC, zC; the rolling joint holds "
                    "all three components of the contact point's velocity) | contact (xP, yP; the "
                    "height is exact, the joint holds the two horizontal ones: ~1-7 % smaller errors, "
                    "~1.6x the Newton iterations, and its Newton iteration fails near a fall)", str,
                    choices=("centre", "contact")),
    "diagnostics": Setting(True, "record the engine's link outputs for constraint_residual, slip, "
                           "penetration and engine_energy (off: constraint_residual only, from the "
                           "coordinates; ~25 % faster)", bool),
    "residual_limit": Setting(1e-4, "end the run with reason 'error' when the contact point's speed "
                              "(constraint_residual, m/s) exceeds this anywhere: a guard against a solver "
                              "that ignores the rolling joint (implicit runs stay near 1e-10; Newton "
                              "tolerance 1e-4 gives 4e-5)", float, positive=True),
}


def _import():
    try:
        import exudyn
    except ModuleNotFoundError:
        raise EngineUnavailable("engine 'exudyn' needs the Python package 'exudyn': pip install exudyn") from None
    return exudyn


def versions() -> dict:
    exu = _import()
    return {"exudyn": package_version("exudyn") or getattr(exu, "__version__", "?")}


def build(scenario, **settings):
    """An :class:`~.model.ExudynSimulation` of ``scenario`` (see SETTINGS)."""
    st = check_settings(NAME, SETTINGS, settings)
    _import()
    if not 0.0 < st["spectral_radius"] <= 1.0:
        raise SettingsError(f"engine 'exudyn': setting spectral_radius={st['spectral_radius']!r}: must be in (0, 1]")
    if st["newmark_gamma"] < 0.5:
        raise SettingsError(f"engine 'exudyn': setting newmark_gamma={st['newmark_gamma']!r}: must be >= 0.5 "
                            "(below, Newmark amplifies every oscillation)")
    fr = scenario.friction
    if fr.model not in ("none", "bearing", "rolling", "yaw_pitch"):
        raise EngineError(f"engine 'exudyn': friction model {fr.model!r} is not implemented")
    from .model import ExudynSimulation

    return ExudynSimulation(scenario, st)
