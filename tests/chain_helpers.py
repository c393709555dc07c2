"""What the tests of the engines on the robot's angle chain share (PyBullet, DART, Newton:
models/gyrover/chain.py's coordinates [xC, yC, zC, q1, q2, q3, q7, q8])."""

from __future__ import annotations

import numpy as np


def chain_mass_matrix(q, p, n):
    """Joint-space mass matrix of the chain [xC, yC, zC, q1, q2, q3, q7, q8] from body Jacobians
    built on gyrowheel.models.gyrover.kinematics (independent of any engine): w_B = q1d a_z - q2d b1,
    w_C = w_B + q3d b3, w_G = w_B - q7d b1 + q8d f3, every mass at C*; the first ``n`` coordinates
    (6: the bare disk, tilt and rotor welded)."""
    from gyrowheel.models.gyrover import kinematics as kin

    q1, q2, q3 = q[3], q[4], q[5]
    q7, q8 = (q[6], q[7]) if n == 8 else (0.0, 0.0)
    RB = kin.R_AB(q1, q2)
    az = np.array([0.0, 0.0, 1.0])
    JB = np.zeros((3, 8))
    JB[:, 3], JB[:, 4] = az, -RB[:, 0]
    JC = JB.copy()
    JC[:, 5] = RB[:, 2]
    JG = JB.copy()
    JG[:, 6], JG[:, 7] = -RB[:, 0], kin.R_AF(q1, q2, q7)[:, 2]
    RC, RG = kin.R_AC(q1, q2, q3), kin.R_AG(q1, q2, q7, q8)
    IC = RC @ np.diag([p.I_C, p.I_C, 2 * p.I_C]) @ RC.T
    IG = RG @ np.diag([p.I_G, p.I_G, 2 * p.I_G]) @ RG.T
    M = JC.T @ IC @ JC + JG.T @ IG @ JG
    M[:3, :3] += p.M * np.eye(3)
    return M[:n, :n]
