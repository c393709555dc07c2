"""The bicycle's state rows <-> the coordinates of the Exudyn kinematic tree: the only place that converts.

The Exudyn model is built in Meijaard's own axes (x forward, y right, z down): the one frame
conversion is :data:`DOWN` (gravity along +z, the ground's upward normal -z, ``build.py``), so
positions, rotations and angular velocities read from Exudyn are the model's without a sign
change. The tree's joint coordinates are the model's angles (``build.py`` has the chain)::

    root ``contact``: x, y (PrismaticX, PrismaticY: the rear contact point)   -> the row's x, y
    root ``centre``:  xc, yc, zc (PrismaticX/Y/Z: the rear wheel centre C_R) -> x, y from C_R
    then yaw (RevoluteZ), roll (RevoluteX), pitch (RevoluteY: the rear frame B), steer
    (RevoluteZ of a joint frame whose z axis is the steer axis: the front frame H), rear_wheel
    (RevoluteY on B), front_wheel (RevoluteY on H, its joint frame turned back to H's axes)

Positions come from :mod:`gyrowheel.models.whipple.geometry` and velocities from
:mod:`gyrowheel.models.whipple.kinematics` only (the model's own dependent rates: the yaw,
pitch and front wheel rates solved from the front contact's constraints), so an engine run
starts exactly on the model's constraint manifold. Back: from the tree coordinates
(:func:`row_from_coordinates`, the stepper's rows) or from the bodies' poses and angular
velocities as Exudyn reports them (:func:`row_from_poses`, with the wheel angles unwrapped
against a previous value); ``roundtrip_error`` checks both on every built-in scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ....models.whipple import geometry as G
from ....models.whipple import kinematics as K

__all__ = ["DOWN", "ROOTS", "ANGLES", "Layout", "layout", "coordinates_from_row", "initial_coordinates",
           "row_from_coordinates", "row_from_poses", "poses_from_row", "tree_kinematics", "contact_points",
           "steer_axis", "roundtrip_error"]

# Meijaard's ground axes are Exudyn's world axes; "down" is +z (gravity g DOWN, ground normal -DOWN)
DOWN = np.array([0.0, 0.0, 1.0])
ROOTS = ("contact", "centre")
ANGLES = ("yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel")


@dataclass(frozen=True)
class Layout:
    """Which coordinate of the tree's node is which (the module docstring)."""

    root: str

    @property
    def base(self) -> tuple:
        return ("x", "y") if self.root == "contact" else ("xc", "yc", "zc")

    @property
    def names(self) -> tuple:
        return self.base + ANGLES

    @property
    def n(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    @property
    def i_angles(self) -> int:
        """Index of the first angle (yaw); the angles follow in the model's order."""
        return len(self.base)


def layout(root: str) -> Layout:
    if root not in ROOTS:
        raise ValueError(f"root must be one of {', '.join(ROOTS)}, got {root!r}")
    return Layout(root)


def steer_axis(params) -> np.ndarray:
    """The steer axis in the rear frame B (unit, pointing down), from the geometry's reference
    configuration (its head and ground points)."""
    b = G.bodies(np.zeros(8), params)
    d = b["S_ground"] - b["S_top"]
    return d / np.linalg.norm(d)


def coordinates_from_row(lay: Layout, row, params, p=None):
    """(c, cdot) of the tree for one state row (x, y, yaw, roll, pitch, steer, rear_wheel,
    front_wheel, roll_rate, rear_wheel_rate, steer_rate); the dependent rates are the model's
    (``kinematics.velocities``), the coordinates the row's own (its pitch included)."""
    row = np.asarray(row, dtype=float)
    v = K.velocities(row, params, p)
    if lay.root == "contact":
        base, base_d = [row[0], row[1]], [v["v_PR"][0], v["v_PR"][1]]
    else:
        base, base_d = list(v["C_R"]), list(v["v_CR"])
    c = np.array(base + list(row[2:8]), dtype=float)
    cd = np.array(base_d + list(v["rates"]), dtype=float)
    return c, cd


def initial_coordinates(scenario, lay: Layout, p=None):
    """(c0, cdot0) of a scenario's initial state (``ModelSpec.initial_row``)."""
    return coordinates_from_row(lay, scenario.spec.initial_row(scenario), scenario.params, p)


def _a(x):
    return np.asarray(x, dtype=float)


def row_from_coordinates(lay: Layout, c, cdot, rR: float) -> np.ndarray:
    """State rows (..., 11) from tree coordinates and rates (..., lay.n). Root ``centre``: the
    rear contact is the wheel centre less geometry's C_R - P_R = Rz(yaw) Rx(roll) (0, 0, -rR)."""
    c, cd = _a(c), _a(cdot)
    k = lay.i_angles
    ang = c[..., k:k + 6]
    if lay.root == "contact":
        x, y = c[..., 0], c[..., 1]
    else:
        yaw, roll = ang[..., 0], ang[..., 1]
        x = c[..., 0] + rR * np.sin(yaw) * np.sin(roll)
        y = c[..., 1] - rR * np.cos(yaw) * np.sin(roll)
    rates = cd[..., k:k + 6]
    speeds = np.stack([rates[..., 1], rates[..., 4], rates[..., 3]], -1)  # roll, rear wheel, steer
    return np.concatenate([x[..., None], y[..., None], ang, speeds], -1)


def poses_from_row(row, params, p=None) -> dict:
    """The bodies' frames, wheel centres and angular velocities of one state row, from the
    model's geometry and kinematics: what Exudyn must report for it (``row_from_poses``' input)."""
    v = K.velocities(row, params, p)
    return {"R_B": v["R_B"], "R_H": v["R_H"], "R_R": v["R_wR"], "R_F": v["R_wF"], "C_R": v["C_R"],
            "C_F": v["C_F"], "w_B": v["w_B"], "w_H": v["w_H"], "w_R": v["w_R"], "w_F": v["w_F"],
            "v_CR": v["v_CR"], "v_CF": v["v_CF"]}


def _unwrap(a: float, near: float) -> float:
    return a + 2.0 * math.pi * round((near - a) / (2.0 * math.pi))


def row_from_poses(poses: dict, params, near=(0.0, 0.0)) -> np.ndarray:
    """The state row from the bodies' poses and angular velocities (ground axes): ``R_B``, ``R_H``
    (the rear and front frames), ``R_R``, ``R_F`` (the wheels, spin included), ``C_R`` (the rear
    wheel centre), ``w_B``, ``w_H``, ``w_R`` (rad/s). B = Rz(yaw) Rx(roll) Ry(pitch)
    (geometry), H = B turned by steer about the steer axis, the wheels B and H turned about
    their y axes; the wheel angles are taken within half a turn of ``near`` (unwrapped)."""
    RB, RH = _a(poses["R_B"]), _a(poses["R_H"])
    roll = math.asin(max(-1.0, min(1.0, RB[2, 1])))
    yaw = math.atan2(-RB[0, 1], RB[1, 1])
    pitch = math.atan2(-RB[2, 0], RB[2, 2])
    d = steer_axis(params)
    S = RB.T @ RH  # about(d, steer)
    sin_s = 0.5 * np.dot([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]], d)
    steer = math.atan2(sin_s, 0.5 * (np.trace(S) - 1.0))
    WR = RB.T @ _a(poses["R_R"])  # Ry(rear_wheel)
    WF = RH.T @ _a(poses["R_F"])  # Ry(front_wheel)
    thR = _unwrap(math.atan2(WR[0, 2], WR[0, 0]), near[0])
    thF = _unwrap(math.atan2(WF[0, 2], WF[0, 0]), near[1])
    # w_B = yaw' z + roll' Rz x + pitch' Rz Rx y (kinematics)
    Rz = G.rot_z(yaw)
    A = np.column_stack([DOWN, Rz[:, 0], (Rz @ G.rot_x(roll))[:, 1]])
    _, roll_rate, _ = np.linalg.solve(A, _a(poses["w_B"]))
    steer_rate = float(np.dot(_a(poses["w_H"]) - _a(poses["w_B"]), RB @ d))
    rear_rate = float(np.dot(_a(poses["w_R"]) - _a(poses["w_B"]), RB[:, 1]))
    C = _a(poses["C_R"])  # geometry: C_R = P_R + Rz(yaw) Rx(roll) (0, 0, -rR)
    P = C - (Rz @ G.rot_x(roll)) @ np.array([0.0, 0.0, -params.rR])
    return np.array([P[0], P[1], yaw, roll, pitch, steer, thR, thF, roll_rate, rear_rate, steer_rate])


