"""An independent route to the linearised bicycle: Meijaard et al. (2007) Appendix A, coded directly.

The closed forms of M, C1, K0, K2 in terms of Table 1 (Appendix A; the same formulas as
moorepants/BicycleParameters ``bicycleparameters/bicycle.py: benchmark_par_to_canonical`` and
moorepants/DynamicistToolKit ``dtk/bicycle.py: benchmark_par_to_canonical``). Nothing is shared
with ``derive.py``: this module uses only the parameters and plain arithmetic, so an agreement
of the two routes checks the derivation (frames, inertias, signs, constraints, the reduction)
and this transcription against each other.

Notation as Appendix A: T the whole bicycle, A the front assembly (front frame H and front
wheel F), lambda-axis the steer axis; positions and inertias in the reference configuration.
"""

from __future__ import annotations

import math

import numpy as np

from .params import Params

__all__ = ["canonical_matrices", "state_matrix"]


def canonical_matrices(params: Params | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, C1, K0, K2) of M q'' + v C1 q' + (g K0 + v^2 K2) q = f, q = (phi, delta)."""
    P = params if params is not None else Params()
    sl, cl = math.sin(P.lam), math.cos(P.lam)
    # the whole bicycle: total mass, its centre, inertia about the rear contact (ground axes)
    mT = P.mR + P.mB + P.mH + P.mF
    xT = (P.xB * P.mB + P.xH * P.mH + P.w * P.mF) / mT
    zT = (-P.rR * P.mR + P.zB * P.mB + P.zH * P.mH - P.rF * P.mF) / mT
    ITxx = (P.IRxx + P.IBxx + P.IHxx + P.IFxx
            + P.mR * P.rR**2 + P.mB * P.zB**2 + P.mH * P.zH**2 + P.mF * P.rF**2)
    ITxz = P.IBxz + P.IHxz - P.mB * P.xB * P.zB - P.mH * P.xH * P.zH + P.mF * P.w * P.rF
    IRzz, IFzz = P.IRxx, P.IFxx  # axisymmetric wheels
    ITzz = IRzz + P.IBzz + P.IHzz + IFzz + P.mB * P.xB**2 + P.mH * P.xH**2 + P.mF * P.w**2
    # the front assembly A = H + F: mass, centre, inertia about its centre
    mA = P.mH + P.mF
    xA = (P.xH * P.mH + P.w * P.mF) / mA
    zA = (P.zH * P.mH - P.rF * P.mF) / mA
    IAxx = P.IHxx + P.IFxx + P.mH * (P.zH - zA)**2 + P.mF * (P.rF + zA)**2
    IAxz = P.IHxz - P.mH * (P.xH - xA) * (P.zH - zA) + P.mF * (P.w - xA) * (P.rF + zA)
    IAzz = P.IHzz + IFzz + P.mH * (P.xH - xA)**2 + P.mF * (P.w - xA)**2
    # A's centre ahead of the steer axis (perpendicular distance), and its inertias about the
    # steer axis and its products with the x and z axes
    uA = (xA - P.w - P.c) * cl - zA * sl
    IAll = mA * uA**2 + IAxx * sl**2 + 2.0 * IAxz * sl * cl + IAzz * cl**2
    IAlx = -mA * uA * zA + IAxx * sl + IAxz * cl
    IAlz = mA * uA * xA + IAxz * sl + IAzz * cl
    mu = P.c / P.w * cl  # the ratio of the mechanical trail to the wheel base
    # gyrostatic coefficients: the wheels' spin angular momenta per unit forward speed
    SR = P.IRyy / P.rR
    SF = P.IFyy / P.rF
    ST = SR + SF
    SA = mA * uA + mu * mT * xT  # the static moment about the steer axis

    M = np.array([[ITxx, IAlx + mu * ITxz],
                  [IAlx + mu * ITxz, IAll + 2.0 * mu * IAlz + mu**2 * ITzz]])
    K0 = np.array([[mT * zT, -SA],
                   [-SA, -SA * sl]])
    K2 = np.array([[0.0, (ST - mT * zT) / P.w * cl],
                   [0.0, (SA + SF * sl) / P.w * cl]])
    C1 = np.array([[0.0, mu * ST + SF * cl + ITxz / P.w * cl - mu * mT * zT],
                   [-(mu * ST + SF * cl), IAlz / P.w * cl + mu * (SA + ITzz / P.w * cl)]])
    return M, C1, K0, K2


def state_matrix(v: float, params: Params | None = None) -> np.ndarray:
    """A (4 x 4) of x = (phi, delta, phi', delta') from :func:`canonical_matrices`."""
    P = params if params is not None else Params()
    M, C1, K0, K2 = canonical_matrices(P)
    Minv = np.linalg.inv(M)
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -Minv @ (P.g * K0 + v * v * K2)
    A[2:4, 2:4] = -Minv @ (v * C1)
    return A
