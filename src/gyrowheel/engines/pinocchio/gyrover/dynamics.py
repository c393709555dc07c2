"""The projected equations of motion (paper Eq. 18-20) with Pinocchio's mass matrix and bias.

Pinocchio's chain (``model.py``) is unconstrained: M(q) vdot + h(q, v) = tau. Rolling and the
prescribed tilt and rotor speed are imposed by the projection onto the paper's speeds u:

    v = S(q) u + k(t),   vdot = S udot + a0,   a0 = Sdot u + kdot
    S^T M S udot = S^T (tau - M a0 - h) = S^T (tau - rnea(q, v, a0))

The constraint forces (and the motor torques holding the tilt and the rotor speed) are
orthogonal to the columns of S and drop out. Two ways to get S and a0 (setting ``path``):

``kinematic``  S and Sdot u in closed form from docs/conventions.md's kinematic equations
               (``mapping.kinematic_S``); Pinocchio gives M (crba) and rnea(q, v, a0).
``jacobian``   S and a0 from Pinocchio's own kinematics: the world Jacobians J(q) (filled by
               crba in the WORLD convention) and their time variation dJ(q, v)
               (computeJointJacobiansTimeVariation); M a0 + h with h from nonLinearEffects.
               Rows: u = R_AB^T omega_C (B from the wheel's axle b3), the horizontal velocity
               of the wheel's material point at the lowest rim point is zero, and the two
               prescribed joint rates. The drift of the rolling rows includes
               omega_C x pdot_geom, the motion of the geometric contact point (the term a
               material-point contact, pin.constraintDynamics, misses).

Every right-hand side call is: small numba kernels writing into one preallocated workspace,
Pinocchio's in-place crba and rnea (``jacobian``: crba, the Jacobian time variation and
nonLinearEffects), and a numba kernel for the 3x3 projection. ``Dynamics.rhs(t, y)`` is what the
integrator calls (a new array each call, as SciPy's solvers need), ``Dynamics.rhs_into(t, y, out)``
the same writing into ``out`` (the engine's own DOP853).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ....models.gyrover.packed import friction_at, inputs_at, omega, pack
from . import mapping

__all__ = ["Dynamics", "PATHS"]

PATHS = ("kinematic", "jacobian")

# workspace layout (one float array; Pinocchio reads views of it)
_Q, _V, _A0, _TAU, _IN = 0, 7, 14, 21, 28  # q, v, a0, tau, inputs (q7, q7d, q7dd, T2, q8)
_A, _G, _PIV, _SUP = 33, 82, 94, 101  # jacobian path: LU of A (7x7), geometry (12), pivots (7),
#                                       support masks of wheel, carrier, heading (3 x 7)
_OM, _RW = 122, 123  # constants: the rotor speed Omega (rad/s) and the wheel radius Rw (m)
_WS = 124


@numba.njit(cache=True)
def _inputs(t, p, ws):
    q7, q7d, q7dd, T2 = inputs_at(t, p)
    ws[_IN], ws[_IN + 1], ws[_IN + 2], ws[_IN + 3] = q7, q7d, q7dd, T2
    # the rotor angle q8 = Omega t: any value does (the rotor is axisymmetric), kept for honesty
    ws[_IN + 4] = (ws[_OM] * t) % (2.0 * math.pi)


@numba.njit(cache=True)
def _pre_kinematic(t, y, p, iq, ws, S):
    """q, v, a0, tau for the kinematic path."""
    _inputs(t, p, ws)
    q = ws[_Q:_Q + 7]
    v = ws[_V:_V + 7]
    a0 = ws[_A0:_A0 + 7]
    tau = ws[_TAU:_TAU + 7]
    mapping.set_q(y, ws[_IN], ws[_IN + 4], iq, q)
    mapping.kinematic_S(y, ws[_IN + 1], ws[_IN + 2], ws[_OM], ws[_RW], iq, S, v, a0)
    # loads: T2 (+ bearing friction) is a joint torque of the wheel joint (reaction on the
    # carrier); ground torques: tau_r about b3 on the wheel, tau_y about a_z on the heading
    # frame, as generalized forces J^T (torque) with omega_C . (a_z, b3) partials:
    # heading column a_z . b3 = sin q2 = -sin(lean), wheel column b3 . b3 = 1.
    u1, u2, u3 = y[5], y[6], y[7]
    tb, tr, ty = friction_at(p, -y[3], u1, u2, u3)
    for i in range(7):
        tau[i] = 0.0
    tau[iq[4]] = ws[_IN + 3] + tb + tr
    tau[iq[2]] = ty - tr * math.sin(y[3])


@numba.njit(cache=True)
def _states_kinematic(t, Y, p, iq, ws, S, Q, V):
    """Q[i], V[i] = the chain's (q, v) at (t[i], Y[i]), as the kinematic path's right-hand side
    builds them (:func:`_pre_kinematic`, the same arithmetic), for many rows in one call."""
    for i in range(t.shape[0]):
        _pre_kinematic(t[i], Y[i], p, iq, ws, S)
        for k in range(7):
            Q[i, k] = ws[_Q + k]
            V[i, k] = ws[_V + k]


@numba.njit(cache=True)
def _set_q(t, y, p, iq, ws):
    _inputs(t, p, ws)
    mapping.set_q(y, ws[_IN], ws[_IN + 4], iq, ws[_Q:_Q + 7])


@numba.njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True)
def _lu(A, piv):
    """In-place LU with partial pivoting of a small square matrix."""
    n = A.shape[0]
    for k in range(n):
        m = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                m = i
        piv[k] = m
        if m != k:
            for j in range(n):
                A[k, j], A[m, j] = A[m, j], A[k, j]
        d = A[k, k]
        for i in range(k + 1, n):
            A[i, k] /= d
            f = A[i, k]
            for j in range(k + 1, n):
                A[i, j] -= f * A[k, j]


@numba.njit(cache=True)
def _lu_solve(A, piv, b):
    n = A.shape[0]
    for k in range(n):
        m = int(piv[k])
        if m != k:
            b[k], b[m] = b[m], b[k]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@numba.njit(cache=True)
def _geometry(J, Cs, iq, Rw, g):
    """Lean frame from the wheel's axle and the lowest rim point, into g (12,): b1, b2, b3, p."""
    iw = iq[4]
    b3x, b3y, b3z = J[3, iw], J[4, iw], J[5, iw]  # the wheel joint's axis in A
    # b1 = a_z x b3 / |a_z x b3| (horizontal, docs/conventions.md), b2 = b3 x b1
    n = math.sqrt(b3x * b3x + b3y * b3y)
    b1x, b1y, b1z = -b3y / n, b3x / n, 0.0
    b2x = b3y * b1z - b3z * b1y
    b2y = b3z * b1x - b3x * b1z
    b2z = b3x * b1y - b3y * b1x
    g[0], g[1], g[2] = b1x, b1y, b1z
    g[3], g[4], g[5] = b2x, b2y, b2z
    g[6], g[7], g[8] = b3x, b3y, b3z
    g[9], g[10], g[11] = Cs[0] - Rw * b2x, Cs[1] - Rw * b2y, Cs[2] - Rw * b2z


