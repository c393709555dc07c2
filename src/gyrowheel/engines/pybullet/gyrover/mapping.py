"""Paper coordinates <-> the PyBullet chain's joint state, both ways; the only module that converts.

The chain (``build.py``) has the joint coordinates ``[xC, yC, zC, q1, q2, q3, q7, q8]``: the wheel
centre C* in A and the paper's angles themselves, the chain that :mod:`gyrowheel.models.gyrover.chain`
maps (shared with DART's): the model's kinematics plus the engine's contact rim (:class:`Rim`;
PyBullet rounds every convex shape by a 1 mm margin, so its rim is a rounded cylinder). When the
tilt and rotor joints are fixed (the bare disk, I_G = 0) the engine has 6 moving coordinates;
``n_dof`` says so. The floating-base variant (below): the carrier as PyBullet's base.
"""

from __future__ import annotations

import numpy as np

from ....models.gyrover import chain
from ....models.gyrover import kinematics as kin
from ....models.gyrover.chain import N_DOF, Rim, wheel_pose
from ....models.gyrover.chain import from_chain as from_engine
from ....models.gyrover.chain import to_chain as to_engine

__all__ = ["Rim", "to_engine", "from_engine", "wheel_pose", "N_DOF", "chain_to_floating", "floating_to_chain",
           "quat_from_matrix", "matrix_from_quat", "roundtrip_error"]


def roundtrip_error(scenario) -> float:
    """Max abs difference of paper -> joint state -> paper (chain.roundtrip_error) for the knife
    edge and the default rounded rim; plus the floating variant's chain -> floating -> chain."""
    from .build import BULLET_MARGIN, DEFAULT_HALF_HEIGHT

    Rw = float(scenario.params.Rw)
    err = chain.roundtrip_error(scenario, (Rim(Rw), Rim.cylinder(Rw, DEFAULT_HALF_HEIGHT, BULLET_MARGIN)))
    for q, u, Omega, q7d in chain.roundtrip_states(scenario):
        jp, jv = to_engine(q, u, Rw, Omega=Omega, q7d=q7d)
        jp2, jv2, pitch = floating_to_chain(*chain_to_floating(jp, jv))
        dq = np.angle(np.exp(1j * (jp2 - jp)))  # q1, q3 come back wrapped
        err = max(err, float(np.abs(dq).max()), float(np.abs(jv2 - jv).max()), abs(pitch))
    return err


# the floating-base variant (urdf(..., floating=True)): base = carrier, joints wheel, tilt, rotor -----

def quat_from_matrix(R):
    """(x, y, z, w) of a rotation matrix (PyBullet's quaternion order)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    return np.array(q)


def matrix_from_quat(q):
    x, y, z, w = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def chain_to_floating(jpos, jvel):
    """Chain joint state -> (base position, base quaternion xyzw, base linear velocity, base angular
    velocity (world), joint positions [q3, q7, q8], joint velocities): the carrier unpitched."""
    q1, q2 = jpos[3], jpos[4]
    RB = kin.R_AB(q1, q2)
    w_B = jvel[3] * np.array([0.0, 0.0, 1.0]) - jvel[4] * RB[:, 0]
    return (np.array(jpos[0:3]), quat_from_matrix(RB), np.array(jvel[0:3]), w_B,
            np.array(jpos[5:]), np.array(jvel[5:]))


def floating_to_chain(pos, quat, lin, ang, jp, jv):
    """The inverse, for any carrier pitch: (chain-equivalent joint positions, velocities (8,) with
    q1, q3 wrapped to (-pi, pi], carrier pitch about b3 relative to B (rad))."""
    Rb = matrix_from_quat(quat)
    R_AC = Rb @ kin.R_z(jp[0])
    q1, q2, q3 = (float(x) for x in kin.angles_from_wheel(R_AC))
    w_C = np.asarray(ang) + jv[0] * Rb[:, 2]
    RB = kin.R_AB(q1, q2)
    u1, u2, u3 = (float(w_C @ RB[:, i]) for i in range(3))
    Rrel = RB.T @ Rb
    pitch = float(np.arctan2(Rrel[1, 0], Rrel[0, 0]))
    jpos = np.array([pos[0], pos[1], pos[2], q1, q2, q3, *jp[1:]], dtype=float)
    jvel = np.array([lin[0], lin[1], lin[2], u2 / np.cos(q2), -u1, u3 - u2 * np.tan(q2), *jv[1:]], dtype=float)
    return jpos, jvel, pitch
