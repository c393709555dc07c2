"""The bicycle's masses and inertias read back from the compiled MjModel (EngineSpec.bodies).

MuJoCo holds each body's principal moments (``body_inertia``) and axes (``body_iquat``, in the
body's frame, which at qpos0 is parallel to the world's): the tensor R diag(I) R^T is turned
back into Meijaard's axes with C = diag(1, -1, -1) (``mapping.C``) for the comparison with the
body table, whose tensors are in the reference configuration's axes."""

from __future__ import annotations

from ....contract import BodyPart
from ..common import body_inertia
from .mapping import C

# MuJoCo body -> the model bodies it carries (models/whipple/bodies.py)
CARRIES = {"rear_frame": ("B",), "rear_wheel": ("R",), "front_frame": ("H",), "front_wheel": ("F",)}


def read_bodies(stepper) -> list:
    m = stepper.model
    out = []
    for i in range(1, m.nbody):
        name, mass, inertia = body_inertia(m, i)
        inertia = C @ inertia @ C
        out.append(BodyPart(name, CARRIES.get(name, ()), mass, inertia))
    return out