def tree_kinematics(lay: Layout, c, cdot, params) -> dict:
    """The tree's forward kinematics from its coordinates and rates (..., lay.n), in numpy,
    written with geometry's frames and reference-configuration points (Exudyn computes the same;
    a test compares): frames ``R_B``, ``R_H``, ``R_R``, ``R_F``, wheel centres ``C_R``, ``C_F``,
    their velocities ``v_CR``, ``v_CF`` and the angular velocities ``w_B``, ``w_H``, ``w_R``, ``w_F``."""
    c, cd = _a(c), _a(cdot)
    k = lay.i_angles
    yaw, roll, pitch, steer, thR, thF = (c[..., k + i] for i in range(6))
    dyaw, droll, dpitch, dsteer, dthR, dthF = (cd[..., k + i] for i in range(6))
    ref = G.bodies(np.zeros(8), params)
    d = steer_axis(params)
    S0 = ref["S_ground"] - ref["C_R"]  # in B
    F0 = ref["C_F"] - ref["S_ground"]  # in B (= H in the reference configuration)

    def rz(a):
        ca, sa, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([ca, -sa, z], -1), np.stack([sa, ca, z], -1), np.stack([z, z, o], -1)], -2)

    def rx(a):
        ca, sa, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([o, z, z], -1), np.stack([z, ca, -sa], -1), np.stack([z, sa, ca], -1)], -2)

    def ry(a):
        ca, sa, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([ca, z, sa], -1), np.stack([z, o, z], -1), np.stack([-sa, z, ca], -1)], -2)

    def about(a):  # Rodrigues about d (geometry.about)
        Kd = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        return (np.eye(3) + np.sin(a)[..., None, None] * Kd + (1.0 - np.cos(a))[..., None, None] * (Kd @ Kd))

    mv = np.matmul
    RZ, RZX = rz(yaw), mv(rz(yaw), rx(roll))
    RB = mv(RZX, ry(pitch))
    RH = mv(RB, about(steer))
    w_B = (dyaw[..., None] * DOWN + droll[..., None] * RZ[..., :, 0] + dpitch[..., None] * RZX[..., :, 1])
    w_H = w_B + dsteer[..., None] * mv(RB, d)
    w_R = w_B + dthR[..., None] * RB[..., :, 1]
    w_F = w_H + dthF[..., None] * RH[..., :, 1]
    if lay.root == "centre":
        C_R, v_CR = c[..., 0:3], cd[..., 0:3]
    else:
        P = np.stack([c[..., 0], c[..., 1], np.zeros_like(yaw)], -1)
        vP = np.stack([cd[..., 0], cd[..., 1], np.zeros_like(yaw)], -1)
        r = mv(RZX, np.array([0.0, 0.0, -params.rR]))
        w_yr = dyaw[..., None] * DOWN + droll[..., None] * RZ[..., :, 0]
        C_R, v_CR = P + r, vP + np.cross(w_yr, r)
    rS = mv(RB, S0)
    rF = mv(RH, F0)
    C_F = C_R + rS + rF
    v_CF = v_CR + np.cross(w_B, rS) + np.cross(w_H, rF)
    return {"R_B": RB, "R_H": RH, "R_R": mv(RB, ry(thR)), "R_F": mv(RH, ry(thF)), "C_R": C_R, "C_F": C_F,
            "v_CR": v_CR, "v_CF": v_CF, "w_B": w_B, "w_H": w_H, "w_R": w_R, "w_F": w_F}


