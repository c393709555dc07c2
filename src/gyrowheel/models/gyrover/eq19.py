"""Paper Eq. 19's matrices and the kinematics S(q), as numbers (from the generated code).

    Mtilde(q) udot + Ntilde(q, u, t) + Gtilde(q) = Etilde(q, u) [T1eq, T2] + Ftilde(q) [tau_r, tau_y]

The symbolic forms are ``gyrowheel.models.gyrover.derive()``'s attributes of the same names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import equations as gen
from .params import Params

__all__ = ["Eq19", "eq19", "S_matrix", "energies_at"]


@dataclass(frozen=True)
class Eq19:
    Mtilde: np.ndarray  # (3, 3) kg m^2
    Ntilde: np.ndarray  # (3,) N m
    Gtilde: np.ndarray  # (3,) N m
    Etilde: np.ndarray  # (3, 2): columns T1eq (rad/s), T2 (N m)
    Ftilde: np.ndarray  # (3, 2): columns tau_r, tau_y (N m)

    def udot(self, T1eq: float = 0.0, T2: float = 0.0, tau_r: float = 0.0, tau_y: float = 0.0) -> np.ndarray:
        rhs = self.Etilde @ [T1eq, T2] + self.Ftilde @ [tau_r, tau_y] - self.Ntilde - self.Gtilde
        return np.linalg.solve(self.Mtilde, rhs)


def eq19(params: Params, q2: float, q7: float, u, q7ddot: float = 0.0, Omega: float = 1500.0) -> Eq19:
    """The terms at lean q2, tilt q7 (rad), speeds u = (u1, u2, u3) (rad/s), tilt acceleration
    q7ddot (rad/s^2) and rotor speed Omega (rad/s). They do not depend on q1, q3, q4, q5."""
    u1, u2, u3 = (float(x) for x in u)
    tr = gen.terms(float(q2), float(q7), u1, u2, u3, float(q7ddot), params.g, params.M, params.Rw,
                   params.I_C, params.I_G, float(Omega))
    tr = np.asarray(tr, dtype=float)
    return Eq19(np.diag(tr[0:3]), tr[3:6], tr[6:9], tr[9:15].reshape(3, 2), tr[15:21].reshape(3, 2))


def S_matrix(q1: float, q2: float, Rw: float) -> np.ndarray:
    """(5, 3) with qdot = S(q) u (paper Eq. 23-24, 29), columns from the generated qdot."""
    return np.column_stack([gen.qdot(float(q1), float(q2), *np.eye(3)[i], float(Rw)) for i in range(3)])


def energies_at(params: Params, q2: float, q7: float, u, q7dot: float = 0.0, Omega: float = 1500.0):
    """(T, V, h): kinetic energy (rotor spin included), potential, Jacobi integral, J."""
    return gen.energy(float(q2), float(q7), *(float(x) for x in u), float(q7dot), params.g, params.M,
                      params.Rw, params.I_C, params.I_G, float(Omega))
