"""The bicycle's state rows <-> Pinocchio's (q, v): the only place that converts.

The tree (``build.py``) is built in Meijaard's own axes with one joint per model coordinate, so
Pinocchio's q is the row's eight coordinates (x, y of the rear contact, yaw, roll, pitch, steer,
rear_wheel, front_wheel), reordered by :class:`~.dynamics.Layout` (Pinocchio orders the joints
depth first: rear_wheel before steer), and v their rates. The integrator's state is the row
itself (the eight coordinates and the three independent speeds: roll, rear wheel and steer
rates); the engine's own projection (``dynamics.py``) gives the five dependent rates.

:func:`to_pin` takes the rates from :mod:`gyrowheel.models.whipple.kinematics` (the model's own
dependent yaw, pitch and front wheel rates and the rear contact's path velocity), so that a
state converts without the engine; :func:`row_from_pin` goes back. :func:`poses` are the
bodies' frames and velocities from Pinocchio's forward kinematics and :func:`row_from_poses`
the row read back from them (the wheel angles unwrapped against a previous value);
``roundtrip_error`` checks both on every built-in scenario (the contract test).
"""

from __future__ import annotations

import math

import numpy as np

from ....models.whipple import geometry as G
from ....models.whipple import kinematics as K
from .build import DOWN, steer_axis
from .dynamics import IND, Layout

__all__ = ["to_pin", "row_from_pin", "poses", "poses_from_row", "row_from_poses", "contact_points",
           "roundtrip_error", "BODY_JOINT"]

# the joint whose frame is each body's (R_B: the pitch joint's, R_H: the steer joint's, ...)
BODY_JOINT = {"B": "pitch", "H": "steer", "R": "rear_wheel", "F": "front_wheel"}


def _a(x):
    return np.asarray(x, dtype=float)


def to_pin(lay: Layout, row, params, p=None):
    """(q, v) of the tree for one state row: q the row's coordinates (its pitch included), v
    their rates from the model's kinematics (``kinematics.velocities``: x', y' of the rear
    contact and the six angle rates)."""
    row = _a(row)
    vel = K.velocities(row, params, p)
    rates = np.r_[vel["v_PR"][:2], vel["rates"]]
    return lay.q_of(row[:8]), lay.q_of(rates)


def row_from_pin(lay: Layout, q, v) -> np.ndarray:
    """The state row of (q, v): the coordinates, then the rates of roll, rear wheel and steer."""
    c, cd = lay.coords_of(q), lay.coords_of(v)
    return np.r_[c, cd[IND]]


def poses(pin, model, data, lay: Layout, q, v) -> dict:
    """The bodies' frames ``R_B``, ``R_H``, ``R_R``, ``R_F``, wheel centres ``C_R``, ``C_F``, their
    velocities ``v_CR``, ``v_CF`` and angular velocities ``w_B``, ``w_H``, ``w_R``, ``w_F``
    (ground axes) from Pinocchio's forward kinematics of (q, v)."""
    pin.forwardKinematics(model, data, _a(q), _a(v))
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    out = {}
    for body, joint in BODY_JOINT.items():
        j = lay.jid[joint]
        out[f"R_{body}"] = data.oMi[j].rotation.copy()
        out[f"w_{body}"] = pin.getVelocity(model, data, j, LWA).angular.copy()
    for wheel, joint in (("R", "pitch"), ("F", "front_wheel")):  # C_R: the pitch joint's origin
        j = lay.jid[joint]
        out[f"C_{wheel}"] = data.oMi[j].translation.copy()
        out[f"v_C{wheel}"] = pin.getVelocity(model, data, j, LWA).linear.copy()
    return out


def poses_from_row(row, params, p=None) -> dict:
    """The same quantities from the model's geometry and kinematics (what Pinocchio must give)."""
    v = K.velocities(row, params, p)
    return {"R_B": v["R_B"], "R_H": v["R_H"], "R_R": v["R_wR"], "R_F": v["R_wF"], "C_R": v["C_R"],
            "C_F": v["C_F"], "w_B": v["w_B"], "w_H": v["w_H"], "w_R": v["w_R"], "w_F": v["w_F"],
            "v_CR": v["v_CR"], "v_CF": v["v_CF"]}


