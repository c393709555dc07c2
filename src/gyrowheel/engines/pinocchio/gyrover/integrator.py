"""DOP853 stepped from Python around a Python right-hand side, with the arithmetic in numba.

The right-hand side calls Pinocchio, so the time loop cannot be compiled as the Kane
reference's is. SciPy's ``solve_ivp``/``DOP853`` spends ~10 us of NumPy overhead per stage on
top of the ~5 us the right-hand side costs; here each stage is one small numba kernel plus the
right-hand side writing into a preallocated row. The algorithm is SciPy's DOP853 (Hairer's
step-size control with the 5th/3rd-order error estimate, SciPy's initial step, the 7th-order
dense output with three extra stages), with the coefficients of
:mod:`gyrowheel.integrate.dop853_coefficients`; the object has the ``OdeSolver`` interface the
engine's driver uses for SciPy's solvers too (``step()``, ``dense_output()``, ``t``, ``t_old``,
``y``, ``status``, ``nfev``). A test checks it against ``scipy.integrate.DOP853``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ....integrate import dop853_coefficients as _dc
from ....integrate.dop853_kernels import dense_coeffs as _dense_coeffs
from ....integrate.dop853_kernels import dense_point
from ....integrate.dop853_kernels import error_norm as _error_norm
from ....integrate.dop853_kernels import stage as _stage

__all__ = ["Dop853"]

_A = np.ascontiguousarray(_dc.A)
_C = np.ascontiguousarray(_dc.C)
_E3 = np.ascontiguousarray(_dc.E3)
_E5 = np.ascontiguousarray(_dc.E5)
_D = np.ascontiguousarray(_dc.D)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)


@numba.njit(cache=True)
def _dense_eval(F, y_old, t_old, h, ts, out):
    """out[:, k] = the dense output at ts[k]."""
    row = np.empty(y_old.shape[0])
    for k in range(ts.shape[0]):
        dense_point(F, y_old, (ts[k] - t_old) / h, row)
        out[:, k] = row


@numba.njit(cache=True)
def _rms_scaled(v, y0, rtol, atol):
    s = 0.0
    for j in range(v.shape[0]):
        r = v[j] / (atol + abs(y0[j]) * rtol)
        s += r * r
    return math.sqrt(s / v.shape[0])


class _Dense:
    def __init__(self, F, y_old, t_old, h):
        self.F, self.y_old, self.t_old, self.h = F, y_old, t_old, h

    def __call__(self, t):
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((self.y_old.shape[0], ts.shape[0]))
        _dense_eval(self.F, self.y_old, self.t_old, self.h, ts, out)
        return out[:, 0] if np.ndim(t) == 0 else out


class Dop853:
    """SciPy's DOP853 for ``fun_into(t, y, out)`` (writes ydot into out), forward in time."""

    def __init__(self, fun_into, t0, y0, t_bound, rtol=1e-10, atol=1e-12, max_step=np.inf):
        self.fun = fun_into
        self.t = float(t0)
        self.t_old = None
        self.t_bound = float(t_bound)
        self.y = np.array(y0, dtype=float)
        self.y_old = None
        self.rtol, self.atol, self.max_step = float(rtol), float(atol), float(max_step)
        n = self.y.shape[0]
        self.n = n
        self.K = np.zeros((16, n))
        self.f = np.empty(n)
        self.fun(self.t, self.y, self.f)
        self.nfev = 1
        self.status = "running" if self.t < self.t_bound else "finished"
        self._tmp = np.empty(n)
        self._F = np.empty((7, n))
        self.h_abs = self._initial_step() if self.status == "running" else 0.0
        self.h_previous = None

    def _initial_step(self):
        interval = self.t_bound - self.t
        y0, f0 = self.y, self.f
        d0 = _rms_scaled(y0, y0, self.rtol, self.atol)
        d1 = _rms_scaled(f0, y0, self.rtol, self.atol)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, interval)
        y1 = y0 + h0 * f0
        f1 = np.empty(self.n)
        self.fun(self.t + h0, y1, f1)
        self.nfev += 1
        d2 = _rms_scaled(f1 - f0, y0, self.rtol, self.atol) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
        return min(100.0 * h0, h1, interval, self.max_step)

    def step(self):
        """One accepted step (SciPy's RungeKutta._step_impl); returns None or a failure message."""
        if self.status != "running":
            raise RuntimeError("attempt to step on a finished or failed solver")
        t, y, K, tmp = self.t, self.y, self.K, self._tmp
        fun, A, C = self.fun, _A, _C
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs = min(self.h_abs, self.max_step) if self.h_abs > self.max_step else max(self.h_abs, min_step)
        accepted = rejected = False
        y_new = np.empty(self.n)
        while not accepted:
            if h_abs < min_step:
                self.status = "failed"
                return "required step size is less than spacing between numbers"
            t_new = t + h_abs
            if t_new > self.t_bound:
                t_new = self.t_bound
            h = t_new - t
            h_abs = abs(h)
            K[0] = self.f
            for s in range(1, 12):
                _stage(K, s, A, y, h, tmp)
                fun(t + C[s] * h, tmp, K[s])
            _stage(K, 12, A, y, h, y_new)  # A[12, :12] = B
            fun(t + h, y_new, K[12])
            self.nfev += 12
            err = _error_norm(K, _E3, _E5, y, y_new, h, self.rtol, self.atol)
            if not (math.isfinite(err) and np.all(np.isfinite(y_new))):
                err = math.inf
            if err < 1.0:
                factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err ** _EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= max(MIN_FACTOR, SAFETY * err ** _EXPONENT) if math.isfinite(err) else MIN_FACTOR
                rejected = True
        self.h_previous = h
        self.y_old = y
        self.t_old = t
        self.t = t_new
        self.y = y_new
        self.f = K[12].copy()
        self.h_abs = h_abs
        if self.t >= self.t_bound:
            self.status = "finished"
        return None

    def dense_output(self):
        """The 7th-order interpolant over the last step (three more stages)."""
        K, h, tmp, y_old = self.K, self.h_previous, self._tmp, self.y_old
        for s in range(13, 16):
            _stage(K, s, _A, y_old, h, tmp)
            self.fun(self.t_old + _C[s] * h, tmp, K[s])
        self.nfev += 3
        F = np.empty((7, self.n))
        _dense_coeffs(K, _D, y_old, self.y, self.f, h, F)
        return _Dense(F, y_old, self.t_old, h)
