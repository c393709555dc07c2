"""The nonlinear compiled bicycle: Basu-Mandal et al. (2007) Table 1, energy, constraints, torques.

Published numbers: Basu-Mandal, Chatterjee, Papadopoulos (2007), Proc. R. Soc. A 463:1983,
Table 1 (one state of the benchmark bicycle and the accelerations it produces without applied
torques), as typed in moorepants/DynamicistToolKit ``dtk/bicycle.py: basu_table_one_input``
and ``basu_table_one_output``; the coordinate conventions as in ``basu_to_moore_input`` and
``moore_to_basu`` of the same file (Moore's coordinates are Meijaard's, with his pitch
q5 = theta_B + lam measured from the steer axis).

Independent checks that do not use the sympy derivation: a hand-written numpy forward
kinematics (rotation matrices) below gives the wheels' contact material point velocities and
the energies, differentiated along the compiled rates by the complex step.
"""

import math

import numpy as np
import pytest

from gyrowheel.models.whipple import dynamics as dyn
from gyrowheel.models.whipple import integrator as itg
from gyrowheel.models.whipple.packed import pack
from gyrowheel.models.whipple.params import Params

P0 = Params()

# moorepants/DynamicistToolKit dtk/bicycle.py: basu_table_one_input (Basu-Mandal 2007 Table 1).
# Basu-Mandal's axes: x backward, y right, z up; (x, y, z) the rear wheel centre; theta yaw
# (about z up), psi the rear frame's lean from the horizontal, phi its pitch, psif steer,
# betar/betaf the wheel rotations
BASU_IN = {
    "x": 0.0, "y": 0.0, "z": 0.2440472102925, "theta": 0.0, "psi": 0.9501292851472,
    "phi": 3.1257073014894, "psif": 0.2311385135743, "betar": 0.0, "betaf": 0.0,
    "xd": -2.8069345714545, "yd": -0.1480982396001, "zd": 0.1058778746261, "thetad": 0.7830033527065,
    "psid": 0.6068425835418, "phid": -0.0119185528069, "psifd": 0.4859824687093,
    "betard": 8.9129896614890, "betafd": 8.0133620584155,
}
# dtk/bicycle.py: basu_table_one_output
BASU_OUT = {
    "xdd": -0.5041626315047, "ydd": -0.3449706619454, "zdd": -1.4604528332980,
    "thetadd": 0.8353281706379, "psidd": -7.8555281128244, "phidd": 0.1205543897884,
    "psifdd": -4.6198904039403, "betardd": 1.8472554144217, "betafdd": 2.4548072904550,
}
# Table 1 prints 12-14 significant digits (dtk basu_sig_figs: 13 for most accelerations) and its
# input state is itself rounded there (the pitch satisfies the contact constraint to 5e-14 rad):
# 1e-10 relative leaves three orders of margin above that rounding and none for a real error
RTOL_BASU = 1e-10


def basu_to_state(b, rR):
    """Basu-Mandal's state -> ours (Meijaard's coordinates; cf. dtk basu_to_moore_input with
    q5 = theta_B + lam): yaw, lean, steer and wheel angles change sign, roll = pi/2 - lean,
    theta_B = pi - phi; (x, y) the rear contact below the rear wheel centre, Basu's x negated."""
    x = np.zeros(dyn.N_STATE)
    x[0] = -rR * math.sin(b["theta"]) * math.cos(b["psi"]) - b["x"]
    x[1] = b["y"] - rR * math.cos(b["theta"]) * math.cos(b["psi"])
    x[2] = -b["theta"]
    x[3] = math.pi / 2 - b["psi"]
    x[4] = math.pi - b["phi"]
    x[5] = -b["psif"]
    x[6] = -b["betar"]
    x[7] = -b["betaf"]
    x[8] = -b["psid"]
    x[9] = -b["betard"]
    x[10] = -b["psifd"]
    return x


def wheel_centre_derivatives(q, qd, qdd, rR):
    """Rear wheel centre c = (x - rR sin(phi) sin(psi), y + rR sin(phi) cos(psi), -rR cos(phi))
    (ground axes) and its first and second time derivatives, by the chain rule."""
    x, y, psi, phi = q[0], q[1], q[2], q[3]
    xd, yd, psid, phid = qd[0], qd[1], qd[2], qd[3]
    xdd, ydd, psidd, phidd = qdd[0], qdd[1], qdd[2], qdd[3]
    sf, cf, sp, cp = math.sin(phi), math.cos(phi), math.sin(psi), math.cos(psi)
    v = np.array([xd - rR * (cf * phid * sp + sf * cp * psid),
                  yd + rR * (cf * phid * cp - sf * sp * psid),
                  rR * sf * phid])
    a = np.array([
        xdd - rR * ((-sf * phid**2 + cf * phidd) * sp + 2 * cf * phid * cp * psid + sf * (-sp * psid**2 + cp * psidd)),
        ydd + rR * ((-sf * phid**2 + cf * phidd) * cp - 2 * cf * phid * sp * psid + sf * (-cp * psid**2 - sp * psidd)),
        rR * (cf * phid**2 + sf * phidd),
    ])
    return v, a


