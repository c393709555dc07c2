"""The bicycle's state row <-> the DART skeleton's generalized state: the only place where this
engine converts the bicycle's states.

The skeleton (``build.py``): a translational joint carries the rear wheel centre, then the joints
yaw, roll, pitch (Meijaard's R_B = Rz(yaw) Rx(roll) Ry(pitch)); the rear wheel, the front frame
(steer) and the front wheel are hinged below::

    jpos = [X, Y, Z, yaw, roll, pitch, rear_wheel, steer, front_wheel]      (9 coordinates)
    jvel = d/dt jpos

(X, Y, Z) is C_R in DART's world (x forward, y left, z up): p_dart = C p_meijaard, C = diag(1, -1, -1).

The rims are thin cylinders (:class:`Rim`: a flat band of half-width hh along the axle at radius
R, its edges rounded by rho with Bullet's detector). ``to_engine`` takes the positions from
:func:`gyrowheel.models.whipple.geometry.bodies` and the velocities from
:func:`gyrowheel.models.whipple.kinematics.velocities` (the model's own dependent rates), puts
C_R at the height where the *engine's* rear rim touches the ground (the knife edge's
rR cos(roll) + hh |sin roll| with the exact cylinder) and gives it the velocity that leaves
that rim's material contact point at rest; the angles and rates are the model's. ``from_engine``
reads the angles and the independent speeds off the joints (never wrapped) and the rear contact
point (x, y) as the knife edge's: rR from C_R down the yawed-and-rolled frame (independent of
C_R's height, so the round trip is exact). The diagnostics are the knife edges' of
:func:`geometry.knife_edge_contacts` on :func:`geometry.chain_poses` of the engine's state.
"""

from __future__ import annotations

import numpy as np

from ....models.whipple import geometry as geo
from ....models.whipple.rim import Rim, resting_rear_centre, rims
from .build import WHIPPLE_HALF_HEIGHT, C

__all__ = ["C", "N_DOF", "J", "Rim", "rims", "to_engine", "from_engine", "poses", "contact_diagnostics",
           "roundtrip_error"]

N_DOF = 9
J = {"x": 0, "y": 1, "z": 2, "yaw": 3, "roll": 4, "pitch": 5, "rear_wheel": 6, "steer": 7, "front_wheel": 8}


def to_engine(row, params, rear_rim: Rim | None = None):
    """(jpos (9,), jvel (9,)) of one state row (x, y, yaw, roll, pitch, steer, rear_wheel,
    front_wheel, roll_rate, rear_wheel_rate, steer_rate): the pitch and the yaw, pitch and front
    wheel rates the model's own (kinematics.velocities), C_R where the engine's rear rim
    (``rear_rim``; default the knife edge) touches the ground, moving so that the rim's material
    contact point is at rest."""
    row = np.asarray(row, dtype=float)
    c_r, v_cr, v = resting_rear_centre(row, params, rear_rim)
    jpos = np.empty(N_DOF)
    jpos[0:3] = C @ c_r
    yaw_d, roll_d, pitch_d, steer_d, rear_d, front_d = v["rates"]
    jpos[3:] = (row[2], row[3], v["pitch"], row[6], row[5], row[7])
    jvel = np.empty(N_DOF)
    jvel[0:3] = C @ v_cr
    jvel[3:] = (yaw_d, roll_d, pitch_d, rear_d, steer_d, front_d)
    return jpos, jvel


def from_engine(jpos, jvel, params) -> np.ndarray:
    """State rows (N, 11) of N engine states (geometry.chain_rows): the generalized coordinates as they are, the
    rear knife edge's contact (x, y) from C_R and the independent speeds."""
    return geo.chain_rows(np.atleast_2d(jpos)[:, 0:3] @ C, jpos, jvel, J, params)


def poses(jpos, jvel, params) -> dict:
    """Meijaard-frame poses and velocities of N engine states (geometry.chain_poses: the centre's
    height and velocity the engine's own, no rolling constraint imposed)."""
    q = np.atleast_2d(jpos)
    u = np.atleast_2d(jvel)
    return geo.chain_poses(q[:, 0:3] @ C, u[:, 0:3] @ C, q, u, J, params)


def contact_diagnostics(jpos, jvel, params, rear_rim: Rim | None = None, front_rim: Rim | None = None) -> dict:
    """Per wheel (``rear_``, ``front_``) the knife edge's ``slip`` (m/s) and ``penetration`` (m,
    geometry.knife_edge_contacts; the harness's ``slip``, ``penetration`` the larger of the two)
    and the engine rim's ``gap`` (m, its lowest point above the ground)."""
    P = poses(jpos, jvel, params)
    out = geo.knife_edge_contacts(P, params)
    for w, centre, R, r, rim in (("rear", P["C_R"], P["R_B"], params.rR, rear_rim),
                                 ("front", P["C_F"], P["R_H"], params.rF, front_rim)):
        off = (rim or Rim(r)).offset(R[:, :, 1])
        out[f"{w}_gap"] = -(centre[:, 2] + off[:, 2])
    return out


def roundtrip_error(scenario) -> float:
    """Max abs difference of state rows mapped to the generalized state and back (the knife edge
    and the default rim): the scenario's initial state and two asymmetric ones
    (models/whipple/scenario.py: roundtrip_states)."""
    from ....contract import roundtrip_states

    q, u = roundtrip_states(scenario)
    par = scenario.params
    err = 0.0
    for rim in (None, rims(par, WHIPPLE_HALF_HEIGHT)[0]):
        for i in range(len(q)):
            row = np.concatenate([q[i], u[i]])
            jpos, jvel = to_engine(row, par, rim)
            back = from_engine(jpos, jvel, par)[0]
            err = max(err, float(np.abs(back - row).max()))
    return err
