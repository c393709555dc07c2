"""What both DART steppers (the robot's, the bicycle's) do alike: the skeleton's generalized
state in and out, and the steps from the stepper's time onto a goal on the grid n dt.

A stepper using :class:`GridSteps` has ``sk`` (the skeleton), ``world``, ``dt`` (s), ``n`` and
``t`` (the step count and the time, s: ``t`` in [n dt, (n + 1) dt)), ``_stats`` (``steps``,
``engine_s``, ``off_grid_steps``) and ``_commands(t, h)``: the commands and external torques of
the step from t to t + h.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["GridSteps"]


class GridSteps:
    def set_state(self, jpos, jvel) -> None:
        """Put the generalized state (positions, velocities; the mapping's order) into the engine."""
        self.sk.setPositions(np.asarray(jpos, dtype=float))
        self.sk.setVelocities(np.asarray(jvel, dtype=float))

    def joint_state(self):
        """(positions, velocities) as DART holds them."""
        return np.array(self.sk.getPositions()), np.array(self.sk.getVelocities())

    def _step_to(self, t_goal: float) -> None:
        """Step from self.t to t_goal on the grid n dt: whole steps, and a shorter one onto
        t_goal when it is off the grid (the next step then goes back onto the grid)."""
        dt, w, st = self.dt, self.world, self._stats
        t0 = time.perf_counter()
        k = 0
        while t_goal - self.t > 1e-9 * dt:
            n_next = self.n + 1  # self.t lies in [n dt, (n + 1) dt)
            t_next = n_next * dt
            if t_next > t_goal + 1e-9 * dt:  # t_goal is off the grid: a shorter step onto it
                t_next = t_goal
            h = t_next - self.t
            self._commands(self.t, h)
            if abs(h - dt) > 1e-9 * dt:
                w.setTimeStep(h)
                w.step()
                w.setTimeStep(dt)
                st["off_grid_steps"] += 1
            else:
                w.step()
            k += 1
            if abs(t_next - n_next * dt) <= 1e-9 * dt:
                self.n, self.t = n_next, n_next * dt
            else:
                self.t = t_next
        st["engine_s"] += time.perf_counter() - t0
        st["steps"] += k
