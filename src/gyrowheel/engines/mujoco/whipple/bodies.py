"""The bicycle's masses and inertias read back from the compiled MjModel (EngineSpec.bodies).

MuJoCo holds each body's principal moments (``body_inertia``) and axes (``body_iquat``, in the
body's frame, which at qpos0 is parallel to the world's): the tensor R diag(I) R^T is turned
back into Meijaard's axes with C = diag(1, -1, -1) (``mapping.C``) for the comparison with the
body table, whose tensors are in the reference configuration's axes."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart
from .mapping import C

# MuJoCo body -> the model bodies it carries (models/whipple/bodies.py)
CARRIES = {"rear_frame": ("B",), "rear_wheel": ("R",), "front_frame": ("H",), "front_wheel": ("F",)}


def read_bodies(stepper) -> list:
    import mujoco

    m = stepper.model
    out = []
    for i in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[i])
        R = R.reshape(3, 3)
        inertia = C @ (R @ np.diag(m.body_inertia[i]) @ R.T) @ C
        out.append(BodyPart(name, CARRIES.get(name, ()), float(m.body_mass[i]), inertia))
    return out
