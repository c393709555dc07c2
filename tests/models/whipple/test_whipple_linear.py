"""The derivation's linearisation against Meijaard et al. (2007): matrices, Table 2, characteristic speeds.

Published numbers, each with the repository and file it is read from (the paper's PDF is not in
the stored sources; /work/shared/BENCHMARKS.md lists where they live):

* M, C1, K0, K2 (Meijaard eqs. A21-A23, 14-15 significant digits):
  moorepants/DynamicistToolKit ``dtk/bicycle.py: benchmark_matrices``.
* Table 2 eigenvalues for v = 0..10 m/s and the characteristic speeds (14 decimals):
  hazelnusse/OBD ``whipple/tests/whipple-eigs-unittest.cpp`` (typed in from the paper; the
  same values in hazelnusse/libbicycle ``src/tests/benchmark_eigenvalues.h``).
* The 4 x 4 state matrix at speed v (15 digits): sympy ``sympy/physics/mechanics/tests/test_kane3.py``
  (its ``Res``, from sympy's own KanesMethod derivation, checked there to 1e-12).
"""

import math

import numpy as np
import pytest

from gyrowheel.models.whipple import benchmark, linear
from gyrowheel.models.whipple.params import TABLE, Params, ParamsError

# dtk/bicycle.py benchmark_matrices (moorepants/DynamicistToolKit): Meijaard 2007 eqs. A21-A23
M_PUB = np.array([[80.81722, 2.31941332208709],
                  [2.31941332208709, 0.29784188199686]])
C1_PUB = np.array([[0.0, 33.86641391492494],
                   [-0.85035641456978, 1.68540397397560]])
K0_PUB = np.array([[-80.95, -2.59951685249872],
                   [-2.59951685249872, -0.80329488458618]])
K2_PUB = np.array([[0.0, 76.59734589573222],
                   [0.0, 2.65431523794604]])

# hazelnusse/OBD whipple/tests/whipple-eigs-unittest.cpp (Meijaard 2007 Table 2): per speed
# v = 0..10 m/s the weave pair (re, |im|), the capsize root, the castor root; at v = 0 the four
# real roots +-3.13164324790656, +-5.53094371765393 (listed there as the v = 0 column)
TABLE2_V0 = [-5.53094371765393, -3.13164324790656, 3.13164324790656, 5.53094371765393]
TABLE2 = {  # v: (weave re, weave im, capsize, castor)
    1: (3.52696170990070, 0.8077402751993, -3.13423125066578, -7.11008014637442),
    2: (2.68234517512745, 1.68066296590675, -3.07158645641514, -8.67387984831735),
    3: (1.70675605663975, 2.31582447384325, -2.63366137253667, -10.35101467245920),
    4: (0.41325331521125, 3.07910818603206, -1.42944427361326, -12.15861426576450),
    5: (-0.77534188219585, 4.46486771378823, -0.32286642900409, -14.07838969279820),
    6: (-1.52644486584142, 5.87673060598709, -0.00406690076970, -16.08537123098030),
    7: (-2.13875644258362, 7.19525913329805, 0.10268170574766, -18.15788466125262),
    8: (-2.69348683581097, 8.46037971396931, 0.14327879765713, -20.27940894394569),
    9: (-3.21675402252485, 9.69377351531791, 0.15790184030917, -22.43788559040858),
    10: (-3.72016840437287, 10.90681139476287, 0.16105338653172, -24.62459635017404),
}
# hazelnusse/OBD whipple/tests/whipple-eigs-unittest.cpp, "Values from Table 2 part (a)"
V_BIFURCATION = 0.68428307889246  # two real roots merge into the weave pair ...
LAMBDA_BIFURCATION = 3.78290405129320  # ... at this double root
V_WEAVE = 4.29238253634111
WEAVE_FREQUENCY = 3.43503384866144  # |im| of the weave pair at V_WEAVE
V_CAPSIZE = 6.02426201538837

# The tolerances. Matrices: 1e-12 relative (the printed 14-15 digits are good to ~2e-14 of each
# entry: M22 = 0.29784188199686 differs from the recomputation by 1.5e-14 relative, its last
# printed place; the derivation's complex-step linearisation is exact to ~1e-15).
# Eigenvalues and speeds: 1e-10 (the table has 14 decimals; BENCHMARKS.md: a few printed digits
# differ from a 40-digit recomputation in the 14th-15th place, so 1e-14 would test the typing).
RTOL_MATRIX = 1e-12
TOL_EIG = 1e-10


@pytest.fixture(scope="module")
def lin():
    return linear.Linear(Params())


