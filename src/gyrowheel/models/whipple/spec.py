"""The Whipple bicycle as a benchmark model: its :class:`~gyrowheel.modelspec.ModelSpec`.

State rows (Meijaard's axes and signs: x forward, y right, z down): the rear contact point
``x, y`` (m), ``yaw``, ``roll`` (positive leaning right), ``pitch`` of the rear frame
(dependent: the front wheel touches the ground), ``steer`` (positive right), the wheel angles
``rear_wheel``, ``front_wheel`` (rad), and the independent speeds ``roll_rate``,
``rear_wheel_rate``, ``steer_rate`` (rad/s). Every run also carries ``yaw_rate``,
``pitch_rate``, ``front_wheel_rate`` and ``v`` = -rR * rear_wheel_rate (m/s, Meijaard's forward
speed) as columns, and the energy T + V.
"""

from __future__ import annotations

import math

import numpy as np

from ...modelspec import Event, Input, ModelSpec
from . import scenario as schema

__all__ = ["MODEL", "COORDINATES", "SPEEDS"]

COORDINATES = ("x", "y", "yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel")
SPEEDS = ("roll_rate", "rear_wheel_rate", "steer_rate")


def _p(sc):
    from .packed import pack

    u = sc.inputs
    return pack(sc.params, u.T_phi, u.T_delta, u.T_theta)


def _rates(x: np.ndarray, sc) -> np.ndarray:
    """d/dt of the coordinates from the model's own right-hand side (exact kinematics); the
    speeds' columns get 0 (interpolated linearly)."""
    from .dynamics import rhs

    p = _p(sc)
    d = np.zeros_like(x)
    out = np.empty(11)
    for i in range(x.shape[0]):
        if np.all(np.isfinite(x[i])):
            rhs(0.0, np.ascontiguousarray(x[i]), p, out)
            d[i, :8] = out[:8]
    return d


def _invariants(sc, t, q, u, spin=None) -> dict:
    """The energy T + V (J) and the dependent rates yaw_rate, pitch_rate, front_wheel_rate
    (rad/s) of every row, and Meijaard's forward speed v = -rR * rear_wheel_rate (m/s)."""
    from .dynamics import columns_rows

    X = np.ascontiguousarray(np.hstack([np.asarray(q, dtype=float), np.asarray(u, dtype=float)]))
    E = np.empty(X.shape[0])
    R = np.empty((X.shape[0], 3))
    columns_rows(X, _p(sc), E, R)
    return {"energy": E, "yaw_rate": R[:, 0], "pitch_rate": R[:, 1], "front_wheel_rate": R[:, 2],
            "v": -float(sc.params.rR) * X[:, 9]}


def _input_power(traj, sc) -> dict:
    """P = T_phi roll' + T_delta steer' + T_theta rear_wheel' (W): each torque's power on its
    angle (the rolling constraints do no work); tests/models/whipple checks the balance."""
    i = sc.inputs
    P = i.T_phi * traj["roll_rate"] + i.T_delta * traj["steer_rate"] + i.T_theta * traj["rear_wheel_rate"]
    return {"t": traj.t, "loads": P, "tilt": np.zeros(len(traj.t)), "total": P}


def _initial_row(sc) -> np.ndarray:
    from .reference import initial_state

    return initial_state(sc)


def _weave_frequency(sc) -> float:
    """The weave pair's frequency (Hz) of the linearisation at the scenario's speed; NaN where
    the weave is two real roots."""
    from .linear import eigenvalues

    ev = np.asarray(eigenvalues(sc.initial.v, sc.params))
    osc = ev[np.abs(ev.imag) > 1e-9]
    return float(np.max(np.abs(osc.imag)) / (2 * math.pi)) if osc.size else math.nan


MODEL = ModelSpec(
    name="whipple",
    summary="Whipple bicycle, Meijaard et al. 2007 benchmark (two knife-edge wheels, steering head)",
    coordinates=COORDINATES,
    speeds=SPEEDS,
    roles={"lean": "roll", "heading": "yaw", "spin": "rear_wheel", "spin_rate": "rear_wheel_rate",
           "path": ("x", "y")},
    inputs=(Input("T_phi", "torque", "N m", "roll torque"), Input("T_delta", "torque", "N m", "steer torque"),
            Input("T_theta", "torque", "N m", "rear wheel torque")),
    dependent=("pitch",),
    units={"x": "m", "y": "m", "yaw": "rad", "roll": "rad", "pitch": "rad", "steer": "rad", "rear_wheel": "rad",
           "front_wheel": "rad", "roll_rate": "rad/s", "rear_wheel_rate": "rad/s", "steer_rate": "rad/s"},
    params=schema.Params,
    events=(Event("fall", "roll", lambda sc: math.radians(float(sc.events.fall_angle_deg)),
                  lambda deg, t: f"the bicycle fell: |roll| reached {deg:g} deg at t = {t:.6g} s"),
            # the handlebar turned sideways: the front frame's geometry leaves the benchmark's domain
            # (past it the pitch solve meets the front wheel's other branch; a falling bicycle gets there)
            Event("domain", "steer", lambda sc: 0.5 * math.pi,
                  lambda deg, t: f"left the model's domain: |steer| reached {deg:g} deg at t = {t:.6g} s "
                                 "(the front frame turned sideways; the bicycle is falling)")),
    coordinate_rates=_rates,
    hermite=tuple(range(8)),
    invariants=_invariants,
    invariant_names={"energy": "energy T + V"},
    input_power=_input_power,
    linearised_frequency=_weave_frequency,
    lean_frequency_min_hz=0.2,  # the weave is 0.7 Hz at 5 m/s (Meijaard Table 2), below the robot's 1 Hz floor
    initial_row=_initial_row,
    rate_scale=lambda sc: abs(float(sc.initial.v)) / float(sc.params.rR),
    features=schema.features,
    feature_names=schema.FEATURES,
    feature_help=schema.FEATURE_HELP,
    schema=schema,
    package="gyrowheel.models.whipple",
    reference="gyrowheel.models.whipple.reference:build",
    modes="gyrowheel.models.whipple.modes",
    conventions="src/gyrowheel/models/whipple/README.md",
    derivation="README.md",
    default_scenario="whipple_benchmark",
    bodies="gyrowheel.models.whipple.bodies:bodies",
    codegen="gyrowheel.models.whipple.codegen",
)