def contact_points(R_wheel, C, v_C, w, r: float) -> dict:
    """A wheel's contact from its pose and velocity (ground axes; arrays (..., 3, 3), (..., 3)):
    the lowest point of its rim ``P`` (geometry's: the wheel plane's steepest descent from the
    centre), the velocity ``vP`` of its material point there (zero when it rolls without slip:
    the rolling joint's constraint), ``slip`` (its horizontal part, m/s) and ``penetration``
    (z of P, m: below the ground when positive, z down)."""
    axle = _a(R_wheel)[..., :, 1]
    g = DOWN - np.sum(DOWN * axle, -1)[..., None] * axle
    arm = r * g / np.linalg.norm(g, axis=-1)[..., None]
    vP = _a(v_C) + np.cross(_a(w), arm)
    return {"P": _a(C) + arm, "vP": vP, "slip": np.linalg.norm(vP[..., :2], axis=-1),
            "penetration": (_a(C) + arm)[..., 2]}


def roundtrip_error(scenario) -> float:
    """Max abs difference after row -> tree coordinates -> row and row -> body poses -> row,
    with both roots, for the scenario's initial state and two asymmetric ones (the model's
    ``roundtrip_states``: every coordinate and speed nonzero, both roll signs; the contract test)."""
    from ....models.whipple.packed import pack

    sc = scenario
    params = sc.params
    p = pack(params)
    q, u = sc.spec.schema.roundtrip_states(sc)
    err = 0.0
    for qi, ui in zip(q, u):
        row = np.concatenate([qi, ui])
        for root in ROOTS:
            lay = layout(root)
            c, cd = coordinates_from_row(lay, row, params, p)
            back = row_from_coordinates(lay, c, cd, params.rR)
            err = max(err, float(np.max(np.abs(back - row))))
        poses = poses_from_row(row, params, p)
        back = row_from_poses(poses, params, near=(row[6] + 0.4, row[7] - 0.4))
        err = max(err, float(np.max(np.abs(back - row))))
    return err
