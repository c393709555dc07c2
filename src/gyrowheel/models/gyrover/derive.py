"""The one-wheel robot's equations of motion, derived with Kane's method (sympy.physics.mechanics).

Nothing here is typed in: the equations come from the frames, points, bodies, loads and the two
nonholonomic rolling constraints of docs/conventions.md. Names follow the physics:

    A   inertial frame (a_z up), origin O on the ground
    H   heading frame: A turned by q1 about a_z
    B   lean frame: b1 = h1 horizontal, b2 from P to C*, b3 the axle; B0 (upright) turned by -q2
        about b1.  The gyro carrier and the driving unit move with B (q6 = 0).
    C   wheel: B turned by q3 about b3
    F   gimbal: B turned by -q7 about b1; G rotor: F turned by Omega t about f3
    P   contact point on the ground (q4, q5);  Cs = C*, the wheel centre, P + Rw b2
    Pw  the wheel's material point at P (its velocity is constrained to zero)

Generalized speeds u1 b1 + u2 b2 + u3 b3 = angular velocity of C in A, and the dependent speeds
u4 = q4dot, u5 = q5dot, fixed by the constraints v(Pw) . a_x = v(Pw) . a_y = 0. The tilt q7(t)
is prescribed (T1eq = q7dot, q7ddot enter as known functions), q8dot = Omega is constant.

Loads: gravity -M g a_z at C*; the drive torque T2 b3 on C with -T2 b3 on the carrier B;
two friction channels (model.friction): tau_r b3 on C and tau_y a_z on B, from the ground.

Result (paper Eq. 19):  Mtilde(q) udot + Ntilde(q, u, t) + Gtilde(q) = Etilde(q, u) tau + Ftilde tau_f
with tau = [T1eq, T2] and tau_f = [tau_r, tau_y]. Like the paper, the terms linear in the tilt
rate q7dot = T1eq are collected in Etilde's first column (e21); the q7ddot term stays in Ntilde.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sm
import sympy.physics.mechanics as me

__all__ = ["KaneModel", "derive", "symbols"]

t = me.dynamicsymbols._t


@dataclass(frozen=True)
class Symbols:
    q: tuple  # q1..q5 (dynamicsymbols)
    u: tuple  # u1..u3 (dynamicsymbols)
    ud: tuple  # u4, u5 dependent speeds
    q7: sm.Function  # q7(t), prescribed
    T2: sm.Function  # T2(t)
    tau_r: sm.Function
    tau_y: sm.Function
    # plain symbols the numeric code receives for the time functions
    q7s: sm.Symbol
    q7d: sm.Symbol  # = T1eq
    q7dd: sm.Symbol
    T2s: sm.Symbol
    tau_rs: sm.Symbol
    tau_ys: sm.Symbol
    # parameters
    g: sm.Symbol
    M: sm.Symbol
    Rw: sm.Symbol
    I_C: sm.Symbol
    I_G: sm.Symbol
    Omega: sm.Symbol
    Mw: sm.Symbol
    Mp: sm.Symbol
    Mg: sm.Symbol


@functools.lru_cache(maxsize=None)
def symbols() -> Symbols:
    q = tuple(me.dynamicsymbols("q1:6"))
    u = tuple(me.dynamicsymbols("u1:4"))
    ud = tuple(me.dynamicsymbols("u4:6"))
    q7, T2, tau_r, tau_y = me.dynamicsymbols("q7 T2 tau_r tau_y")
    g, M, Rw, I_C, I_G, Mw, Mp, Mg = sm.symbols("g M R_w I_C I_G M_w M_p M_g", positive=True)
    Omega = sm.Symbol("Omega", real=True)
    q7s, q7d, q7dd, T2s, tau_rs, tau_ys = sm.symbols("q7 q7d q7dd T2 tau_r tau_y", real=True)
    return Symbols(q, u, ud, q7, T2, tau_r, tau_y, q7s, q7d, q7dd, T2s, tau_rs, tau_ys,
                   g, M, Rw, I_C, I_G, Omega, Mw, Mp, Mg)


@dataclass(frozen=True)
class KaneModel:
    """Symbolic results, in plain symbols: q1..q5, u1..u3 (as functions of t), q7, q7d, q7dd."""

    sym: Symbols
    Mtilde: sm.Matrix  # 3x3
    Ntilde: sm.Matrix  # 3x1, includes the q7ddot and Omega terms, excludes T1eq-linear terms
    Gtilde: sm.Matrix  # 3x1
    Etilde: sm.Matrix  # 3x2, columns [T1eq, T2]
    Ftilde: sm.Matrix  # 3x2, columns [tau_r, tau_y]
    S: sm.Matrix  # 5x3, qdot = S u
    kinetic: sm.Expr  # T, total kinetic energy (rotor spin included)
    potential: sm.Expr  # V = M g Rw cos q2
    jacobi: sm.Expr  # h = K2 - K0 + V (parts of T by degree in u)
    T_parts: tuple  # (K2, K1, K0): the parts of T of degree 2, 1, 0 in u (K, so that T2 stays the drive torque)
    frames: dict  # the frames and points, for kinematics and tests

    @property
    def forcing(self) -> sm.Matrix:
        """Right-hand side f with Mtilde udot = f."""
        s = self.sym
        tau = sm.Matrix([s.q7d, s.T2s])
        tau_f = sm.Matrix([s.tau_rs, s.tau_ys])
        return self.Etilde * tau + self.Ftilde * tau_f - self.Ntilde - self.Gtilde


def _to_plain(expr, s: Symbols):
    """Replace q7(t) and its derivatives, T2(t), tau(t) by plain symbols."""
    rep = {
        s.q7.diff(t, 2): s.q7dd,
        s.q7.diff(t): s.q7d,
    }
    expr = expr.subs(rep)
    return expr.subs({s.q7: s.q7s, s.T2: s.T2s, s.tau_r: s.tau_rs, s.tau_y: s.tau_ys})


def build_system(s: Symbols | None = None) -> dict:
    """Frames, points, bodies and loads of docs/conventions.md (shared by Kane and the checks)."""
    s = s or symbols()
    q1, q2, q3, q4, q5 = s.q
    u1, u2, u3 = s.u
    u4, u5 = s.ud
    A = me.ReferenceFrame("A")
    H = A.orientnew("H", "Axis", [q1, A.z])
    # upright lean frame B0: b1 = h1, b2 = a_z, b3 = h1 x a_z = -h2
    B0 = me.ReferenceFrame("B0")
    B0.orient_explicit(H, sm.Matrix([[1, 0, 0], [0, 0, 1], [0, -1, 0]]).T)
    B = B0.orientnew("B", "Axis", [-q2, B0.x])
    C = B.orientnew("C", "Axis", [q3, B.z])
    F = B.orientnew("F", "Axis", [-s.q7, B.x])
    G = F.orientnew("G", "Axis", [s.Omega * t, F.z])

    O = me.Point("O")
    O.set_vel(A, 0)
    P = O.locatenew("P", q4 * A.x + q5 * A.y)
    Cs = P.locatenew("Cs", s.Rw * B.y)
    return dict(A=A, H=H, B0=B0, B=B, C=C, F=F, G=G, O=O, P=P, Cs=Cs)


def kinematic_equations(s: Symbols | None = None) -> list:
    """Paper Eq. 23-24 for q1..q3 (the definition of u1..u3), and q4dot = u4, q5dot = u5."""
    s = s or symbols()
    q1, q2, q3, q4, q5 = s.q
    u1, u2, u3 = s.u
    u4, u5 = s.ud
    return [
        q1.diff(t) - u2 / sm.cos(q2),
        q2.diff(t) + u1,
        q3.diff(t) - (u3 - u2 * sm.tan(q2)),
        q4.diff(t) - u4,
        q5.diff(t) - u5,
    ]


@functools.lru_cache(maxsize=None)
def derive() -> KaneModel:
    """Run the derivation (about 5 s); cached per process. Fast code lives in model.equations (kane.codegen prints it)."""
    s = symbols()
    q1, q2, q3, q4, q5 = s.q
    u1, u2, u3 = s.u
    u4, u5 = s.ud
    fr = build_system(s)
    A, B, C, F, G, Cs = fr["A"], fr["B"], fr["C"], fr["F"], fr["G"], fr["Cs"]

    kd = kinematic_equations(s)
    qdot_sol = sm.solve(kd, [qi.diff(t) for qi in s.q], dict=True)[0]

    # velocities from the positions (no rolling assumed here: that is the constraint below);
    # angular velocities follow from the orientations, and KanesMethod replaces qdot by u
    Cs.set_vel(A, Cs.pos_from(fr["O"]).dt(A).subs(qdot_sol))
    Pw = Cs.locatenew("Pw", -s.Rw * B.y)
    vPw = Pw.v2pt_theory(Cs, A, C).subs(qdot_sol)
    velocity_constraints = [vPw.dot(A.x), vPw.dot(A.y)]

    wheel = me.RigidBody("wheel", Cs, C, s.Mw, (me.inertia(B, s.I_C, s.I_C, 2 * s.I_C), Cs))
    carrier = me.Particle("carrier", Cs, s.Mp)
    # the rotor is axisymmetric about f3, so its central inertia dyadic is constant in F
    rotor = me.RigidBody("rotor", Cs, G, s.Mg, (me.inertia(F, s.I_G, s.I_G, 2 * s.I_G), Cs))
    bodies = [wheel, carrier, rotor]
    loads = [
        (Cs, -(s.Mw + s.Mp + s.Mg) * s.g * A.z),
        (C, s.T2 * B.z + s.tau_r * B.z),
        (B, -s.T2 * B.z + s.tau_y * A.z),
    ]
    KM = me.KanesMethod(
        A,
        q_ind=list(s.q),
        u_ind=list(s.u),
        u_dependent=[u4, u5],
        kd_eqs=kd,
        velocity_constraints=velocity_constraints,
    )
    KM.kanes_equations(bodies, loads)
    MM = KM.mass_matrix
    ff = KM.forcing
    # rows 0..2: Fr + Fr* = 0 with the nonholonomic partial velocities, still holding u4', u5';
    # rows 3..4: the differentiated constraints, u4' + (...) = ..., u5' + (...) = ...
    assert sm.simplify(MM[3:, 3:] - sm.eye(2)) == sm.zeros(2, 2)
    Mred = MM[:3, :3] - MM[:3, 3:] * MM[3:, :3]
    fred = ff[:3, :] - MM[:3, 3:] * ff[3:, :]

    def tidy(e):
        e = _to_plain(e, s)
        e = sm.expand(e).subs(s.Mw, s.M - s.Mp - s.Mg)
        e = sm.expand(e)
        return sm.trigsimp(sm.simplify(e))

    Mtilde = Mred.applyfunc(tidy)
    f = fred.applyfunc(lambda e: sm.expand(_to_plain(e, s).subs(s.Mw, s.M - s.Mp - s.Mg)))

    tau_syms = [s.q7d, s.T2s, s.tau_rs, s.tau_ys]
    E = sm.zeros(3, 2)
    Ff = sm.zeros(3, 2)
    Gt = sm.zeros(3, 1)
    Nt = sm.zeros(3, 1)
    for i in range(3):
        fi = f[i]
        poly = sm.Poly(fi, *tau_syms)
        if poly.total_degree() > 1:
            raise AssertionError(f"row {i + 1} is not affine in (T1eq, T2, tau_r, tau_y)")
        E[i, 0] = sm.trigsimp(sm.simplify(fi.coeff(s.q7d)))
        E[i, 1] = sm.simplify(fi.coeff(s.T2s))
        Ff[i, 0] = sm.simplify(fi.coeff(s.tau_rs))
        Ff[i, 1] = sm.simplify(fi.coeff(s.tau_ys))
        rest = sm.expand(fi.subs({k: 0 for k in tau_syms}))
        gpart = sm.expand(rest.coeff(s.g) * s.g)
        Gt[i] = sm.simplify(-gpart)
        Nt[i] = sm.trigsimp(sm.simplify(-(rest - gpart)))

    # the rolling constraints solved for the dependent speeds; with the kinematic equations they
    # give qdot = S(q) u, and the constraint-consistent velocities for the energies
    dep = sm.solve(velocity_constraints, [u4, u5], dict=True)[0]
    S = sm.Matrix([[sm.simplify(sm.expand(qdot_sol[qi.diff(t)].subs(dep)).coeff(uj)) for uj in s.u]
                   for qi in s.q])

    T = sum(b.kinetic_energy(A) for b in bodies)
    T = _to_plain(sm.expand(T.subs(qdot_sol).subs(dep)), s)
    T = sm.expand(T.subs(s.Mw, s.M - s.Mp - s.Mg))
    V = s.M * s.g * s.Rw * sm.cos(q2)
    Tp = sm.Poly(T, *s.u)
    parts = {0: 0, 1: 0, 2: 0}
    for monom, coeff in Tp.terms():
        parts[sum(monom)] += coeff * sm.Mul(*[ui**k for ui, k in zip(s.u, monom)])
    K2, K1, K0 = (sm.simplify(parts[k]) for k in (2, 1, 0))
    h = K2 - K0 + V
    Tsimp = sm.simplify(T)

    frames = dict(fr, Pw=Pw, bodies=bodies, loads=loads, kd=kd, constraints=velocity_constraints,
                  dependent=dep, KM=KM)
    return KaneModel(s, Mtilde, Nt, Gt, E, Ff, S, Tsimp, V, h, (K2, K1, K0), frames)