@numba.njit(cache=True)
def _jac_S(y, J, Cs, p, iq, ws, S):
    """S and v from the Jacobians: A(q) v = [u; 0; 0; -q7dot; Omega]; A is kept (LU) for a0."""
    A = ws[_A:_A + 49].reshape((7, 7))
    g = ws[_G:_G + 12]
    piv = ws[_PIV:_PIV + 7]
    sup_w = ws[_SUP:_SUP + 7]
    _geometry(J, Cs, iq, ws[_RW], g)
    w = np.empty(3)
    r = np.empty(3)
    pt = g[9:12]
    for i in range(7):
        for j in range(7):
            A[i, j] = 0.0
    for j in range(7):
        if sup_w[j] != 0.0:
            w[0], w[1], w[2] = J[3, j], J[4, j], J[5, j]
            for i in range(3):  # u_i = b_i . omega_C
                A[i, j] = g[3 * i] * w[0] + g[3 * i + 1] * w[1] + g[3 * i + 2] * w[2]
            _cross(w, pt, r)  # material point at p: v_O + omega x p
            A[3, j] = J[0, j] + r[0]
            A[4, j] = J[1, j] + r[1]
    A[5, iq[5]] = 1.0
    A[6, iq[6]] = 1.0
    _lu(A, piv)
    col = np.empty(7)
    for c in range(3):
        for i in range(7):
            col[i] = 0.0
        col[c] = 1.0
        _lu_solve(A, piv, col)
        for i in range(7):
            S[i, c] = col[i]
    for i in range(7):
        col[i] = 0.0
    col[5] = -ws[_IN + 1]
    col[6] = ws[_OM]
    _lu_solve(A, piv, col)
    v = ws[_V:_V + 7]
    for i in range(7):
        v[i] = col[i] + S[i, 0] * y[5] + S[i, 1] * y[6] + S[i, 2] * y[7]


