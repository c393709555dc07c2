"""The robot's masses and inertias read back from the compiled MjModel (EngineSpec.bodies)."""

from __future__ import annotations

from ....contract import BodyPart
from ..common import body_inertia

# MuJoCo body -> the model bodies it carries; the ball chain's "centre" holds CENTRE_MASS of Mp
CARRIES = {"centre": ("carrier",), "carrier": ("carrier",), "wheel": ("wheel",), "rotor": ("rotor",)}


def read_bodies(stepper) -> list:
    m = stepper.model
    out = []
    for i in range(1, m.nbody):
        name, mass, inertia = body_inertia(m, i)
        ph = stepper.settings["carrier_inertia"] if name in ("centre", "carrier") else 0.0
        out.append(BodyPart(name, CARRIES.get(name, ()), mass, inertia, placeholder=ph,
                            why="MuJoCo rejects a zero inertia on a moving body (setting carrier_inertia)"))
    return out
