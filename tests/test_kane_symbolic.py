"""The Kane derivation against the paper's printed terms, the bare disk, and Lagrange.

The bare disk and the invariants are those of docs/conventions.md. Exact (symbolic) where
sympy can decide it; the Lagrange comparison is numeric at random asymmetric states to 1e-12
relative (both sides are evaluated in double precision from different expression trees, so
~1e-15 is the floor; 1e-12 leaves three digits of headroom).
"""

import random

import numpy as np
import pytest
import sympy as sm

from gyrowheel.models.gyrover.derive import derive
from gyrowheel.models.gyrover.lagrange import derive_lagrange


@pytest.fixture(scope="module")
def K():
    return derive()


def _q2(K):
    return K.sym.q[1]


def _zero(expr):
    return sm.simplify(sm.expand_trig(sm.simplify(expr))) == 0


def test_mass_matrix_is_diagonal_and_printed(K):
    s = K.sym
    q2, q7 = _q2(K), s.q7s
    IC, IG, M, Rw = s.I_C, s.I_G, s.M, s.Rw
    for i in range(3):
        for j in range(3):
            if i != j:
                assert K.Mtilde[i, j] == 0
    assert _zero(K.Mtilde[0, 0] - (IC + IG + Rw**2 * M))
    assert _zero(K.Mtilde[1, 1] - (IC + IG * (1 + sm.sin(q7 + q2) ** 2) / sm.cos(q2) ** 2))
    assert _zero(K.Mtilde[2, 2] - (2 * IC + Rw**2 * M))


def test_gravity_and_input_matrix_as_printed(K):
    s = K.sym
    q2, q7, u2 = _q2(K), s.q7s, s.u[1]
    assert _zero(K.Gtilde[0] - s.g * s.M * s.Rw * sm.sin(q2))
    assert K.Gtilde[1] == 0 and K.Gtilde[2] == 0
    E = K.Etilde
    assert E[0, 0] == 0 and E[0, 1] == 0 and E[2, 0] == 0
    assert _zero(E[1, 1] + sm.tan(q2))
    assert E[2, 1] == 1
    # e21 = -I_G / cos^3 q2 [2 cos q2 cos(q7 + q2) (q8dot cos q2 + sin(q7 + q2) u2)]
    e21 = -s.I_G / sm.cos(q2) ** 3 * (2 * sm.cos(q2) * sm.cos(q7 + q2)
                                      * (s.Omega * sm.cos(q2) + sm.sin(q7 + q2) * u2))
    assert _zero(E[1, 0] - e21)


def test_printed_n1_terms_that_survive(K):
    """n1 as printed, minus its garbled bracket (which belongs to n2, docs/derivation.md)."""
    s = K.sym
    q2, q7 = _q2(K), s.q7s
    u1, u2, u3 = s.u
    IC, IG, M, Rw = s.I_C, s.I_G, s.M, s.Rw
    n1_printed = ((2 * IC + Rw**2 * M) * u2 * u3
                  + 2 * IG * s.Omega * sm.cos(q7 + q2) * u2 / sm.cos(q2)
                  + IG * sm.sin(q7 + q2) * sm.cos(q7 + q2) * u2**2 / sm.cos(q2) ** 2
                  - IG * s.q7dd - IC * sm.tan(q2) * u2**2)
    assert _zero(K.Ntilde[0] - n1_printed)


def test_n2_n3_shape(K):
    """n2 carries u1 in every term (so a turn with u1 = 0 has u2dot = 0); n3 = -M Rw^2 u1 u2."""
    s = K.sym
    u1, u2, u3 = s.u
    assert sm.simplify(K.Ntilde[1].subs(u1, 0)) == 0
    assert _zero(K.Ntilde[2] + s.M * s.Rw**2 * u1 * u2)