@numba.njit(cache=True)
def _jac_drift_post(y, J, dJ, Cs, M, h, p, iq, ws, S, out):
    """a0 = A^-1 ([0; 0; 0; 0; 0; -q7ddot; 0] - Adot v) and tau from J and dJ; then b = h + M a0
    (= rnea(q, v, a0)) and the projection (:func:`_post`)."""
    A = ws[_A:_A + 49].reshape((7, 7))
    g = ws[_G:_G + 12]
    piv = ws[_PIV:_PIV + 7]
    sup_w = ws[_SUP:_SUP + 7]
    sup_c = ws[_SUP + 7:_SUP + 14]
    sup_h = ws[_SUP + 14:_SUP + 21]
    v = ws[_V:_V + 7]
    wC = np.zeros(3)
    wB = np.zeros(3)
    vO = np.zeros(3)
    dwC = np.zeros(3)
    dvO = np.zeros(3)
    for j in range(7):
        if sup_w[j] != 0.0:
            for i in range(3):
                vO[i] += J[i, j] * v[j]
                wC[i] += J[3 + i, j] * v[j]
                dvO[i] += dJ[i, j] * v[j]
                dwC[i] += dJ[3 + i, j] * v[j]
        if sup_c[j] != 0.0:
            for i in range(3):
                wB[i] += J[3 + i, j] * v[j]
    pt = g[9:12]
    b2 = g[3:6]
    t1 = np.empty(3)
    t2 = np.empty(3)
    # u = R_AB^T omega_C: udot = R_AB^T (omegadot_C - omega_B x omega_C)
    _cross(wB, wC, t1)
    rhs = np.empty(7)
    for i in range(3):
        rhs[i] = -(g[3 * i] * (dwC[0] - t1[0]) + g[3 * i + 1] * (dwC[1] - t1[1])
                   + g[3 * i + 2] * (dwC[2] - t1[2]))
    # rolling rows: d/dt (v_O + omega_C x p) with p the geometric contact point, moving with
    # pdot = v(C*) - Rw omega_B x b2 (the lowest point, not a material point)
    _cross(wC, Cs, t1)
    _cross(wB, b2, t2)
    pd = np.empty(3)
    for i in range(3):
        pd[i] = vO[i] + t1[i] - ws[_RW] * t2[i]
    _cross(dwC, pt, t1)
    _cross(wC, pd, t2)
    rhs[3] = -(dvO[0] + t1[0] + t2[0])
    rhs[4] = -(dvO[1] + t1[1] + t2[1])
    rhs[5] = -ws[_IN + 2]
    rhs[6] = 0.0
    _lu_solve(A, piv, rhs)
    a0 = ws[_A0:_A0 + 7]
    for i in range(7):
        a0[i] = rhs[i]
    # loads: T2 (+ bearing) on the wheel joint; ground torques as J^T (torque):
    # tau_r b3 on the wheel (support of the wheel), tau_y a_z on the heading frame
    tau = ws[_TAU:_TAU + 7]
    q2 = math.asin(g[8])  # a_z . b3 = sin q2
    tb, tr, ty = friction_at(p, q2, y[5], y[6], y[7])
    for j in range(7):
        tau[j] = 0.0
        if sup_w[j] != 0.0 and tr != 0.0:
            tau[j] += tr * (J[3, j] * g[6] + J[4, j] * g[7] + J[5, j] * g[8])
        if sup_h[j] != 0.0 and ty != 0.0:
            tau[j] += ty * J[5, j]
    tau[iq[4]] += ws[_IN + 3] + tb
    b = np.empty(7)
    for i in range(7):
        s = h[i]
        for k in range(7):
            s += M[i, k] * a0[k]
        b[i] = s
    _post(M, b, S, y, iq, ws, out)


