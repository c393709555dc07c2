"""The bicycle's masses and inertias read back from Drake's MultibodyPlant (EngineSpec.bodies).

Every link frame is parallel to Meijaard's axes in the reference configuration (build.py), so the
tensors Drake holds (about each link's origin, in its frame) are shifted to the mass centre and
compared with the body table as they are; the five stages are massless helpers."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .build import LINKS, MODEL


def read_bodies(stepper) -> list:
    pl = stepper.plant
    out = []
    for b in pl.GetBodyIndices(pl.GetModelInstanceByName(MODEL)):
        body = pl.get_body(b)
        m = float(body.default_mass())
        c = np.asarray(body.default_com(), dtype=float)  # in the body frame
        I_o = body.default_rotational_inertia().CopyToFullMatrix3()  # about the body origin
        inertia = I_o - m * (c @ c * np.eye(3) - np.outer(c, c))  # about the mass centre
        carried = LINKS.get(body.name())
        out.append(BodyPart(body.name(), (carried,) if carried else (), m, inertia))
    return out