def test_bare_disk_reduces_to_physics_md(K):
    s = K.sym
    q2 = _q2(K)
    u1, u2, u3 = s.u
    IC, M, Rw, g = s.I_C, s.M, s.Rw, s.g
    sub = {s.I_G: 0, s.T2s: 0, s.tau_rs: 0, s.tau_ys: 0}
    f = K.forcing.subs(sub)
    Mt = K.Mtilde.subs(sub)
    assert _zero(Mt[0, 0] - (IC + M * Rw**2))
    assert _zero(f[0] - (-(M * Rw**2 + 2 * IC) * u2 * u3 + IC * sm.tan(q2) * u2**2 - M * g * Rw * sm.sin(q2)))
    assert _zero(Mt[1, 1] - IC)
    assert _zero(f[1] - IC * (2 * u1 * u3 - sm.tan(q2) * u1 * u2))
    assert _zero(Mt[2, 2] - (2 * IC + M * Rw**2))
    assert _zero(f[2] - M * Rw**2 * u1 * u2)
    E = (K.kinetic + K.potential).subs(sub)
    E_md = (sm.Rational(1, 2) * M * Rw**2 * (u1**2 + u3**2) + sm.Rational(1, 2) * IC * (u1**2 + u2**2)
            + IC * u3**2 + M * g * Rw * sm.cos(q2))
    assert _zero(E - E_md)


def test_kinematics_matrix_is_the_papers(K):
    s = K.sym
    q1, q2 = s.q[0], s.q[1]
    Rw = s.Rw
    S_paper = sm.Matrix([
        [0, 1 / sm.cos(q2), 0], [-1, 0, 0], [0, -sm.tan(q2), 1],
        [0, Rw * sm.cos(q1) * sm.tan(q2), -Rw * sm.cos(q1)],
        [0, Rw * sm.sin(q1) * sm.tan(q2), -Rw * sm.sin(q1)],
    ])
    assert (K.S - S_paper).applyfunc(sm.simplify) == sm.zeros(5, 3)


def test_jacobi_integral_rate_is_the_power_of_the_loads(K):
    """dh/dt along the motion = T2 q3dot + tau_r u3 + tau_y q1dot with q7 constant.

    With T2 = 0 and friction off that is zero: h is conserved (docs/conventions.md, Invariants).
    """
    s = K.sym
    q = s.q
    u1, u2, u3 = s.u
    sub = {s.q7d: 0, s.q7dd: 0}
    h = K.jacobi.subs(sub)
    qdot = K.S * sm.Matrix(s.u)
    f = K.forcing.subs(sub)
    udot = [f[i] / K.Mtilde[i, i] for i in range(3)]
    dh = sum(sm.diff(h, q[i]) * qdot[i] for i in range(5)) + sum(sm.diff(h, s.u[i]) * udot[i] for i in range(3))
    power = s.T2s * qdot[2] + s.tau_rs * u3 + s.tau_ys * qdot[0]
    assert _zero(dh - power)
    assert _zero(dh.subs({s.T2s: 0, s.tau_rs: 0, s.tau_ys: 0}))
    # h = K2 - K0 + V, and K0 (free of u) is the rotor's spin energy I_G Omega^2 at q7dot = 0
    assert _zero(K.T_parts[2].subs(sub) - s.I_G * s.Omega**2)


