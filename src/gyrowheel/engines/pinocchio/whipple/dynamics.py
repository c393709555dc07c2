"""The bicycle's equations of motion: Pinocchio's mass matrix and bias, projected onto the independent speeds.

Pinocchio's tree (``build.py``) is unconstrained: M(q) vdot + h(q, v) = tau, with q the model's
eight coordinates (x, y, yaw, roll, pitch, steer, rear_wheel, front_wheel) and v their rates.
The bicycle's constraints are imposed as the reference imposes them (models/whipple/dynamics.py),
but every quantity comes from Pinocchio's own kinematics of the tree:

1. **the pitch** (the holonomic closure): the front contact on the ground. The contact point is
   the rim's lowest point, found from the wheel plane as ``models/whipple/geometry.py`` does:
   with the front axle a (the front wheel joint's y axis) and its centre C_F (the joint's origin)
   from Pinocchio's forward kinematics, P_F = C_F + rF g / |g|, g = z - (z . a) a (z down), so its
   height is z(P_F) = z(C_F) + rF sqrt(1 - a_z^2). Newton's method on the pitch from the state's
   pitch (carried by the integrator), the derivative from the pitch joint's axis e and origin
   C_R (dC_F/dpitch = e x (C_F - C_R), da/dpitch = e x a), until a correction below 1e-9 rad
   and then once more: the reference's rule (``dynamics.pitch``);
2. **the rolling constraints** at the solved pitch: the velocity of each wheel's material point
   at its contact point P (the same construction on each rim) is zero, A(q) v = 0: the two
   horizontal rows of the rear wheel (its height is exact by construction: the pitch joint sits
   rR above the rear contact in the rolled frame) and all three of the front wheel (the vertical
   one is the time derivative of the contact condition of step 1). Each row is
   (J_lin + J_ang x P) of the wheel's world Jacobian (Pinocchio's ``crba`` in the WORLD
   convention fills it: v_O + omega x P for the material point at P);
3. **the projection** onto the independent speeds u = (roll rate, rear wheel rate, steer rate):
   A_dep v_dep = -A_ind u gives v = S(q) u (a 5 x 5 LU); differentiating A v = 0 gives the drift
   a0 = Sdot u: A_dep a0_dep = -(dJ v + (dJ_ang v) x P + omega x Pdot), with dJ Pinocchio's
   Jacobian time variation and Pdot the velocity of the *geometric* contact point (the lowest
   point moves along the rim: Pdot = v(C) + r d(g / |g|)/dt, adot = omega x a);
4. S^T M S udot = S^T (tau - rnea(q, v, a0)), a 3 x 3 Cholesky. tau: T_phi on roll, T_delta on
   steer, T_theta on rear_wheel (the reference's loads' generalized forces, derive.py).

The state is the model's row, y = [x, y, yaw, roll, pitch, steer, rear_wheel, front_wheel,
roll_rate, rear_wheel_rate, steer_rate]; ydot = [v (the eight coordinate rates, the pitch's the
solved one's), udot]. Every right-hand side call is Pinocchio's in-place forwardKinematics (per
Newton iteration), crba, computeJointJacobiansTimeVariation and rnea, and small numba kernels
reading Pinocchio's live arrays (data.J, data.dJ, data.M and the placements' views), writing
into one preallocated workspace.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ....models.whipple.packed import T_DELTA, T_PHI, T_THETA, pack
from ..gyrover.dynamics import _lu, _lu_solve

__all__ = ["Dynamics", "Layout", "N_Y", "COORDS", "IND", "DEP", "NEWTON_TOL", "NEWTON_MAXIT"]

COORDS = ("x", "y", "yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel")
X, Y, YAW, ROLL, PITCH, STEER, THR, THF = range(8)
IND = np.array([ROLL, THR, STEER], dtype=np.int64)  # the independent speeds' coordinates (y[8:11])
DEP = np.array([X, Y, YAW, PITCH, THF], dtype=np.int64)
N_Y = 11
NEWTON_TOL = 1e-9  # rad: the reference's (dynamics.pitch)
NEWTON_MAXIT = 30

# workspace layout (one float array; Pinocchio reads views of it)
_Q, _V, _A0, _TAU = 0, 8, 16, 24
_LU, _PIV = 32, 57  # LU of A_dep (5 x 5), its pivots (5)
_GR, _GF = 62, 75  # per wheel: C (3), a (3), g/|g| (3), |g| (1), P (3)
_SR, _SF = 88, 96  # support masks (8 each): the columns that move the rear and the front wheel
_RR, _RF = 104, 105  # wheel radii
_WS = 106


class Layout:
    """Where each coordinate of the model (``COORDS``) sits in Pinocchio's q and v (nq = nv = 8,
    one coordinate per joint; Pinocchio orders the joints depth first: rear_wheel before steer)."""

    def __init__(self, model):
        if model.nq != 8 or model.nv != 8:
            raise ValueError(f"pinocchio bicycle: expected nq = nv = 8, got {model.nq}, {model.nv}")
        jid, iq = [], []
        for name in COORDS:
            if not model.existJointName(name):
                raise ValueError(f"pinocchio bicycle: no joint {name!r}")
            j = model.getJointId(name)
            if model.nqs[j] != 1 or model.nvs[j] != 1 or model.idx_qs[j] != model.idx_vs[j]:
                raise ValueError(f"pinocchio bicycle: joint {name!r} must have one coordinate")
            jid.append(j)
            iq.append(model.idx_qs[j])
        self.jid = dict(zip(COORDS, jid))
        self.iq = np.array(iq, dtype=np.int64)

    def q_of(self, coords) -> np.ndarray:
        """Pinocchio's q (or v) of the model's eight coordinates (or their rates)."""
        q = np.empty(8)
        q[self.iq] = np.asarray(coords, dtype=float)[:8]
        return q

    def coords_of(self, q) -> np.ndarray:
        """The model's eight coordinates (or rates) of Pinocchio's q (or v)."""
        return np.asarray(q, dtype=float)[self.iq]


@numba.njit(cache=True)
def _set_q(y, iq, ws):
    for k in range(8):
        ws[_Q + iq[k]] = y[k]


@numba.njit(cache=True)
def _height(tF, RF, rF):
    """z (down) of the front rim's lowest point: z(C_F) + rF sqrt(1 - a_z^2), a = RF's y axis."""
    az = RF[2, 1]
    return tF[2] + rF * math.sqrt(max(0.0, 1.0 - az * az))


@numba.njit(cache=True)
def _newton(ws, ip, tF, RF, tB, RB, rF):
    """One Newton correction of the pitch q[ip] from the front contact's height at the placements
    of the last forward kinematics; returns the correction (rad)."""
    ax, ay, az = RF[0, 1], RF[1, 1], RF[2, 1]
    ex, ey, ez = RB[0, 1], RB[1, 1], RB[2, 1]  # the pitch axis (B's y), through C_R
    n = math.sqrt(max(0.0, 1.0 - az * az))
    h = tF[2] + rF * n
    dx, dy = tF[0] - tB[0], tF[1] - tB[1]
    dCz = ex * dy - ey * dx  # (e x (C_F - C_R))_z
    daz = ex * ay - ey * ax  # (e x a)_z
    if not n > 0.0:  # the front wheel lying flat (a trial state far off): no contact point, no step
        return math.nan
    dh = dCz - rF * az * daz / n
    if dh == 0.0:  # a turning point of the contact height: no Newton step (NaN: the caller gives up)
        return math.nan
    step = h / dh
    ws[_Q + ip] -= step
    return step


@numba.njit(cache=True)
def _contact(t, R, r, ws, o):
    """Wheel centre C, axle a, g / |g|, |g| and the contact point P into ws[o:o + 13]."""
    ax, ay, az = R[0, 1], R[1, 1], R[2, 1]
    gx, gy, gz = -az * ax, -az * ay, 1.0 - az * az
    n = math.sqrt(gx * gx + gy * gy + gz * gz)
    ws[o], ws[o + 1], ws[o + 2] = t[0], t[1], t[2]
    ws[o + 3], ws[o + 4], ws[o + 5] = ax, ay, az
    if n > 0.0:
        ws[o + 6], ws[o + 7], ws[o + 8] = gx / n, gy / n, gz / n
    else:  # a wheel lying flat has no lowest point: NaN, which the integrator rejects
        ws[o + 6] = ws[o + 7] = ws[o + 8] = math.nan
    ws[o + 9] = n
    for i in range(3):
        ws[o + 10 + i] = ws[o + i] + r * ws[o + 6 + i]


@numba.njit(cache=True)
def _speeds(y, J, tR, RR, tF, RF, iq, ws, S):
    """The constraint rows A (5 x 8) at the contact points, S (v = S u) and v; the LU of A_dep is
    kept for the drift."""
    _contact(tR, RR, ws[_RR], ws, _GR)
    _contact(tF, RF, ws[_RF], ws, _GF)
    A = np.zeros((5, 8))
    for w in range(2):
        o = _GR if w == 0 else _GF
        sup = _SR if w == 0 else _SF
        r0 = 0 if w == 0 else 2
        nr = 2 if w == 0 else 3
        px, py, pz = ws[o + 10], ws[o + 11], ws[o + 12]
        for j in range(8):
            if ws[sup + j] != 0.0:
                wx, wy, wz = J[3, j], J[4, j], J[5, j]
                # the material point at P: v_O + omega x P
                cx = wy * pz - wz * py
                cy = wz * px - wx * pz
                cz = wx * py - wy * px
                A[r0, j] = J[0, j] + cx
                A[r0 + 1, j] = J[1, j] + cy
                if nr == 3:
                    A[r0 + 2, j] = J[2, j] + cz
    lu = ws[_LU:_LU + 25].reshape((5, 5))
    piv = ws[_PIV:_PIV + 5]
    for r in range(5):
        for k in range(5):
            lu[r, k] = A[r, iq[DEP[k]]]
    _lu(lu, piv)
    for i in range(8):
        for c in range(3):
            S[i, c] = 0.0
    col = np.empty(5)
    for c in range(3):
        jc = iq[IND[c]]
        for r in range(5):
            col[r] = -A[r, jc]
        _lu_solve(lu, piv, col)
        S[jc, c] = 1.0
        for k in range(5):
            S[iq[DEP[k]], c] = col[k]
    for i in range(8):
        ws[_V + i] = S[i, 0] * y[8] + S[i, 1] * y[9] + S[i, 2] * y[10]


@numba.njit(cache=True)
def _drift(J, dJ, p, iq, ws):
    """a0 = Sdot u from d/dt (A v) = 0 at vdot = 0, and the input torques tau."""
    v = ws[_V:_V + 8]
    rhs = np.empty(5)
    for w in range(2):
        o = _GR if w == 0 else _GF
        sup = _SR if w == 0 else _SF
        r = ws[_RR] if w == 0 else ws[_RF]
        vO = np.zeros(3)
        om = np.zeros(3)
        dvO = np.zeros(3)
        dom = np.zeros(3)
        for j in range(8):
            if ws[sup + j] != 0.0:
                for i in range(3):
                    vO[i] += J[i, j] * v[j]
                    om[i] += J[3 + i, j] * v[j]
                    dvO[i] += dJ[i, j] * v[j]
                    dom[i] += dJ[3 + i, j] * v[j]
        C = ws[o:o + 3]
        a = ws[o + 3:o + 6]
        gh = ws[o + 6:o + 9]
        n = ws[o + 9]
        P = ws[o + 10:o + 13]
        # adot = omega x a (the axle is fixed in the wheel's frame and along its spin)
        adx = om[1] * a[2] - om[2] * a[1]
        ady = om[2] * a[0] - om[0] * a[2]
        adz = om[0] * a[1] - om[1] * a[0]
        # g = z - a_z a: gdot = -adot_z a - a_z adot; d(g/|g|) = (gdot - gh (gh . gdot)) / |g|
        gdx = -adz * a[0] - a[2] * adx
        gdy = -adz * a[1] - a[2] * ady
        gdz = -adz * a[2] - a[2] * adz
        s = gh[0] * gdx + gh[1] * gdy + gh[2] * gdz
        # the geometric contact point's velocity: v(C) + r d(g/|g|)/dt, v(C) = v_O + omega x C
        pdx = vO[0] + om[1] * C[2] - om[2] * C[1] + r * (gdx - gh[0] * s) / n
        pdy = vO[1] + om[2] * C[0] - om[0] * C[2] + r * (gdy - gh[1] * s) / n
        pdz = vO[2] + om[0] * C[1] - om[1] * C[0] + r * (gdz - gh[2] * s) / n
        # d/dt (v_O + omega x P) at vdot = 0: dJ v + (dJ_ang v) x P + omega x Pdot
        acc0 = dvO[0] + dom[1] * P[2] - dom[2] * P[1] + om[1] * pdz - om[2] * pdy
        acc1 = dvO[1] + dom[2] * P[0] - dom[0] * P[2] + om[2] * pdx - om[0] * pdz
        acc2 = dvO[2] + dom[0] * P[1] - dom[1] * P[0] + om[0] * pdy - om[1] * pdx
        if w == 0:
            rhs[0], rhs[1] = -acc0, -acc1
        else:
            rhs[2], rhs[3], rhs[4] = -acc0, -acc1, -acc2
    _lu_solve(ws[_LU:_LU + 25].reshape((5, 5)), ws[_PIV:_PIV + 5], rhs)
    for i in range(8):
        ws[_A0 + i] = 0.0
        ws[_TAU + i] = 0.0
    for k in range(5):
        ws[_A0 + iq[DEP[k]]] = rhs[k]
    ws[_TAU + iq[ROLL]] = p[T_PHI]
    ws[_TAU + iq[STEER]] = p[T_DELTA]
    ws[_TAU + iq[THR]] = p[T_THETA]


@numba.njit(cache=True)
def _post(M, b, S, iq, ws, out):
    """udot from S^T M S udot = S^T (tau - b) (M: its upper triangle, as crba fills it);
    out = [the eight coordinate rates, udot]."""
    MS = np.empty((8, 3))
    for i in range(8):
        for c in range(3):
            s = 0.0
            for k in range(8):
                s += (M[i, k] if i <= k else M[k, i]) * S[k, c]
            MS[i, c] = s
    A = np.empty((3, 3))
    f = np.empty(3)
    for r in range(3):
        s = 0.0
        for k in range(8):
            s += S[k, r] * (ws[_TAU + k] - b[k])
        f[r] = s
        for c in range(3):
            s = 0.0
            for k in range(8):
                s += S[k, r] * MS[k, c]
            A[r, c] = s
    # Cholesky of the reduced mass matrix; a pivot that is not positive (a trial state far off the
    # manifold, where the projection degenerates) gives NaN, which the integrator rejects, instead
    # of a ZeroDivisionError from compiled code (the bicycle atlas's point v = 2.5 m/s, 0.1 rad/s)
    for k in range(8):
        out[k] = ws[_V + iq[k]]
    l00 = math.sqrt(A[0, 0]) if A[0, 0] > 0.0 else 0.0
    if not l00 > 0.0:
        out[8] = out[9] = out[10] = math.nan
        return
    l10 = A[1, 0] / l00
    l20 = A[2, 0] / l00
    d11 = A[1, 1] - l10 * l10
    if not d11 > 0.0:
        out[8] = out[9] = out[10] = math.nan
        return
    l11 = math.sqrt(d11)
    l21 = (A[2, 1] - l20 * l10) / l11
    d22 = A[2, 2] - l20 * l20 - l21 * l21
    if not d22 > 0.0:
        out[8] = out[9] = out[10] = math.nan
        return
    l22 = math.sqrt(d22)
    z0 = f[0] / l00
    z1 = (f[1] - l10 * z0) / l11
    z2 = (f[2] - l20 * z0 - l21 * z1) / l22
    x2 = z2 / l22
    x1 = (z1 - l21 * x2) / l11
    x0 = (z0 - l10 * x1 - l20 * x2) / l00
    out[8], out[9], out[10] = x0, x1, x2


@numba.njit(cache=True)
def _nan(out):
    for k in range(out.shape[0]):
        out[k] = np.nan


class Dynamics:
    """The right-hand side ``rhs(t, y) -> ydot`` of one bicycle scenario (see the module doc)."""

    def __init__(self, model, scenario):
        import pinocchio as pin

        self.pin = pin
        self.model = model
        self.data = data = model.createData()
        self.layout = lay = Layout(model)
        self.iq = lay.iq
        par = scenario.params
        u = scenario.inputs
        self.p = pack(par, u.T_phi, u.T_delta, u.T_theta)  # the stepper holds a controller's torques in it
        self.ws = ws = np.zeros(_WS)
        ws[_RR], ws[_RF] = par.rR, par.rF
        for off, name in ((_SR, "rear_wheel"), (_SF, "front_wheel")):
            for j in model.supports[lay.jid[name]]:
                if j > 0:
                    ws[off + model.idx_vs[j]] = 1.0
        self.S = np.zeros((8, 3))
        # views Pinocchio reads and writes in place
        self.q = ws[_Q:_Q + 8]
        self.v = ws[_V:_V + 8]
        self.a0 = ws[_A0:_A0 + 8]
        self.tau = ws[_TAU:_TAU + 8]
        pin.forwardKinematics(model, data, np.zeros(8))
        self.M, self.J, self.dJ = data.M, data.J, data.dJ
        # the placements' live views (the forward kinematics write into them)
        pl = {n: data.oMi[lay.jid[n]] for n in ("pitch", "rear_wheel", "front_wheel")}
        self._views = {n: (m.translation, m.rotation) for n, m in pl.items()}
        self.newton_iterations = 0  # forward kinematics calls of the pitch solve (a count, for the study)
        self.rhs, self.rhs_into = self._make_rhs()

    def _make_rhs(self):
        pin = self.pin
        model, data = self.model, self.data
        p, iq, ws, S, M, J, dJ, q, v, a0 = (self.p, self.iq, self.ws, self.S, self.M, self.J, self.dJ, self.q,
                                             self.v, self.a0)
        (tB, RB), (tR, RR), (tF, RF) = (self._views[n] for n in ("pitch", "rear_wheel", "front_wheel"))
        ip, rF = int(iq[PITCH]), float(ws[_RF])
        fk, crba, jtv, rnea = pin.forwardKinematics, pin.crba, pin.computeJointJacobiansTimeVariation, pin.rnea
        WORLD = pin.Convention.WORLD
        setq, newton, speeds, drift, post, nan = _set_q, _newton, _speeds, _drift, _post, _nan
        empty, tol, maxit = np.empty, NEWTON_TOL, NEWTON_MAXIT
        dyn = self

        def solve_pitch(y):
            """q of y with the pitch solved; False if Newton does not converge."""
            setq(y, iq, ws)
            for it in range(maxit):
                fk(model, data, q)
                step = newton(ws, ip, tF, RF, tB, RB, rF)
                if abs(step) < tol:  # and once more (the last step leaves rounding only)
                    fk(model, data, q)
                    newton(ws, ip, tF, RF, tB, RB, rF)
                    dyn.newton_iterations += it + 2
                    return True
                if not math.isfinite(step):
                    break
            return False

        def rhs_into(t, y, out):
            if not solve_pitch(y):
                nan(out)
                return
            crba(model, data, q, WORLD)  # M, and the world Jacobians J with the placements
            speeds(y, J, tR, RR, tF, RF, iq, ws, S)
            jtv(model, data, q, v)  # dJ
            drift(J, dJ, p, iq, ws)
            post(M, rnea(model, data, q, v, a0), S, iq, ws, out)

        def rhs(t, y):
            out = empty(N_Y)
            rhs_into(t, np.asarray(y, dtype=float), out)
            return out

        def velocity(y):
            """v (Pinocchio's order) of the row y, at the solved pitch: Newton, the world Jacobians and S."""
            if not solve_pitch(y):
                return np.full(8, np.nan)
            jac(model, data, q)
            speeds(y, J, tR, RR, tF, RF, iq, ws, S)
            return v.copy()

        jac = pin.computeJointJacobians
        self.solve_pitch, self.velocity = solve_pitch, velocity
        return rhs, rhs_into

    def pitch(self, y) -> float:
        """The pitch solved from the roll and steer of the row ``y`` (its pitch the guess); NaN if
        Newton does not converge."""
        y = np.ascontiguousarray(y, dtype=float)
        return float(self.q[self.iq[PITCH]]) if self.solve_pitch(y) else math.nan

    def state(self, t: float, y):
        """(q, v) of the tree at (t, y) as the right-hand side builds them (the pitch solved; copies)."""
        self.rhs(t, y)
        return self.q.copy(), self.v.copy()

    def S_a0(self, t: float, y):
        """(S, a0) at (t, y) in Pinocchio's v order (copies), for tests."""
        self.rhs(t, y)
        return self.S.copy(), self.a0.copy()

    def constraint_rows(self, t: float, y) -> np.ndarray:
        """A (5 x 8, Pinocchio's v order) at (t, y): rear contact x, y; front contact x, y, z."""
        self.rhs(t, y)
        A = np.zeros((5, 8))
        for w, (o, sup, r0, nr) in enumerate(((_GR, _SR, 0, 2), (_GF, _SF, 2, 3))):
            P = self.ws[o + 10:o + 13]
            for j in range(8):
                if self.ws[sup + j]:
                    col = self.J[:3, j] + np.cross(self.J[3:, j], P)
                    A[r0:r0 + nr, j] = col[:nr]
        return A