@numba.njit(cache=True)
def _post(M, b, S, y, iq, ws, out):
    """udot from S^T M S udot = S^T (tau - b); out = [joint rates of y, udot]."""
    tau = ws[_TAU:_TAU + 7]
    v = ws[_V:_V + 7]
    MS = np.empty((7, 3))
    for i in range(7):
        for c in range(3):
            s = 0.0
            for k in range(7):
                s += M[i, k] * S[k, c]
            MS[i, c] = s
    A = np.empty((3, 3))
    f = np.empty(3)
    for r in range(3):
        s = 0.0
        for k in range(7):
            s += S[k, r] * (tau[k] - b[k])
        f[r] = s
        for c in range(3):
            s = 0.0
            for k in range(7):
                s += S[k, r] * MS[k, c]
            A[r, c] = s
    # Cholesky of the 3x3 projected mass matrix (symmetric positive definite)
    l00 = math.sqrt(A[0, 0])
    l10 = A[1, 0] / l00
    l20 = A[2, 0] / l00
    l11 = math.sqrt(A[1, 1] - l10 * l10)
    l21 = (A[2, 1] - l20 * l10) / l11
    l22 = math.sqrt(A[2, 2] - l20 * l20 - l21 * l21)
    z0 = f[0] / l00
    z1 = (f[1] - l10 * z0) / l11
    z2 = (f[2] - l20 * z0 - l21 * z1) / l22
    x2 = z2 / l22
    x1 = (z1 - l21 * x2) / l11
    x0 = (z0 - l10 * x1 - l20 * x2) / l00
    for k in range(5):
        out[k] = v[iq[k]]
    out[5], out[6], out[7] = x0, x1, x2


