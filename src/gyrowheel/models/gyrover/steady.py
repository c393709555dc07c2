"""Steady turns: the u2 that makes udot = 0 at a given lean, wheel rate and rotor speed."""

from __future__ import annotations

import math

import numpy as np

from . import equations as gen
from .dynamics import rhs_py
from .packed import pack_free
from .params import Params

__all__ = ["steady_turn_u2", "row1_residual", "linearised_nutation"]


def row1_residual(params: Params, q2: float, q7: float, u2: float, u3: float, Omega: float) -> float:
    """n1 + g1 of paper Eq. 19 at u1 = 0, q7dot = q7ddot = 0 (N m): zero on a steady turn.

    Rows 2 and 3 vanish identically there (every term of n2, n3 carries u1 or q7dot), so
    u1dot = 0 alone makes udot = 0 when T2 = 0 and friction is off.
    """
    tr = gen.terms(q2, q7, 0.0, u2, u3, 0.0, params.g, params.M, params.Rw, params.I_C,
                   params.I_G, Omega)
    return tr[3] + tr[6]


def steady_turn_u2(params: Params, q2: float, q7: float, u3: float, Omega: float) -> float:
    """The root of the (quadratic in u2) residual with the smaller |u2|: the slow, wide turn.

    Raises ValueError when no real root exists.
    """
    r0 = row1_residual(params, q2, q7, 0.0, u3, Omega)
    rp = row1_residual(params, q2, q7, 1.0, u3, Omega)
    rm = row1_residual(params, q2, q7, -1.0, u3, Omega)
    a = 0.5 * (rp + rm) - r0
    b = 0.5 * (rp - rm)
    c = r0
    scale = max(abs(a), abs(b), abs(c), 1e-300)
    if abs(a) <= 1e-14 * scale:
        if b == 0.0:
            raise ValueError("no steady turn: the residual does not depend on u2")
        roots = [-c / b]
    else:
        disc = b * b - 4 * a * c
        if disc < 0:
            raise ValueError(f"no steady turn exists at lean {math.degrees(q2):.6g} deg and u3 = {u3:g} rad/s")
        sq = math.sqrt(disc)
        # numerically stable pair
        qq = -0.5 * (b + math.copysign(sq, b))
        roots = [qq / a, c / qq] if qq != 0.0 else [0.0]
    u2 = min(roots, key=abs)
    # one Newton polish on the exact residual
    for _ in range(2):
        r = row1_residual(params, q2, q7, u2, u3, Omega)
        d = (row1_residual(params, q2, q7, u2 + 1e-6, u3, Omega)
             - row1_residual(params, q2, q7, u2 - 1e-6, u3, Omega)) / 2e-6
        if d != 0.0:
            u2 -= r / d
    return u2


def linearised_nutation(params: Params, q2: float, q7: float, u3: float, Omega: float) -> float:
    """Nutation frequency (Hz) of the equations linearised about the steady turn at lean q2,
    tilt q7 (rad), wheel rate u3 and rotor speed Omega (rad/s), inputs and friction off: the
    largest imaginary part of the eigenvalues of d(q2, u1, u2, u3)dot / d(q2, u1, u2, u3)
    (central differences, step 1e-6); NaN where no steady turn exists."""
    try:
        u2s = steady_turn_u2(params, q2, q7, u3, Omega)
    except ValueError:
        return math.nan
    p = pack_free(params, Omega, q7)
    x0 = np.array([0.0, q2, 0.0, 0.0, 0.0, 0.0, u2s, u3])
    idx = [1, 5, 6, 7]
    J = np.zeros((4, 4))
    for j, k in enumerate(idx):
        h = 1e-6 * max(1.0, abs(x0[k]))
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        J[:, j] = (rhs_py(0.0, xp, p)[idx] - rhs_py(0.0, xm, p)[idx]) / (2 * h)
    ev = np.linalg.eigvals(J)
    im = np.max(np.abs(ev.imag))
    return float(im / (2 * np.pi)) if im > 0 else math.nan
