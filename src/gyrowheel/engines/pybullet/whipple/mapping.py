"""The bicycle's state row <-> the PyBullet chain's joint state: the only place where this engine
converts the bicycle's states.

The chain (``build.py``): three slides carry the rear wheel centre, then the joints yaw, roll,
pitch (each about its axis as turned by the earlier ones: Meijaard's R_B = Rz(yaw) Rx(roll)
Ry(pitch)); the rear wheel, the front frame (steer) and the front wheel are hinged below::

    jpos = [X, Y, Z - rR, yaw, roll, pitch, rear_wheel, steer, front_wheel]      (9 joints)
    jvel = d/dt jpos

(X, Y, Z) is the rear wheel centre C_R in PyBullet's world (x forward, y left, z up).
Meijaard's ground axes (x forward, y right, z down) and PyBullet's differ by a half turn about x:
p_pybullet = C p_meijaard, C = diag(1, -1, -1) (:data:`C`).

The rims are not knife edges: PyBullet's 1 mm collision margin rounds each contact cylinder
into a torus (:class:`Rim`: tube radius rho about a circle of radius R = r + offset - rho, plus
a flat band of half-width hh when the cylinder is thicker than the margin). ``to_engine`` takes
the positions from :func:`gyrowheel.models.whipple.geometry.bodies` and the velocities from
:func:`gyrowheel.models.whipple.kinematics.velocities` (the model's own dependent rates), puts
C_R at the height where the *engine's* rear rim touches the ground (the knife edge's rR cos(roll)
+ rho (1 - cos roll) with the default rim) and gives it the velocity that leaves that rim's
material contact point at rest; the joint angles and rates are the model's. ``from_engine``
reads the angles and the independent speeds off the joints (continuous: never wrapped) and the
rear contact point (x, y) as the knife edge's: rR from C_R in the rear wheel's plane, down the
yawed-and-rolled frame (independent of C_R's height, so the round trip is exact).
"""

from __future__ import annotations

import numpy as np

from ....models.whipple import geometry as geo
from ....models.whipple.rim import Rim, resting_rear_centre, rims

__all__ = ["C", "N_JOINTS", "J", "Rim", "to_engine", "from_engine", "poses", "contact_diagnostics", "roll",
           "steer", "roundtrip_error", "rims"]

C = np.diag([1.0, -1.0, -1.0])  # Meijaard's ground axes -> PyBullet's world axes (a half turn about x)
N_JOINTS = 9
# joint index of each coordinate
J = {"x": 0, "y": 1, "z": 2, "yaw": 3, "roll": 4, "pitch": 5, "rear_wheel": 6, "steer": 7, "front_wheel": 8}


def to_engine(row, params, rear_rim: Rim | None = None):
    """(jpos (9,), jvel (9,)) of one state row (x, y, yaw, roll, pitch, steer, rear_wheel,
    front_wheel, roll_rate, rear_wheel_rate, steer_rate): the pitch and the yaw, pitch and front
    wheel rates the model's own (kinematics.velocities), C_R where the engine's rear rim
    (``rear_rim``; default the knife edge) touches the ground and moving so that the rim's
    material contact point is at rest."""
    row = np.asarray(row, dtype=float)
    c_r, v_cr, v = resting_rear_centre(row, params, rear_rim)
    jpos = np.empty(N_JOINTS)
    jpos[0:3] = C @ c_r - np.array([0.0, 0.0, params.rR])
    yaw_d, roll_d, pitch_d, steer_d, rear_d, front_d = v["rates"]
    jpos[3:] = (row[2], row[3], v["pitch"], row[6], row[5], row[7])
    jvel = np.empty(N_JOINTS)
    jvel[0:3] = C @ v_cr
    jvel[3:] = (yaw_d, roll_d, pitch_d, rear_d, steer_d, front_d)
    return jpos, jvel


def from_engine(jpos, jvel, params) -> np.ndarray:
    """State rows (N, 11) of N engine states (geometry.chain_rows): the joint readings as they are, the
    rear knife edge's contact (x, y) from C_R and the independent speeds."""
    return geo.chain_rows((np.atleast_2d(jpos)[:, 0:3] + np.array([0.0, 0.0, params.rR])) @ C, jpos, jvel, J, params)


def roll(jpos) -> np.ndarray:
    return np.atleast_2d(jpos)[:, J["roll"]]


def steer(jpos) -> np.ndarray:
    return np.atleast_2d(jpos)[:, J["steer"]]


# ------------------------------------------------------------------ poses of engine states (vectorized)


def poses(jpos, jvel, params) -> dict:
    """Meijaard-frame poses and velocities of N engine states, whatever the contacts do (the
    centre's height and velocity are the engine's own): ``C_R``, ``C_F`` (N, 3), ``R_B``,
    ``R_H`` (N, 3, 3), ``v_CR``, ``v_CF``, ``w_B``, ``w_H``, ``w_R``, ``w_F`` (N, 3): the
    formulas of geometry.py and kinematics.py for every row at once, without the rolling
    constraints (the diagnostics measure how far the engine is from them)."""
    q = np.atleast_2d(jpos)
    u = np.atleast_2d(jvel)
    return geo.chain_poses((q[:, 0:3] + np.array([0.0, 0.0, params.rR])) @ C, u[:, 0:3] @ C, q, u, J, params)


def contact_diagnostics(jpos, jvel, params, rear_rim: Rim | None = None, front_rim: Rim | None = None) -> dict:
    """Per wheel (``rear_``, ``front_``): ``slip`` (m/s, the horizontal speed of the wheel's
    material point at the engine rim's lowest point), ``penetration`` (m, how far the knife
    edge's lowest point is below the ground: it includes the rim's rounding, -rho (1 - cos) of
    the wheel's camber) and ``gap`` (m, the engine rim's lowest point above the ground);
    ``slip`` and ``penetration``: the larger of the two wheels' (the harness's columns)."""
    P = poses(jpos, jvel, params)
    out = {}
    for w, centre, vc, om, R, r, rim in (("rear", P["C_R"], P["v_CR"], P["w_R"], P["R_B"], params.rR, rear_rim),
                                         ("front", P["C_F"], P["v_CF"], P["w_F"], P["R_H"], params.rF, front_rim)):
        axle = R[:, :, 1]
        knife = Rim(r).offset(axle)
        off = (rim or Rim(r)).offset(axle)
        v = vc + np.cross(om, off)
        out[f"{w}_slip"] = np.hypot(v[:, 0], v[:, 1])
        out[f"{w}_penetration"] = centre[:, 2] + knife[:, 2]
        out[f"{w}_gap"] = -(centre[:, 2] + off[:, 2])
    out["slip"] = np.maximum(out["rear_slip"], out["front_slip"])
    out["penetration"] = np.maximum(out["rear_penetration"], out["front_penetration"])
    return out


def roundtrip_error(scenario) -> float:
    """Max abs difference of state rows mapped to the joint state and back (the knife edge and the
    default rims): the scenario's initial state and two asymmetric ones (models/whipple/scenario.py:
    roundtrip_states)."""
    from ....contract import roundtrip_states
    from .build import BULLET_MARGIN, OPTIONS

    q, u = roundtrip_states(scenario)
    par = scenario.params
    err = 0.0
    for rim in (None, rims(par, OPTIONS["half_height"], OPTIONS["rim_offset"], BULLET_MARGIN)[0]):
        for i in range(len(q)):
            row = np.concatenate([q[i], u[i]])
            jpos, jvel = to_engine(row, par, rim)
            back = from_engine(jpos, jvel, par)[0]
            err = max(err, float(np.abs(back - row).max()))
    return err
