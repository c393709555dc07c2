"""Both models' masses and inertias as the MJX model holds them (float64, or float32 with
``precision = float32``), read back through the ``mujoco`` engine's read-back of the same bodies
(EngineSpec.bodies)."""

from __future__ import annotations

from types import SimpleNamespace

from .rollout import held_model


def _as_held(stepper):
    return SimpleNamespace(model=held_model(stepper), settings=stepper.settings)


def gyrover(stepper) -> list:
    from ..gyrover.bodies import read_bodies

    return read_bodies(_as_held(stepper))


def whipple(stepper) -> list:
    from ..whipple.bodies import read_bodies

    return read_bodies(_as_held(stepper))
