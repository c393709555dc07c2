"""The bicycle's state row <-> Drake's joint coordinates: the only place where this engine converts its states.

The chain (``build.py``) has one coordinate per joint, in the order of ``build.JOINTS``::

    coords = [X, Y, Z + rR, yaw, roll, pitch, rear_wheel, steer, front_wheel]      (9)
    rates  = d/dt coords                              (every joint is prismatic or revolute)

(X, Y, Z) is the rear wheel centre C_R in Drake's world, which is Meijaard's ground frame (x
forward, y right, z down): no axis conversion. The revolute joints are Meijaard's angles
themselves (tests/test_engine_drake_whipple.py compares Drake's body poses and spatial velocities
with ``models/whipple/geometry.py`` and ``kinematics.py``). Drake orders its generalized
positions and velocities by its own forest; :func:`permutation` reads each joint's
position_start / velocity_start from the plant: Drake's q = coords[perm_q], v = rates[perm_v].

``to_engine`` takes the positions from :func:`gyrowheel.models.whipple.geometry.bodies` and the
velocities from :func:`gyrowheel.models.whipple.kinematics.velocities` (the model's own dependent
rates: rolling without slip at both wheels); ``from_engine`` reads the angles and the independent
speeds off the joints (continuous: the wheel angles are never wrapped) and the rear contact point
(x, y) as the point rR below C_R in the rear wheel's plane (the knife edge's contact).
"""

from __future__ import annotations

import numpy as np

from ....models.whipple import geometry as geo
from ....models.whipple import kinematics as kin

__all__ = ["N", "INDEX", "to_engine", "from_engine", "poses", "contact_diagnostics", "permutation",
           "roundtrip_error"]

N = 9
INDEX = {"x": 0, "y": 1, "z": 2, "yaw": 3, "roll": 4, "pitch": 5, "rear_wheel": 6, "steer": 7, "front_wheel": 8}


def to_engine(row, params, *, height: float | None = None):
    """(coords (9,), rates (9,)) of one state row (x, y, yaw, roll, pitch, steer, rear_wheel,
    front_wheel, roll_rate, rear_wheel_rate, steer_rate): the pitch and the yaw, pitch and front
    wheel rates the model's own (kinematics.velocities), C_R a radius above the rear contact in
    the wheel plane (``height``: C_R's z instead, m; Meijaard's z is down) moving as it does
    rolling without slip."""
    row = np.asarray(row, dtype=float)
    v = kin.velocities(row, params)
    c_r = np.array(v["C_R"], dtype=float)
    if height is not None:
        c_r[2] = height
    c = np.empty(N)
    c[0:3] = c_r + np.array([0.0, 0.0, params.rR])
    yaw_d, roll_d, pitch_d, steer_d, rear_d, front_d = v["rates"]
    c[3:] = (row[2], row[3], v["pitch"], row[6], row[5], row[7])
    r = np.empty(N)
    r[0:3] = v["v_CR"]
    r[3:] = (yaw_d, roll_d, pitch_d, rear_d, steer_d, front_d)
    return c, r


def from_engine(coords, rates, params) -> np.ndarray:
    """State rows (N, 11) of N engine states (geometry.chain_rows): the joint readings as they are, the
    rear knife edge's contact (x, y) from C_R and the independent speeds."""
    return geo.chain_rows(np.atleast_2d(coords)[:, 0:3] - np.array([0.0, 0.0, params.rR]), coords, rates, INDEX, params)


def poses(coords, rates, params) -> dict:
    """Poses and velocities of N joint states, whatever the contacts do (the centre's height and
    velocity are the engine's own): ``C_R``, ``C_F`` (N, 3), ``R_B``, ``R_H`` (N, 3, 3), ``v_CR``,
    ``v_CF``, ``w_B``, ``w_H``, ``w_R``, ``w_F`` (N, 3): geometry.py's and kinematics.py's formulas
    for every row at once, without the rolling constraints (the diagnostics measure them)."""
    c = np.atleast_2d(coords)
    u = np.atleast_2d(rates)
    return geo.chain_poses(c[:, 0:3] - np.array([0.0, 0.0, params.rR]), u[:, 0:3], c, u, INDEX, params)


def contact_diagnostics(coords, rates, params) -> dict:
    """Per wheel (``rear_``, ``front_``): ``slip`` (m/s, the horizontal speed of the wheel's material
    point at its knife edge's lowest point) and ``penetration`` (m, how far that point is below the
    ground); ``slip`` and ``penetration``: the larger of the two wheels'."""
    return geo.knife_edge_contacts(poses(coords, rates, params), params)


def permutation(plant, joints: dict):
    """(perm_q, perm_v): Drake's q = coords[perm_q], v = rates[perm_v] (coords in build.JOINTS order)."""
    from .build import JOINTS

    perm_q = np.empty(plant.num_positions(), dtype=int)
    perm_v = np.empty(plant.num_velocities(), dtype=int)
    for i, name in enumerate(JOINTS):
        perm_q[joints[name].position_start()] = i
        perm_v[joints[name].velocity_start()] = i
    return perm_q, perm_v


def roundtrip_error(scenario) -> float:
    """Max abs difference of state rows mapped to joint coordinates and back: the scenario's initial
    state and two asymmetric ones (every coordinate and speed nonzero, the roll of both signs; the
    pitch solved from the contact constraint, models/whipple/scenario.py: roundtrip_states)."""
    from ....contract import roundtrip_states

    q, u = roundtrip_states(scenario)
    err = 0.0
    for i in range(len(q)):
        row = np.concatenate([q[i], u[i]])
        c, r = to_engine(row, scenario.params)
        back = from_engine(c, r, scenario.params)[0]
        err = max(err, float(np.abs(back - row).max()))
    return err
