"""The robot's masses and inertias read back from the built Newton model (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .build import central_inertias

CARRIES = {"carrier": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",)}


def read_bodies(stepper) -> list:
    """One BodyPart per Newton link: its mass and its inertia about its mass centre, in its own
    frame (B, C, G for the carrier, wheel and rotor; build.py), as the model holds them (float32)."""
    out = []
    for label, mass, inertia, com in central_inertias(stepper.model):
        assert np.all(com == 0.0), label  # every mass at its frame's origin (C*)
        ph = float(stepper.placeholders.get(label, 0.0))
        out.append(BodyPart(label, CARRIES.get(label, ()), mass, inertia, placeholder=ph,
                            why="" if not ph else "MuJoCo, XPBD and the semi-implicit solver need a rotational "
                                                  "inertia on every moving link (docs/engines/newton.md#solvers)"))
    return out
