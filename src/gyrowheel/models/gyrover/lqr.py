"""LQR design on the reference's linearisation, in discrete time (zero-order hold at the tick).

The plant is :func:`gyrowheel.models.gyrover.linear.linearise` (the symbolic Jacobian of the derived
equations) about the target motion, rewritten in the error coordinates of a task:

* ``balance``: (q2 - q2*, u1, u2 - u2*, u3 - u3*), about upright rolling (lean 0) or the
  steady turn at the target lean;
* ``heading``: psi = q1 - heading target, then the balance states;
* ``path``: the integral of the cross-track error, the cross-track error e (m, left of the
  direction of travel positive), the heading error psi from the path's tangent, then the
  balance states; about upright rolling for a line, the steady turn of the circle's radius
  for a circle.

The path rows are the Frenet kinematics of the contact point linearised at e = psi = 0:
de/dt = V psi, dpsi/dt = d(q1dot) - kappa dV - kappa^2 V e, with the travel speed
V = Rw (u3 - u2 tan q2) and q1dot taken from the q1 and q4 rows of the same Jacobian.

The tilt q7 is not a design state. At upright rolling the linearised robot has the exact
invariant u2 + a q2 + b q7 (a = -A[u2,u1], b = -B[u2,T1eq]: the vertical angular momentum),
which neither input changes, so (q2, q7, u2) cannot all be steered (docs/control.md, the
controllability table); q7 does not enter the dynamics there (its column of A is zero), so
dropping it leaves an exact, controllable model, and the tilt settles where the invariant
puts it. About a steady turn the five states are still short of one controllable direction
(rank deficit 1, docs/control.md), but q7's column is small and not zero; the design neglects
it and the path controller's integral state removes the offset it leaves.

A delay of d whole ticks is designed for by augmenting the sampled plant with the d commands
in flight. Weights are diagonal (Q on the design states, R on T1eq, T2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from . import STATE_NAMES
from .linear import linearise
from .params import Params
from .steady import steady_turn_u2

__all__ = ["Design", "OperatingPoint", "zoh", "dlqr", "controllability", "plant", "design",
           "steady_lean_for_radius", "operating_point", "DESIGN_STATES"]

I = {n: i for i, n in enumerate(STATE_NAMES)}
BALANCE = ("q2", "u1", "u2", "u3")
DESIGN_STATES = {
    "balance": BALANCE,
    "heading": ("psi",) + BALANCE,
    "path": ("ie", "e", "psi") + BALANCE,
}


@dataclass(frozen=True)
class OperatingPoint:
    """The target motion: lean q2 (rad), heading rate carrier u2 (rad/s), wheel rate u3 (rad/s),
    tilt q7 (rad), rotor speed Omega (rad/s), path curvature kappa (1/m, left turns positive)."""

    q2: float
    u2: float
    u3: float
    q7: float
    Omega: float
    kappa: float = 0.0

    def x9(self) -> np.ndarray:
        x = np.zeros(9)
        x[I["q2"]], x[I["q7"]], x[I["u2"]], x[I["u3"]] = self.q2, self.q7, self.u2, self.u3
        return x


@dataclass(frozen=True)
class Design:
    """Gains K (2 x n) for the states ``names`` (plus ``delay`` x 2 commands in flight, the
    last 2 * delay columns), designed at ``op`` for the tick ``dt`` (s)."""

    names: tuple
    K: np.ndarray
    op: OperatingPoint
    dt: float
    delay: int
    closed_loop_radius: float  # spectral radius of the closed-loop sampled plant (< 1: stable)


def zoh(A: np.ndarray, B: np.ndarray, dt: float):
    """(Ad, Bd) of x' = A x + B u sampled every dt (s) with u held: the exact matrix exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]


def dlqr(Ad, Bd, Q, R):
    """The discrete LQR gain K (u = -K x) and the Riccati solution P."""
    P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    return K, P


def controllability(A: np.ndarray, B: np.ndarray, rel_tol: float = 1e-8) -> dict:
    """The PBH test on every eigenvalue of A (and on 0, where the steady families sit):
    rank [A - lambda I, B] = n for all of them iff (A, B) is controllable. Returns
    ``{"controllable", "rank_deficit", "margin", "worst_eig"}``: margin is the smallest relative
    singular value found (how far from uncontrollable), rank_deficit the number of singular
    values under rel_tol at the worst eigenvalue."""
    n = A.shape[0]
    scale = max(np.linalg.norm(np.hstack([A, B]), 2), 1e-300)
    lams = list(np.linalg.eigvals(A)) + [0.0]
    worst, margin, deficit = 0.0, math.inf, 0
    for lam in lams:
        s = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False) / scale
        if s[-1] < margin:
            margin, worst = float(s[-1]), complex(lam)
            deficit = int(np.sum(s < rel_tol))
    return {"controllable": margin > rel_tol, "rank_deficit": deficit, "margin": margin, "worst_eig": worst}


