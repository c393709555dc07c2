"""The bicycle's masses and inertias read back from Pinocchio's model (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .build import LINK_BODY


def read_bodies(stepper) -> list:
    """One part per joint body: the pitch, rear_wheel, steer and front_wheel joints carry B, R, H
    and F (each link's frame is parallel to the reference configuration's axes, so the central
    inertia Pinocchio holds is the body table's tensor as it is); the prismatic stages, yaw and
    roll are massless."""
    m = stepper.model
    return [BodyPart(m.names[j], (LINK_BODY[m.names[j]],) if m.names[j] in LINK_BODY else (),
                     float(m.inertias[j].mass), np.asarray(m.inertias[j].inertia, dtype=float))
            for j in range(1, m.njoints)]