def _rel(a, b):
    """Entry-wise |a - b| / |b|, with the matrix's largest entry as the scale of a zero entry."""
    scale = np.where(b == 0.0, np.abs(b).max(), np.abs(b))
    return np.abs(a - b) / scale


def test_matrices_match_meijaard_a21_a23(lin):
    M, C1, K0, K2 = lin.matrices()
    worst = {}
    for name, got, pub in (("M", M, M_PUB), ("C1", C1, C1_PUB), ("K0", K0, K0_PUB), ("K2", K2, K2_PUB)):
        r = _rel(got, pub)
        worst[name] = r.max()
        assert r.max() < RTOL_MATRIX, f"{name}: {got} vs {pub} (rel {r})"
    # the structural zeros (C1 roll-roll, K2 first column) are zeros of the derivation too
    assert abs(C1[0, 0]) < 1e-13 * np.abs(C1).max() and np.abs(K2[:, 0]).max() < 1e-13 * np.abs(K2).max()
    # Meijaard's form assumes the rear wheel speed decouples from roll and steer: to rounding
    assert lin.decoupling < 1e-13
    print("worst relative error vs A21-A23:", worst)


def test_matrices_match_appendix_a_formulas(lin):
    """The independent route (benchmark.py, Appendix A coded directly) at the benchmark."""
    for got, ref in zip(lin.matrices(), benchmark.canonical_matrices(Params())):
        assert _rel(got, ref).max() < RTOL_MATRIX
    # and the Appendix A transcription itself against the printed values
    for got, pub in zip(benchmark.canonical_matrices(Params()), (M_PUB, C1_PUB, K0_PUB, K2_PUB)):
        assert _rel(got, pub).max() < RTOL_MATRIX


def _random_params(rng):
    """A parameter set inside the validated ranges that is a physical body (hard checks pass)."""
    while True:
        d = {n: rng.uniform(*TABLE[n].validated) for n in TABLE}
        try:
            return Params(**d)
        except ParamsError:
            continue


def test_matrices_match_appendix_a_at_random_parameters():
    """The validated ranges of params.TABLE are where this holds: 40 random sets."""
    rng = np.random.default_rng(20070905)
    worst = 0.0
    for _ in range(40):
        P = _random_params(rng)
        assert P.outside_validated() == []
        lin = linear.Linear(P)
        for got, ref in zip(lin.matrices(), benchmark.canonical_matrices(P)):
            worst = max(worst, (np.abs(got - ref) / np.abs(ref).max()).max())
        assert lin.decoupling < 1e-12
    # relative to each matrix's largest entry: the complex step is exact, the Appendix A
    # formulas subtract terms of the size of the largest entries, so rounding is ~1e-15
    assert worst < 1e-12, worst
    print("worst relative error at random parameters:", worst)


def test_state_matrix_matches_sympy_test_kane3(lin):
    """sympy/physics/mechanics/tests/test_kane3.py: Res (rows roll'', steer'' of x' = A x)."""
    for v in (0.0, 1.0, 3.0, 5.0):  # test_kane3 checks v = 0..5
        res = np.array([
            [9.48977444677355, -0.891197738059089 * v**2 - 0.571523173729245, -0.105522449805691 * v,
             -0.330515398992311 * v],
            [11.7194768719633, -1.97171508499972 * v**2 + 30.9087533932407, 3.67680523332152 * v,
             -3.08486552743311 * v],
        ])
        A = lin.state_matrix(v)
        # 15 significant digits printed: 1e-12 relative to each row's largest entry
        assert np.abs(A[2:, :] - res).max() < 1e-12 * np.abs(res).max()


def test_reduction_to_meijaard_form_matches_full_jacobian(lin):
    """The complex-step Jacobian of the whole compiled rhs (pitch re-solved) at speeds where no
    matrix was formed equals A(v) from M, C1, K0, K2: the form M q'' + v C1 q' + (g K0 + v^2 K2) q."""
    for v in (0.37, 3.7, 8.1):
        J = linear.jacobian(v)
        A = lin.state_matrix(v)
        # rounding of entries up to ~200 1/s^2: 1e-12 relative to the largest entry
        assert np.abs(J - A).max() < 1e-12 * np.abs(A).max()
        assert np.abs(A[2:, :]).max() > 1.0  # a real matrix, not zeros


