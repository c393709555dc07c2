"""The robot's masses and inertias read back from DART's body nodes (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart

CARRIES = {"carrier": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",)}


def read_bodies(stepper) -> list:
    """One BodyPart per body node: its mass and its moment of inertia about its mass centre, in its
    own frame (B, C, G for the carrier, wheel and rotor; build.py), as DART holds them."""
    out = []
    sk = stepper.sk
    for i in range(sk.getNumBodyNodes()):
        b = sk.getBodyNode(i)
        I = b.getInertia()
        assert np.allclose(I.getLocalCOM(), 0.0, atol=0.0), b.getName()  # every mass at its frame's origin (C*)
        out.append(BodyPart(b.getName(), CARRIES.get(b.getName(), ()), float(b.getMass()), np.array(I.getMoment())))
    return out
