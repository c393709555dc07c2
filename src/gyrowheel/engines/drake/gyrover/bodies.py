"""The robot's masses and inertias read back from Drake's MultibodyPlant (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart

# the stages and the gimbal are massless helpers, or carry ``stage_mass`` of the carrier's Mp
CARRIES = {"carrier": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",),
           "x_stage": ("carrier",), "y_stage": ("carrier",), "z_stage": ("carrier",),
           "heading_stage": ("carrier",), "gimbal": ("carrier",)}


def read_bodies(stepper) -> list:
    pl = stepper.plant
    out = []
    for b in pl.GetBodyIndices(pl.GetModelInstanceByName("gyrowheel")):
        body = pl.get_body(b)
        m = float(body.default_mass())
        c = np.asarray(body.default_com(), dtype=float)  # in the body frame
        I_o = body.default_rotational_inertia().CopyToFullMatrix3()  # about the body origin
        inertia = I_o - m * (c @ c * np.eye(3) - np.outer(c, c))  # about the mass centre
        name = body.name()
        carries = CARRIES.get(name, ())
        if name in ("x_stage", "y_stage", "z_stage", "heading_stage", "gimbal") and m == 0.0:
            carries = ()
        out.append(BodyPart(name, carries, m, inertia))
    return out
