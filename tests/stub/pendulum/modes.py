"""The pendulum's modes hook: linearised about hanging down, x = (theta, omega), the pair
+-i sqrt(g / l); it becomes a real (unstable) pair where g changes sign (a boundary along params.g)."""

import math
from dataclasses import dataclass

import numpy as np

ABOUT = ("down",)
PLOT = "modes"


@dataclass(frozen=True)
class Mode:
    name: str
    kind: str
    eig: complex


def reference_at(sc, about):
    k = sc.params.g / sc.params.l
    A = np.array([[0.0, 1.0], [-k, 0.0]])
    ev = sorted(np.linalg.eigvals(A), key=lambda z: (z.imag, z.real))
    kind = "oscillatory" if k > 0 else "real"
    return np.zeros(2), A, np.array([[0.0], [1.0]]), [Mode("swing-", kind, complex(ev[0])), Mode("swing+", kind, complex(ev[1]))]


def boundaries(sc, about, key, values, at):
    vals = np.asarray(values, dtype=float)
    s = [-at(v).params.g for v in vals]  # lambda^2 = -g / l changes sign with g
    return [{"value": float(vals[i] - s[i] * (vals[i + 1] - vals[i]) / (s[i + 1] - s[i])), "name": "swing",
             "unstable_side": "below"}
            for i in range(len(vals) - 1) if s[i] != 0 and math.copysign(1, s[i]) != math.copysign(1, s[i + 1])]
