"""The robot as a chain on the paper's own angles, resting on a rim of finite width: the joint
state ``[xC, yC, zC, q1, q2, q3, q7, q8]`` (the wheel centre C* in A, then q1, q2, q3, the tilt
q7 and the rotor angle q8 relative to the gimbal) that the engines built on these joints share
(PyBullet's and DART's chains; each engine's ``mapping.py`` re-exports what it uses).

* to the chain (:func:`to_chain`): C* horizontally at P + Rw b2 (:func:`kinematics.centre`); its
  height such that the engine's contact rim (:class:`Rim`) just touches z = 0 (for a knife edge
  Rw cos q2); the rates q1dot, q2dot, q3dot of :func:`kinematics.body_velocities`; v(C*) such that
  the wheel's material point at the rim's contact point is at rest (for a knife edge
  Rw (u1 b3 - u3 b1)); the tilt q7, q7dot from the inputs; q8 and its rate Omega.
* back (:func:`from_chain`): q1, q2, q3, q7 as they are (joint coordinates are continuous, never
  wrapped); P = C* - Rw b2 gives q4, q5 (exactly the inverse of the above); the wheel's angular
  velocity w_C = q1dot a_z - q2dot b1 + q3dot b3 projected on B gives u1, u2, u3; ``slip`` is the
  horizontal speed of the wheel's material point at the rim's contact point, ``penetration`` =
  Rw cos q2 - z(C*) (as :func:`kinematics.contact_slip` defines it; it includes the rim's geometric
  offset, :meth:`Rim.dz`).

With the tilt and rotor joints fixed (the bare disk, I_G = 0) the chain has 6 moving
coordinates; ``n_dof`` says so. Lengths m, angles rad, A's z up (docs/conventions.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kinematics as kin

__all__ = ["Rim", "EllipsoidRim", "to_chain", "from_chain", "wheel_pose", "N_DOF", "roundtrip_error", "roundtrip_states"]

N_DOF = 8  # [xC, yC, zC, q1, q2, q3, q7, q8]


@dataclass(frozen=True)
class Rim:
    """An engine's contact rim as a rounded cylinder about b3: a flat band of half-width ``hh``
    (along b3) at radius ``R`` (the inner core), its edges swept by a ball of radius ``rho``
    (Bullet's collision margin; 0 for FCL, DART, ODE). The exact cylinder of radius Rc and
    half-height h is ``Rim.cylinder(Rc, h)``; the paper's knife edge ``Rim(Rw)``. Its lowest point
    is C* - R b2 - hh sgn(q2) b3 - rho a_z."""

    R: float
    hh: float = 0.0
    rho: float = 0.0

    @classmethod
    def cylinder(cls, radius: float, half_height: float, margin: float = 0.0) -> "Rim":
        return cls(radius - margin, max(half_height - margin, 0.0), margin)

    def height(self, q2):
        """Height of C* when the rim touches the ground."""
        q2 = np.asarray(q2, dtype=float)
        return self.R * np.cos(q2) + self.hh * np.abs(np.sin(q2)) + self.rho

    def dz(self, q2, Rw):
        """Height of C* above the knife edge's Rw cos q2 when the rim touches."""
        return self.height(q2) - Rw * np.cos(np.asarray(q2, dtype=float))

    def offset(self, q2, RB):
        """The rim's lowest point relative to C* (A coordinates), given R_AB."""
        s = np.sign(np.asarray(q2, dtype=float))[..., None]
        r = -self.R * RB[..., :, 1] - self.hh * s * RB[..., :, 2]
        r[..., 2] -= self.rho
        return r

    def lowest(self, q1, q2, x_C):
        """The rim's lowest point (the engine's contact point) in A."""
        return np.asarray(x_C) + self.offset(q2, kin.R_AB(q1, q2))


@dataclass(frozen=True)
class EllipsoidRim:
    """An engine's contact rim as an ellipsoid about b3, semi-axes (R, R, ``hw``) (MuJoCo's and
    Newton's knife-edge stand-in): its lowest point is where its support along -a_z is attained.
    The same members as :class:`Rim`."""

    R: float
    hw: float

    def height(self, q2):
        """Height of C* when the rim touches the ground: the ellipsoid's support along a_z."""
        q2 = np.asarray(q2, dtype=float)
        return np.sqrt((self.R * np.cos(q2)) ** 2 + (self.hw * np.sin(q2)) ** 2)

    def dz(self, q2, Rw):
        """Height of C* above the knife edge's Rw cos q2 when the rim touches."""
        return self.height(q2) - Rw * np.cos(np.asarray(q2, dtype=float))

    def offset(self, q2, RB):
        """The rim's lowest point relative to C* (A coordinates), given R_AB: -A^2 n / h, with n the
        ground normal in the ellipsoid's axes and h its support."""
        q2 = np.asarray(q2, dtype=float)[..., None]
        c, s = np.cos(q2), np.sin(q2)
        h = np.sqrt((self.R * c) ** 2 + (self.hw * s) ** 2)
        return -(self.R ** 2 * c * RB[..., :, 1] + self.hw ** 2 * s * RB[..., :, 2]) / h

    def lowest(self, q1, q2, x_C):
        """The rim's lowest point (the engine's contact point) in A."""
        return np.asarray(x_C) + self.offset(q2, kin.R_AB(q1, q2))


def to_chain(q, u, Rw, *, rim: "Rim | EllipsoidRim | None" = None, Omega=0.0, q7d=0.0, q8=0.0, n_dof=N_DOF):
    """(joint positions, joint velocities), each (n_dof,), of the paper state q = q1..q5, q7 and
    u = u1..u3, the wheel resting on its ``rim`` (default: the knife edge) without slip."""
    rim = rim or Rim(Rw)
    q1, q2, q3, q4, q5, q7 = (float(x) for x in q)
    u1, u2, u3 = (float(x) for x in u)
    xC = kin.centre(q1, q2, q4, q5, Rw)
    xC[2] = float(rim.height(q2))
    v = kin.body_velocities(q1, q2, q7, u1, u2, u3, q7d, Omega, Rw)
    vC = -np.cross(v["w_C"], rim.lowest(q1, q2, xC) - xC)  # the material point at the contact at rest
    pos = [xC[0], xC[1], xC[2], q1, q2, q3, q7, q8]
    vel = [vC[0], vC[1], vC[2], float(v["q1d"]), float(v["q2d"]), float(v["q3d"]), float(q7d), float(Omega)]
    return np.array(pos[:n_dof], dtype=float), np.array(vel[:n_dof], dtype=float)


def wheel_pose(jpos, jvel):
    """(R_AC, x_C, v_C, w_C) of the wheel from joint states (arrays (..., n_dof))."""
    jpos = np.asarray(jpos, dtype=float)
    jvel = np.asarray(jvel, dtype=float)
    q1, q2, q3 = jpos[..., 3], jpos[..., 4], jpos[..., 5]
    w_C = _wheel_rate(jvel, kin.R_AB(q1, q2))
    return kin.R_AC(q1, q2, q3), jpos[..., 0:3], jvel[..., 0:3], w_C


def from_chain(jpos, jvel, Rw, *, rim: Rim | None = None, q7=None):
    """Paper coordinates of joint states (arrays (N, n_dof) or (n_dof,)).

    Returns (q (..., 6) = q1..q5, q7; u (..., 3); extra dict with ``slip`` (m/s) and
    ``penetration`` (m)). ``q7`` gives the tilt when the tilt joint is fixed (bare disk). One
    state is mapped in floats (:func:`_from_chain_row`: a run loop that maps every sample alone)."""
    rim = rim or Rim(Rw)
    jpos = np.asarray(jpos, dtype=float)
    jvel = np.asarray(jvel, dtype=float)
    if jpos.ndim == 1 and isinstance(rim, Rim):
        return _from_chain_row(jpos, jvel, Rw, rim, q7)
    if jpos.ndim == 1:
        q, u, extra = from_chain(jpos[None], jvel[None], Rw, rim=rim, q7=q7)
        return q[0], u[0], {k: float(v[0]) for k, v in extra.items()}
    q1, q2, q3 = jpos[..., 3], jpos[..., 4], jpos[..., 5]
    RB = kin.R_AB(q1, q2)
    w_C = _wheel_rate(jvel, RB)
    u = np.einsum("...ji,...j->...i", RB, w_C)  # w_C in B
    x_C, v_C = jpos[..., 0:3], jvel[..., 0:3]
    P = x_C - Rw * RB[..., :, 1]
    if q7 is None:
        q7 = jpos[..., 6] if jpos.shape[-1] > 6 else np.zeros_like(q1)
    q = np.stack([q1, q2, q3, P[..., 0], P[..., 1], np.broadcast_to(np.asarray(q7, dtype=float), q1.shape)], -1)
    vP = v_C + _cross(w_C, rim.offset(q2, RB))  # the wheel's material point at the rim's contact point
    slip = np.hypot(vP[..., 0], vP[..., 1])
    pen = Rw * np.cos(q2) - x_C[..., 2]  # kinematics.contact_slip's penetration, without re-deriving q2
    return q, u, {"slip": slip, "penetration": pen}


def _from_chain_row(jpos, jvel, Rw, rim, q7):
    """:func:`from_chain` of one state, in floats (the same formulas; a tenth of the numpy calls)."""
    xC, yC, zC, q1, q2, q3 = (float(v) for v in jpos[:6])
    vx, vy, _, q1d, q2d, q3d = (float(v) for v in jvel[:6])
    (b1x, b2x, b3x), (b1y, b2y, b3y), (b1z, b2z, b3z) = kin.R_AB(q1, q2).tolist()
    w = (-q2d * b1x + q3d * b3x, -q2d * b1y + q3d * b3y, -q2d * b1z + q3d * b3z + q1d)  # w_C, as _wheel_rate
    u = (w[0] * b1x + w[1] * b1y + w[2] * b1z, w[0] * b2x + w[1] * b2y + w[2] * b2z,
         w[0] * b3x + w[1] * b3y + w[2] * b3z)
    if q7 is None:
        q7 = float(jpos[6]) if jpos.shape[0] > 6 else 0.0
    q = np.array([q1, q2, q3, xC - Rw * b2x, yC - Rw * b2y, float(q7)])
    sg = float(np.sign(q2))  # the rim's lowest point relative to C*, as Rim.offset
    r = (-rim.R * b2x - rim.hh * sg * b3x, -rim.R * b2y - rim.hh * sg * b3y, -rim.R * b2z - rim.hh * sg * b3z - rim.rho)
    slip = math.hypot(vx + w[1] * r[2] - w[2] * r[1], vy + w[2] * r[0] - w[0] * r[2])
    pen = Rw * math.cos(q2) - zC
    return q, np.array(u), {"slip": slip, "penetration": pen}


def _wheel_rate(jvel, RB):
    """w_C = q1dot a_z - q2dot b1 + q3dot b3 (A coordinates)."""
    w_C = -jvel[..., 4, None] * RB[..., :, 0] + jvel[..., 5, None] * RB[..., :, 2]
    w_C[..., 2] += jvel[..., 3]
    return w_C


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], -1)


