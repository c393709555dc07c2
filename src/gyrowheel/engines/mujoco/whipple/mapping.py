"""The bicycle's state row <-> MuJoCo qpos/qvel: the only place where this engine converts its states.

The chain (``build.py``): the rear frame carries three slides and the hinges yaw, roll, pitch
(in this order, each about its axis as turned by the earlier ones, which is Meijaard's
R_B = Rz(yaw) Rx(roll) Ry(pitch)); the rear wheel, the front frame (steer) and the front wheel
are hinged below it::

    qpos = [X, Y, Z - rR, yaw, roll, pitch, rear_wheel, steer, front_wheel]      (nq = nv = 9)
    qvel = d/dt qpos

(X, Y, Z) is the rear wheel centre C_R in MuJoCo's world (x forward, y left, z up), the body's
qpos0 is the upright reference configuration (C_R at height rR). Meijaard's ground axes
(x forward, y right, z down) and MuJoCo's differ by a half turn about x:

    p_mujoco = C p_meijaard,   R_mujoco = C R_meijaard C,   C = diag(1, -1, -1)   (:data:`C`)

and every MuJoCo body frame is, at qpos0, parallel to the world's, so a body-fixed vector or
tensor goes the same way (an inertia tensor's xy and xz products change sign).

``to_engine`` takes the positions from :func:`gyrowheel.models.whipple.geometry.bodies` and the
velocities from :func:`gyrowheel.models.whipple.kinematics.velocities` (the model's own dependent
rates: rolling without slip at both wheels); ``from_engine`` reads the angles and the
independent speeds off the hinges (continuous: the wheel angles are never wrapped) and the rear
contact point (x, y) as the point a radius below C_R in the rear wheel's plane (the knife edge's
contact). tests/test_engine_mujoco_whipple.py checks every MuJoCo body pose and velocity against
geometry.py and kinematics.py at asymmetric states, so that these readings are Meijaard's angles.
"""

from __future__ import annotations

import numpy as np

from ....models.whipple import geometry as geo
from ....models.whipple import kinematics as kin

__all__ = ["C", "NQ", "NV", "QPOS", "to_engine", "from_engine", "poses", "contact_diagnostics", "roll",
           "steer", "roundtrip_error"]

C = np.diag([1.0, -1.0, -1.0])  # Meijaard's ground axes -> MuJoCo's world axes (a half turn about x)
NQ = NV = 9
# qpos (= qvel) index of each joint
QPOS = {"x": 0, "y": 1, "z": 2, "yaw": 3, "roll": 4, "pitch": 5, "rear_wheel": 6, "steer": 7, "front_wheel": 8}


def to_engine(row, params, *, height: float | None = None):
    """(qpos (9,), qvel (9,)) of one state row (x, y, yaw, roll, pitch, steer, rear_wheel,
    front_wheel, roll_rate, rear_wheel_rate, steer_rate): the pitch and the yaw, pitch and front
    wheel rates the model's own (solved from the contact constraints, kinematics.velocities),
    C_R a radius above the rear contact in the wheel plane (``height``: C_R's height instead,
    m) moving as it does rolling without slip."""
    row = np.asarray(row, dtype=float)
    v = kin.velocities(row, params)
    c_r = C @ v["C_R"]
    if height is not None:
        c_r[2] = height
    qpos = np.empty(NQ)
    qpos[0:3] = c_r - np.array([0.0, 0.0, params.rR])
    yaw_d, roll_d, pitch_d, steer_d, rear_d, front_d = v["rates"]
    qpos[3:] = (row[2], row[3], v["pitch"], row[6], row[5], row[7])
    qvel = np.empty(NV)
    qvel[0:3] = C @ v["v_CR"]
    qvel[3:] = (yaw_d, roll_d, pitch_d, rear_d, steer_d, front_d)
    return qpos, qvel


def from_engine(qpos, qvel, params) -> np.ndarray:
    """State rows (N, 11) of N engine states (geometry.chain_rows): the hinge readings as they are, the
    rear knife edge's contact (x, y) from C_R and the independent speeds."""
    return geo.chain_rows((np.atleast_2d(qpos)[:, 0:3] + np.array([0.0, 0.0, params.rR])) @ C, qpos, qvel, QPOS, params)


def roll(qpos) -> np.ndarray:
    """The roll angles (rad) of (N, 9) qpos (the fall check)."""
    return np.atleast_2d(qpos)[:, QPOS["roll"]]


def steer(qpos) -> np.ndarray:
    """The steer angles (rad) of (N, 9) qpos (the domain check)."""
    return np.atleast_2d(qpos)[:, QPOS["steer"]]


# ------------------------------------------------------------------ poses of MuJoCo states (vectorized)


def poses(qpos, qvel, params) -> dict:
    """Meijaard-frame poses and velocities of N engine states, whatever the contacts do (the
    centre's height and velocity are the engine's own): ``C_R``, ``C_F`` (N, 3) the wheel
    centres, ``R_B``, ``R_H`` (N, 3, 3), ``v_CR``, ``v_CF`` and ``w_B``, ``w_H``, ``w_R``, ``w_F``
    (N, 3). The same formulas as geometry.py and kinematics.py, for every row at once and without
    the rolling constraints (the diagnostics measure how far the engine is from them)."""
    q = np.atleast_2d(qpos)
    u = np.atleast_2d(qvel)
    return geo.chain_poses((q[:, 0:3] + np.array([0.0, 0.0, params.rR])) @ C, u[:, 0:3] @ C, q, u, QPOS, params)


def contact_diagnostics(qpos, qvel, params) -> dict:
    """Per wheel (``rear_``, ``front_``): ``slip`` (m/s, the horizontal speed of the wheel's
    material point at its knife edge's lowest point) and ``penetration`` (m, how far that point
    is below the ground); ``slip`` and ``penetration``: the larger of the two wheels' (the
    harness's columns)."""
    return geo.knife_edge_contacts(poses(qpos, qvel, params), params)


def roundtrip_error(scenario) -> float:
    """Max abs difference of state rows mapped to qpos/qvel and back: the scenario's initial state
    and two asymmetric ones (every coordinate and speed nonzero, the roll of both signs; the
    pitch solved from the contact constraint, models/whipple/scenario.py: roundtrip_states)."""
    from ....contract import roundtrip_states

    q, u = roundtrip_states(scenario)
    err = 0.0
    for i in range(len(q)):
        row = np.concatenate([q[i], u[i]])
        qpos, qvel = to_engine(row, scenario.params)
        back = from_engine(qpos, qvel, scenario.params)[0]
        err = max(err, float(np.abs(back - row).max()))
    return err