def steady_lean_for_radius(params: Params, radius: float, u3: float, Omega: float, q7: float = 0.0,
                           turn: str = "left") -> float:
    """The lean q2 (rad) of the steady turn whose contact point runs a circle of ``radius`` (m)
    at wheel rate u3 (rad/s) and tilt q7; ``turn`` is the direction of travel (left = counter-
    clockwise seen from above). ValueError where no steady turn of that radius exists."""
    sgn = 1.0 if u3 >= 0 else -1.0
    want = 1.0 if turn == "left" else -1.0  # sign of the travel direction's rate = q1dot

    def curvature(q2):  # signed curvature of the contact path at the steady turn of lean q2
        u2 = steady_turn_u2(params, q2, q7, u3, Omega)
        V = params.Rw * (u3 - u2 * math.tan(q2))
        return (u2 / math.cos(q2)) / V

    target = want / radius
    # search both signs of lean for the bracket that reaches the target curvature
    grid = np.radians(np.linspace(0.01, 80.0, 800))
    for s in (1.0, -1.0):
        prev = None
        for q2 in s * grid:
            try:
                k = curvature(q2) - target
            except ValueError:
                prev = None
                continue
            if prev is not None and np.sign(k) != np.sign(prev[1]):
                return float(scipy.optimize.brentq(lambda a: curvature(a) - target, prev[0], q2, xtol=1e-14))
            prev = (q2, k)
    raise ValueError(f"no steady turn of radius {radius:g} m at u3 = {u3:g} rad/s ({sgn:+g})")


def operating_point(params: Params, Omega: float, u3: float, lean: float = 0.0, radius: float | None = None,
                    turn: str = "left", q7: float = 0.0) -> OperatingPoint:
    """Upright rolling (lean 0), a steady turn at ``lean`` (rad), or the steady turn of ``radius``."""
    if radius is not None:
        q2 = steady_lean_for_radius(params, radius, u3, Omega, q7, turn)
        u2 = steady_turn_u2(params, q2, q7, u3, Omega)
        return OperatingPoint(q2, u2, u3, q7, Omega, (1.0 if turn == "left" else -1.0) / radius)
    if lean == 0.0:
        return OperatingPoint(0.0, 0.0, u3, q7, Omega, 0.0)
    u2 = steady_turn_u2(params, lean, q7, u3, Omega)
    return OperatingPoint(lean, u2, u3, q7, Omega, 0.0)


def plant(params: Params, op: OperatingPoint, task: str):
    """(A, B, names): the continuous error-state model of ``task`` about ``op``."""
    A9, B9 = linearise(params, _rhs_state(op), op.q7, op.Omega, tilt_state=True)
    names = DESIGN_STATES[task]
    n = len(names)
    A, B = np.zeros((n, n)), np.zeros((n, 2))
    pos = {nm: i for i, nm in enumerate(names)}
    body = [nm for nm in names if nm in I]
    for r in body:
        for c in body:
            A[pos[r], pos[c]] = A9[I[r], I[c]]
        B[pos[r]] = B9[I[r]]
    # the heading rate q1dot and the travel speed V = -q4dot at q1 = 0, from the same Jacobian
    dq1 = {c: A9[I["q1"], I[c]] for c in body}
    dV = {c: -A9[I["q4"], I[c]] for c in body}
    V0 = params.Rw * (op.u3 - op.u2 * math.tan(op.q2))
    if "psi" in pos:
        for c in body:
            A[pos["psi"], pos[c]] = dq1[c] - op.kappa * dV[c]
        if "e" in pos:
            A[pos["psi"], pos["e"]] = -op.kappa ** 2 * V0
    if "e" in pos:
        A[pos["e"], pos["psi"]] = V0
    if "ie" in pos:
        A[pos["ie"], pos["e"]] = 1.0
    return A, B, names


def _rhs_state(op: OperatingPoint) -> np.ndarray:
    return np.array([0.0, op.q2, 0.0, 0.0, 0.0, 0.0, op.u2, op.u3])


def design(params: Params, op: OperatingPoint, task: str, Q: dict, R: dict, dt: float, delay: int = 0) -> Design:
    """The discrete LQR of ``task`` about ``op`` sampled at dt with ``delay`` ticks of delay.

    Q: weight per design state (missing: 0), R: weights of T1eq and T2. ValueError (naming the
    operating point) where the sampled plant is not stabilisable."""
    A, B, names = plant(params, op, task)
    c = controllability(A, B)
    if not c["controllable"]:
        raise ValueError(f"the {task} model is not controllable at u3 = {op.u3:g} rad/s, lean "
                         f"{math.degrees(op.q2):.3g} deg (PBH margin {c['margin']:.2g} at eigenvalue "
                         f"{c['worst_eig']:.3g})")
    Ad, Bd = zoh(A, B, dt)
    n = len(names)
    Qm = np.diag([float(Q.get(nm, 0.0)) for nm in names])
    Rm = np.diag([float(R["T1eq"]), float(R["T2"])])
    if delay:
        # xi = [x, c_{k-d}, ..., c_{k-1}]: the applied input is the oldest command in flight
        na = n + 2 * delay
        Aa = np.zeros((na, na))
        Ba = np.zeros((na, 2))
        Aa[:n, :n] = Ad
        Aa[:n, n:n + 2] = Bd
        for j in range(delay - 1):
            Aa[n + 2 * j:n + 2 * j + 2, n + 2 * (j + 1):n + 2 * (j + 2)] = np.eye(2)
        Ba[na - 2:, :] = np.eye(2)
        Qa = np.zeros((na, na))
        Qa[:n, :n] = Qm
        Ad, Bd, Qm = Aa, Ba, Qa
    K, _ = dlqr(Ad, Bd, Qm, Rm)
    rho = float(np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))))
    return Design(names=names, K=K, op=op, dt=dt, delay=delay, closed_loop_radius=rho)