def roundtrip_error(scenario, rims) -> float:
    """Max abs difference of paper -> joint state -> paper over three asymmetric states (the
    scenario's initial one and two with every q, u non-zero) for each of ``rims`` (an engine's
    ``mapping.roundtrip_error`` gives its own rims)."""
    Rw = float(scenario.params.Rw)
    n_dof = 6 if scenario.params.I_G == 0.0 else N_DOF
    err = 0.0
    for q, u, Omega, q7d in roundtrip_states(scenario):
        for rim in rims:
            jp, jv = to_chain(q, u, Rw, rim=rim, Omega=Omega, q7d=q7d, n_dof=n_dof)
            q_, u_, _ = from_chain(jp, jv, Rw, rim=rim, q7=q[5] if n_dof == 6 else None)
            err = max(err, float(np.abs(q_ - np.asarray(q)).max()), float(np.abs(u_ - np.asarray(u)).max()))
    return err


def roundtrip_states(scenario) -> list:
    """(q (6,), u (3,), Omega, q7dot) of the round-trip checks: the scenario's initial state and two
    with every q, u non-zero."""
    from .packed import inputs_at, pack

    ini = scenario.initial
    q7d = float(inputs_at(0.0, pack(scenario))[1])
    return [((*ini.q, ini.q7), tuple(ini.u), float(ini.Omega), q7d),
            ((0.3, 0.35, -0.7, 0.12, -0.05, 0.2), (0.4, -0.9, 14.0), 1500.0, 0.3),
            ((-2.9, -0.6, 5.1, -3.0, 2.0, -0.4), (-1.3, 0.25, -7.5), -800.0, -0.1)]
