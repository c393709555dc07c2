"""The compiled reference integrator: against SciPy, convergence orders, invariants, events.

Tolerances come from the measurements in docs/kane.md (bench/bench_kane.py and the numbers
quoted next to each assertion), with the headroom stated.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gyrowheel import engines, scenarios
from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.packed import pack
from gyrowheel.kane.sim import initial_state, integrate


@pytest.fixture(scope="module")
def robot():
    return scenarios.load("paper_robot")


def test_matches_scipy_dop853(robot):
    """Same algorithm as scipy's DOP853: measured max difference over 2 s at rtol = atol = 1e-12:
    2e-13 in q, 1.3e-11 rad/s in u (roundoff amplified by the 19.4 Hz nutation). Asserted 1e-10."""
    ts = np.linspace(0, 2, 2001)
    t, X, stop, stats = integrate(robot, ts, rtol=1e-12, atol=1e-12)
    p = pack(robot)
    sol = solve_ivp(lambda t, x: rhs_py(t, x, p), (0, 2), initial_state(robot), method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=ts)
    assert stop.reason == "end" and sol.success
    np.testing.assert_allclose(X, sol.y.T, rtol=0, atol=1e-10)
    assert abs(stats["nfev"] - sol.nfev) <= 0.02 * sol.nfev  # measured: 15210 vs 15209


def test_tolerance_convergence_10s(robot):
    """Max lean error over 10 s against the fixed-step 8th-order reference (h = 2.5e-4 s).

    Measured (docs/kane.md): rtol 1e-8 -> 2.6e-9 rad, rtol 1e-10 -> 2.5e-11 rad: error ~ rtol/4.
    Asserted: error <= rtol (4x headroom) and a decrease of at least 30x per 100x in rtol."""
    ts = np.linspace(0, 10, 1001)
    _, Xf, _, _ = integrate(robot, ts, method="dop853-fixed", h=2.5e-4)
    errs = {}
    for rtol in (1e-8, 1e-10):
        _, X, _, _ = integrate(robot, ts, rtol=rtol, atol=rtol * 1e-2)
        errs[rtol] = np.max(np.abs(X[:, 1] - Xf[:, 1]))
        assert errs[rtol] <= rtol
    assert errs[1e-8] / errs[1e-10] > 30


@pytest.mark.parametrize("method,hs,order", [("rk4", (4e-4, 2e-4), 4), ("dop853-fixed", (4e-3, 2e-3), 8)])
def test_fixed_step_orders(robot, method, hs, order):
    """Observed order from two steps (measured ratios: rk4 16.2 -> 4.0; dop853 278 -> 8.1)."""
    sc = robot.with_duration(1.0)
    ts = np.linspace(0, 1, 11)
    _, Xr, _, _ = integrate(sc, ts, rtol=1e-13, atol=1e-14)
    e = [np.max(np.abs(integrate(sc, ts, method=method, h=h)[1] - Xr)) for h in hs]
    observed = math.log2(e[0] / e[1])
    assert abs(observed - order) < 0.5


def test_jacobi_integral_conserved(robot):
    """No friction, T2 = 0, q7 constant: h is conserved. Measured relative drift over 10 s at
    rtol 1e-12: 2.7e-16 (goal 1e-10). Asserted 1e-13, and the rotor's T + V is *not* conserved
    (the motor holding Omega does work), which shows the check can fail."""
    tr = engines.simulate("kane", robot, {"rtol": 1e-12, "atol": 1e-12})
    h = tr["jacobi"]
    assert np.max(np.abs(h - h[0])) / abs(h[0]) < 1e-13
    E = tr["energy"]
    assert np.max(np.abs(E - E[0])) / abs(E[0]) > 1e-6
    assert abs(tr["q1"][-1]) > 1.0  # the robot really turned (measured -5.9 rad)


def test_jacobi_rate_equals_drive_power():
    """With a constant T2, dh/dt = T2 q3dot, so h(t) - h(0) = T2 (q3(t) - q3(0)) exactly.
    Measured relative residual at rtol 1e-12 over 2 s: ~1e-13; asserted 1e-10."""
    sc = scenarios.from_dict({"name": "drive", "duration": 2.0, "inputs": {"T2": 0.3}})
    tr = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    lhs = tr["jacobi"] - tr["jacobi"][0]
    rhs = 0.3 * (tr["q3"] - tr["q3"][0])
    assert np.max(np.abs(rhs)) > 1.0  # the torque really did work
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-10 * np.max(np.abs(rhs)))


@pytest.mark.parametrize("name", ["steady_turn_robot", "steady_turn_disk"])
def test_steady_turns_are_steady(name):
    """udot(0) = 0 to roundoff (measured <= 7e-15), and the motion stays on the circle: over
    10 s at rtol 1e-12, u varies by <= 9e-13 rad/s (measured). Asserted 1e-9 / 1e-10."""
    sc = scenarios.load(name)
    xd = rhs_py(0.0, initial_state(sc), pack(sc))
    np.testing.assert_allclose(xd[5:], 0.0, atol=1e-12)
    tr = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    assert np.max(np.ptp(tr.u, axis=0)) < 1e-9
    q1_rate = sc.initial.u2 / math.cos(sc.initial.q2)
    assert abs(q1_rate) > 0.1  # it is a real turn (measured -0.59 and -1.30 rad/s)
    np.testing.assert_allclose(tr["q1"], q1_rate * tr.t, rtol=0, atol=1e-8)


def test_fall_event_is_located_exactly():
    """A slow disk falls; the run stops at |q2| = fall angle (to 1e-9 rad) and says so."""
    sc = scenarios.from_dict({"name": "slow_disk", "duration": 10.0, "params": {"Rg": 0.0},
                              "initial": {"u3": 2.0}, "events": {"fall_angle_deg": 60.0}})
    tr = engines.simulate("kane", sc, {"rtol": 1e-10})
    stop = tr.stop
    assert stop.reason == "fall"
    assert 0.1 < stop.t < 10.0
    assert "fell" in stop.message
    assert tr.t[-1] == pytest.approx(stop.t, abs=0)
    assert abs(abs(tr["q2"][-1]) - math.radians(60.0)) < 1e-9
    assert np.all(np.abs(tr["q2"][:-1]) < math.radians(60.0))
    assert np.all(np.diff(tr.t) > 0)


def test_dense_output_matches_step_grid(robot):
    """Samples come from the 7th-order dense output: a coarse grid equals the fine one at the
    common times to within the tolerance (measured 3e-12 at rtol 1e-12; asserted 1e-10)."""
    fine = engines.simulate("kane", robot, {"rtol": 1e-12, "atol": 1e-12}, duration=2.0, sample=1e-3)
    coarse = engines.simulate("kane", robot, {"rtol": 1e-12, "atol": 1e-12}, duration=2.0, sample=0.25)
    idx = np.searchsorted(fine.t, coarse.t)
    np.testing.assert_allclose(coarse.t, fine.t[idx], atol=1e-12)
    np.testing.assert_allclose(coarse.q, fine.q[idx], rtol=0, atol=1e-10)


def test_tilt_input_is_followed():
    """q7(t) in the output is the integral of T1eq; a tilting gyro torques the robot."""
    sc = scenarios.from_dict({"name": "tilt", "duration": 2.0,
                              "inputs": {"T1eq": {"type": "ramp", "t0": 0.5, "t1": 1.5, "start": 0.0, "end": 0.2}}})
    tr = engines.simulate("kane", sc, {"rtol": 1e-10})
    t = tr.t
    expect = np.where(t < 0.5, 0.0, np.where(t < 1.5, 0.1 * (t - 0.5) ** 2, 0.1 + 0.2 * (t - 1.5)))
    np.testing.assert_allclose(tr["q7"], expect, atol=1e-14)
    still = engines.simulate("kane", scenarios.load("paper_robot"), {"rtol": 1e-10}, duration=2.0)
    assert np.max(np.abs(tr["q2"] - still["q2"])) > 1e-3  # the tilt changed the motion
