"""The Exudyn stepper of the bicycle: one implicit solver, initialised once and advanced chunk by chunk.

The robot's step loop (``../stepping.py``, docs/engines/exudyn.md#stepping-chunk-by-chunk):
``InitializeSolver`` once (initial accelerations, h = duration / ceil(duration / dt)), then
``SolveSteps`` per chunk with the solver's ``it.endTime`` at the chunk's end; the post-step user
function puts the step index, step size and Jacobian flag back at the start of every
``SolveSteps`` (so the states are those of one long solve), and ends a chunk right after the
step where one of the model's events is passed (|roll| at the fall angle, |steer| at 90 deg).
The run loop then locates the event itself on the segment's dense output and stops there
(``ModelSpec.events``: the engine does not stop the run, it only stops integrating past it).

Rows are Exudyn's own steps (read from the in-memory sensors after each chunk) in the model's
state order (``mapping.row_from_coordinates``); between steps the dense output is the cubic
Hermite of the tree coordinates and rates (O(h^4)).
"""

from __future__ import annotations

import numpy as np

from ....contract import Segment
from ....models.whipple.packed import pack, set_torques
from ..stepping import ChunkedStepper
from . import mapping
from .build import WhippleModel, exudyn_module

__all__ = ["WhippleStepper"]

N_STATE = 11


def first_step_error(msg: str, scenario, settings: dict) -> str:
    """One line in the project's terms for a solver that fails on its first step."""
    ini = scenario.initial
    return (f"engine 'exudyn': the implicit solver cannot take its first step from the bicycle's initial state "
            f"({' '.join(msg.split())}): Newton does not converge at dt = {settings['dt']:g} s for v = {ini.v:g} m/s, "
            f"roll {ini.roll:g} rad, steer {ini.steer:g} rad, roll rate {ini.roll_rate:g} rad/s, steer rate "
            f"{ini.steer_rate:g} rad/s; lower dt (--dt) or bring the scenario into the validated ranges "
            f"(docs/scenarios.md)")


class WhippleStepper(ChunkedStepper):
    """A run of the Exudyn bicycle of one scenario (the module docstring; engine.SETTINGS)."""

    n_state = N_STATE
    constraint_name = "the rolling constraints do not hold"

    def __init__(self, scenario, settings: dict):
        self.scenario, self.settings = scenario, settings
        self.exu = exudyn_module()
        u = scenario.inputs
        self.p = pack(scenario.params, u.T_phi, u.T_delta, u.T_theta)
        self.model = WhippleModel(scenario, settings, self.p)
        self.lay = self.model.lay
        self.rR = float(scenario.params.rR)
        # the model's events (ModelSpec.events): the chunk ends right after the step that passes one
        self.limits = [(self.lay.index(ev.column), float(ev.limit(scenario))) for ev in scenario.spec.events
                       if ev.column in self.lay.names]
        self._init_stepping()
        # the bicycle's stale Jacobian costs 7.3 Newton iterations per step instead of 2.4 (the study)
        self.ss.timeIntegration.newton.modifiedNewtonJacUpdatePerStep = settings["newton_jacobian"] == "per_step"

    def first_step_error(self, msg: str) -> str:
        return first_step_error(msg, self.scenario, self.settings)

    # --- rows -----------------------------------------------------------------------------------
    def rows(self, C, CD) -> np.ndarray:
        return mapping.row_from_coordinates(self.lay, C, CD, self.rR)

    def _passed(self, x) -> bool:
        """Whether the tree coordinates ``x`` are past one of the model's events."""
        return any(abs(x[i]) >= lim for i, lim in self.limits)

    def diagnostics(self, C, CD, links: dict) -> dict:
        """Per-row diagnostics: the rolling constraints' residual (the larger contact material point
        speed of the two wheels, from Exudyn's link outputs; from the coordinates without
        ``diagnostics``), slip, penetration (the contact point's z of larger size) and Exudyn's T + V."""
        par = self.scenario.params
        if self.settings["diagnostics"]:
            ck = self.model.contacts(links)
            out = {"engine_energy": self.model.engine_energy(links)}
        else:
            kin = mapping.tree_kinematics(self.lay, C, CD, par)
            ck = {"rear_wheel": mapping.contact_points(kin["R_R"], kin["C_R"], kin["v_CR"], kin["w_R"], par.rR),
                  "front_wheel": mapping.contact_points(kin["R_F"], kin["C_F"], kin["v_CF"], kin["w_F"], par.rF)}
            out = {}
        r, f = ck["rear_wheel"], ck["front_wheel"]
        out["constraint_residual"] = np.maximum(np.linalg.norm(r["vP"], axis=-1), np.linalg.norm(f["vP"], axis=-1))
        if self.settings["diagnostics"]:
            out["slip"] = np.maximum(r["slip"], f["slip"])
            out["penetration"] = np.where(np.abs(r["penetration"]) >= np.abs(f["penetration"]), r["penetration"],
                                          f["penetration"])
        return out

    def _segment(self, t, C, CD, links) -> Segment:
        return Segment(t=t, x=self.rows(C, CD), extra=self.diagnostics(C, CD, links))

    def _dense_row(self, t, c, cd):
        return self.rows(c, cd)

    def _past_event_sys(self, q) -> bool:
        i0 = self.model.i_sys
        return any(abs(q[i0 + i]) >= lim for i, lim in self.limits)

    def _past_event(self, seg, C) -> bool:
        return self._passed(C[-1])

    def set_inputs(self, t: float, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
        """Hold the roll, steer and rear wheel torques (N m) from t on (the tree's joint forces)."""
        self.model.set_inputs(T_phi, T_delta, T_theta)
        set_torques(self.p, T_phi, T_delta, T_theta)
