"""The bicycle as a first-order system, compiled: the state, the right-hand side, energy, residuals.

State (11): x = [x, y, psi, phi, theta_B, delta, theta_R, theta_F, u_phi, u_theta_R, u_delta]
(m, rad, rad/s; Meijaard's coordinates, then the independent speeds roll rate, rear wheel
rate, steer rate). At every evaluation:

1. the pitch is solved from the configuration constraint (the front wheel touches the ground)
   by Newton's method on the printed ``holonomic``, starting from the state's theta_B (which
   the integrator carries along with its rate, so the guess is good to the integration error):
   the dynamics never leave the constraint manifold, and the holonomic residual is rounding;
2. the dependent speeds (yaw, pitch, front wheel rates) from the front contact's three
   velocity constraints A u = 0: u_dep = A_sr u_ind, A_sr = -A_dep^-1 A_ind;
3. Kane's nonholonomic equations (``derive.py``): with T = du/du_ind and
   u_dep' = A_sr u_ind' + c_dep (c_dep = -A_dep^-1 b), T^T Mf T u_ind' = T^T (ff - Mf c);
4. x' and y' of the rear contact point from the printed ``contact_rates``.

Every function is generic in the state's dtype, so the right-hand side also compiles for
complex states: ``linear.py`` differentiates it by the complex step.
"""

from __future__ import annotations

import numba
import numpy as np

from . import equations as gen
from .packed import OFFSET

__all__ = ["rhs", "rhs_py", "pitch", "solve_speeds", "reduced", "accelerations", "state_speeds", "energy", "residuals",
           "N_STATE", "STATE_NAMES", "upright_state"]

N_STATE = 11
STATE_NAMES = ("x", "y", "psi", "phi", "theta_B", "delta", "theta_R", "theta_F", "u_phi", "u_theta_R", "u_delta")
# positions of the independent and dependent speeds in u = (u_psi, u_phi, u_theta_B, u_delta,
# u_theta_R, u_theta_F) (derive.IND, derive.DEP)
I0, I1, I2 = 1, 4, 3
D0, D1, D2 = 0, 2, 5
NEWTON_MAXIT = 30


@numba.njit(cache=True)
def pitch(phi, delta, guess, p):
    """theta_B (rad) with the front wheel on the ground, by Newton from ``guess``.

    Iterates until a correction below 1e-9 rad, then once more (quadratic convergence: the last
    step leaves rounding only). Returns NaN if it does not converge in 30 iterations.
    """
    th = guess
    for _ in range(NEWTON_MAXIT):
        h, dh = gen.holonomic(phi, th, delta, p)
        if dh == 0.0:  # a turning point of the contact height (a trial state far off): no solution here
            return th * np.nan
        step = h / dh
        th = th - step
        if abs(step) < 1e-9:
            h, dh = gen.holonomic(phi, th, delta, p)
            return th - h / dh if dh != 0.0 else th * np.nan
    return th * np.nan


@numba.njit(cache=True)
def _solve3(A, b, out):
    """out = A^-1 b for 3 x 3 A (Gaussian elimination, partial pivoting on |real part|); b may be
    3 x k (columns solved together). A and b are overwritten."""
    n = 3
    k = b.shape[1]
    for col in range(n):
        piv = col
        best = abs(A[col, col].real)
        for r in range(col + 1, n):
            if abs(A[r, col].real) > best:
                best = abs(A[r, col].real)
                piv = r
        if piv != col:
            for j in range(n):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            for j in range(k):
                b[col, j], b[piv, j] = b[piv, j], b[col, j]
        if A[col, col] == 0.0:  # singular (a degenerate configuration): NaN, which the integrator rejects
            for j in range(k):
                for r in range(n):
                    out[r, j] = A[col, col] * np.nan
            return
        for r in range(col + 1, n):
            f = A[r, col] / A[col, col]
            for j in range(col, n):
                A[r, j] = A[r, j] - f * A[col, j]
            for j in range(k):
                b[r, j] = b[r, j] - f * b[col, j]
    for j in range(k):
        for r in range(n - 1, -1, -1):
            acc = b[r, j]
            for c in range(r + 1, n):
                acc = acc - A[r, c] * out[c, j]
            out[r, j] = acc / A[r, r]


@numba.njit(cache=True)
def _dependent(phi, thB, delta, p, dtype_like):
    """(A_sr, A_dep, A_ind): u_dep = A_sr u_ind."""
    a = np.empty(18, dtype=dtype_like.dtype)
    gen.constraint_matrix(phi, thB, delta, p, a)
    A_dep = np.empty((3, 3), dtype=dtype_like.dtype)
    A_ind = np.empty((3, 3), dtype=dtype_like.dtype)
    for r in range(3):
        A_dep[r, 0], A_dep[r, 1], A_dep[r, 2] = a[6 * r + D0], a[6 * r + D1], a[6 * r + D2]
        A_ind[r, 0], A_ind[r, 1], A_ind[r, 2] = -a[6 * r + I0], -a[6 * r + I1], -a[6 * r + I2]
    Asr = np.empty((3, 3), dtype=dtype_like.dtype)
    _solve3(A_dep.copy(), A_ind.copy(), Asr)
    return Asr, A_dep


