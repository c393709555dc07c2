"""Both models' masses and inertias as the MJX model holds them (float64, or float32 with
``precision = float32``), read back through the ``mujoco`` engine's read-back of the same bodies
(EngineSpec.bodies; ..held)."""

from __future__ import annotations

from ..held import bodies


def _held(stepper, model: str) -> list:
    xm = stepper.mjx.m
    return bodies(stepper, model, xm.body_mass, xm.body_inertia, xm.body_iquat)


def gyrover(stepper) -> list:
    return _held(stepper, "gyrover")


def whipple(stepper) -> list:
    return _held(stepper, "whipple")
