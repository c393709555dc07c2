"""The ``advance`` of a fixed-step stepper that steps onto every wanted sample time and reads one
state there (DART's robot, Newton's robot): what they share of the stepper contract
(docs/engine_contract.md "The stepper").

A stepper using :class:`StepsToSamples` has ``t`` (s), ``fall`` (rad: the lean beyond which the
run loop stops), ``_step_to(t_goal)``, ``joint_state() -> (jpos, jvel)`` and ``_row(t, jpos, jvel)
-> (row (9,), extra dict)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..segment import Segment

__all__ = ["StepsToSamples", "rows_segment"]


class StepsToSamples:
    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        """Step to every wanted sample time up to t_target, a state at each; stop after a row that
        is not finite or beyond the fall angle (the run loop ends the run there)."""
        goals = [float(t) for t in t_want if self.t + 1e-12 < t < t_target - 1e-12 * max(1.0, t_target)] + [t_target]
        times, rows, extras = [], [], []
        for g in goals:
            self._step_to(g)
            jp, jv = self.joint_state()
            x, extra = self._row(g, jp, jv)
            times.append(g)
            rows.append(x)
            extras.append(extra)
            if not (np.all(np.isfinite(x)) and abs(x[1]) < self.fall):
                break
        return rows_segment(times, rows, extras)


def rows_segment(times, rows, extras, n_state: int = 9) -> Segment:
    """A Segment of rows (each (n_state,)) at ``times`` with per-row ``extras`` (dicts; a key missing
    from a row is NaN there)."""
    if not rows:
        return Segment(t=np.zeros(0), x=np.zeros((0, n_state)))
    keys = extras[0].keys()
    return Segment(t=np.asarray(times, dtype=float), x=np.vstack(rows),
                   extra={k: np.array([e.get(k, math.nan) for e in extras]) for k in keys})
