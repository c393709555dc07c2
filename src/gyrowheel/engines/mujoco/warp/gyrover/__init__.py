"""The robot in MuJoCo Warp: the ``mujoco`` engine's model and mapping (engines/mujoco/gyrover),
stepped on a Warp device (sim.py) (its masses: ../bodies.py)."""
