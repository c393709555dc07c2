"""The robot's three bodies, as every engine builds them (docs/conventions.md, Bodies and Frames).

One place for the masses, central inertias, frames and driven joints; the engine builders
(``engines/<engine>/gyrover/build.py``) read them from here and ``tests/test_bodies.py`` reads
them back from each engine. All mass centres sit at the wheel centre C*, the origin of every
body frame. The bare disk (``Rg = 0``, ``I_G = 0``) keeps the rotor as a point mass Mg at C*,
welded to the carrier.
"""

from __future__ import annotations

from ...modelspec import Body, diagonal_inertia
from .params import Params

__all__ = ["bodies", "by_name", "mass_and_diagonal"]


def bodies(p: Params) -> tuple[Body, ...]:
    """(carrier, wheel, rotor) for parameters ``p``."""
    rotor = p.I_G > 0.0
    return (
        Body("carrier", "B", p.Mp, diagonal_inertia(0.0, 0.0, 0.0), parent="ground",
             joint="heading q1 about a_z, lean q2 about -b1 (C* follows the rolling constraint)"),
        Body("wheel", "C", p.Mw, diagonal_inertia(p.I_C, p.I_C, 2.0 * p.I_C), parent="carrier",
             joint="spin q3 about b3", drive="torque"),  # the drive torque T2 between B and C
        Body("rotor", "G", p.Mg, diagonal_inertia(p.I_G, p.I_G, 2.0 * p.I_G), parent="carrier",
             joint="tilt q7 about -b1, then spin q8 about f3" if rotor else "welded (bare disk)",
             drive="prescribed" if rotor else "free"),  # tilt: the rate T1eq; spin: held at Omega or free
    )


def by_name(p: Params) -> dict:
    """{name: Body}."""
    return {b.name: b for b in bodies(p)}


def mass_and_diagonal(p: Params, name: str) -> tuple[float, float, float, float]:
    """(mass, Ixx, Iyy, Izz) of one body: what a builder writes into its model file."""
    b = by_name(p)[name]
    return (b.mass,) + b.diagonal
