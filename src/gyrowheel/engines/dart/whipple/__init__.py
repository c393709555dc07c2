"""The Whipple bicycle (model ``whipple``) in DART: ``build.py`` the engine's model of it (a skeleton
built in code from the bicycle's Params and body table), ``mapping.py`` its state <-> the model's
state row, ``sim.py`` the stepper, ``bodies.py`` the masses and inertias read back."""
