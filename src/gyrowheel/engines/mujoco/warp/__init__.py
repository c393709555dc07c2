"""MuJoCo Warp engine (docs/engines/mujoco_warp.md): ``engine.py`` declares it; the model is the
``mujoco`` engine's MJCF, compiled by C MuJoCo and put on a Warp device; ``rollout.py`` steps it
with ``mujoco_warp.step``; ``gyrover/`` and ``whipple/`` hold the steppers; ``bodies.py`` reads the masses back."""

from .engine import ENGINE

__all__ = ["ENGINE"]
