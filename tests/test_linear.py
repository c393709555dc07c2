"""The exact linearisation (model/linear.py, the generated equations.jacobian) against central
differences of the compiled right-hand side, and the structure of its spectrum."""

import math

import numpy as np
import pytest

from gyrowheel.models.gyrover import DEFAULTS, STATE_NAMES
from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.linear import (RHS_STATE, linearise, operating_point, pair_square, reduced,
                                    spectrum)
from gyrowheel.models.gyrover.packed import hold_inputs, pack_free

# asymmetric states (not steady motions): every entry of the Jacobian is exercised
STATES = [
    (DEFAULTS, [0.3, math.radians(20), 0.1, 0.2, -0.3, 0.4, -0.7, 15.0], 0.2, 1500.0, 0.05, 0.3),
    (DEFAULTS.replace(Rw=0.25, Mp=3.0, Rg=0.07), [-1.1, -0.6, 2.0, 0.0, 0.0, -2.0, 1.3, -4.0], -0.4, -800.0, -0.2, -0.1),
    (DEFAULTS.replace(Rg=0.0), [2.0, 1.2, 0.0, 1.0, 1.0, 0.5, 3.0, 2.0], 0.0, 0.0, 0.0, 0.0),
]


def _fd(params, x, q7, Om, T1eq, T2, h=1e-6):
    """Central differences of rhs in the state (8), q7 and the inputs; held inputs (q7dd = 0)."""
    def f(xx, q7_, T1_, T2_):
        p = pack_free(params, Om, q7_)
        hold_inputs(p, 0.0, q7_, T1_, T2_)
        return rhs_py(0.0, xx, p)

    J = np.zeros((8, 11))
    for k in range(8):
        hk = h * max(1.0, abs(x[k]))
        xp, xm = np.array(x, float), np.array(x, float)
        xp[k] += hk
        xm[k] -= hk
        J[:, k] = (f(xp, q7, T1eq, T2) - f(xm, q7, T1eq, T2)) / (2 * hk)
    for j, (dq7, d1, d2) in enumerate([(h, 0, 0), (0, h, 0), (0, 0, h)]):
        J[:, 8 + j] = (f(np.array(x, float), q7 + dq7, T1eq + d1, T2 + d2)
                       - f(np.array(x, float), q7 - dq7, T1eq - d1, T2 - d2)) / (2 * h)
    return J


@pytest.mark.parametrize("case", range(len(STATES)))
def test_jacobian_matches_central_differences(case):
    """A, B and the q7 column against central differences (step 1e-6, relative); measured
    agreement 3.4e-11 of the largest entry over these three states (the differences' own
    truncation and rounding error), so the bound is 1e-9."""
    params, x, q7, Om, T1eq, T2 = STATES[case]
    A, B = linearise(params, x, q7, Om, T1eq=T1eq, T2=T2)
    A9, B9 = linearise(params, x, q7, Om, T1eq=T1eq, T2=T2, tilt_state=True)
    J = _fd(params, x, q7, Om, T1eq, T2)
    scale = np.max(np.abs(J))
    assert scale > 1.0  # something non-trivial was differentiated
    np.testing.assert_allclose(A, J[:, :8], atol=1e-9 * scale, rtol=0)
    np.testing.assert_allclose(B, J[:, 9:11], atol=1e-9 * scale, rtol=0)
    # the 9-state layout: q7 at STATE_NAMES' index 5, q7dot = T1eq
    i9 = [STATE_NAMES.index(n) for n in RHS_STATE]
    np.testing.assert_array_equal(A9[np.ix_(i9, i9)], A)
    np.testing.assert_array_equal(B9[i9], B)
    np.testing.assert_allclose(A9[i9, 5], J[:, 8], atol=1e-9 * scale, rtol=0)
    assert np.all(A9[5] == 0) and tuple(B9[5]) == (1.0, 0.0)
    # q3, q4, q5 appear nowhere; q1 only in q4dot, q5dot
    assert np.all(A[:, 2:5] == 0)
    assert np.all(A[[0, 1, 2, 5, 6, 7], 0] == 0) and np.any(A[3:5, 0] != 0)


@pytest.mark.parametrize("params,q2_deg,u3,Om", [(DEFAULTS, 20.0, 15.0, 1500.0), (DEFAULTS, -35.0, 4.0, 300.0),
                                                 (DEFAULTS.replace(Rg=0.0), 20.0, 15.0, 0.0),
                                                 (DEFAULTS.replace(Rg=0.0), 60.0, 2.0, 0.0)])
def test_spectrum_of_steady_turns(params, q2_deg, u3, Om):
    """About a steady turn: four ignorable zeros, two steady-family zeros (the reduced block
    has rank 2), and the pair from the trace formula, which numpy's eigenvalues confirm (to
    1e-9 of the pair's modulus: the eigen-solver's error on the zero block)."""
    x0 = operating_point(params, "steady", math.radians(q2_deg), 0.0, u3, Om)
    p = pack_free(params, Om, 0.0)
    assert np.max(np.abs(rhs_py(0.0, x0, p)[5:])) < 1e-12  # a steady motion: udot = 0
    A, _ = linearise(params, x0, 0.0, Om)
    modes = spectrum(A)
    assert [m.kind for m in modes[:6]] == ["zero: ignorable"] * 4 + ["zero: steady family"] * 2
    pair = np.array([m.eig for m in modes[6:]])
    assert abs(pair[0]) > 1.0
    assert np.linalg.matrix_rank(reduced(A), tol=1e-9 * np.abs(reduced(A)).max()) == 2
    ev = np.linalg.eigvals(A)
    big = sorted(ev[np.abs(ev) > 1e-6 * abs(pair[0])], key=lambda z: z.imag)
    np.testing.assert_allclose(sorted(pair, key=lambda z: z.imag), big, rtol=1e-9)
    assert np.sum(np.abs(ev) <= 1e-6 * abs(pair[0])) == 6
    assert math.isclose(pair_square(A), (pair[0] ** 2).real, rel_tol=1e-12)


def test_upright_operating_point_and_bad_inputs():
    x0 = operating_point(DEFAULTS, "upright", 0.7, 0.0, 9.0, 1500.0)
    assert x0.tolist() == [0, 0, 0, 0, 0, 0, 0, 9.0]
    with pytest.raises(ValueError, match="about"):
        operating_point(DEFAULTS, "sideways", 0.0, 0.0, 9.0, 1500.0)
    with pytest.raises(ValueError, match="8 values"):
        linearise(DEFAULTS, [0.0] * 9)
