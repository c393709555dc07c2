"""models/whipple/kinematics.py against central differences of the geometry along a reference
run: the velocities an engine starts from are the model's. Differences at h = 1e-5 s on the
dense samples have an O(h^2) error of ~1e-9 m/s here; the tolerance 1e-6 leaves room for the
run's own interpolation (samples every 1e-5 s from the 7th-order dense output)."""

import numpy as np
import pytest

import gyrowheel as g
from gyrowheel.models.whipple.geometry import bodies
from gyrowheel.models.whipple.kinematics import point_velocity, velocities


@pytest.fixture(scope="module")
def run():
    sc = g.load_scenario("whipple_large", duration=0.3)
    return sc, g.reference(sc, sample=1e-5)


def test_velocities_are_the_time_derivatives_of_the_geometry(run):
    sc, tr = run
    p = sc.params
    cols = list(tr.coordinates) + list(tr.speeds)
    X = np.column_stack([tr[c] for c in cols])
    h = tr.t[1] - tr.t[0]
    checked = 0
    for i in (5_000, 15_000, 28_000):
        v = velocities(X[i], p)
        b0, b1 = bodies(X[i - 1], p), bodies(X[i + 1], p)
        for key, vk in (("C_R", "v_CR"), ("C_F", "v_CF"), ("S_ground", "v_S"), ("P_R", "v_PR")):
            fd = (b1[key] - b0[key]) / (2 * h)
            np.testing.assert_allclose(v[vk], fd, rtol=0, atol=1e-6, err_msg=key)
        # angular velocities: dR/dt = [w]x R
        for R, w in (("R_B", "w_B"), ("R_H", "w_H"), ("R_wR", "w_R"), ("R_wF", "w_F")):
            dR = (b1[R] - b0[R]) / (2 * h)
            W = dR @ v[R].T
            np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], v[w], rtol=0, atol=1e-6, err_msg=R)
        checked += 1
        assert np.linalg.norm(v["v_CR"]) > 1.0  # the bicycle really moves (5 m/s)
    assert checked == 3


def test_both_contact_points_of_the_wheels_are_at_rest(run):
    """Rolling without slip: the wheel material at each contact has no velocity."""
    sc, tr = run
    cols = list(tr.coordinates) + list(tr.speeds)
    row = np.array([tr[c][20_000] for c in cols])
    v = velocities(row, sc.params)
    np.testing.assert_allclose(point_velocity(v, "R", v["P_R"]), 0.0, atol=1e-12)
    np.testing.assert_allclose(point_velocity(v, "F", v["P_F"]), 0.0, atol=1e-9)
