"""The bicycle in MuJoCo Warp: the ``mujoco`` engine's model and mapping (engines/mujoco/whipple),
stepped on a Warp device (sim.py) (its masses: ../bodies.py)."""
