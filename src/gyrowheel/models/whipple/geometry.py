"""Where the bicycle's bodies are, from a state row: the one place the bicycle's coordinates
become points and orientations (the animation draws them; engines map initial states with them).

Meijaard's axes (x forward, y right, z down; right-handed rotations). The rear frame B is the
ground frame turned by yaw about z, roll about the yawed x, pitch about the rolled y:
R_B = Rz(yaw) Rx(roll) Ry(pitch). In the reference configuration (all angles 0) the rear wheel
centre is at (0, 0, -rR) from the rear contact, the front wheel centre at (w, 0, -rF), and the
steer axis, tilted back by lam from the vertical, meets the ground at (w + c, 0, 0) (the trail
c ahead of the front contact); the front frame H is B turned by steer about that axis (pointing
down). The wheels turn about their axles (B's and H's y) by rear_wheel and front_wheel.
A test checks that the front contact computed here lies on the ground along a run (the model's
holonomic constraint) and that both wheel centres sit a radius above their contacts.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rot_x", "rot_y", "rot_z", "about", "rots", "abouts", "bodies", "N_RIM", "chain_poses", "chain_rows",
           "knife_edge_contacts"]

N_RIM = 48


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def about(d: np.ndarray, a: float) -> np.ndarray:
    """The rotation by ``a`` about the unit vector ``d`` (Rodrigues)."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    K = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
    return np.eye(3) + math.sin(a) * K + (1.0 - math.cos(a)) * (K @ K)


def rots(axis: int, a) -> np.ndarray:
    """Rotations (N, 3, 3) by the angles ``a`` (N,) about ground axis ``axis`` (0 x, 1 y, 2 z): the
    vectorised rot_x, rot_y, rot_z (the engines' mappings, every row at once)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if axis == 0:
        rows = ((o, z, z), (z, c, -s), (z, s, c))
    elif axis == 1:
        rows = ((c, z, s), (z, o, z), (-s, z, c))
    else:
        rows = ((c, -s, z), (s, c, z), (z, z, o))
    return np.stack([np.stack(r, -1) for r in rows], -2)


def abouts(d, a) -> np.ndarray:
    """Rotations (N, 3, 3) by the angles ``a`` (N,) about the unit vector ``d`` (Rodrigues): the
    vectorised :func:`about`."""
    K = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
    return np.eye(3) + np.sin(a)[:, None, None] * K + (1.0 - np.cos(a))[:, None, None] * (K @ K)


def bodies(row, params) -> dict:
    """Points (m) and orientations in the ground frame of one state row (x, y, yaw, roll, pitch,
    steer, rear_wheel, front_wheel, ...): rear and front contacts ``P_R``, ``P_F``, wheel centres
    ``C_R``, ``C_F``, the steer axis from the head ``S_top`` to its ground point ``S_ground``,
    the frames ``R_B``, ``R_H`` and the wheels' own ``R_wR``, ``R_wF`` (their spin included)."""
    x, y, yaw, roll, pitch, steer, thR, thF = (float(v) for v in row[:8])
    p = params
    R_B = rot_z(yaw) @ rot_x(roll) @ rot_y(pitch)
    P_R = np.array([x, y, 0.0])
    # the rear wheel centre: a radius from the contact, in the wheel plane, perpendicular to the
    # ground line of that plane (a knife edge): along the rolled frame's -z, whatever the pitch
    C_R = P_R + (rot_z(yaw) @ rot_x(roll)) @ np.array([0.0, 0.0, -p.rR])
    # reference-configuration geometry relative to the rear wheel centre, in B
    d = np.array([math.sin(p.lam), 0.0, math.cos(p.lam)])  # the steer axis, pointing down
    S0 = np.array([p.w + p.c, 0.0, p.rR])  # its ground point (reference configuration)
    F0 = np.array([p.w, 0.0, p.rR - p.rF])  # the front wheel centre
    # the head: the point of the axis nearest the rear wheel centre's height above it
    S_top0 = S0 - d * (p.rR + 0.25 * p.w) / max(d[2], 1e-9)
    R_steer = about(d, steer)
    C_F = C_R + R_B @ (S0 + R_steer @ (F0 - S0))
    R_H = R_B @ R_steer
    # the front contact: the front wheel's lowest point (its plane's steepest descent from C_F)
    axle = R_H[:, 1]
    down = np.array([0.0, 0.0, 1.0])
    g = down - (down @ axle) * axle
    n = np.linalg.norm(g)
    P_F = C_F + p.rF * (g / n if n > 1e-12 else down)
    return {"P_R": P_R, "P_F": P_F, "C_R": C_R, "C_F": C_F, "R_B": R_B, "R_H": R_H,
            "S_top": C_R + R_B @ S_top0, "S_ground": C_R + R_B @ S0,
            "R_wR": R_B @ rot_y(thR), "R_wF": R_H @ rot_y(thF)}


def rim(centre, R_wheel, r: float) -> np.ndarray:
    """(N_RIM, 3): the wheel's rim, the circle of radius r about its centre in its x-z plane."""
    s = np.linspace(0.0, 2.0 * math.pi, N_RIM)
    return centre + r * (np.cos(s)[:, None] * R_wheel[:, 0] + np.sin(s)[:, None] * R_wheel[:, 2])


# ------------------------------------------------------------------ a chain's poses, many states at once