def _close(got, want, rtol):
    return abs(got - want) <= rtol * abs(want)


def test_basu_mandal_table1_accelerations():
    p = pack(P0)
    x = basu_to_state(BASU_IN, P0.rR)
    sp = np.empty(7)
    dyn.state_speeds(x, p, sp)
    # the table's pitch is on the constraint to its rounding
    assert abs(sp[0] - x[4]) < 1e-12
    x[4] = sp[0]
    u = sp[1:]  # u_psi, u_phi, u_theta_B, u_delta, u_theta_R, u_theta_F
    xd = dyn.rhs_py(0.0, x, p)
    acc = np.empty(8)
    dyn.accelerations(x, p, acc)
    errs = {}
    # the dependent speeds are the table's input rates (yaw, pitch, front wheel) ...
    for key, got in (("thetad", -u[0]), ("phid", -u[2]), ("betafd", -u[5])):
        errs[key] = abs(got - BASU_IN[key]) / abs(BASU_IN[key])
    v, a = wheel_centre_derivatives(x[:4], xd[:4], acc[:4], P0.rR)
    # ... and so is the rear wheel centre's velocity (Basu-Mandal's axes: x and z reversed)
    for key, got in (("xd", -v[0]), ("yd", v[1]), ("zd", -v[2])):
        errs[key] = abs(got - BASU_IN[key]) / abs(BASU_IN[key])
    # the accelerations of Table 1
    got = {"xdd": -a[0], "ydd": a[1], "zdd": -a[2], "thetadd": -acc[2], "psidd": -acc[3], "phidd": -acc[4],
           "psifdd": -acc[5], "betardd": -acc[6], "betafdd": -acc[7]}
    assert set(got) == set(BASU_OUT)
    for key, val in got.items():
        errs[key] = abs(val - BASU_OUT[key]) / abs(BASU_OUT[key])
    print("Basu-Mandal relative errors:", {k: f"{e:.1e}" for k, e in errs.items()})
    bad = {k: e for k, e in errs.items() if not e < RTOL_BASU}
    assert not bad, bad


# --- an independent forward kinematics (numpy, no sympy) -------------------------------------

def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.result_type(a, float))


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.result_type(a, float))


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.result_type(a, float))


def _raxis(k, a):
    """Rodrigues: the rotation by a about the unit vector k."""
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


def kinematics(q, P):
    """Rotation matrices (body -> ground) and points of the bicycle at q = (x, y, psi, phi,
    theta_B, delta, theta_R, theta_F), written from Meijaard's description, not from derive.py."""
    x, y, psi, phi, thB, delta, thR, thF = q
    RL = _rz(psi) @ _rx(phi)
    RB = RL @ _ry(thB)
    s = np.array([math.sin(P.lam), 0.0, math.cos(P.lam)])
    RH = RB @ _raxis(s, delta)
    RR = RB @ _ry(thR)
    RF = RH @ _ry(thF)
    Pc = np.array([x, y, 0.0 * x])
    R0 = Pc + RL @ np.array([0.0, 0.0, -P.rR])
    Bo = R0 + RB @ np.array([P.xB, 0.0, P.zB + P.rR])
    S = R0 + RB @ np.array([P.w + P.c, 0.0, P.rR])
    F0 = S + RH @ np.array([-P.c, 0.0, -P.rF])
    Ho = S + RH @ np.array([P.xH - P.w - P.c, 0.0, P.zH])
    hy = RH[:, 1]
    gdir = np.array([0.0, 0.0, 1.0]) - hy[2] * hy
    Q = F0 + P.rF * gdir / np.sqrt(gdir @ gdir)
    return dict(RB=RB, RH=RH, RR=RR, RF=RF, P=Pc, R0=R0, Bo=Bo, F0=F0, Ho=Ho, Q=Q)


def _ddt(fun, q, qd, h=1e-30):
    """d/dt fun(q(t)) = (d fun / d q) q' by the complex step."""
    return np.imag(fun(q.astype(complex) + 1j * h * qd)) / h


