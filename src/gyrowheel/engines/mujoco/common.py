"""What every MuJoCo model of the project shares: quaternions in MuJoCo's order, one rollout of a
chunk with MuJoCo's warnings caught, and a body's inertia tensor read back from a compiled model.

Imports ``mujoco`` only inside the functions that need it (the engine's declaration must load
without it).
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["quat_to_mat", "mat_to_quat", "rollout", "body_inertia"]


def quat_to_mat(q):
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) in MuJoCo's order (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    # the entries written into one array (nested np.stack cost a third of the harness's MuJoCo
    # mapping; the same expressions, the same bits; issue 22)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return R


def mat_to_quat(R):
    """Unit quaternions (..., 4), w >= 0, of rotation matrices (..., 3, 3) (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    out = np.empty((len(R), 4))
    for i, m in enumerate(R):
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr)
            q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
            q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
            q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
        q = np.array(q)
        out[i] = -q if q[0] < 0 else q
    return out.reshape(shape + (4,))


def rollout(model, data, state: np.ndarray, ctrl: np.ndarray, warm: np.ndarray, n: int):
    """n steps of ``model`` from the full-physics ``state`` with one ``ctrl`` row per step, all in
    C (``mujoco.rollout``, warm-started from ``warm``): (states (n, nstate), sensors at each step's
    start (n, nsensordata), the first MuJoCo warning or "", the new warm start (1, nv), seconds
    spent inside MuJoCo). MuJoCo's warnings (an unstable run) are caught for the failure message
    instead of going to MUJOCO_LOG.TXT."""
    import mujoco
    from mujoco import rollout as mj_rollout

    warnings: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: warnings.append(str(msg).strip()))
    try:
        t0 = time.perf_counter()
        with mj_rollout.Rollout(nthread=0) as ro:
            st, sd = ro.rollout(model, data, state[None], ctrl[None], initial_warmstart=warm, nstep=n)
        elapsed = time.perf_counter() - t0
    finally:
        mujoco.set_mju_user_warning(previous)
    return st[0], sd[0], (warnings[0] if warnings else ""), np.array(data.qacc_warmstart)[None], elapsed


def body_inertia(model, i: int) -> tuple:
    """(name, mass kg, central inertia tensor (3, 3) kg m^2 in the body's frame) of body ``i`` of a
    compiled MjModel: R diag(body_inertia) R^T with R the principal axes ``body_iquat``."""
    import mujoco

    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, model.body_iquat[i])
    R = R.reshape(3, 3)
    return name, float(model.body_mass[i]), R @ np.diag(model.body_inertia[i]) @ R.T
