"""The arithmetic of one DOP853 step, compiled: shared by the fully compiled loop of the models'
references (dop853_loop.py) and the Pinocchio engine's Python-driven stepper.

The algorithm is SciPy's DOP853 (scipy/integrate/_ivp/rk.py): stages, the 5th/3rd-order error
norm, and the 7th-order dense output. ``K`` holds the stage derivatives as rows (16 with the
three extra dense-output stages).

Each kernel is written once, as ``<name>_inline`` (``inline="always"``: numba inlines it into a
compiled caller at its IR level), and exported cached under its plain name (for callers from
Python, such as the Pinocchio stepper). The models' compiled loop (:func:`.dop853_loop.solve`)
uses the inline ones: inlined there, the state's size is a constant, the loops over it are
unrolled and the whole 10-s run of paper_robot costs 13.5 ms instead of 15.7 (the same bits:
the same operations in the same order; docs/kane.md, "The reference's speed").
"""

from __future__ import annotations

import math

import numba

__all__ = ["stage", "error_norm", "dense_coeffs", "dense_point", "stage_inline", "error_norm_inline",
           "dense_coeffs_inline", "dense_point_inline"]


@numba.njit(inline="always")
def stage_inline(K, s, A, y, h, out):
    """out = y + h sum_{m < s} A[s, m] K[m] (with s = 12 and A[12, :12] = B: the new state)."""
    n = y.shape[0]
    for j in range(n):
        acc = 0.0
        for m in range(s):
            acc += A[s, m] * K[m, j]
        out[j] = y[j] + h * acc


@numba.njit(inline="always")
def error_norm_inline(K, E3, E5, y, y_new, h, rtol, atol):
    """SciPy's DOP853 error norm from K rows 0..12 (< 1 accepts the step)."""
    n = y.shape[0]
    e5 = 0.0
    e3 = 0.0
    for j in range(n):
        sc = atol + max(abs(y[j]), abs(y_new[j])) * rtol
        a5 = 0.0
        a3 = 0.0
        for m in range(13):
            a5 += E5[m] * K[m, j]
            a3 += E3[m] * K[m, j]
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)


@numba.njit(inline="always")
def dense_coeffs_inline(K, D, y_old, y, f_new, h, F):
    """The 7 rows F of the dense output over a step (K rows 0..15 filled; f_new = K[12])."""
    n = y.shape[0]
    for j in range(n):
        dy = y[j] - y_old[j]
        F[0, j] = dy
        F[1, j] = h * K[0, j] - dy
        F[2, j] = 2.0 * dy - h * (f_new[j] + K[0, j])
        for r in range(D.shape[0]):
            acc = 0.0
            for m in range(16):
                acc += D[r, m] * K[m, j]
            F[3 + r, j] = h * acc


@numba.njit(inline="always")
def dense_point_inline(F, y_old, theta, out):
    """The dense output at theta = (t - t_old) / h in [0, 1] (SciPy's Dop853DenseOutput)."""
    nf = F.shape[0]
    for j in range(y_old.shape[0]):
        acc = 0.0
        for i in range(nf):
            acc += F[nf - 1 - i, j]
            if i % 2 == 0:
                acc *= theta
            else:
                acc *= 1.0 - theta
        out[j] = acc + y_old[j]


@numba.njit(cache=True)
def stage(K, s, A, y, h, out):
    """:func:`stage_inline`, compiled on its own (cached)."""
    stage_inline(K, s, A, y, h, out)


@numba.njit(cache=True)
def error_norm(K, E3, E5, y, y_new, h, rtol, atol):
    """:func:`error_norm_inline`, compiled on its own (cached)."""
    return error_norm_inline(K, E3, E5, y, y_new, h, rtol, atol)


@numba.njit(cache=True)
def dense_coeffs(K, D, y_old, y, f_new, h, F):
    """:func:`dense_coeffs_inline`, compiled on its own (cached)."""
    dense_coeffs_inline(K, D, y_old, y, f_new, h, F)


@numba.njit(cache=True)
def dense_point(F, y_old, theta, out):
    """:func:`dense_point_inline`, compiled on its own (cached)."""
    dense_point_inline(F, y_old, theta, out)
