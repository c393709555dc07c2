"""The linearisation about the upright straight run, from the derived (compiled) model.

Meijaard et al. (2007) eq. 4.2:  M q'' + v C1 q' + (g K0 + v^2 K2) q = f,  q = (phi, delta),
f = (T_phi, T_delta). Here the matrices come from the compiled nonholonomic equations of
``dynamics.py`` (Kane's M~ u_ind' = f~ with the pitch solved and the dependent speeds
eliminated), differentiated by the complex step: f~ evaluated at a state perturbed by i h
(h = 1e-30) has Im f~ / h = the derivative to rounding, with no subtractive cancellation, so the
matrices are exact to ~1e-15 relative (a finite difference would give ~1e-8).

* M  = M~ restricted to (roll, steer) at the upright state (v-independent);
* K0 = -d f~ / d q at v = 0 with g = 1, K2 = -d f~ / d q at v = 1 with g = 0 (the gravity and
  speed parts separate exactly, so K0 needs no g > 0 and no subtraction);
* C1 = -d f~ / d q' at v = 1, g = 0;

the upright state at speed v: every coordinate zero (the pitch is then zero), theta_R' = -v/rR.
The state matrix A(v) of x = (phi, delta, phi', delta') follows, its eigenvalues, and the
characteristic speeds by root finding: the weave speed (the weave pair's real part crosses 0),
the capsize speed (a real root crosses 0: det(g K0 + v^2 K2) = 0, the product of the roots)
and the speed where the two real roots merge into the weave pair.
"""

from __future__ import annotations

import numpy as np

from . import dynamics as dyn
from .packed import OFFSET, pack, set_torques
from .params import Params

__all__ = ["canonical_matrices", "state_matrix", "input_matrix", "eigenvalues", "eigenvalues_vs_speed",
           "weave_speed", "capsize_speed", "bifurcation_speed", "jacobian", "Linear"]

H_CS = 1e-30  # complex step
ROLL, STEER = 0, 2  # rows of M~, f~ (independent speeds: roll, rear wheel, steer)


def _reduced_c(x, p):
    Mt = np.empty((3, 3), dtype=x.dtype)
    ft = np.empty(3, dtype=x.dtype)
    dyn.reduced(x, p, Mt, ft)
    return Mt, ft