def _unwrap(a: float, near: float) -> float:
    return a + 2.0 * math.pi * round((near - a) / (2.0 * math.pi))


def row_from_poses(poses: dict, params, near=(0.0, 0.0)) -> np.ndarray:
    """The state row from the bodies' poses and angular velocities: B = Rz(yaw) Rx(roll)
    Ry(pitch), H = B turned by steer about the steer axis, the wheels B and H turned about their
    y axes (geometry.py); the wheel angles within half a turn of ``near``; the roll rate from
    w_B = yaw' z + roll' Rz x + pitch' Rz Rx y, the steer and wheel rates from the relative
    angular velocities about their axes; the rear contact P_R = C_R - Rz Rx (0, 0, -rR)."""
    RB, RH = _a(poses["R_B"]), _a(poses["R_H"])
    roll = math.asin(max(-1.0, min(1.0, RB[2, 1])))
    yaw = math.atan2(-RB[0, 1], RB[1, 1])
    pitch = math.atan2(-RB[2, 0], RB[2, 2])
    d = steer_axis(params)
    S = RB.T @ RH  # about(d, steer)
    sin_s = 0.5 * np.dot([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]], d)
    steer = math.atan2(sin_s, 0.5 * (np.trace(S) - 1.0))
    WR = RB.T @ _a(poses["R_R"])
    WF = RH.T @ _a(poses["R_F"])
    thR = _unwrap(math.atan2(WR[0, 2], WR[0, 0]), near[0])
    thF = _unwrap(math.atan2(WF[0, 2], WF[0, 0]), near[1])
    Rz = G.rot_z(yaw)
    A = np.column_stack([DOWN, Rz[:, 0], (Rz @ G.rot_x(roll))[:, 1]])
    _, roll_rate, _ = np.linalg.solve(A, _a(poses["w_B"]))
    steer_rate = float(np.dot(_a(poses["w_H"]) - _a(poses["w_B"]), RB @ d))
    rear_rate = float(np.dot(_a(poses["w_R"]) - _a(poses["w_B"]), RB[:, 1]))
    P = _a(poses["C_R"]) - (Rz @ G.rot_x(roll)) @ np.array([0.0, 0.0, -params.rR])
    return np.array([P[0], P[1], yaw, roll, pitch, steer, thR, thF, roll_rate, rear_rate, steer_rate])


def contact_points(R_wheel, C, v_C, w, r: float) -> dict:
    """A wheel's contact from its pose and velocity (ground axes; arrays (..., 3, 3), (..., 3)):
    the lowest point of its rim ``P`` (geometry.py's: the wheel plane's steepest descent from the
    centre), the velocity ``vP`` of its material point there (zero when it rolls without slip),
    ``slip`` (its horizontal part, m/s) and ``penetration`` (z of P, m: below the ground when
    positive, z down)."""
    axle = _a(R_wheel)[..., :, 1]
    g = DOWN - np.sum(DOWN * axle, -1)[..., None] * axle
    arm = r * g / np.linalg.norm(g, axis=-1)[..., None]
    vP = _a(v_C) + np.cross(_a(w), arm)
    return {"P": _a(C) + arm, "vP": vP, "slip": np.linalg.norm(vP[..., :2], axis=-1),
            "penetration": (_a(C) + arm)[..., 2]}


def roundtrip_error(scenario) -> float:
    """Max abs difference after row -> (q, v) -> row, and row -> Pinocchio's poses of (q, v) ->
    row, for the scenario's initial state and two asymmetric ones (the model's
    ``roundtrip_states``; the contract test)."""
    import pinocchio as pin

    from ....models.whipple.packed import pack
    from .build import build_model

    sc = scenario
    params = sc.params
    p = pack(params)
    model, _ = build_model(params)
    data = model.createData()
    lay = Layout(model)
    qs, us = sc.spec.schema.roundtrip_states(sc)
    err = 0.0
    for qi, ui in zip(qs, us):
        row = np.concatenate([qi, ui])
        q, v = to_pin(lay, row, params, p)
        err = max(err, float(np.max(np.abs(row_from_pin(lay, q, v) - row))))
        back = row_from_poses(poses(pin, model, data, lay, q, v), params, near=(row[6] + 0.4, row[7] - 0.4))
        err = max(err, float(np.max(np.abs(back - row))))
    return err
