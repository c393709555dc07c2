"""The robot's masses and inertias read back from the compiled MjModel (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart

# MuJoCo body -> the model bodies it carries; the ball chain's "centre" holds CENTRE_MASS of Mp
CARRIES = {"centre": ("carrier",), "carrier": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",)}


def read_bodies(stepper) -> list:
    import mujoco

    m = stepper.model
    out = []
    for i in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[i])
        R = R.reshape(3, 3)
        inertia = R @ np.diag(m.body_inertia[i]) @ R.T
        ph = stepper.settings["carrier_inertia"] if name in ("centre", "carrier") else 0.0
        out.append(BodyPart(name, CARRIES.get(name, ()), float(m.body_mass[i]), inertia, placeholder=ph,
                            why="MuJoCo rejects a zero inertia on a moving body (setting carrier_inertia)"))
    return out
