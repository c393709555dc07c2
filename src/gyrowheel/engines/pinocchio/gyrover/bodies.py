"""The robot's masses and inertias read back from Pinocchio's model (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart

# joint -> the model bodies its inertia carries (the stages, heading and tilt joints carry none)
CARRIES = {"lean": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",)}


def read_bodies(stepper) -> list:
    m = stepper.model
    return [BodyPart(m.names[j], CARRIES.get(m.names[j], ()), float(m.inertias[j].mass),
                     np.asarray(m.inertias[j].inertia, dtype=float)) for j in range(1, m.njoints)]
