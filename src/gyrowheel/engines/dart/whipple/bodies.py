"""The bicycle's masses and inertias read back from DART's body nodes (EngineSpec.bodies).

At the zero joint state every body frame is parallel to the world's, so DART's tensor about each
node's mass centre (``Inertia.getMoment``, the node's axes) is turned back into Meijaard's axes
with C = diag(1, -1, -1) (``mapping.C``) for the comparison with the body table."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .build import CARRIES, C


def read_bodies(stepper) -> list:
    out = []
    sk = stepper.sk
    for i in range(sk.getNumBodyNodes()):
        b = sk.getBodyNode(i)
        I = b.getInertia()
        out.append(BodyPart(b.getName(), CARRIES.get(b.getName(), ()), float(b.getMass()),
                            C @ np.array(I.getMoment()) @ C))
    return out