class Dynamics:
    """The right-hand side ``rhs(t, y) -> ydot`` for one model and scenario (see module doc)."""

    def __init__(self, model, scenario, path: str = "kinematic"):
        import pinocchio as pin

        if path not in PATHS:
            raise ValueError(f"unknown path {path!r}; known: {', '.join(PATHS)}")
        self.pin = pin
        self.model = model
        self.data = model.createData()
        self.layout = mapping.Layout.of(model)
        self.path = path
        self.p = pack(scenario)  # the stepper holds a controller's inputs in it (hold_inputs)
        self.iq = self.layout.iq
        self.ws = np.zeros(_WS)
        self.ws[_OM] = omega(self.p)
        self.ws[_RW] = scenario.params.Rw
        self.S = np.zeros((7, 3))
        # views Pinocchio reads and writes in place
        self.q = self.ws[_Q:_Q + 7]
        self.v = self.ws[_V:_V + 7]
        self.a0 = self.ws[_A0:_A0 + 7]
        self.M = self.data.M
        self.J = self.data.J
        self.dJ = self.data.dJ
        # which columns move the wheel, the carrier (frame B) and the heading frame
        for k, name in enumerate(("wheel", "lean", "heading")):
            for j in model.supports[model.getJointId(name)]:
                if j > 0:
                    self.ws[_SUP + 7 * k + model.idx_vs[j]] = 1.0
        self.wheel_id = model.getJointId("wheel")
        self.rhs, self.rhs_into = self._make_rhs()

    def _make_rhs(self):
        pin = self.pin
        model, data = self.model, self.data
        p, iq, ws, S, M, q, v, a0 = self.p, self.iq, self.ws, self.S, self.M, self.q, self.v, self.a0
        crba, rnea, empty = pin.crba, pin.rnea, np.empty
        pre, post = _pre_kinematic, _post
        if self.path == "kinematic":
            def rhs_into(t, y, out):
                pre(t, y, p, iq, ws, S)
                crba(model, data, q)
                post(M, rnea(model, data, q, v, a0), S, y, iq, ws, out)

            def rhs(t, y):
                out = empty(8)
                pre(t, y, p, iq, ws, S)
                crba(model, data, q)
                post(M, rnea(model, data, q, v, a0), S, y, iq, ws, out)
                return out
            return rhs, rhs_into
        J, dJ = self.J, self.dJ
        oMi, wid = data.oMi, self.wheel_id
        WORLD = pin.Convention.WORLD
        jtv, nle = pin.computeJointJacobiansTimeVariation, pin.nonLinearEffects
        setq, jS, jdp = _set_q, _jac_S, _jac_drift_post

        def rhs_into(t, y, out):
            setq(t, y, p, iq, ws)
            crba(model, data, q, WORLD)  # M, and the world Jacobians J with the placements
            Cs = oMi[wid].translation
            jS(y, J, Cs, p, iq, ws, S)
            jtv(model, data, q, v)  # dJ
            jdp(y, J, dJ, Cs, M, nle(model, data, q, v), p, iq, ws, S, out)

        def rhs(t, y):
            out = empty(8)
            rhs_into(t, y, out)
            return out
        return rhs, rhs_into

    def state(self, t: float, y):
        """(q, v) of the chain at (t, y), as the right-hand side builds them (copies)."""
        self.rhs(t, np.asarray(y, dtype=float))
        return self.q.copy(), self.v.copy()

    def states(self, t, Y):
        """(Q, V), each (n, 7): :meth:`state` of every row (t[i], Y[i]), bit for bit; the kinematic
        path in one compiled call (no mass matrix or bias: q and v are built before them)."""
        t = np.ascontiguousarray(t, dtype=float)
        Y = np.ascontiguousarray(Y, dtype=float).reshape(-1, mapping.N_Y)
        n = t.shape[0]
        Q, V = np.empty((n, 7)), np.empty((n, 7))
        if self.path == "kinematic":
            _states_kinematic(t, Y, self.p, self.iq, self.ws, self.S, Q, V)
        else:
            for i in range(n):
                self.rhs(float(t[i]), Y[i])
                Q[i], V[i] = self.q, self.v
        return Q, V

    def parts(self, t: float, y) -> list:
        """The right-hand side's parts at (t, y) as (label, zero-argument callable), in call order,
        for the cost study (bench/pinocchio_study.py, group rhs)."""
        pin, model, data = self.pin, self.model, self.data
        p, iq, ws, S, M, q, v, a0 = self.p, self.iq, self.ws, self.S, self.M, self.q, self.v, self.a0
        y = np.asarray(y, dtype=float)
        out = np.empty(8)
        self.rhs(t, y)  # the workspace at (t, y)
        if self.path == "kinematic":
            b = pin.rnea(model, data, q, v, a0)
            return [("numba: q, S, v, a0, tau (pre)", lambda: _pre_kinematic(t, y, p, iq, ws, S)),
                    ("pin.crba (in place)", lambda: pin.crba(model, data, q)),
                    ("pin.rnea(q, v, a0)", lambda: pin.rnea(model, data, q, v, a0)),
                    ("numba: 3x3 projection (post)", lambda: _post(M, b, S, y, iq, ws, out))]
        W, wid = pin.Convention.WORLD, self.wheel_id
        Cs = data.oMi[wid].translation
        h = pin.nonLinearEffects(model, data, q, v)
        return [("numba: q (set_q)", lambda: _set_q(t, y, p, iq, ws)),
                ("pin.crba, WORLD convention (M and J)", lambda: pin.crba(model, data, q, W)),
                ("data.oMi[wheel].translation", lambda: data.oMi[wid].translation),
                ("numba: S, v from J (7x7 LU)", lambda: _jac_S(y, self.J, Cs, p, iq, ws, S)),
                ("pin.computeJointJacobiansTimeVariation",
                 lambda: pin.computeJointJacobiansTimeVariation(model, data, q, v)),
                ("pin.nonLinearEffects", lambda: pin.nonLinearEffects(model, data, q, v)),
                ("numba: a0 from dJ, M a0 + h, projection",
                 lambda: _jac_drift_post(y, self.J, self.dJ, Cs, M, h, p, iq, ws, S, out))]

    def S_a0(self, t: float, y):
        """(S, a0) at (t, y) from this path (copies), for tests."""
        self.rhs(t, np.asarray(y, dtype=float))
        return self.S.copy(), self.a0.copy()
