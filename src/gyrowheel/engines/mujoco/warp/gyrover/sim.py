"""The robot's MuJoCo Warp stepper: the ``mujoco`` engine's stepper (engines/mujoco/gyrover/sim.py:
model, inputs, rows, events) with its steps and sensors on a Warp device (rollout.OnWarp)."""

from __future__ import annotations

from ...gyrover.sim import MujocoStepper
from ..rollout import OnWarp

__all__ = ["WarpStepper"]


class WarpStepper(OnWarp, MujocoStepper):
    """One run of the robot in MuJoCo Warp (settings: engine.SETTINGS, already checked)."""
