"""A second, independent derivation: Lagrange's equations projected with S(q) (paper Eq. 18-20).

Nothing is shared with ``kane.derive`` but the conventions of docs/conventions.md: the bodies are
placed with explicit rotation matrices (not sympy.physics.mechanics frames), angular
velocities come from R^T Rdot, the kinetic energy is summed by hand, and the rolling
constraints enter only through the paper's printed S(q) (Eq. 23-24, 29):

    M(q) qddot + N(q, qdot, t) + G(q) = E tau + A^T lambda          (Eq. 15)
    S^T ( M (S udot + Sdot u) + N + G ) = S^T E tau                 (Eq. 18)

Tests compare the projected equations with Kane's at random asymmetric states.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sm

__all__ = ["LagrangeModel", "derive_lagrange"]


def _Rx(a):
    return sm.Matrix([[1, 0, 0], [0, sm.cos(a), -sm.sin(a)], [0, sm.sin(a), sm.cos(a)]])


def _Rz(a):
    return sm.Matrix([[sm.cos(a), -sm.sin(a), 0], [sm.sin(a), sm.cos(a), 0], [0, 0, 1]])


def _vee(W):
    return sm.Matrix([W[2, 1], W[0, 2], W[1, 0]])


@dataclass(frozen=True)
class LagrangeModel:
    q: tuple  # plain symbols q1..q5
    u: tuple  # u1..u3
    ud: tuple  # u1dot..u3dot
    q7: sm.Symbol
    q7d: sm.Symbol
    q7dd: sm.Symbol
    T2: sm.Symbol
    tau_r: sm.Symbol
    tau_y: sm.Symbol
    params: dict  # name -> symbol (g, M, R_w, I_C, I_G, Omega, M_w, M_p, M_g)
    S: sm.Matrix
    Mq: sm.Matrix  # 5x5 unconstrained mass matrix
    projected: sm.Matrix  # 3x1: S^T (M qddot + N + G - Q), zero on motions; linear in ud
    Mtilde: sm.Matrix  # S^T M S


@functools.lru_cache(maxsize=None)
def derive_lagrange() -> LagrangeModel:
    q = sm.symbols("q1:6", real=True)
    qd = sm.symbols("qd1:6", real=True)
    qdd = sm.symbols("qdd1:6", real=True)
    u = sm.symbols("u1:4", real=True)
    ud = sm.symbols("ud1:4", real=True)
    q7, q7d, q7dd, T2, tau_r, tau_y, t = sm.symbols("q7 q7d q7dd T2 tau_r tau_y t", real=True)
    g, M, Rw, IC, IG, Mw, Mp, Mg = sm.symbols("g M R_w I_C I_G M_w M_p M_g", positive=True)
    Omega = sm.Symbol("Omega", real=True)
    q1, q2, q3, q4, q5 = q

    # orientations (columns = body axes in A coordinates)
    R_HB0 = sm.Matrix([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    R_AB = _Rz(q1) * R_HB0 * _Rx(-q2)
    R_AC = R_AB * _Rz(q3)
    R_AF = R_AB * _Rx(-q7)
    R_AG = R_AF * _Rz(Omega * t)

    def ddt(expr):
        """Total time derivative along (q, qd), q7(t) and q8 = Omega t."""
        e = sum(sm.diff(expr, q[i]) * qd[i] for i in range(5))
        return e + sm.diff(expr, q7) * q7d + sm.diff(expr, t)

    def body_omega(R):
        """Angular velocity in body coordinates: vee(R^T Rdot)."""
        Rdot = R.applyfunc(ddt)
        return _vee(sm.simplify(R.T * Rdot))

    w_C = body_omega(R_AC)
    w_G = body_omega(R_AG)
    w_B = body_omega(R_AB)
    x_C = sm.Matrix([q4, q5, 0]) + Rw * R_AB[:, 1]
    v_C = x_C.applyfunc(ddt)

    T = (sm.Rational(1, 2) * (Mw + Mp + Mg) * (v_C.T * v_C)[0]
         + sm.Rational(1, 2) * (w_C.T * sm.diag(IC, IC, 2 * IC) * w_C)[0]
         + sm.Rational(1, 2) * (w_G.T * sm.diag(IG, IG, 2 * IG) * w_G)[0])
    T = sm.expand(sm.simplify(T.subs(Mw, M - Mp - Mg)))
    V = M * g * Rw * sm.cos(q2)
    # generalized forces from the loads' power: T2 on C about b3 with -T2 on B (power T2 q3dot),
    # tau_r on C about b3 (power tau_r w_C.b3), tau_y on B about a_z (power tau_y w_B.a_z)
    wC_b3 = w_C[2]  # the wheel's axle is c3 = b3
    wB_az = (R_AB * w_B)[2]
    power = T2 * qd[2] + tau_r * wC_b3 + tau_y * wB_az
    Q = sm.Matrix([sm.diff(power, qd[i]) for i in range(5)])

    L = T - V
    Mq = sm.Matrix(5, 5, lambda i, j: sm.diff(T, qd[i], qd[j]))
    EL = []
    for i in range(5):
        p_i = sm.diff(L, qd[i])
        # d/dt p_i: through q, qd (-> qdd), q7 and q7d (-> q7dd), and t
        dp = ddt(p_i) + sum(sm.diff(p_i, qd[j]) * qdd[j] for j in range(5)) + sm.diff(p_i, q7d) * q7dd
        EL.append(dp - sm.diff(L, q[i]) - Q[i])
    EL = sm.Matrix(EL)

    # the paper's S(q), Eq. 23-24, 29 (printed), and its time derivative
    S = sm.Matrix([
        [0, 1 / sm.cos(q2), 0],
        [-1, 0, 0],
        [0, -sm.tan(q2), 1],
        [0, Rw * sm.cos(q1) * sm.tan(q2), -Rw * sm.cos(q1)],
        [0, Rw * sm.sin(q1) * sm.tan(q2), -Rw * sm.sin(q1)],
    ])
    uvec = sm.Matrix(u)
    qd_u = S * uvec
    Sdot = S.applyfunc(lambda e: sum(sm.diff(e, q[j]) * qd_u[j] for j in range(5)))
    qdd_u = S * sm.Matrix(ud) + Sdot * uvec
    rep = {qd[i]: qd_u[i] for i in range(5)}
    rep.update({qdd[i]: qdd_u[i] for i in range(5)})
    # the rotor angle enters only through t in R_AG: the rotor is axisymmetric, so t drops out
    projected = (S.T * EL.subs(rep)).applyfunc(sm.expand)
    Mtilde = (S.T * Mq.subs(rep) * S).applyfunc(sm.simplify)
    params = dict(g=g, M=M, R_w=Rw, I_C=IC, I_G=IG, Omega=Omega, M_w=Mw, M_p=Mp, M_g=Mg)
    return LagrangeModel(q, u, ud, q7, q7d, q7dd, T2, tau_r, tau_y, params, S, Mq, projected, Mtilde)