def material_contact_velocities(q, qd, P):
    """Velocities (ground axes) of the rear and front wheels' material points now at their
    contacts, and of the rear wheel centre (a velocity that is not zero)."""
    k = kinematics(q, P)
    XR = k["RR"].T @ (k["P"] - k["R0"])  # fixed in the rear wheel
    XF = k["RF"].T @ (k["Q"] - k["F0"])  # fixed in the front wheel

    def rear(qq):
        kk = kinematics(qq, P)
        return kk["R0"] + kk["RR"] @ XR

    def front(qq):
        kk = kinematics(qq, P)
        return kk["F0"] + kk["RF"] @ XF

    return _ddt(rear, q, qd), _ddt(front, q, qd), _ddt(lambda qq: kinematics(qq, P)["R0"], q, qd)


def energies(q, qd, P):
    """(T, V) from the numpy kinematics: T = sum 1/2 m v.v + 1/2 w.I w (w in body axes from
    R^T R'), V = -g sum m z (z down)."""
    k = kinematics(q, P)
    bodies = [  # (point, rotation, mass, inertia in body axes)
        ("R0", "RR", P.mR, np.diag([P.IRxx, P.IRyy, P.IRxx])),
        ("Bo", "RB", P.mB, np.array([[P.IBxx, 0, P.IBxz], [0, P.IByy, 0], [P.IBxz, 0, P.IBzz]])),
        ("Ho", "RH", P.mH, np.array([[P.IHxx, 0, P.IHxz], [0, P.IHyy, 0], [P.IHxz, 0, P.IHzz]])),
        ("F0", "RF", P.mF, np.diag([P.IFxx, P.IFyy, P.IFxx])),
    ]
    T = V = 0.0
    for pt, rot, m, I in bodies:
        v = _ddt(lambda qq: kinematics(qq, P)[pt], q, qd)
        Rd = _ddt(lambda qq: kinematics(qq, P)[rot].ravel(), q, qd).reshape(3, 3)
        W = k[rot].T @ Rd  # skew: the angular velocity in body axes
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        # (the wheels are axisymmetric about y: their inertia is the same in R, F as in B, H)
        T += 0.5 * m * v @ v + 0.5 * w @ I @ w
        V += -P.g * m * k[pt][2]
    return T, V


def _rates(x, p):
    """q' (8) at x with the pitch solved (the compiled rhs)."""
    x = x.copy()
    sp = np.empty(7)
    dyn.state_speeds(x, p, sp)
    x[4] = sp[0]
    return x, dyn.rhs_py(0.0, x, p)[:8]


def test_independent_kinematics_at_basu_state():
    """The compiled rates make both wheels' contact points material-at-rest, by the numpy
    kinematics; and the compiled energies equal the numpy ones."""
    p = pack(P0)
    x, qd = _rates(basu_to_state(BASU_IN, P0.rR), p)
    q = x[:8]
    vr, vf, vc = material_contact_velocities(q, qd, P0)
    assert np.linalg.norm(vc) > 1.0  # the bicycle moves (about 2.8 m/s)
    # rounding of velocities ~ 10 m/s (wheel rates 9 rad/s times 0.3 m): 1e-13 m/s
    assert np.abs(vr).max() < 1e-13 and np.abs(vf).max() < 1e-13, (vr, vf)
    assert abs(kinematics(q, P0)["Q"][2]) < 1e-15  # the front wheel touches the ground
    T, V = energies(q, qd, P0)
    Tc, Vc, _ = dyn.energy(x, p)
    assert T > 100.0 and V > 100.0
    assert abs(Tc - T) < 1e-13 * T and abs(Vc - V) < 1e-13 * V


def test_independent_energies_at_random_states():
    rng = np.random.default_rng(1983)
    p = pack(P0)
    for _ in range(10):
        x = np.zeros(dyn.N_STATE)
        x[:2] = rng.uniform(-5, 5, 2)
        x[2] = rng.uniform(-math.pi, math.pi)
        x[3] = rng.uniform(-0.8, 0.8)
        x[5] = rng.uniform(-0.8, 0.8)
        x[6:8] = rng.uniform(-10, 10, 2)
        x[8:] = rng.uniform(-3, 3, 3)
        x, qd = _rates(x, p)
        vr, vf, _ = material_contact_velocities(x[:8], qd, P0)
        assert np.abs(vr).max() < 1e-13 and np.abs(vf).max() < 1e-13
        T, V = energies(x[:8], qd, P0)
        Tc, Vc, _ = dyn.energy(x, p)
        assert abs(Tc - T) < 1e-13 * T and abs(Vc - V) < 1e-13 * abs(V)


