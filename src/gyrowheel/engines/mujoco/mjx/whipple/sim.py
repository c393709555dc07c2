"""The bicycle's MuJoCo MJX stepper: the ``mujoco`` engine's (engines/mujoco/whipple/sim.py: model,
inputs, rows, events) with its steps and sensors in MJX (rollout.OnMjx)."""

from __future__ import annotations

from ...whipple.sim import MujocoWhippleStepper
from ..rollout import OnMjx

__all__ = ["MjxWhippleStepper"]


class MjxWhippleStepper(OnMjx, MujocoWhippleStepper):
    """One run of the bicycle in MuJoCo MJX (settings: engine.SETTINGS, already checked)."""
