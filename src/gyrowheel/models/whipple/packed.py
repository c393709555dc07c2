"""The packed float64 array the compiled bicycle reads its parameters and inputs from.

Compiled code cannot take a :class:`~.params.Params`, so :func:`pack` flattens it, with the three
constant input torques, into one array. Only this module knows the offsets; the generated code
(``equations.py``) reads the parameters at the offsets ``codegen`` takes from :data:`OFFSET`, and
everything else uses the accessors below.

Layout: the 26 fields of Meijaard's Table 1 in the order of :data:`~.params.FIELDS`, then
T_phi, T_delta, T_theta (N m, constant).
"""

from __future__ import annotations

import numba
import numpy as np

from .params import FIELDS, Params

__all__ = ["pack", "OFFSET", "P_LEN", "torques", "set_torques", "param", "unpack", "T_PHI", "T_DELTA",
           "T_THETA"]

OFFSET = {name: i for i, name in enumerate(FIELDS)}
T_PHI, T_DELTA, T_THETA = len(FIELDS), len(FIELDS) + 1, len(FIELDS) + 2
P_LEN = len(FIELDS) + 3


def pack(params: Params | None = None, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> np.ndarray:
    """The packed array of ``params`` (default: the benchmark) with constant input torques (N m):
    the roll torque T_phi (ground on rear frame, about the roll axis), the steer torque T_delta
    (rear frame on front frame, about the steer axis) and the rear wheel torque T_theta (rear
    frame on rear wheel, about its axle, conjugate to theta_R: forward drive is negative)."""
    params = params if params is not None else Params()
    p = np.zeros(P_LEN)
    for name, i in OFFSET.items():
        p[i] = getattr(params, name)
    set_torques(p, T_phi, T_delta, T_theta)
    return p


def set_torques(p: np.ndarray, T_phi: float = 0.0, T_delta: float = 0.0, T_theta: float = 0.0) -> None:
    """Replace the input torques in ``p`` (in place)."""
    p[T_PHI], p[T_DELTA], p[T_THETA] = T_phi, T_delta, T_theta


@numba.njit(cache=True)
def torques(p):
    """(T_phi, T_delta, T_theta), N m."""
    return p[T_PHI], p[T_DELTA], p[T_THETA]


def param(p: np.ndarray, name: str) -> float:
    """One Table 1 field from the packed array, by name."""
    return float(p[OFFSET[name]])


def unpack(p: np.ndarray) -> Params:
    """The :class:`~.params.Params` a packed array was made from."""
    return Params(**{name: float(p[i]) for name, i in OFFSET.items()})
