"""The robot's modes for ``gyrowheel modes`` (the model's modes hook, ModelSpec.modes).

The reference linearised exactly (linear.linearise, the symbolic Jacobian) about ``upright``
(q2 = 0, u1 = u2 = 0 at the scenario's u3 and tilt) or ``steady`` (the steady turn at the
scenario's lean); its eight eigenvalues named (linear.spectrum: four ignorable zero modes, two
steady-family zero modes, the nutation or fall pair); the stability boundaries where lambda^2
of the pair (linear.pair_square) changes sign, by Brent's method to 1e-12 relative.
"""

from __future__ import annotations

import math

import numpy as np

from .linear import linearise, operating_point, pair_square, spectrum

__all__ = ["ABOUT", "PLOT", "reference_at", "boundaries"]

ABOUT = ("upright", "steady")
PLOT = "pair"  # the nutation/fall pair drawn as two branches


def _op(sc, about: str):
    ini = sc.initial
    x0 = operating_point(sc.params, about, ini.q2, ini.q7, ini.u3, ini.Omega)
    return x0, ini.q7, ini.Omega


def reference_at(sc, about: str):
    """(x0, A, B, modes) about the operating point (x0 None where no steady turn exists)."""
    try:
        x0, q7, Om = _op(sc, about)
    except ValueError:
        return None, None, None, []
    A, B = linearise(sc.params, x0, q7, Om)
    return x0, A, B, spectrum(A)


def _pair_square_at(about: str, sc_at) -> float:
    x0, A, _, _ = reference_at(sc_at, about)
    return pair_square(A) if A is not None else math.nan


def boundaries(sc, about: str, key: str, values, at, xtol: float = 1e-12) -> list[dict]:
    """Where lambda^2 of the pair changes sign between neighbouring swept values, refined by
    Brent's method (|dx| <= xtol (1 + |x|)): the value, and which side is unstable."""
    from scipy.optimize import brentq

    vals = np.asarray(values, dtype=float)
    s = np.array([_pair_square_at(about, at(v)) for v in vals])
    out = []
    for i in range(len(vals) - 1):
        a, b = s[i], s[i + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or a == 0.0 or np.sign(a) == np.sign(b):
            if a == 0.0 and np.isfinite(a):
                out.append({"value": float(vals[i]), "unstable_side": "at", "residual": 0.0})
            continue
        f = lambda x: _pair_square_at(about, at(x))  # noqa: E731
        x = brentq(f, vals[i], vals[i + 1], xtol=xtol * (1 + abs(vals[i])), rtol=4 * np.finfo(float).eps,
                   maxiter=200)
        out.append({"value": float(x), "unstable_side": "above" if b > 0 else "below",
                    "residual_per_s2": float(f(x))})
    return out
