"""The exact linearisation of the model about a motion, and its modes.

The Jacobian is symbolic: ``models/gyrover/codegen.py`` differentiates the derived right-hand side and
prints ``equations.jacobian`` (no finite differences anywhere). :func:`linearise` evaluates it:

    d(dx) / dt = A dx + B du,   x = (q1..q5, u1..u3),   u = (T1eq, T2)

with friction off (a steady motion needs it off; docs/conventions.md, Steady turns). With
``tilt_state=True`` the state is the paper's 9-state in ``STATE_NAMES`` order, the tilt q7
included (q7dot = T1eq), which is what a controller designer wants for LQR.

Modes (:func:`spectrum`): q1, q3, q4, q5 are ignorable (no right-hand side depends on q3, q4,
q5; q1 enters only q4dot, q5dot), so A is block triangular and they contribute four exact zero
eigenvalues. The remaining block, the reduced state (q2, u1, u2, u3), has rank 2 at every
steady motion: the steady motions form a two-parameter family (lean and wheel rate), so two
more eigenvalues are exactly zero (the neighbouring steady motions). The last two are the
roots of lambda^2 - c1 lambda + c2 with c1 = tr A_r and c2 the sum of A_r's principal 2 x 2
minors, computed from traces: exact, and smooth through the stability boundary, where an
eigen-solver would meet a Jordan block. Frictionless, the motion is reversible, c1 = 0 and
the pair is +-sqrt(-c2): a nutation pair +-i omega where -c2 < 0, a fall/recovery pair +-lambda
where -c2 > 0. :func:`pair_square` is that -c2 + c1^2 / 4 (lambda^2, in 1/s^2): its zero is the
stability boundary.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from . import STATE_NAMES
from . import equations as gen
from .params import Params
from .steady import steady_turn_u2

__all__ = ["linearise", "operating_point", "reduced", "pair_square", "spectrum", "Mode", "RHS_STATE",
           "REDUCED", "INPUTS", "IGNORABLE", "nutation_hz"]

RHS_STATE = ("q1", "q2", "q3", "q4", "q5", "u1", "u2", "u3")  # dynamics.rhs's order
INPUTS = ("T1eq", "T2")
REDUCED = (1, 5, 6, 7)  # (q2, u1, u2, u3) in RHS_STATE
IGNORABLE = {"q1": "heading", "q3": "wheel angle", "q4": "contact x", "q5": "contact y"}
# the Jacobian's columns (equations.jacobian) in RHS_STATE / inputs terms
_COLS = (0, 1, 5, 6, 7)  # q1, q2, u1, u2, u3 -> RHS_STATE index; then q7, T1eq, T2


def linearise(params: Params, x0, q7: float = 0.0, Omega: float = 1500.0, *, T1eq: float = 0.0,
              T2: float = 0.0, q7dd: float = 0.0, tilt_state: bool = False):
    """(A, B) of the model at the state ``x0`` (8 values in ``RHS_STATE`` order, rad, rad/s),
    tilt q7 (rad), rotor speed Omega (rad/s) and inputs T1eq (rad/s), T2 (N m); friction off.

    A is 8 x 8 and B 8 x 2 (columns T1eq, T2). With ``tilt_state`` they are 9 x 9 and 9 x 2
    in ``STATE_NAMES`` order (q7 after q5, with q7dot = T1eq). ``q7dd`` is the tilt
    acceleration, zero for a held input. A is exact: the symbolic Jacobian of the derivation.
    """
    x = np.asarray(x0, dtype=float)
    if x.shape != (8,):
        raise ValueError(f"x0: expected 8 values (q1..q5, u1..u3), got shape {x.shape}")
    q1, q2, u1, u2, u3 = x[0], x[1], x[5], x[6], x[7]
    J = np.array(gen.jacobian(q1, q2, q7, u1, u2, u3, T1eq, q7dd, T2, params.g, params.M, params.Rw,
                              params.I_C, params.I_G, Omega)).reshape(8, 8)
    A = np.zeros((8, 8))
    A[:, list(_COLS)] = J[:, :5]
    B = J[:, 6:8].copy()
    if not tilt_state:
        return A, B
    # 9-state: insert q7 at index 5 (STATE_NAMES)
    order = [RHS_STATE.index(n) if n != "q7" else None for n in STATE_NAMES]
    A9 = np.zeros((9, 9))
    B9 = np.zeros((9, 2))
    for i, oi in enumerate(order):
        if oi is None:
            B9[i, 0] = 1.0  # q7dot = T1eq
            continue
        B9[i] = B[oi]
        A9[i, 5] = J[oi, 5]
        for j, oj in enumerate(order):
            if oj is not None:
                A9[i, j] = A[oi, oj]
    return A9, B9


def operating_point(params: Params, about: str, q2: float, q7: float, u3: float, Omega: float) -> np.ndarray:
    """The state (``RHS_STATE`` order) of a steady motion: ``upright`` rolls straight with
    q2 = 0, u1 = u2 = 0 at the wheel rate u3 (the lean argument is ignored); ``steady`` is the
    steady turn at lean q2 (``model.steady.steady_turn_u2``; ValueError where none exists)."""
    if about == "upright":
        return np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(u3)])
    if about == "steady":
        u2 = steady_turn_u2(params, q2, q7, u3, Omega)
        return np.array([0.0, float(q2), 0.0, 0.0, 0.0, 0.0, u2, float(u3)])
    raise ValueError(f"about: expected 'upright' or 'steady', got {about!r}")


def reduced(A: np.ndarray) -> np.ndarray:
    """The (q2, u1, u2, u3) block of an 8 x 8 A (``RHS_STATE`` order)."""
    idx = list(REDUCED)
    return A[np.ix_(idx, idx)]


def _c1_c2(Ar: np.ndarray):
    c1 = float(np.trace(Ar))
    c2 = 0.5 * (c1 * c1 - float(np.trace(Ar @ Ar)))
    return c1, c2


def pair_square(A: np.ndarray) -> float:
    """lambda^2 of the non-zero pair (1/s^2), (c1^2 - 4 c2) / 4 of the reduced block: negative
    for a nutation pair (-omega^2), positive for a real pair; its zero is the stability
    boundary. A is 8 x 8 (``RHS_STATE``) or the 4 x 4 reduced block."""
    Ar = reduced(A) if A.shape == (8, 8) else A
    c1, c2 = _c1_c2(Ar)
    return 0.25 * c1 * c1 - c2


@dataclass(frozen=True)
class Mode:
    name: str  # nutation+, nutation-, fall, recovery, steady family 1/2, or an ignorable coordinate
    eig: complex  # rad/s (re: growth rate 1/s, im: angular frequency)
    kind: str  # "oscillatory", "real", "zero: ignorable", "zero: steady family"


def spectrum(A: np.ndarray, rank_tol: float = 1e-9) -> list[Mode]:
    """The eight modes of an 8 x 8 A, each named (module docstring for why each zero is exact).

    The pair comes from the trace formula; the checks that justify it (rank of the reduced
    block <= 2) raise ValueError if they fail, e.g. about a state that is not a steady motion.
    """
    if A.shape != (8, 8):
        raise ValueError(f"spectrum: expected an 8 x 8 A, got {A.shape}")
    Ar = reduced(A)
    sv = np.linalg.svd(Ar, compute_uv=False)
    if sv[0] > 0 and sv[2] > rank_tol * sv[0]:
        raise ValueError(f"the reduced Jacobian has rank > 2 (singular values {sv}): not a steady motion")
    c1, c2 = _c1_c2(Ar)
    disc = 0.25 * c1 * c1 - c2
    root = cmath.sqrt(disc)
    lam_a, lam_b = 0.5 * c1 + root, 0.5 * c1 - root  # lam_a: +i omega, or the larger real root
    modes = [Mode(f"{IGNORABLE[n]} ({n})", 0j, "zero: ignorable") for n in ("q1", "q3", "q4", "q5")]
    modes += [Mode("steady family 1", 0j, "zero: steady family"), Mode("steady family 2", 0j, "zero: steady family")]
    if disc < 0:
        modes += [Mode("nutation+", complex(lam_a), "oscillatory"), Mode("nutation-", complex(lam_b), "oscillatory")]
    else:
        modes += [Mode("fall", complex(lam_a), "real"), Mode("recovery", complex(lam_b), "real")]
    return modes


def nutation_hz(A: np.ndarray) -> float:
    """The nutation frequency (Hz) of the pair, NaN where the pair is real."""
    s = pair_square(A)
    return math.sqrt(-s) / (2 * math.pi) if s < 0 else math.nan
