"""The bicycle's masses and inertias read back from Exudyn's kinematic tree (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .build import LINK_BODY


def read_bodies(stepper) -> list:
    """One part per tree link: the four body links carry R, B, H, F (their central inertias turned
    from the link's axes back into the reference configuration's, the body table's frame); the
    root's prismatic links and the yaw and roll links are massless."""
    model = stepper.model
    masses, inertias, _ = model.held()
    frame0 = model.tree["frame0"]
    out = []
    for i, name in enumerate(model.lay.names):
        if name in LINK_BODY:
            R0 = frame0[name]
            out.append(BodyPart(name, (LINK_BODY[name],), float(masses[i]), R0 @ inertias[i] @ R0.T))
        else:
            out.append(BodyPart(name, (), float(masses[i]), np.asarray(inertias[i])))
    return out
