"""The bicycle's velocities from a state row: the one place its rates become body velocities.

With the positions of :mod:`gyrowheel.models.whipple.geometry`, this is what an engine needs
to start from a scenario's state: every body's angular velocity and the velocity of any of
its points, in the ground frame (Meijaard's axes: x forward, y right, z down). The dependent
rates (yaw, pitch, front wheel) are the model's own (``dynamics.state_speeds``: the rolling
constraints and the holonomic contact condition). Exact (no differencing):

* omega_B = yaw' z + roll' Rz(yaw) x + pitch' Rz(yaw) Rx(roll) y; omega_H = omega_B + steer' d
  (d the steer axis); omega_R = omega_B + thR' y_B; omega_F = omega_H + thF' y_H;
* the rear wheel rolls: v(C_R) = omega_R x (C_R - P_R); B's points: v(C_R) + omega_B x (p - C_R);
  H's points: about the steer axis' ground point S (fixed in B and H);
* the rear contact's path: d/dt P_R = v(C_R) + (yaw' z + roll' Rz x) x (P_R - C_R).

tests/models/whipple/test_whipple_kinematics.py checks them against central differences of the
geometry along a reference run, and the front wheel's contact velocity against zero.
"""

from __future__ import annotations

import numpy as np

from .geometry import bodies, rot_x, rot_z

__all__ = ["velocities", "point_velocity"]


def velocities(row, params, p=None) -> dict:
    """``geometry.bodies(row)`` plus ``w_B``, ``w_H``, ``w_R``, ``w_F`` (rad/s), ``v_CR``, ``v_CF``,
    ``v_S`` (m/s, the wheel centres and the steer axis' ground point), ``v_PR`` (the rear contact
    point's path velocity: (x', y', 0)), and the model's rates ``rates`` = (yaw', roll', pitch',
    steer', rear_wheel', front_wheel') of this row (``p``: the packed parameters, made if None)."""
    from .dynamics import state_speeds
    from .packed import pack

    x = np.asarray(row, dtype=float)
    pk = pack(params) if p is None else p
    out = np.empty(7)
    state_speeds(x[:11], pk, out)
    thB = out[0]
    u_psi, u_phi, u_thB, u_delta, u_thR, u_thF = out[1:]
    xs = x.copy()
    xs[4] = thB  # the solved pitch: the geometry at the constraint's own pitch
    b = bodies(xs, params)
    yaw, roll = xs[2], xs[3]
    ez = np.array([0.0, 0.0, 1.0])
    Rz = rot_z(yaw)
    w_yr = u_psi * ez + u_phi * (Rz @ np.array([1.0, 0.0, 0.0]))
    w_B = w_yr + u_thB * (Rz @ rot_x(roll) @ np.array([0.0, 1.0, 0.0]))
    d = b["S_ground"] - b["S_top"]
    d = d / np.linalg.norm(d)
    w_H = w_B + u_delta * d
    w_R = w_B + u_thR * b["R_B"][:, 1]
    w_F = w_H + u_thF * b["R_H"][:, 1]
    v_CR = np.cross(w_R, b["C_R"] - b["P_R"])
    v_S = v_CR + np.cross(w_B, b["S_ground"] - b["C_R"])
    v_CF = v_S + np.cross(w_H, b["C_F"] - b["S_ground"])
    v_PR = v_CR + np.cross(w_yr, b["P_R"] - b["C_R"])
    return dict(b, w_B=w_B, w_H=w_H, w_R=w_R, w_F=w_F, v_CR=v_CR, v_S=v_S, v_CF=v_CF, v_PR=v_PR,
                rates=np.array([u_psi, u_phi, u_thB, u_delta, u_thR, u_thF]), pitch=thB)


def point_velocity(v: dict, body: str, point) -> np.ndarray:
    """The ground-frame velocity (m/s) of ``point`` (ground coordinates, m) fixed in ``body``:
    "B" (rear frame), "H" (front frame), "R" or "F" (the wheels), from :func:`velocities`."""
    point = np.asarray(point, dtype=float)
    if body == "B":
        return v["v_CR"] + np.cross(v["w_B"], point - v["C_R"])
    if body == "R":
        return v["v_CR"] + np.cross(v["w_R"], point - v["C_R"])
    if body == "H":
        return v["v_S"] + np.cross(v["w_H"], point - v["S_ground"])
    if body == "F":
        return v["v_CF"] + np.cross(v["w_F"], point - v["C_F"])
    raise ValueError(f"body {body!r}: one of B, H, R, F")