def test_input_matrix_is_minv(lin):
    """The torques enter as Meijaard's f = (T_phi, T_delta): the rhs's response to unit torques
    at the upright state is M^-1 (from the compiled rhs, torques in the packed array)."""
    from gyrowheel.models.whipple import dynamics as dyn
    from gyrowheel.models.whipple.packed import pack

    Minv = np.linalg.inv(M_PUB)
    for k, (Tp, Td) in enumerate(((1.0, 0.0), (0.0, 1.0))):
        p = pack(Params(), T_phi=Tp, T_delta=Td)
        xd = dyn.rhs_py(0.0, dyn.upright_state(p, 4.0), p)
        got = xd[[8, 10]]  # roll and steer accelerations
        assert np.abs(got - Minv[:, k]).max() < 1e-12 * np.abs(Minv).max()
        assert abs(xd[9]) < 1e-14  # no rear wheel acceleration from roll or steer torque


def _match(computed, published):
    """Greatest |computed - published| / max(1, |published|) over a one-to-one nearest matching."""
    computed = list(computed)
    worst = 0.0
    for lam in published:
        k = int(np.argmin([abs(c - lam) for c in computed]))
        worst = max(worst, abs(computed[k] - lam) / max(1.0, abs(lam)))
        computed.pop(k)
    return worst


def test_table2_eigenvalues(lin):
    worst = _match(lin.eigenvalues(0.0), TABLE2_V0)
    assert worst < TOL_EIG
    n = 4
    for v, (wr, wi, cap, cas) in TABLE2.items():
        pub = [complex(wr, wi), complex(wr, -wi), cap, cas]
        w = _match(lin.eigenvalues(float(v)), pub)
        worst = max(worst, w)
        n += 4
        assert w < TOL_EIG, (v, lin.eigenvalues(float(v)), pub)
        # the same from the Jacobian of the full nonlinear rhs
        assert _match(np.linalg.eigvals(linear.jacobian(float(v))), pub) < TOL_EIG
    assert n == 44  # every entry of Table 2
    print("worst eigenvalue error vs Table 2:", worst)


def test_characteristic_speeds(lin):
    vb, lamb = lin.bifurcation_speed()
    vw = lin.weave_speed()
    vc = lin.capsize_speed()
    errs = {"bifurcation": abs(vb - V_BIFURCATION) / V_BIFURCATION,
            "double root": abs(lamb - LAMBDA_BIFURCATION) / LAMBDA_BIFURCATION,
            "weave": abs(vw - V_WEAVE) / V_WEAVE,
            "capsize": abs(vc - V_CAPSIZE) / V_CAPSIZE}
    print("characteristic speeds:", vb, lamb, vw, vc, errs)
    for k, e in errs.items():
        assert e < TOL_EIG, (k, e)
    # at the weave speed the weave pair is on the imaginary axis at the published frequency
    ev = lin.eigenvalues(vw)
    pair = ev[np.abs(ev.imag) > 1.0]
    assert len(pair) == 2 and np.abs(pair.real).max() < 1e-12
    assert abs(abs(pair[0].imag) - WEAVE_FREQUENCY) < TOL_EIG * WEAVE_FREQUENCY
    # self-stable between the two: every real part negative at 5 m/s, not at 4 and 7
    assert lin.eigenvalues(5.0).real.max() < 0 < min(lin.eigenvalues(4.0).real.max(), lin.eigenvalues(7.0).real.max())


def test_characteristic_speeds_from_the_characteristic_polynomial():
    """A second root finder on the Appendix A matrices (no eigenvalues): capsize where
    det(g K0 + v^2 K2) = 0, weave where the quartic's Hurwitz determinant a3 a2 a1 - a1^2 a4 - a3^2 a0
    vanishes (a pair of roots on the imaginary axis)."""
    from scipy.optimize import brentq

    P = Params()
    M, C1, K0, K2 = benchmark.canonical_matrices(P)

    def coeffs(v):
        # det(s^2 M + s v C1 + K) as a polynomial in s: the 2x2 determinant expanded
        K = P.g * K0 + v * v * K2
        C = v * C1
        a = [np.poly1d([M[i, j], C[i, j], K[i, j]]) for i in range(2) for j in range(2)]
        return (a[0] * a[3] - a[1] * a[2]).coeffs  # a4, a3, a2, a1, a0

    def hurwitz(v):
        a4, a3, a2, a1, a0 = coeffs(v)
        return a3 * a2 * a1 - a1 * a1 * a4 - a3 * a3 * a0

    vw = brentq(hurwitz, 4.0, 5.0, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    vc = brentq(lambda v: coeffs(v)[-1], 5.5, 6.5, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    assert abs(vw - V_WEAVE) < TOL_EIG * V_WEAVE
    assert abs(vc - V_CAPSIZE) < TOL_EIG * V_CAPSIZE
    lin = linear.Linear(P)
    assert abs(vw - lin.weave_speed()) < 1e-12 * vw
    assert abs(vc - lin.capsize_speed()) < 1e-12 * vc
    assert math.isfinite(vw) and math.isfinite(vc)
