"""The Whipple bicycle (model ``whipple``) in exudyn: ``build.py`` the engine's model of it,
``mapping.py`` its state <-> the model's coordinates, ``sim.py`` the stepper, ``bodies.py`` the
masses and inertias read back."""
