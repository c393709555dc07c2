"""The bicycle's MuJoCo Warp stepper: the ``mujoco`` engine's (engines/mujoco/whipple/sim.py: model,
inputs, rows, events) with its steps and sensors on a Warp device (rollout.OnWarp)."""

from __future__ import annotations

from ...whipple.sim import MujocoWhippleStepper
from ..rollout import OnWarp

__all__ = ["WarpWhippleStepper"]


class WarpWhippleStepper(OnWarp, MujocoWhippleStepper):
    """One run of the bicycle in MuJoCo Warp (settings: engine.SETTINGS, already checked)."""
