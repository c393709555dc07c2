"""The bicycle in MuJoCo MJX: the ``mujoco`` engine's model and mapping (engines/mujoco/whipple),
stepped by MJX on JAX (sim.py) (its masses: ../bodies.py)."""