@numba.njit(cache=True)
def solve_speeds(phi, thB, delta, u_phi, u_thR, u_delta, p, dtype_like):
    """All six speeds (u_psi, u_phi, u_theta_B, u_delta, u_theta_R, u_theta_F), and A_sr, A_dep,
    at a configuration on the constraint (theta_B solved); ``dtype_like``: an array whose dtype
    the results take (the state: float, or complex for the complex step)."""
    Asr, A_dep = _dependent(phi, thB, delta, p, dtype_like)
    u = np.empty(6, dtype=dtype_like.dtype)
    u[I0], u[I1], u[I2] = u_phi, u_thR, u_delta
    for k, i in enumerate((D0, D1, D2)):
        u[i] = Asr[k, 0] * u_phi + Asr[k, 1] * u_thR + Asr[k, 2] * u_delta
    return u, Asr, A_dep


@numba.njit(cache=True)
def _reduced(x, p):
    """(theta_B, u, A_sr, c_dep, M~, f~) at the state x: Kane's nonholonomic equations
    M~ u_ind' = f~ (3 x 3, 3 x 1) for (u_phi, u_theta_R, u_delta), u_dep' = A_sr u_ind' + c_dep."""
    phi, delta = x[3], x[5]
    thB = pitch(phi, delta, x[4], p)
    u, Asr, A_dep = solve_speeds(phi, thB, delta, x[8], x[9], x[10], p, x)
    b = np.empty(3, dtype=x.dtype)
    gen.constraint_bias(phi, thB, delta, u[0], u[1], u[2], u[3], u[4], u[5], p, b)
    rb = np.empty((3, 1), dtype=x.dtype)
    for r in range(3):
        rb[r, 0] = -b[r]
    cdep = np.empty((3, 1), dtype=x.dtype)
    _solve3(A_dep.copy(), rb, cdep)
    mf = np.empty(27, dtype=x.dtype)
    gen.mass_forcing(phi, thB, delta, u[0], u[1], u[2], u[3], u[4], u[5], p, mf)
    Mf = np.empty((6, 6), dtype=x.dtype)
    k = 0
    for i in range(6):
        for j in range(i, 6):
            Mf[i, j] = mf[k]
            Mf[j, i] = mf[k]
            k += 1
    ff = np.empty(6, dtype=x.dtype)
    for i in range(6):
        ff[i] = mf[21 + i]
    # T (6 x 3) and c (6)
    Tm = np.zeros((6, 3), dtype=x.dtype)
    c = np.zeros(6, dtype=x.dtype)
    Tm[I0, 0] = 1.0
    Tm[I1, 1] = 1.0
    Tm[I2, 2] = 1.0
    for kk, i in enumerate((D0, D1, D2)):
        for j in range(3):
            Tm[i, j] = Asr[kk, j]
        c[i] = cdep[kk, 0]
    r6 = np.empty(6, dtype=x.dtype)
    MT = np.empty((6, 3), dtype=x.dtype)
    for i in range(6):
        acc = ff[i]
        for j in range(6):
            acc = acc - Mf[i, j] * c[j]
        r6[i] = acc
        for a in range(3):
            acc = 0.0 * ff[i]
            for j in range(6):
                acc = acc + Mf[i, j] * Tm[j, a]
            MT[i, a] = acc
    Mt = np.empty((3, 3), dtype=x.dtype)
    ft = np.empty((3, 1), dtype=x.dtype)
    for a in range(3):
        acc = r6[0] * 0.0
        for i in range(6):
            acc = acc + Tm[i, a] * r6[i]
        ft[a, 0] = acc
        for bb in range(3):
            acc = r6[0] * 0.0
            for i in range(6):
                acc = acc + Tm[i, a] * MT[i, bb]
            Mt[a, bb] = acc
    return thB, u, Asr, cdep, Mt, ft


@numba.njit(cache=True)
def reduced(x, p, Mt_out, ft_out):
    """Write Kane's nonholonomic mass matrix M~ (3 x 3) and forcing f~ (3) for the independent
    speeds (u_phi, u_theta_R, u_delta) at the state x into ``Mt_out``, ``ft_out``:
    M~ u_ind' = f~ (the torques of p included). Returns the solved pitch."""
    thB, u, Asr, cdep, Mt, ft = _reduced(x, p)
    for a in range(3):
        ft_out[a] = ft[a, 0]
        for b in range(3):
            Mt_out[a, b] = Mt[a, b]
    return thB


@numba.njit(cache=True)
def _core(x, p):
    """(theta_B, u (6), u' (6)) on the constraint manifold at the state x."""
    thB, u, Asr, cdep, Mt, ft = _reduced(x, p)
    ui = np.empty((3, 1), dtype=x.dtype)
    _solve3(Mt.copy(), ft.copy(), ui)
    ud = np.empty(6, dtype=x.dtype)
    ud[I0], ud[I1], ud[I2] = ui[0, 0], ui[1, 0], ui[2, 0]
    for kk, i in enumerate((D0, D1, D2)):
        ud[i] = Asr[kk, 0] * ui[0, 0] + Asr[kk, 1] * ui[1, 0] + Asr[kk, 2] * ui[2, 0] + cdep[kk, 0]
    return thB, u, ud