def chain_poses(c_r, v_cr, q, u, ix, params) -> dict:
    """Meijaard-frame poses and velocities of N states of an engine's hinge chain (the rear frame on
    yaw, roll and pitch hinges about z, the turned x and the turned y; the steer about the head
    axis; the wheels about their y axes), whatever the contacts do: ``c_r``, ``v_cr`` (N, 3) the
    rear wheel's centre and its velocity as the engine has them (m, m/s; its height is the
    engine's own), ``q``, ``u`` (N, n) the engine's joint coordinates and rates, ``ix`` the column
    of each of yaw, roll, pitch, steer, rear_wheel, front_wheel. Returns ``C_R``, ``C_F`` (N, 3),
    ``R_B``, ``R_H`` (N, 3, 3), ``v_CR``, ``v_CF``, ``w_B``, ``w_H``, ``w_R``, ``w_F`` (N, 3): the
    formulas of :func:`bodies` and kinematics.py for every row at once, without the rolling
    constraints (the engines' diagnostics measure how far they are from them)."""
    ref = bodies(np.zeros(8), params)  # the reference configuration: the chain's fixed offsets
    S0 = ref["S_ground"] - ref["C_R"]
    F0 = ref["C_F"] - ref["C_R"]
    d = ref["S_ground"] - ref["S_top"]
    d = d / np.linalg.norm(d)
    Rz, Rx, Ry = rots(2, q[:, ix["yaw"]]), rots(0, q[:, ix["roll"]]), rots(1, q[:, ix["pitch"]])
    R_B = Rz @ Rx @ Ry
    R_H = R_B @ abouts(d, q[:, ix["steer"]])
    ez = np.array([0.0, 0.0, 1.0])
    w_B = (u[:, ix["yaw"], None] * ez + u[:, ix["roll"], None] * Rz[:, :, 0]
           + u[:, ix["pitch"], None] * (Rz @ Rx)[:, :, 1])
    w_H = w_B + u[:, ix["steer"], None] * np.einsum("nij,j->ni", R_B, d)
    w_R = w_B + u[:, ix["rear_wheel"], None] * R_B[:, :, 1]
    w_F = w_H + u[:, ix["front_wheel"], None] * R_H[:, :, 1]
    S = c_r + np.einsum("nij,j->ni", R_B, S0)
    C_F = S + np.einsum("nij,j->ni", R_H, F0 - S0)
    v_s = v_cr + np.cross(w_B, S - c_r)
    v_cf = v_s + np.cross(w_H, C_F - S)
    return {"C_R": c_r, "C_F": C_F, "R_B": R_B, "R_H": R_H, "v_CR": v_cr, "v_CF": v_cf, "w_B": w_B, "w_H": w_H,
            "w_R": w_R, "w_F": w_F}


def chain_rows(c_r, q, u, ix, params) -> np.ndarray:
    """State rows (N, 11) of N states of an engine's hinge chain (as :func:`chain_poses`): the
    joints' readings as they are (continuous angles), the rear contact point's (x, y) and the
    independent speeds (roll, rear wheel and steer rates). ``c_r`` (N, 3) is the rear wheel's
    centre in Meijaard's axes; the contact is the knife edge's, rR from it along the yawed and
    rolled frame's z (down): independent of the centre's height, so a mapping's round trip is
    exact whatever rim the engine stands on."""
    q = np.atleast_2d(q)
    u = np.atleast_2d(u)
    yaw, roll = q[:, ix["yaw"]], q[:, ix["roll"]]
    # Rz(yaw) Rx(roll) (0, 0, 1) = (sin yaw sin roll, -cos yaw sin roll, cos roll)
    down = np.column_stack([np.sin(yaw) * np.sin(roll), -np.cos(yaw) * np.sin(roll), np.cos(roll)])
    p_r = np.atleast_2d(c_r) + params.rR * down
    out = np.empty((len(q), 11))
    out[:, 0], out[:, 1] = p_r[:, 0], p_r[:, 1]
    for i, name in enumerate(("yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel"), start=2):
        out[:, i] = q[:, ix[name]]
    out[:, 8] = u[:, ix["roll"]]
    out[:, 9] = u[:, ix["rear_wheel"]]
    out[:, 10] = u[:, ix["steer"]]
    return out


def knife_edge_contacts(P, params) -> dict:
    """Per wheel (``rear_``, ``front_``) of the poses ``P`` (:func:`chain_poses`): ``slip`` (m/s, the
    horizontal speed of the wheel's material point at its knife edge's lowest point) and
    ``penetration`` (m, how far that point is below the ground, z down); ``slip`` and
    ``penetration``: the larger of the two wheels' (the harness's columns)."""
    out = {}
    down = np.array([0.0, 0.0, 1.0])
    for w, centre, vc, om, R, r in (("rear", P["C_R"], P["v_CR"], P["w_R"], P["R_B"], params.rR),
                                    ("front", P["C_F"], P["v_CF"], P["w_F"], P["R_H"], params.rF)):
        axle = R[:, :, 1]
        g = down - axle[:, 2:3] * axle
        n = np.linalg.norm(g, axis=1, keepdims=True)
        low = centre + r * g / np.where(n > 1e-12, n, 1.0)
        v = vc + np.cross(om, low - centre)
        out[f"{w}_slip"] = np.hypot(v[:, 0], v[:, 1])
        out[f"{w}_penetration"] = low[:, 2]
    out["slip"] = np.maximum(out["rear_slip"], out["front_slip"])
    out["penetration"] = np.maximum(out["rear_penetration"], out["front_penetration"])
    return out