@pytest.fixture(scope="module")
def kicked_run():
    """The benchmark at 5 m/s (self-stable) with a 0.5 rad/s roll-rate kick, 10 s, compiled
    DOP853 at rtol = atol = 1e-13, sampled every 10 ms."""
    p = pack(P0)
    x0 = dyn.upright_state(p, 5.0, roll_rate=0.5)
    t = np.linspace(0.0, 10.0, 1001)
    return p, itg.simulate(p, x0, 10.0, t, rtol=1e-13, atol=1e-13)


def test_energy_conserved(kicked_run):
    p, run = kicked_run
    E = np.array([dyn.energy(x, p) for x in run.x])
    drift = np.abs(E[:, 2] - E[0, 2]).max() / E[0, 2]
    print(f"energy drift over 10 s: {drift:.2e} relative; {run.nsteps} steps, {run.nfev} evaluations")
    # the motion is not trivial: it leans, steers, turns, and exchanges energy between T and V
    assert np.abs(run.x[:, 3]).max() > 0.05 and np.abs(run.x[:, 5]).max() > 0.01
    assert abs(run.x[-1, 2]) > 0.1
    assert np.ptp(E[:, 1]) > 1e-4 * E[0, 2]
    # 1e-12 relative: the integrator's rtol 1e-13 over ~200 steps
    assert drift < 1e-12


def test_constraint_residuals_along_the_run(kicked_run):
    p, run = kicked_run
    res = np.empty(5)
    R = np.array([(dyn.residuals(x, p, res), res.copy())[1] for x in run.x])
    worst = np.abs(R).max(axis=0)
    print("residuals: holonomic carried %.1e m, solved %.1e m; front contact velocity %.1e m/s"
          % (worst[0], worst[1], worst[2:].max()))
    # solved pitch: rounding of terms of ~1 m (eps 2.2e-16, times ~20)
    assert worst[1] < 5e-15
    # front contact material point: rounding of velocities ~ 10 m/s
    assert worst[2:].max() < 1e-13
    # the pitch the integrator carries drifts from the constraint only by its error
    assert worst[0] < 1e-11
    # the same by the independent numpy kinematics, on every 50th sample, both wheels
    for x in run.x[::50]:
        xs, qd = _rates(x, p)
        vr, vf, vc = material_contact_velocities(xs[:8], qd, P0)
        assert np.linalg.norm(vc) > 4.0
        assert np.abs(vr).max() < 1e-13 and np.abs(vf).max() < 1e-13
        assert abs(kinematics(xs[:8], P0)["Q"][2]) < 5e-15


def test_work_of_constant_torques():
    """With constant torques, E - T_phi phi - T_delta delta - T_theta theta_R is conserved (each
    torque's power is T times its angle's rate): checks where and how each torque acts."""
    p = pack(P0, T_phi=0.7, T_delta=-0.3, T_theta=-1.5)
    x0 = dyn.upright_state(p, 4.5, roll_rate=0.2)
    t = np.linspace(0.0, 2.0, 201)
    run = itg.simulate(p, x0, 2.0, t, rtol=1e-13, atol=1e-13)
    E = np.array([dyn.energy(x, p)[2] for x in run.x])
    W = 0.7 * run.x[:, 3] - 0.3 * run.x[:, 5] - 1.5 * run.x[:, 6]
    # the torques do work of ~10 J and the energy changes by as much
    assert np.ptp(W) > 5.0 and np.ptp(E) > 5.0
    assert np.abs((E - W) - (E[0] - W[0])).max() < 1e-12 * E[0]


def test_compiled_integrator_matches_scipy():
    from scipy.integrate import solve_ivp

    p = pack(P0)
    x0 = dyn.upright_state(p, 4.6, roll_rate=0.5, steer_rate=-0.2)  # Meijaard fig. 4: 4.6 m/s, 0.5 rad/s
    t = np.linspace(0.0, 2.0, 21)
    run = itg.simulate(p, x0, 2.0, t, rtol=1e-12, atol=1e-12)
    sol = solve_ivp(lambda tt, x: dyn.rhs_py(tt, x, p), (0.0, 2.0), x0, method="DOP853", t_eval=t,
                    rtol=1e-12, atol=1e-12)
    assert sol.success
    assert np.abs(run.x[:, 3]).max() > 0.05  # it leans
    # the same method, controller and dense output (SciPy's, on the shared kernels): they differ
    # by rounding only (3e-14 when written), far below the 1e-12 tolerance's error (~3e-11 here)
    err = np.abs(run.x - sol.y.T).max()
    assert err < 1e-12, err
