"""The robot's MuJoCo MJX stepper: the ``mujoco`` engine's stepper (engines/mujoco/gyrover/sim.py:
model, inputs, rows, events) with its steps and sensors in MJX (rollout.OnMjx)."""

from __future__ import annotations

from ...gyrover.sim import MujocoStepper
from ..rollout import OnMjx

__all__ = ["MjxStepper"]


class MjxStepper(OnMjx, MujocoStepper):
    """One run of the robot in MuJoCo MJX (settings: engine.SETTINGS, already checked)."""
