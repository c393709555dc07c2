"""The Exudyn stepper of the robot: one implicit solver, initialised once and advanced chunk by chunk
(the loop itself, shared with the bicycle: ``../stepping.py``).

Exudyn's solver is driven through its own step-loop API: ``InitializeSolver`` once (initial
accelerations, step size h = duration / ceil(duration / dt)), then ``SolveSteps`` for every
chunk the run loop asks for, with ``it.endTime`` set to the chunk's end. ``SolveSteps`` starts
its step counter at 0 and asks for a new Jacobian; the post-step user function, which Exudyn
calls once at the start of each ``SolveSteps``, puts back the step index (time = index * h, as
in one long run) and the Jacobian flag, so the states are those of a single ``SolveSystem``
over the whole duration, to the last bit (tests/test_engine_exudyn.py checks it). The same
function ends a chunk right after the step where |q2| passed the fall angle.

Rows are Exudyn's own steps (read from the in-memory sensors after each chunk); between steps
the segment's dense output is the cubic Hermite of the tree coordinates and rates (O(h^4)).
"""

from __future__ import annotations

import numpy as np

from ....contract import Segment
from ....models.gyrover.packed import fall_angle, hold_inputs, inputs_at, pack, q7_at
from ..stepping import ChunkedStepper, simulation_settings
from . import mapping
from .build import ExudynModel, exudyn_module

__all__ = ["ExudynStepper", "simulation_settings"]


def first_step_error(msg: str, scenario, settings: dict) -> str:
    """One line in the project's terms for an Exudyn solver that fails on its first step."""
    par, ini = scenario.params, scenario.initial
    return (f"engine 'exudyn': the implicit solver cannot take its first step from the initial state "
            f"({' '.join(msg.split())}): Newton does not converge at dt = {settings['dt']:g} s for params "
            f"g {par.g:g}, Mw {par.Mw:g}, Mp {par.Mp:g}, Mg {par.Mg:g}, Rw {par.Rw:g}, Rg {par.Rg:g} and initial "
            f"u = ({ini.u1:g}, {ini.u2:g}, {ini.u3:g}) rad/s, Omega {ini.Omega:g} rad/s; lower dt (--dt) or bring "
            f"the scenario into the validated ranges (docs/scenarios.md)")


class ExudynStepper(ChunkedStepper):
    """A run of the Exudyn model of one scenario (see the module docstring and SETTINGS)."""

    n_state = 9  # [q1..q5, q7, u1..u3]

    def __init__(self, scenario, settings: dict):
        self.scenario, self.settings = scenario, settings
        self.exu = exudyn_module()
        self.p = pack(scenario)
        self.fall = fall_angle(self.p)
        self.model = ExudynModel(scenario, settings, self.p)
        self.lay = self.model.lay
        self._init_stepping()
        # tree angles are continuous; shift q1, q3 by whole turns to start at the scenario's values
        ini = scenario.initial
        c0 = self.model.c0
        self._turns = (2 * np.pi * np.round((c0[self.lay.i_psi] - ini.q1) / (2 * np.pi)),
                       2 * np.pi * np.round((c0[self.lay.i_phi] - ini.q3) / (2 * np.pi)))

    def first_step_error(self, msg: str) -> str:
        return first_step_error(msg, self.scenario, self.settings)

    # --- rows -----------------------------------------------------------------------------------
    def rows(self, t, C, CD) -> np.ndarray:
        """Paper rows [q1..q5, q7, u1..u3] from tree coordinates and rates at times t."""
        pap = mapping.paper_from_coordinates(self.lay, C, CD, self.scenario.params.Rw)
        q, u = pap["q"], pap["u"]
        q[..., 0] -= self._turns[0]
        q[..., 2] -= self._turns[1]
        if not self.lay.rotor:  # no tilt coordinate: the prescribed tilt
            q[..., 5] = q7_at(np.atleast_1d(np.asarray(t, dtype=float)), self.p).reshape(np.shape(t))
        return np.concatenate([q, u], axis=-1), pap["q8dot"]

    def diagnostics(self, t, C, CD, q7, q8dot, links: dict) -> dict:
        """Per-row diagnostics: tilt and rotor-rate residuals, the rolling constraint's residual
        (from Exudyn's link outputs, or from the coordinates without ``diagnostics``), slip,
        penetration and Exudyn's own T + V."""
        st, Rw = self.settings, self.scenario.params.Rw
        out = {}
        if self.lay.rotor:
            out["tilt_residual"] = q7 - q7_at(t, self.p)
            out["rotor_rate_deviation"] = q8dot - self.scenario.initial.Omega
            if st["rotor"] == "free":
                out["q8dot"] = q8dot  # the energies then use the actual spin rate
        if st["diagnostics"]:
            R = links["wheel_R"].reshape(-1, 3, 3)
            ck = mapping.contact_kinematics(R, links["wheel_x"], links["wheel_v"], links["wheel_w"], Rw)
            out.update({"constraint_residual": np.linalg.norm(ck["vP"], axis=-1), "slip": ck["slip"],
                        "penetration": ck["penetration"], "engine_energy": self.model.engine_energy(links)})
        else:
            ck = mapping.contact_kinematics(*mapping.wheel_from_coordinates(self.lay, C, CD, Rw), Rw)
            out["constraint_residual"] = np.linalg.norm(ck["vP"], axis=-1)
        return out

    def _segment(self, t, C, CD, links) -> Segment:
        x, q8dot = self.rows(t, C, CD)
        return Segment(t=t, x=x, extra=self.diagnostics(t, C, CD, x[:, 5], q8dot, links))

    def _dense_row(self, t, c, cd):
        return self.rows(t, c, cd)[0]

    def _past_event_sys(self, q) -> bool:
        return abs(q[self.model.i_theta_sys]) >= self.fall  # fallen

    def _past_event(self, seg, C) -> bool:
        return abs(seg.x[-1, 1]) >= self.fall

    def set_inputs(self, t: float, T1eq: float, T2: float) -> None:
        self.model.use_input_functions()
        hold_inputs(self.p, t, inputs_at(t, self.p)[0], T1eq, T2)
        if self.lay.rotor:
            self._set_tilt_rate(-float(T1eq))

    def _set_tilt_rate(self, rate: float) -> None:
        """The tilt coordinate's rate jumps to the held one at the tick (the other rates, and so
        the paper's speeds, are continuous, as in the reference): in the initial state before
        the solver starts, else in its current state between two SolveSteps."""
        mbs, exu = self.model.mbs, self.exu
        cfg = exu.ConfigurationType.Initial if self.solver is None else exu.ConfigurationType.Current
        i = mbs.GetNodeODE2Index(self.model.node) + self.lay.i_tilt
        v = np.array(mbs.systemData.GetODE2Coordinates_t(configuration=cfg), dtype=float)
        v[i] = rate
        mbs.systemData.SetODE2Coordinates_t(list(v), configuration=cfg)
        if self._last is not None:
            t, c, cd = self._last
            cd = cd.copy()
            cd[self.lay.i_tilt] = rate
            self._last = (t, c, cd)
