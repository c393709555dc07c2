"""The pendulum's ModelSpec (see the package docstring)."""

from __future__ import annotations

import math

import numpy as np

from gyrowheel.modelspec import Event, Input, ModelSpec

from . import schema

__all__ = ["MODEL"]


def _rates(x, sc):
    d = np.zeros_like(x)
    d[:, 0] = x[:, 1]  # theta dot = omega, exact
    return d


def _invariants(sc, t, q, u, spin=None):
    p = sc.params
    return {"energy": 0.5 * p.m * p.l ** 2 * u[:, 0] ** 2 - p.m * p.g * p.l * np.cos(q[:, 0])}


def _input_power(traj, sc):
    tau = np.array([sc.inputs.tau] * len(traj.t), dtype=float)
    return {"t": traj.t, "loads": tau * traj["omega"], "tilt": np.zeros(len(traj.t)),
            "total": tau * traj["omega"]}


MODEL = ModelSpec(
    name="pendulum",
    summary="planar pendulum (a stub model for the model contract's test)",
    coordinates=("theta",),
    speeds=("omega",),
    roles={"lean": "theta"},
    inputs=(Input("tau", "torque", "N m", "hinge torque"),),
    units={"theta": "rad", "omega": "rad/s"},
    params=schema.Params,
    events=(Event("fall", "theta", lambda sc: math.radians(sc.events.max_angle_deg),
                  lambda deg, t: f"the pendulum swung over: |theta| reached {deg:g} deg at t = {t:.6g} s"),),
    coordinate_rates=_rates,
    hermite=(0,),
    invariants=_invariants,
    invariant_names={"energy": "energy T + V"},
    input_power=_input_power,
    linearised_frequency=lambda sc: math.sqrt(sc.params.g / sc.params.l) / (2 * math.pi),
    initial_row=lambda sc: np.array([sc.initial.theta, sc.initial.omega]),
    features=lambda sc: ["inputs.tau"] if sc.inputs.tau != 0.0 else [],
    feature_names=("inputs.tau",),
    feature_help={"inputs.tau": "`[inputs] tau`: a constant hinge torque (N m)"},
    schema=schema,
    package="pendulum",
    reference="pendulum.reference:build",
    modes="pendulum.modes",
    default_scenario="pendulum_swing",
)
