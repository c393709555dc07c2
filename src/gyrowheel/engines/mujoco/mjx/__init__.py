"""MuJoCo MJX engine (docs/engines/mjx.md): ``engine.py`` declares it; the model is the ``mujoco``
engine's MJCF, compiled by C MuJoCo and put into JAX (``mujoco.mjx.put_model``); ``rollout.py``
steps it with MJX's forward pass and integrators under one jitted ``jax.lax.scan`` per chunk;
``gyrover/`` and ``whipple/`` hold the steppers; ``bodies.py`` reads the masses back."""

from .engine import ENGINE

__all__ = ["ENGINE"]
