"""A wheel's contact rim of finite width, for the engines whose wheels stand on a cylinder instead
of the model's knife edge (PyBullet's and DART's): where its lowest point is, and where the rear
wheel's centre must be for that rim to touch the ground at rest.

Meijaard's axes (x forward, y right, z down); lengths m (docs/conventions.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kinematics as kin

__all__ = ["Rim", "rims", "resting_rear_centre"]


@dataclass(frozen=True)
class Rim:
    """A wheel's contact rim: a flat band of half-width ``hh`` (along the axle) at radius ``R``, its
    edges swept by a ball of radius ``rho`` (Bullet's collision margin; 0 for FCL, DART, ODE). The
    exact cylinder of radius r and half-height h is ``Rim.cylinder(r, h)``, the knife edge
    ``Rim(r)``."""

    R: float
    hh: float = 0.0
    rho: float = 0.0

    @classmethod
    def cylinder(cls, radius: float, half_height: float, margin: float = 0.0) -> "Rim":
        return cls(radius - margin, max(half_height - margin, 0.0), margin)

    def offset(self, axle):
        """The rim's lowest point relative to the wheel centre (N, 3), Meijaard's axes (z down),
        for unit axles (N, 3): R along the wheel plane's steepest descent, hh along the axle
        towards the ground, rho straight down."""
        axle = np.atleast_2d(axle)
        down = np.array([0.0, 0.0, 1.0])
        g = down - axle[:, 2:3] * axle
        n = np.linalg.norm(g, axis=1, keepdims=True)
        g = np.where(n > 1e-12, g / np.where(n > 1e-12, n, 1.0), down)
        s = np.where(axle[:, 2:3] >= 0.0, 1.0, -1.0)
        return self.R * g + self.hh * s * axle + self.rho * down


def rims(params, half_height: float, rim_offset: float = 0.0, margin: float = 0.0) -> tuple:
    """(rear, front) :class:`Rim` of the contact cylinders of radius rR, rF + ``rim_offset``."""
    return (Rim.cylinder(params.rR + rim_offset, half_height, margin),
            Rim.cylinder(params.rF + rim_offset, half_height, margin))


def resting_rear_centre(row, params, rear_rim: Rim | None = None):
    """(C_R (3,), v_CR (3,), v) of one state row: the rear wheel's centre where ``rear_rim``
    (default the knife edge) touches the ground, moving so that the rim's material contact point
    is at rest; ``v`` is :func:`kinematics.velocities` of the row (the pitch and the dependent
    rates, the model's own)."""
    v = kin.velocities(np.asarray(row, dtype=float), params)
    rim = rear_rim or Rim(params.rR)
    off = rim.offset(v["R_B"][:, 1])[0]
    c_r = np.array(v["C_R"], dtype=float)
    c_r[2] = -off[2]  # the rim's lowest point on the ground (z down)
    return c_r, -np.cross(v["w_R"], off), v