@numba.njit(cache=True)
def rhs(t, x, p, out):
    """Write x' into ``out`` (length 11); constant torques from ``p`` (packed.py)."""
    thB, u, ud = _core(x, p)
    xd, yd = gen.contact_rates(x[2], u[2], u[4], p)
    out[0], out[1] = xd, yd
    out[2], out[3], out[4], out[5], out[6], out[7] = u[0], u[1], u[2], u[3], u[4], u[5]
    out[8], out[9], out[10] = ud[I0], ud[I1], ud[I2]


@numba.njit(cache=True)
def accelerations(x, p, out):
    """Write (x'', y'', psi'', phi'', theta_B'', delta'', theta_R'', theta_F'') into ``out`` (8)."""
    thB, u, ud = _core(x, p)
    xdd, ydd = gen.contact_accelerations(x[2], u[0], u[2], u[4], ud[2], ud[4], p)
    out[0], out[1] = xdd, ydd
    for i in range(6):
        out[2 + i] = ud[i]


@numba.njit(cache=True)
def state_speeds(x, p, out):
    """Write (theta_B solved, u_psi, u_phi, u_theta_B, u_delta, u_theta_R, u_theta_F) into ``out`` (7)."""
    thB = pitch(x[3], x[5], x[4], p)
    u, _, _ = solve_speeds(x[3], thB, x[5], x[8], x[9], x[10], p, x)
    out[0] = thB
    for i in range(6):
        out[1 + i] = u[i]


@numba.njit(cache=True)
def energy(x, p):
    """(T, V, T + V) in J at the state x (pitch and dependent speeds solved)."""
    thB = pitch(x[3], x[5], x[4], p)
    u, _, _ = solve_speeds(x[3], thB, x[5], x[8], x[9], x[10], p, x)
    T, V = gen.energy(x[3], thB, x[5], u[0], u[1], u[2], u[3], u[4], u[5], p)
    return T, V, T + V


@numba.njit(cache=True)
def residuals(x, p, out):
    """Write into ``out`` (5): the holonomic residual (m) at the state's own theta_B (the
    integration error of the carried pitch), the same at the solved pitch (rounding), and the
    front contact material point's velocity A u (m/s; y_x, y_y, n_z) at the solved speeds."""
    h0, _ = gen.holonomic(x[3], x[4], x[5], p)
    thB = pitch(x[3], x[5], x[4], p)
    h1, _ = gen.holonomic(x[3], thB, x[5], p)
    u, _, _ = solve_speeds(x[3], thB, x[5], x[8], x[9], x[10], p, x)
    a = np.empty(18, dtype=x.dtype)
    gen.constraint_matrix(x[3], thB, x[5], p, a)
    out[0], out[1] = h0, h1
    for r in range(3):
        acc = 0.0 * u[0]
        for j in range(6):
            acc = acc + a[6 * r + j] * u[j]
        out[2 + r] = acc


def rhs_py(t: float, x, p) -> np.ndarray:
    """Convenience wrapper returning a new array (for SciPy and tests)."""
    x = np.asarray(x, dtype=float)
    out = np.empty(N_STATE)
    rhs(t, x, p, out)
    return out


def upright_state(p, v: float, roll_rate: float = 0.0, steer_rate: float = 0.0) -> np.ndarray:
    """The upright straight run at forward speed v (m/s) (theta_R' = -v / rR), with optional
    roll and steer rates: the state of Meijaard's linearisation, and a kicked start."""
    x = np.zeros(N_STATE)
    x[8] = roll_rate
    x[9] = -v / p[OFFSET["rR"]]
    x[10] = steer_rate
    return x


@numba.njit(cache=True)
def columns_rows(X, p, E, R):
    """For many state rows X (n x 11): the energy T + V into E (n) and the dependent rates
    (yaw, pitch, front wheel) into R (n x 3); NaN for a non-finite row. One compiled loop
    (the per-row Python calls cost ~15 us a row). The pitch and the dependent speeds are solved
    once a row for both (:func:`energy` and :func:`state_speeds` each solve them)."""
    for i in range(X.shape[0]):
        ok = True
        for j in range(X.shape[1]):
            if not np.isfinite(X[i, j]):
                ok = False
        if not ok:
            E[i] = np.nan
            R[i, 0] = R[i, 1] = R[i, 2] = np.nan
            continue
        x = X[i].copy()
        thB = pitch(x[3], x[5], x[4], p)
        u, _, _ = solve_speeds(x[3], thB, x[5], x[8], x[9], x[10], p, x)
        T, V = gen.energy(x[3], thB, x[5], u[0], u[1], u[2], u[3], u[4], u[5], p)
        E[i] = T + V
        R[i, 0], R[i, 1], R[i, 2] = u[0], u[2], u[5]
