"""The one-wheel robot (model ``gyrover``) in mujoco: ``build.py`` the engine's model of it,
``mapping.py`` its state <-> the model's coordinates, ``sim.py`` the stepper."""
