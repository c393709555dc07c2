"""The robot's masses and inertias read back from PyBullet's links (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart

CARRIES = {"carrier": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",)}


def read_bodies(stepper) -> list:
    from .sim import pb

    b, c = stepper.body, stepper.cid
    out = []
    for j in range(-1, pb.getNumJoints(b, physicsClientId=c)):
        info = pb.getDynamicsInfo(b, j, physicsClientId=c)
        name = "base" if j < 0 else pb.getJointInfo(b, j, physicsClientId=c)[12].decode()
        R = np.array(pb.getMatrixFromQuaternion(info[4])).reshape(3, 3)  # the inertial frame's axes
        inertia = R @ np.diag(info[2]) @ R.T
        ph = stepper.settings.get("carrier_inertia", 0.0) if name == "carrier" else 0.0
        out.append(BodyPart(name, CARRIES.get(name, ()), float(info[0]), inertia, placeholder=ph,
                            why="the floating variant needs a carrier inertia (setting carrier_inertia)"))
    return out
