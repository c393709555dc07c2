"""Both models' masses and inertias as the Warp model holds them (float32), read back through the
``mujoco`` engine's read-back of the same bodies (EngineSpec.bodies; ..held)."""

from __future__ import annotations

from ..held import bodies


def _held(stepper, model: str) -> list:
    wm = stepper.warp.m
    return bodies(stepper, model, wm.body_mass.numpy()[0], wm.body_inertia.numpy()[0], wm.body_iquat.numpy()[0])


def gyrover(stepper) -> list:
    return _held(stepper, "gyrover")


def whipple(stepper) -> list:
    return _held(stepper, "whipple")
