"""Paper coordinates <-> the DART skeleton's generalized state, both ways; the only module that converts.

The skeleton (``build.py``) has the coordinates ``[xC, yC, zC, q1, q2, q3, q7, q8]``: the wheel centre
C* in A and the paper's angles themselves, so the mapping is the geometry of
``gyrowheel.models.gyrover.kinematics`` plus the shape of the engine's contact rim:

* to the engine: C* horizontally at P + Rw b2 (:func:`kinematics.centre`); its height such that
  the rim (a cylinder of radius R and half-width hh about b3, its edges rounded by rho: see
  :class:`Rim`) just touches z = 0; the rates q1dot, q2dot, q3dot of
  :func:`kinematics.body_velocities`; v(C*) such that the wheel's material point at the rim's
  contact point is at rest; the tilt q7, q7dot from the inputs; the rotor angle q8 and its rate
  Omega relative to the gimbal.
* back: q1, q2, q3, q7 as they are (generalized coordinates are never wrapped); P = C* - Rw b2
  gives q4, q5 (exactly the inverse of the above); w_C = q1dot a_z - q2dot b1 + q3dot b3
  projected on B gives u1, u2, u3; ``slip`` is the horizontal speed of the wheel's material point
  at the rim's contact point, ``penetration`` = Rw cos q2 - z(C*) (as
  :func:`kinematics.contact_slip` defines it; it includes the rim's geometric offset, :meth:`Rim.dz`).

With the tilt and rotor welded (the bare disk, I_G = 0) the skeleton has 6 coordinates (``n_dof``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ....models.gyrover import kinematics as kin

__all__ = ["Rim", "to_engine", "from_engine", "N_DOF", "roundtrip_error"]

N_DOF = 8  # [xC, yC, zC, q1, q2, q3, q7, q8]


@dataclass(frozen=True)
class Rim:
    """The engine's contact rim: a flat band of half-width ``hh`` (along b3) at radius ``R``, its
    edges swept by a ball of radius ``rho`` (Bullet's cylinder margin; 0 for FCL, DART, ODE). The
    exact cylinder of radius Rc and half-height h is ``Rim(Rc, h)``; the knife edge ``Rim(Rw)``.
    Its lowest point is C* - R b2 - hh sgn(q2) b3 - rho a_z."""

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


def to_engine(q, u, Rw, *, rim: Rim | None = None, Omega=0.0, q7d=0.0, q8=0.0, n_dof=N_DOF):
    """(positions, velocities), each (n_dof,), of the paper state q = q1..q5, q7 and u = u1..u3,
    the wheel resting on its ``rim`` (default: the knife edge) without slip."""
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


def from_engine(jpos, jvel, Rw, *, rim: Rim | None = None, q7=None):
    """Paper coordinates of generalized states (arrays (N, n_dof) or (n_dof,)).

    Returns (q (..., 6) = q1..q5, q7; u (..., 3); extra dict with ``slip`` (m/s) and
    ``penetration`` (m)). ``q7`` gives the tilt when the tilt joint is welded (bare disk)."""
    rim = rim or Rim(Rw)
    jpos = np.asarray(jpos, dtype=float)
    jvel = np.asarray(jvel, dtype=float)
    one = jpos.ndim == 1
    jpos, jvel = np.atleast_2d(jpos), np.atleast_2d(jvel)
    q1, q2, q3 = jpos[:, 3], jpos[:, 4], jpos[:, 5]
    RB = kin.R_AB(q1, q2)
    w_C = -jvel[:, 4, None] * RB[..., :, 0] + jvel[:, 5, None] * RB[..., :, 2]
    w_C[:, 2] += jvel[:, 3]
    u = np.einsum("...ji,...j->...i", RB, w_C)  # w_C in B
    x_C, v_C = jpos[:, 0:3], jvel[:, 0:3]
    P = x_C - Rw * RB[..., :, 1]
    if q7 is None:
        q7 = jpos[:, 6] if jpos.shape[-1] > 6 else np.zeros_like(q1)
    q = np.stack([q1, q2, q3, P[:, 0], P[:, 1], np.broadcast_to(np.asarray(q7, dtype=float), q1.shape)], -1)
    vP = v_C + np.cross(w_C, rim.offset(q2, RB))  # the wheel's material point at the rim's contact point
    extra = {"slip": np.hypot(vP[:, 0], vP[:, 1]), "penetration": Rw * np.cos(q2) - x_C[:, 2]}
    if one:
        return q[0], u[0], {k: float(v[0]) for k, v in extra.items()}
    return q, u, extra


def roundtrip_error(scenario) -> float:
    """Max abs difference of paper -> generalized state -> paper over three asymmetric states
    (the scenario's initial one and two with every q, u non-zero), for the knife edge, the exact
    default cylinder and Bullet's rounded one."""
    from ....models.gyrover.packed import inputs_at, pack
    from .build import DEFAULT_HALF_HEIGHT, detector_margin

    ini = scenario.initial
    Rw = float(scenario.params.Rw)
    n_dof = 6 if scenario.params.I_G == 0.0 else N_DOF
    q7d = float(inputs_at(0.0, pack(scenario))[1])
    states = [((*ini.q, ini.q7), tuple(ini.u), float(ini.Omega), q7d),
              ((0.3, 0.35, -0.7, 0.12, -0.05, 0.2), (0.4, -0.9, 14.0), 1500.0, 0.3),
              ((-2.9, -0.6, 5.1, -3.0, 2.0, -0.4), (-1.3, 0.25, -7.5), -800.0, -0.1)]
    rims = (Rim(Rw), Rim.cylinder(Rw, DEFAULT_HALF_HEIGHT),
            Rim.cylinder(Rw, DEFAULT_HALF_HEIGHT, detector_margin("bullet", Rw, DEFAULT_HALF_HEIGHT)))
    err = 0.0
    for q, u, Omega, q7d in states:
        for rim in rims:
            jp, jv = to_engine(q, u, Rw, rim=rim, Omega=Omega, q7d=q7d, n_dof=n_dof)
            q_, u_, _ = from_engine(jp, jv, Rw, rim=rim, q7=q[5] if n_dof == 6 else None)
            err = max(err, float(np.abs(q_ - np.asarray(q)).max()), float(np.abs(u_ - np.asarray(u)).max()))
    return err