def _dforcing(p, v: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M~, d f~/d q, d f~/d q', d f~ / d(u_theta_R), each for rows (roll, rear, steer)) at the upright state."""
    x0 = dyn.upright_state(p, v).astype(complex)
    Mt, _ = _reduced_c(x0, p)
    cols = []
    for j in (3, 5, 8, 10, 9):  # phi, delta, u_phi, u_delta, u_theta_R
        xc = x0.copy()
        xc[j] += 1j * H_CS
        _, ft = _reduced_c(xc, p)
        cols.append(ft.imag / H_CS)
    J = np.array(cols).T  # 3 x 5
    return Mt.real, J[:, 0:2], J[:, 2:4], J[:, 4]


class Linear:
    """M, C1, K0, K2 of the derivation for one parameter set, with the checks that the
    linearisation has Meijaard's structure (roll and steer decouple from the rear wheel speed)."""

    def __init__(self, params: Params | None = None):
        self.params = params if params is not None else Params()
        p = pack(self.params)
        p0 = p.copy()
        p0[OFFSET["g"]] = 1.0
        M3, dK0, dC0, _ = _dforcing(p0, 0.0)
        p1 = p.copy()
        p1[OFFSET["g"]] = 0.0
        _, dK2, dC1, dW = _dforcing(p1, 1.0)
        rs = [ROLL, STEER]
        self.M = M3[np.ix_(rs, rs)].copy()
        self.K0 = -dK0[rs, :]
        self.K2 = -dK2[rs, :]
        self.C1 = -dC1[rs, :]
        # the structure Meijaard's form assumes, to rounding: no damping at v = 0, the rear
        # wheel's row and column decoupled from roll and steer
        scale = np.abs(M3).max()
        self.decoupling = max(np.abs(M3[1, rs]).max(), np.abs(dC0[rs, :]).max(),
                              np.abs(dK2[1, :]).max(), np.abs(dC1[1, :]).max(), np.abs(dW[rs]).max()) / scale
        self.g = self.params.g

    def matrices(self):
        return self.M.copy(), self.C1.copy(), self.K0.copy(), self.K2.copy()

    def state_matrix(self, v: float) -> np.ndarray:
        """A (4 x 4) with x' = A x + B f, x = (phi, delta, phi', delta')."""
        Minv = np.linalg.inv(self.M)
        A = np.zeros((4, 4))
        A[0:2, 2:4] = np.eye(2)
        A[2:4, 0:2] = -Minv @ (self.g * self.K0 + v * v * self.K2)
        A[2:4, 2:4] = -Minv @ (v * self.C1)
        return A

    def input_matrix(self) -> np.ndarray:
        B = np.zeros((4, 2))
        B[2:4, :] = np.linalg.inv(self.M)
        return B

    def eigenvalues(self, v: float) -> np.ndarray:
        """The four eigenvalues at speed v (1/s), sorted by real part, then imaginary part."""
        ev = np.linalg.eigvals(self.state_matrix(v))
        return ev[np.lexsort((ev.imag, ev.real))]

    # --- the characteristic speeds -------------------------------------------------------
    def _pair(self, v):
        """The two eigenvalues with the largest real parts (the weave pair, or below the
        bifurcation the two real roots that merge into it)."""
        ev = np.linalg.eigvals(self.state_matrix(v))
        return ev[np.argsort(ev.real)[-2:]]

    def _merge(self, v):
        a, b = self._pair(v)
        return ((a - b) ** 2).real  # > 0: two real roots; < 0: a complex pair

    def _weave_re(self, v):
        a, b = self._pair(v)
        return 0.5 * (a.real + b.real)

    def _det_K(self, v):
        return np.linalg.det(self.g * self.K0 + v * v * self.K2)

    def bifurcation_speed(self, vmax: float = 10.0, n: int = 201) -> tuple[float, float]:
        """(v, lambda): the speed where two real roots merge into the weave pair, and the double root."""
        v = _first_sign_change(self._merge, 0.0, vmax, n, want=-1)
        a, b = self._pair(v)
        return v, 0.5 * (a.real + b.real)

    def weave_speed(self, vmax: float = 10.0, n: int = 201) -> float:
        """The speed (m/s) where the weave pair's real part crosses zero (becomes stable)."""
        vb, _ = self.bifurcation_speed(vmax, n)
        lo = vb * (1 + 1e-6) + 1e-9
        return _first_sign_change(self._weave_re, lo, vmax, n, want=-1)

    def capsize_speed(self, vmax: float = 10.0, n: int = 201) -> float:
        """The speed (m/s) above the weave speed where a real root (capsize) crosses zero:
        det(g K0 + v^2 K2) = 0."""
        vw = self.weave_speed(vmax, n)
        vc = _first_sign_change(self._det_K, vw, vmax, n, want=None)
        ev = self.eigenvalues(vc)
        k = np.argmin(np.abs(ev))
        if abs(ev[k].imag) > 1e-9 or abs(ev[k]) > 1e-9:
            raise RuntimeError(f"no real root crosses zero at {vc} m/s (nearest root {ev[k]})")
        return vc


def _first_sign_change(f, lo: float, hi: float, n: int, want: int | None) -> float:
    """brentq on the first bracket of a grid over [lo, hi] where f changes sign (to
    negative if want=-1); xtol 1e-15 (the last places are then rounding)."""
    from scipy.optimize import brentq  # here, not at import: scipy.optimize costs 0.3-0.8 s to import

    vs = np.linspace(lo, hi, n)
    fs = np.array([f(v) for v in vs])
    for i in range(n - 1):
        if np.sign(fs[i]) != np.sign(fs[i + 1]) and (want is None or np.sign(fs[i + 1]) == want):
            return brentq(f, vs[i], vs[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    raise RuntimeError(f"no sign change of {f.__name__} on [{lo}, {hi}]")


def canonical_matrices(params: Params | None = None):
    """(M, C1, K0, K2) of Meijaard's eq. 4.2 from the derivation."""
    return Linear(params).matrices()


def state_matrix(v: float, params: Params | None = None) -> np.ndarray:
    return Linear(params).state_matrix(v)


def input_matrix(params: Params | None = None) -> np.ndarray:
    return Linear(params).input_matrix()


def eigenvalues(v: float, params: Params | None = None) -> np.ndarray:
    return Linear(params).eigenvalues(v)


def eigenvalues_vs_speed(speeds, params: Params | None = None) -> np.ndarray:
    """Eigenvalues (len(speeds) x 4), each row sorted as :meth:`Linear.eigenvalues`."""
    lin = Linear(params)
    return np.array([lin.eigenvalues(v) for v in speeds])


def weave_speed(params: Params | None = None) -> float:
    return Linear(params).weave_speed()


def capsize_speed(params: Params | None = None) -> float:
    return Linear(params).capsize_speed()


def bifurcation_speed(params: Params | None = None) -> tuple[float, float]:
    return Linear(params).bifurcation_speed()


def jacobian(v: float, params: Params | None = None, T_phi: float = 0.0, T_delta: float = 0.0) -> np.ndarray:
    """The 4 x 4 Jacobian of the full compiled right-hand side, d(phi', delta', phi'', delta'') /
    d(phi, delta, phi', delta') at the upright state, by the complex step (the pitch re-solved,
    the other coordinates held): equal to :meth:`Linear.state_matrix` if the reduction to
    Meijaard's form is right."""
    p = pack(params if params is not None else Params())
    set_torques(p, T_phi, T_delta, 0.0)
    x0 = dyn.upright_state(p, v).astype(complex)
    J = np.empty((4, 4))
    out = np.empty(dyn.N_STATE, dtype=complex)
    for k, j in enumerate((3, 5, 8, 10)):
        xc = x0.copy()
        xc[j] += 1j * H_CS
        dyn.rhs(0.0, xc, p, out)
        J[:, k] = out[[3, 5, 8, 10]].imag / H_CS
    return J
