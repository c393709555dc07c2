"""The Whipple bicycle (model ``whipple``) in drake: ``build.py`` the engine's model of it (SDFormat from
the bicycle's Params), ``mapping.py`` its state <-> the model's state row, ``sim.py`` the stepper,
``bodies.py`` the masses and inertias read back."""
