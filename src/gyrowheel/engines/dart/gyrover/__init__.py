"""The one-wheel robot (model ``gyrover``) in DART: ``build.py`` the engine's model of it (a
skeleton built in code from the parameters), ``mapping.py`` its state <-> the model's
coordinates, ``sim.py`` the stepper, ``bodies.py`` the masses and inertias read back."""
