"""The one-wheel robot as a benchmark model: its :class:`~gyrowheel.modelspec.ModelSpec`.

State rows [q1, q2, q3, q4, q5, q7, u1, u2, u3] (rad, m, rad/s; docs/conventions.md): heading,
lean, wheel angle, contact point, gyro tilt (prescribed by the input T1eq = q7dot), and the
wheel's angular velocity in the lean frame B.
"""

from __future__ import annotations

import math

import numpy as np

from ...modelspec import Event, Input, ModelSpec
from . import STATE_NAMES, scenario as schema
from .params import Params

__all__ = ["MODEL"]

I_Q1, I_Q2, I_U1 = 0, 1, 6


def _rates(x: np.ndarray, sc) -> np.ndarray:
    """d/dt of q1..q5 under rolling (kinematics.coordinate_rates); q7 and the speeds get 0."""
    from .kinematics import coordinate_rates

    d = np.zeros_like(x)
    d[:, :5] = coordinate_rates(x[:, I_Q1], x[:, I_Q2], x[:, 6], x[:, 7], x[:, 8], float(sc.params.Rw))
    return d


def _invariants(sc, t, q, u, spin=None) -> dict:
    from .energies import energies

    E, H = energies(sc, t, q, u, spin)
    return {"energy": E, "jacobi": H}


def _initial_row(sc) -> np.ndarray:
    i = sc.initial
    return np.array([i.q1, i.q2, i.q3, i.q4, i.q5, i.q7, i.u1, i.u2, i.u3], dtype=float)


def _rate_scale(sc) -> float:
    return max(abs(float(sc.initial.Omega)), math.sqrt(abs(float(sc.params.g)) / float(sc.params.Rw)))


def _domain_limit(sc) -> float:
    from .packed import DOMAIN_Q2

    return DOMAIN_Q2


def _input_power(traj, sc) -> dict:
    """The power (W) that the inputs and friction feed into the run's invariant, per sample,
    computed from the trajectory alone (docs/metrics.md):

    ``loads`` = (T2 + tau_b) q3dot + tau_r u3 + tau_y q1dot: the drive torque and the bearing
    friction on the wheel's spin relative to the carrier, rolling and yaw friction from the ground
    (the identity dh/dt = T2 q3dot + tau_r u3 + tau_y q1dot at constant q7 is
    tests/test_kane_symbolic.py's);

    ``tilt`` = -dL/dt at fixed (q, u), L = T - V: the tilt input q7(t)'s work, through the Jacobi
    integral's rate (dh/dt = -dL/dt|explicit + loads); a central difference along (q7dot, q7ddot).
    For the energy invariant (free rotor) the tilt motor's power is not a function of the state,
    so ``tilt`` is NaN where q7 moves and 0 where it does not.
    """
    from .energies import input_power as power
    from .packed import omega, pack

    p = pack(sc)
    invariant = traj.meta.get("invariant", "jacobi")
    n = len(traj.t)
    om = traj["q8dot"] if (invariant == "energy" and "q8dot" in traj.extra) else np.full(n, omega(p))
    t = np.ascontiguousarray(traj.t, dtype=float)
    c = {k: np.ascontiguousarray(traj[k], dtype=float) for k in ("q2", "q7", "u1", "u2", "u3")}
    loads, tilt = np.empty(n), np.empty(n)
    power(t, c["q2"], c["q7"], c["u1"], c["u2"], c["u3"], np.ascontiguousarray(om, dtype=float), p,
          invariant == "energy", loads, tilt)
    return {"t": t, "loads": loads, "tilt": tilt, "total": loads + tilt}


def _linearised_nutation(sc) -> float:
    """Nutation frequency (Hz) linearised about the steady turn at the scenario's initial lean,
    wheel rate, tilt and rotor speed (steady.linearised_nutation)."""
    from .steady import linearised_nutation

    i = sc.initial
    return linearised_nutation(sc.params, i.q2, i.q7, i.u3, i.Omega)



MODEL = ModelSpec(
    name="gyrover",
    summary="one-wheel robot with a 1500 rad/s gyroscope (the seed paper's Gyrover-type robot)",
    coordinates=STATE_NAMES[:6],
    speeds=STATE_NAMES[6:],
    roles={"lean": "q2", "heading": "q1", "spin": "q3", "spin_rate": "u3", "path": ("q4", "q5")},
    inputs=(Input("T1eq", "rate", "rad/s", "tilt rate"),
            Input("T2", "torque", "N m", "drive torque")),
    prescribed=("q7",),
    units={"q1": "rad", "q2": "rad", "q3": "rad", "q4": "m", "q5": "m", "q7": "rad",
           "u1": "rad/s", "u2": "rad/s", "u3": "rad/s"},
    params=Params,
    events=(
        Event("fall", "q2", lambda sc: math.radians(float(sc.events.fall_angle_deg)),
              lambda deg, t: f"the robot fell: |q2| reached {deg:g} deg at t = {t:.6g} s"),
        Event("domain", "q2", _domain_limit,
              lambda deg, t: f"left the model's domain (cos q2 -> 0) at t = {t:.6g} s"),
    ),
    coordinate_rates=_rates,
    hermite=(0, 1, 2, 3, 4),
    invariants=_invariants,
    input_power=_input_power,
    linearised_frequency=_linearised_nutation,
    invariant_names={"jacobi": "Jacobi integral h = K2 - K0 + V (rotor held at Omega)",
                     "energy": "energy T + V (rotor free)"},
    initial_row=_initial_row,
    rate_scale=_rate_scale,
    features=schema.features,
    feature_names=schema.FEATURES,
    feature_help=schema.FEATURE_HELP,
    schema=schema,
    package="gyrowheel.models.gyrover",
    reference="gyrowheel.models.gyrover.reference:build",
    modes="gyrowheel.models.gyrover.modes",
    conventions="docs/conventions.md",
    derivation="derivation.md",
    default_scenario="paper_robot",
    bodies="gyrowheel.models.gyrover.bodies:bodies",
    codegen="gyrowheel.models.gyrover.codegen",
)

