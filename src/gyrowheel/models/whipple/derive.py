"""The Whipple bicycle of Meijaard et al. (2007), derived with Kane's method (sympy.physics.mechanics).

Nothing here is typed in from the papers: the equations come from the frames, points, bodies,
loads and contact constraints below. Axes and signs are Meijaard's (Proc. R. Soc. A 463:1955,
sec. 2 and 3): x forward, y right, z down; right-handed rotations.

    N   ground frame, origin on the ground
    Y   yaw frame: N turned by psi about N.z (heading, positive turning right)
    L   roll frame: Y turned by phi about Y.x (the roll axis; positive leaning right)
    B   rear frame (with the rider): L turned by theta_B about L.y (pitch, positive nose up);
        B's axes are the ground axes in the reference (upright, straight) configuration, so the
        rear frame's inertia of Table 1 is entered as it is printed, in B
    R   rear wheel: B turned by theta_R about B.y (forward rolling: theta_R' < 0)
    H   front frame (fork and handlebar): B turned by delta about the steer axis
        s = sin(lam) b_x + cos(lam) b_z (pointing down; positive delta steers right);
        H = B in the reference configuration
    F   front wheel: H turned by theta_F about H.y

Points (reference configuration in brackets, ground coordinates): P rear contact (0, 0, 0),
R0 rear wheel centre (0, 0, -rR), Bo rear frame mass centre (xB, 0, zB), S the steer axis'
point at the ground (w + c, 0, 0), F0 front wheel centre (w, 0, -rF), Ho front frame mass
centre (xH, 0, zH), Q front contact (w, 0, 0). The wheel centres sit at a radius above their
contact points in the wheel planes: R0 = P - rR l_z, F0 = Q - rF n_F with n_F the unit vector
of the front wheel plane that points most downward.

Coordinates (8): x, y (the rear contact point in N), psi, phi, theta_B, delta, theta_R, theta_F.
Generalized speeds (6): the angle rates u = (psi', phi', theta_B', delta', theta_R', theta_F').
The rear wheel's rolling is built into the kinematics (its contact material point is the
fixed point from which every velocity is formed, so x and y are ignorable and x', y' follow
from u: :func:`WhippleModel.contact_rates`). The front wheel's contact material point has zero
velocity: three linear constraints A(q) u = 0 (the components along y_x, y_y and n_z; the
last is the time derivative of the configuration constraint that the front wheel touches the
ground, ``holonomic`` = (Q - P) . n_z = 0, which fixes the pitch theta_B).
Independent speeds: roll rate, rear wheel rate, steer rate (as sympy's test_kane3);
dependent: yaw rate, pitch rate, front wheel rate.

Kane's method: KanesMethod forms the generalized active and inertia forces for the six speeds
(``mass_matrix`` Mf, ``forcing`` ff: Mf u' = ff + constraint forces); the front contact force is
a constraint force (its point does not move), so the nonholonomic equations are Kane's
combination F~_r = F_r + sum_s F_s A_sr (Kane and Levinson 1985, sec. 6.1) with
u_dep = A_sr u_ind, A_sr = -A_dep^-1 A_ind:  T^T (ff - Mf u') = 0 with u = T u_ind. The
compiled model (``dynamics.py``) forms that combination numerically from the printed pieces;
:func:`reduced_equations` forms it symbolically (after substituting numbers, it is large).

Loads: gravity on the four mass centres; the roll torque T_phi y_x on B from the ground; the
steer torque T_delta s on H with -T_delta s on B; a rear wheel torque T_theta b_y on R with
-T_theta b_y on B (conjugate to theta_R: forward drive is negative).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sm
import sympy.physics.mechanics as me

__all__ = ["WhippleModel", "Symbols", "symbols", "derive", "reduced_equations", "dependent_speeds",
           "PARAM_NAMES", "Q_NAMES", "U_NAMES", "IND", "DEP"]

t = me.dynamicsymbols._t

# Meijaard's Table 1, in order (params.Params has the same fields)
PARAM_NAMES = ("w", "c", "lam", "g", "rR", "mR", "IRxx", "IRyy", "xB", "zB", "mB", "IBxx", "IByy",
               "IBzz", "IBxz", "xH", "zH", "mH", "IHxx", "IHyy", "IHzz", "IHxz", "rF", "mF", "IFxx",
               "IFyy")
Q_NAMES = ("x", "y", "psi", "phi", "theta_B", "delta", "theta_R", "theta_F")
U_NAMES = ("u_psi", "u_phi", "u_theta_B", "u_delta", "u_theta_R", "u_theta_F")  # rates of q[2:]
IND = (1, 4, 3)  # positions in U_NAMES of the independent speeds: roll, rear wheel, steer
DEP = (0, 2, 5)  # yaw, pitch, front wheel


@dataclass(frozen=True)
class Symbols:
    q: tuple  # x, y, psi, phi, theta_B, delta, theta_R, theta_F (dynamicsymbols)
    u: tuple  # u_psi, u_phi, u_theta_B, u_delta, u_theta_R, u_theta_F (dynamicsymbols)
    par: dict  # name -> Symbol, Table 1
    T_phi: sm.Symbol
    T_delta: sm.Symbol
    T_theta: sm.Symbol

    @property
    def u_ind(self) -> tuple:
        return tuple(self.u[i] for i in IND)

    @property
    def u_dep(self) -> tuple:
        return tuple(self.u[i] for i in DEP)

    @property
    def torques(self) -> tuple:
        return (self.T_phi, self.T_delta, self.T_theta)


@functools.lru_cache(maxsize=None)
def symbols() -> Symbols:
    q = tuple(me.dynamicsymbols(" ".join(Q_NAMES)))
    u = tuple(me.dynamicsymbols(" ".join(U_NAMES)))
    par = {n: sm.Symbol(n, real=True) for n in PARAM_NAMES}
    T_phi, T_delta, T_theta = sm.symbols("T_phi T_delta T_theta", real=True)
    return Symbols(q, u, par, T_phi, T_delta, T_theta)


@dataclass(frozen=True)
class WhippleModel:
    """Symbolic results; q and u are sympy dynamicsymbols (functions of t), parameters plain symbols.

    ``mass_matrix`` (6 x 6, symmetric) and ``forcing`` (6): Kane's equations for the six angle
    rates with the rear wheel rolling, Mf u' = ff (+ the front contact's constraint forces).
    ``constraint_matrix`` A (3 x 6): the front contact material point's velocity components
    (y_x, y_y, n_z) = A u; ``constraint_bias`` b (3) with d/dt(A u) = A u' + b.
    ``holonomic``: (Q - P) . n_z, zero when the front wheel touches the ground (fixes theta_B).
    ``contact_rates``: (x', y') of the rear contact point; ``kinetic``, ``potential``: T, V (J).
    """

    sym: Symbols
    mass_matrix: sm.Matrix
    forcing: sm.Matrix
    constraint_matrix: sm.Matrix
    constraint_bias: sm.Matrix
    holonomic: sm.Expr
    contact_rates: sm.Matrix
    kinetic: sm.Expr
    potential: sm.Expr
    frames: dict  # frames, points, bodies, loads, the KanesMethod object

    @property
    def energy(self) -> sm.Expr:
        """T + V: conserved without applied torques (rolling without slip does no work)."""
        return self.kinetic + self.potential


def build_system(s: Symbols | None = None) -> dict:
    """Frames, points, bodies and loads (the module docstring); velocities in terms of u."""
    s = s or symbols()
    p = s.par
    x, y, psi, phi, thB, delta, thR, thF = s.q
    u_psi, u_phi, u_thB, u_delta, u_thR, u_thF = s.u
    lam = p["lam"]

    N = me.ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", [psi, N.z])
    L = Y.orientnew("L", "Axis", [phi, Y.x])
    B = L.orientnew("B", "Axis", [thB, L.y])
    R = B.orientnew("R", "Axis", [thR, B.y])
    steer_axis = sm.sin(lam) * B.x + sm.cos(lam) * B.z
    H = B.orientnew("H", "Axis", [delta, steer_axis])
    F = H.orientnew("F", "Axis", [thF, H.y])
    # angular velocities directly in the speeds (the same as orientnew's with q' = u)
    Y.set_ang_vel(N, u_psi * N.z)
    L.set_ang_vel(Y, u_phi * Y.x)
    B.set_ang_vel(L, u_thB * L.y)
    R.set_ang_vel(B, u_thR * B.y)
    H.set_ang_vel(B, u_delta * steer_axis)
    F.set_ang_vel(H, u_thF * H.y)

    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * N.x + y * N.y)  # rear contact point (geometric)
    R0 = P.locatenew("R0", -p["rR"] * L.z)
    Bo = R0.locatenew("Bo", p["xB"] * B.x + (p["zB"] + p["rR"]) * B.z)
    S = R0.locatenew("S", (p["w"] + p["c"]) * B.x + p["rR"] * B.z)
    F0 = S.locatenew("F0", -p["c"] * H.x - p["rF"] * H.z)
    Ho = S.locatenew("Ho", (p["xH"] - p["w"] - p["c"]) * H.x + p["zH"] * H.z)
    # front contact: from F0 along the front wheel plane's steepest downward direction
    # (Y.z is N.z; written in Y so that the yaw angle never enters the expressions)
    e = Y.z.dot(H.y)
    n_F = (Y.z - e * H.y) / sm.sqrt(1 - e**2)
    Q = F0.locatenew("Q", p["rF"] * n_F)

    # velocities: the rear wheel's contact material point is at rest
    Pw = me.Point("Pw")
    Pw.set_pos(R0, p["rR"] * L.z)
    Pw.set_vel(N, 0)
    R0.v2pt_theory(Pw, N, R)
    Bo.v2pt_theory(R0, N, B)
    S.v2pt_theory(R0, N, B)
    F0.v2pt_theory(S, N, H)
    Ho.v2pt_theory(S, N, H)
    Qw = me.Point("Qw")  # the front wheel's material point at the contact
    Qw.set_pos(F0, p["rF"] * n_F)
    Qw.v2pt_theory(F0, N, F)

    # Table 1 inertias: the wheels' about their centres, constant in B and H (axisymmetric);
    # the frames' in B and H, which are the ground axes in the reference configuration, so the
    # printed products of inertia go in unchanged (test_kane3 flips their signs because its
    # frames have z up and y left)
    rear_wheel = me.RigidBody("rear_wheel", R0, R, p["mR"], (me.inertia(B, p["IRxx"], p["IRyy"], p["IRxx"]), R0))
    rear_frame = me.RigidBody("rear_frame", Bo, B, p["mB"],
                              (me.inertia(B, p["IBxx"], p["IByy"], p["IBzz"], 0, 0, p["IBxz"]), Bo))
    front_frame = me.RigidBody("front_frame", Ho, H, p["mH"],
                               (me.inertia(H, p["IHxx"], p["IHyy"], p["IHzz"], 0, 0, p["IHxz"]), Ho))
    front_wheel = me.RigidBody("front_wheel", F0, F, p["mF"], (me.inertia(H, p["IFxx"], p["IFyy"], p["IFxx"]), F0))
    bodies = [rear_wheel, rear_frame, front_frame, front_wheel]
    g = p["g"]
    loads = [
        (R0, p["mR"] * g * N.z),
        (Bo, p["mB"] * g * N.z),
        (Ho, p["mH"] * g * N.z),
        (F0, p["mF"] * g * N.z),
        (B, s.T_phi * Y.x - s.T_delta * steer_axis - s.T_theta * B.y),
        (H, s.T_delta * steer_axis),
        (R, s.T_theta * B.y),
    ]
    return dict(N=N, Y=Y, L=L, B=B, R=R, H=H, F=F, O=O, P=P, Pw=Pw, R0=R0, Bo=Bo, S=S, F0=F0, Ho=Ho,
                Q=Q, Qw=Qw, steer_axis=steer_axis, bodies=bodies, loads=loads)


@functools.lru_cache(maxsize=None)
def derive() -> WhippleModel:
    """Run the derivation (about 20 s); cached per process. The compiled model lives in
    ``equations.py`` (printed by ``codegen``) and ``dynamics.py``."""
    s = symbols()
    fr = build_system(s)
    N, Y = fr["N"], fr["Y"]
    qa = list(s.q[2:])  # the angles; x, y are ignorable
    u = list(s.u)
    kd = [qi.diff(t) - ui for qi, ui in zip(qa, u)]
    KM = me.KanesMethod(N, q_ind=qa, u_ind=u, kd_eqs=kd)
    KM.kanes_equations(fr["bodies"], fr["loads"])
    Mf = KM.mass_matrix
    ff = KM.forcing
    qd_to_u = {qi.diff(t): ui for qi, ui in zip(qa, u)}

    # components in the yaw frame (Y.z = N.z): expressing in Y first keeps psi out
    vQ = fr["Qw"].vel(N).express(Y)
    cons = sm.Matrix([vQ.dot(Y.x), vQ.dot(Y.y), vQ.dot(Y.z)])
    A = cons.jacobian(u)
    if sm.expand(cons - A * sm.Matrix(u)) != sm.zeros(3, 1):
        raise AssertionError("the front contact velocity is not linear in the speeds")
    # d/dt (A u) = A u' + sum_j d(A u)/dq_j q_j'   (q' = u for the angles)
    Au = A * sm.Matrix(u)
    b = Au.jacobian(qa) * sm.Matrix(u)

    hol = fr["Q"].pos_from(fr["P"]).dot(N.z)

    # the rear contact point's rates: v(R0) = v_P + d/dt (R0 - P)
    vP = fr["R0"].vel(N) - fr["R0"].pos_from(fr["P"]).dt(N).subs(qd_to_u)
    vP = vP.express(N)
    if sm.simplify(vP.dot(N.z)) != 0:
        raise AssertionError("the rear contact point leaves the ground")
    rates = sm.Matrix([sm.simplify(vP.dot(N.x)), sm.simplify(vP.dot(N.y))])

    T = sum(bd.kinetic_energy(N) for bd in fr["bodies"]).subs(qd_to_u)
    g = s.par["g"]
    V = -g * sum(bd.mass * bd.masscenter.pos_from(fr["O"]).dot(N.z) for bd in fr["bodies"])
    frames = dict(fr, KM=KM, kd=kd, constraints=cons)
    return WhippleModel(s, Mf, ff, A, b, hol, rates, T, V, frames)


def dependent_speeds(m: WhippleModel, subs: dict | None = None) -> sm.Matrix:
    """A_sr (3 x 3) with (u_psi, u_theta_B, u_theta_F) = A_sr (u_phi, u_theta_R, u_delta).

    ``subs`` (numbers for the parameters and coordinates) first: the symbolic inverse is large.
    """
    A = m.constraint_matrix
    if subs:
        A = A.xreplace(subs)
    A_ind = A.extract(list(range(3)), list(IND))
    A_dep = A.extract(list(range(3)), list(DEP))
    return -A_dep.LUsolve(A_ind)


def reduced_equations(m: WhippleModel, subs: dict | None = None):
    """(M~, f~, A_sr) of Kane's nonholonomic equations for the independent speeds
    (roll, rear wheel, steer): M~ u_ind' = f~, u_dep = A_sr u_ind.

    With T = d u / d u_ind (6 x 3) and u_dep' = A_sr u_ind' + c (c from the constraint bias):
    M~ = T^T Mf T, f~ = T^T (ff - Mf c_full). ``subs`` as in :func:`dependent_speeds` (give the
    speeds too, and the substitution is made everywhere before the algebra).
    """
    Mf, ff, A, b = m.mass_matrix, m.forcing, m.constraint_matrix, m.constraint_bias
    if subs:
        Mf, ff, A, b = (X.xreplace(subs) for X in (Mf, ff, A, b))
    A_ind = A.extract(list(range(3)), list(IND))
    A_dep = A.extract(list(range(3)), list(DEP))
    Asr = -A_dep.LUsolve(A_ind)
    c_dep = -A_dep.LUsolve(b)
    Tm = sm.zeros(6, 3)
    c = sm.zeros(6, 1)
    for k, i in enumerate(IND):
        Tm[i, k] = 1
    for k, i in enumerate(DEP):
        Tm[i, :] = Asr[k, :]
        c[i] = c_dep[k]
    Mt = Tm.T * Mf * Tm
    ft = Tm.T * (ff - Mf * c)
    return Mt, ft, Asr
