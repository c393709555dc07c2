"""The Whipple bicycle (model ``whipple``) in pinocchio: ``build.py`` the engine's model of it,
``mapping.py`` its state <-> the model's coordinates, ``dynamics.py`` the projected equations,
``sim.py`` the stepper, ``bodies.py`` the masses and inertias read back."""