def test_lagrange_projection_agrees_with_kane(K):
    """Paper Eq. 18 from Lagrange's equations equals Kane's Eq. 19, at random asymmetric states."""
    L = derive_lagrange()
    s = K.sym
    rng = random.Random(20261213)
    kane_res = K.Mtilde * sm.Matrix(sm.symbols("ud1:4", real=True)) - K.forcing
    # map Kane's symbols onto Lagrange's
    qk = {s.q[i]: L.q[i] for i in range(5)}
    qk.update({s.u[i]: L.u[i] for i in range(3)})
    qk.update({s.q7s: L.q7, s.q7d: L.q7d, s.q7dd: L.q7dd, s.T2s: L.T2, s.tau_rs: L.tau_r, s.tau_ys: L.tau_y})
    qk.update({s.g: L.params["g"], s.M: L.params["M"], s.Rw: L.params["R_w"], s.I_C: L.params["I_C"],
               s.I_G: L.params["I_G"], s.Omega: L.params["Omega"]})
    kane_res = kane_res.subs(qk)
    kane_res = kane_res.subs({sm.Symbol(f"ud{i + 1}", real=True): L.ud[i] for i in range(3)})
    syms = list(L.q) + list(L.u) + list(L.ud) + [L.q7, L.q7d, L.q7dd, L.T2, L.tau_r, L.tau_y]
    pars = [L.params[k] for k in ("g", "M", "R_w", "I_C", "I_G", "Omega", "M_p", "M_g")]
    fk = sm.lambdify(syms + pars, list(kane_res), "math")
    fl = sm.lambdify(syms + pars, list(L.projected), "math")
    worst = 0.0
    for _ in range(12):
        x = [rng.uniform(-3, 3) for _ in range(5)]
        x[1] = rng.uniform(-1.2, 1.2)  # lean within the domain
        x += [rng.uniform(-20, 20) for _ in range(3)]  # u
        x += [rng.uniform(-50, 50) for _ in range(3)]  # udot
        x += [rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(-5, 5)]  # q7, q7d, q7dd
        x += [rng.uniform(-1, 1) for _ in range(3)]  # T2, tau_r, tau_y
        M_tot = rng.uniform(2, 10)
        p = [rng.uniform(5, 15), M_tot, rng.uniform(0.1, 0.4), rng.uniform(1e-3, 0.05),
             rng.uniform(1e-4, 5e-3), rng.uniform(-2000, 2000), M_tot * 0.5, M_tot * 0.3]
        a = np.array(fk(*(x + p)), dtype=float)
        b = np.array(fl(*(x + p)), dtype=float)
        scale = max(1.0, np.max(np.abs(a)))
        worst = max(worst, np.max(np.abs(a - b)) / scale)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * scale)
    assert worst < 1e-12


def test_documented_n2_form(K):
    """docs/derivation.md's n2: the paper's garbled bracket, repaired (sin q2 -> sin q2 (1 + sin^2 s),
    the stray I_C inside dropped, the q7-free term 2 cos q2 sin(s) cos^2 q2 u1 removed)."""
    s = K.sym
    q2, q7 = _q2(K), s.q7s
    u1, u2, u3 = s.u
    sg = q7 + q2
    n2_doc = (s.I_C * (sm.tan(q2) * u1 * u2 - 2 * u1 * u3)
              - s.I_G / sm.cos(q2) ** 3 * ((sm.sin(q2) * (1 + sm.sin(sg) ** 2) + 2 * sm.cos(q2) * sm.sin(sg) * sm.cos(sg)) * u1 * u2
                                          + 2 * s.Omega * sm.cos(sg) * sm.cos(q2) ** 2 * u1))
    assert _zero(K.Ntilde[1] - n2_doc)


def test_documented_kinetic_energy(K):
    s = K.sym
    q2, q7 = _q2(K), s.q7s
    u1, u2, u3 = s.u
    sg = q7 + q2
    w2, w3 = u2 * sm.cos(sg) / sm.cos(q2), u2 * sm.sin(sg) / sm.cos(q2)
    T_doc = (sm.Rational(1, 2) * (s.I_C + s.Rw**2 * s.M) * u1**2 + sm.Rational(1, 2) * s.I_C * u2**2
             + sm.Rational(1, 2) * (2 * s.I_C + s.Rw**2 * s.M) * u3**2
             + sm.Rational(1, 2) * s.I_G * (u1 - s.q7d) ** 2 + sm.Rational(1, 2) * s.I_G * w2**2
             + s.I_G * (w3 + s.Omega) ** 2)
    assert _zero(K.kinetic - T_doc)
