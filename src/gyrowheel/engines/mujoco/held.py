"""The masses and inertias as a device copy of a compiled MjModel holds them (MuJoCo Warp in float32,
MJX at the run's precision), read back through the ``mujoco`` engine's own read-back of the same
bodies: what the contract compares with the body table (EngineSpec.bodies)."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np

__all__ = ["bodies"]


def bodies(stepper, model: str, body_mass, body_inertia, body_iquat) -> list:
    """The BodyParts of ``model`` ("gyrover" or "whipple") with the stepper's MjModel's masses (kg),
    principal inertias (kg m^2) and principal axes (quaternions) replaced by the device's arrays
    (nbody,), (nbody, 3), (nbody, 4)."""
    if model == "whipple":
        from .whipple.bodies import read_bodies
    else:
        from .gyrover.bodies import read_bodies
    m = copy.copy(stepper.model)
    m.body_mass[:] = np.asarray(body_mass, dtype=float)
    m.body_inertia[:] = np.asarray(body_inertia, dtype=float)
    m.body_iquat[:] = np.asarray(body_iquat, dtype=float)
    return read_bodies(SimpleNamespace(model=m, settings=stepper.settings))
