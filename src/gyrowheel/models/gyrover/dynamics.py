"""The model as a first-order system, compiled: x = [q1..q5, u1..u3], xdot = f(t, x).

Paper Eq. 22: qdot = S(q) u and udot = Mtilde^-1 (Etilde tau + Ftilde tau_f - Ntilde - Gtilde),
with the generated terms of :mod:`gyrowheel.models.gyrover.equations`. The tilt q7(t), its rate and
acceleration, the torque T2(t) and the friction torques are evaluated inside, from the packed
array ``p`` (:mod:`gyrowheel.models.gyrover.packed`), so that an integrator's inner loop never returns
to Python.
"""

from __future__ import annotations

import numba
import numpy as np

from . import equations as gen
from .packed import DOMAIN_Q2, constants, friction_at, inputs_at

__all__ = ["rhs", "rhs_py", "margins", "N_STATE", "N_EVENTS", "EVENT_NAMES"]

N_STATE = 8
N_EVENTS = 2
EVENT_NAMES = ("fall", "domain")


@numba.njit(cache=True)
def rhs(t, x, p, out):
    """Write xdot into ``out`` (length 8)."""
    q1, q2 = x[0], x[1]
    u1, u2, u3 = x[5], x[6], x[7]
    q7, q7d, q7dd, T2 = inputs_at(t, p)
    tau_b, tau_r, tau_y = friction_at(p, q2, u1, u2, u3)
    g, M, Rw, I_C, I_G, Om = constants(p)
    qd = gen.qdot(q1, q2, u1, u2, u3, Rw)
    ud = gen.udot(q2, q7, u1, u2, u3, q7d, q7dd, T2 + tau_b, tau_r, tau_y, g, M, Rw, I_C, I_G, Om)
    out[0], out[1], out[2], out[3], out[4] = qd
    out[5], out[6], out[7] = ud


@numba.njit(cache=True)
def margins(q2, fall, out):
    """Stop-event margins, positive inside the model's domain: [fall - |q2|, domain limit - |q2|]."""
    a = abs(q2)
    out[0] = fall - a
    out[1] = DOMAIN_Q2 - a


def rhs_py(t: float, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Convenience wrapper returning a new array (for SciPy and tests)."""
    out = np.empty(N_STATE)
    rhs(t, np.asarray(x, dtype=float), p, out)
    return out
