"""The bicycle's masses and inertias read back from PyBullet's links (EngineSpec.bodies).

PyBullet holds each link's principal moments (``getDynamicsInfo`` [2]) and the orientation of its
inertial frame in the link frame ([4]); at the zero joint state every link frame is parallel to the
world's, so the tensor R diag(I) R^T is turned back into Meijaard's axes with C = diag(1, -1, -1)
(``mapping.C``) for the comparison with the body table, whose tensors are in the reference
configuration's axes."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .mapping import C

# PyBullet link -> the model bodies it carries (models/whipple/bodies.py); the others are massless
CARRIES = {"rear_frame": ("B",), "rear_wheel": ("R",), "front_frame": ("H",), "front_wheel": ("F",)}


def read_bodies(stepper) -> list:
    from .sim import pb

    b, c = stepper.body, stepper.cid
    out = []
    for j in range(-1, pb.getNumJoints(b, physicsClientId=c)):
        info = pb.getDynamicsInfo(b, j, physicsClientId=c)
        name = "world" if j < 0 else pb.getJointInfo(b, j, physicsClientId=c)[12].decode()
        R = np.array(pb.getMatrixFromQuaternion(info[4])).reshape(3, 3)
        inertia = C @ (R @ np.diag(info[2]) @ R.T) @ C
        out.append(BodyPart(name, CARRIES.get(name, ()), float(info[0]), inertia))
    return out
