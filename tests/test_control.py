"""The controller interface (model/control.py) and the LQR design (model/lqr.py).

One controller object, its ticks and held inputs, in every engine: a controller replaying a
prescribed signal reproduces the open-loop run; noise is seeded and reset; a delay shifts the
applied inputs by whole ticks; limits cut and are recorded. The design: the sampled plant, the
controllability facts of docs/control.md, and stable closed loops.
"""

import math

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines, scenarios
from gyrowheel.models.gyrover import DEFAULTS, STATE_NAMES
from gyrowheel.models.gyrover.control import SAT_Q7, SAT_T1EQ, SAT_T2, Controller, Limits, Noise, Replay
from gyrowheel.models.gyrover.linear import linearise, operating_point as lin_op
from gyrowheel.models.gyrover.lqr import controllability, design, operating_point, plant, steady_lean_for_radius, zoh
from gyrowheel.signals import Signal

ENGINES = ["kane", "pinocchio", "exudyn", "mujoco", "pybullet"]
# T1eq constant, T2 jumps at 0.25 s (a tick of the 100 Hz controller): a prescribed signal that a
# zero-order hold at the ticks represents exactly
OPEN = {"name": "prescribed", "duration": 0.4, "initial": {"q2_deg": 15.0, "u3": 10.0},
        "inputs": {"T1eq": 0.05, "T2": {"type": "step", "t0": 0.25, "before": 0.0, "after": 0.3, "rise": 0.0}}}


# PyBullet alone differs after the jump, by 1.7e-5 rad in q and 8.5e-4 rad/s in u (measured, with
# or without the tilt moving): its open-loop run of a non-constant T2 takes one Bullet step per
# call and sets T2 before each, a held input goes through its substepped path; with constant
# inputs both paths agree to 1e-9 (tests/test_engine_contract.py). Bound: the measurement x 3.
TOL = {"pybullet": (5e-5, 2.5e-3)}


@pytest.mark.parametrize("name", ENGINES)
def test_replaying_a_prescribed_signal_reproduces_the_open_loop_run(name):
    """Closed loop with Replay (the scenario's own signals sampled at 100 Hz ticks) = open loop.

    Measured max differences (q and u): kane 0 (rtol 1e-12 both ways, the hold breaks its step
    at the same jump the open-loop run breaks), the fixed-step engines 0 (same steps, same
    inputs); the bound is the engine contract's 1e-9 (tests/test_engine_contract.py)."""
    spec = require_engine(name)
    sc = scenarios.from_dict(OPEN)
    settings = {"rtol": 1e-12, "atol": 1e-12} if name in ("kane", "pinocchio") else None
    open_loop = engines.simulate(name, sc, settings)
    ctl = Controller(Replay(sc.inputs.T1eq, sc.inputs.T2), 100.0)
    closed = engines.simulate(name, sc, settings, controller=ctl)
    assert ctl.log["t"].size == 40 and closed.stop.reason == open_loop.stop.reason == "end"
    tol_q, tol_u = TOL.get(name, (1e-9, 1e-9))
    np.testing.assert_allclose(closed.q, open_loop.q, rtol=0, atol=tol_q)
    np.testing.assert_allclose(closed.u, open_loop.u, rtol=0, atol=tol_u)
    # the inputs really acted: T2 drove the wheel, the tilt moved, and the held columns say so
    assert closed["u3"][-1] - closed["u3"][200] > 0.1 and abs(closed["q7"][-1] - 0.05 * 0.4) < 1e-6
    assert closed["ctrl_T2"][100] == 0.0 and closed["ctrl_T2"][-1] == 0.3
    assert spec.name == name


def test_noise_is_seeded_and_reset_gives_the_same_ticks():
    x = np.zeros(9)
    std = tuple(0.01 * (i + 1) for i in range(9))
    seen = []

    class Echo:  # the law returns the measured lean as the tilt rate
        def __call__(self, t, y, dt):
            seen.append(y.copy())
            return (y[1], y[8]), math.nan, math.nan

    c = Controller(Echo(), 100.0, noise=Noise(std, seed=7))
    a = [c(k / 100.0, x) for k in range(50)]
    c.reset()
    b = [c(k / 100.0, x) for k in range(50)]
    assert a == b and len(set(a)) == 50  # reproducible, and it is noise
    d = Controller(Echo(), 100.0, noise=Noise(std, seed=8))
    assert [d(k / 100.0, x) for k in range(50)] != a
    ys = np.array(seen[:50])
    np.testing.assert_allclose(ys.std(axis=0), std, rtol=0.35)  # 50 samples: ~20 % spread


def test_delay_applies_the_command_whole_ticks_later():
    class Count:
        def __call__(self, t, y, dt):
            return (float(round(t * 100)), -float(round(t * 100))), math.nan, math.nan

    c = Controller(Count(), 100.0, delay_ticks=2)
    out = [c(k / 100.0, np.zeros(9)) for k in range(6)]
    assert out == [(0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (1.0, -1.0), (2.0, -2.0), (3.0, -3.0)]
    # the log's command is what reaches the actuator at that tick (before the limits)
    np.testing.assert_array_equal(c.log["T1eq_cmd"], [0, 0, 0, 1, 2, 3])


def test_limits_cut_and_are_recorded():
    class Big:
        def __call__(self, t, y, dt):
            return (10.0, -5.0), math.nan, math.nan

    c = Controller(Big(), 100.0, Limits(q7_max=math.radians(10), T1eq_max=2.0, T2_max=1.0))
    x = np.zeros(9)
    assert c(0.0, x) == (2.0, -1.0)
    assert int(c.log["saturated"][-1]) == SAT_T1EQ | SAT_T2
    x[5] = math.radians(10) - 0.005  # 5 mrad from the tilt limit: at most 0.5 rad/s for 10 ms
    T1, _ = c(0.01, x)
    assert T1 == pytest.approx(0.5, abs=1e-12) and int(c.log["saturated"][-1]) & SAT_Q7
    x[5] = math.radians(10)
    assert c(0.02, x)[0] == 0.0


def test_q7_limit_holds_in_a_run_and_saturation_time_is_recorded():
    """The heading change with |q7| <= 20 deg: the tilt stays inside, the cut is recorded."""
    sc = scenarios.load("ctrl_heading90").with_duration(2.0)
    spec = sc.controller
    from dataclasses import replace

    spec = replace(spec, limits=Limits(math.radians(20.0), 5.0, 2.0))
    tr = engines.simulate("kane", sc, controller=spec.build())
    assert np.max(np.abs(tr["q7"])) <= math.radians(20.0) + 1e-12
    assert np.max(np.abs(tr["q7"])) > math.radians(19.9)  # it did run into the limit
    assert np.any(tr["saturated"].astype(int) & SAT_Q7)


def test_zoh_is_the_exact_sampled_plant():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    Ad, Bd = zoh(A, B, 0.1)
    np.testing.assert_allclose(Ad, [[1, 0.1], [0, 1]], atol=1e-15)
    np.testing.assert_allclose(Bd, [[0.005], [0.1]], atol=1e-15)


@pytest.mark.parametrize("u3", [0.0, 2.0, 10.0, 20.0])
def test_upright_tilt_invariant_makes_lean_tilt_and_turn_rate_uncontrollable(u3):
    """Upright rolling: w = (a, b, 0, 1, 0) with a = A[u2,u1], b = -B[u2,T1eq] annihilates
    [A, B] on (q2, q7, u1, u2, u3): u2 + a q2 + b q7 is invariant (docs/control.md)."""
    A9, B9 = linearise(DEFAULTS, lin_op(DEFAULTS, "upright", 0.0, 0.0, u3, 1500.0), 0.0, 1500.0, tilt_state=True)
    idx = [STATE_NAMES.index(n) for n in ("q2", "q7", "u1", "u2", "u3")]
    A, B = A9[np.ix_(idx, idx)], B9[idx]
    a, b = A[3, 2], -B[3, 0]
    w = np.array([a, b, 0.0, 1.0, 0.0])
    assert abs(a) > 100 and abs(b) > 100  # the gyroscopic terms are there
    np.testing.assert_allclose(w @ A, 0, atol=1e-9 * abs(a))
    np.testing.assert_allclose(w @ B, 0, atol=1e-9 * abs(a))
    c = controllability(A, B)
    assert not c["controllable"] and c["rank_deficit"] == 1
    # without q7 (the design states) it is controllable at every wheel rate
    op = operating_point(DEFAULTS, 1500.0, u3)
    for task in ("balance", "heading"):
        assert controllability(*plant(DEFAULTS, op, task)[:2])["controllable"], task


def test_the_path_is_not_controllable_standing_still():
    op = operating_point(DEFAULTS, 1500.0, 0.0)
    c = controllability(*plant(DEFAULTS, op, "path")[:2])
    assert not c["controllable"] and c["rank_deficit"] == 1  # de/dt = V psi with V = 0
    with pytest.raises(ValueError, match="not controllable at u3 = 0"):
        design(DEFAULTS, op, "path", {"e": 1.0}, {"T1eq": 1.0, "T2": 1.0}, 0.005)


def test_steady_lean_for_radius_is_a_steady_turn_of_that_radius():
    for turn in ("left", "right"):
        op = operating_point(DEFAULTS, 1500.0, 10.0, radius=3.0, turn=turn)
        V = DEFAULTS.Rw * (op.u3 - op.u2 * math.tan(op.q2))
        q1dot = op.u2 / math.cos(op.q2)
        assert V / q1dot == pytest.approx(3.0 if turn == "left" else -3.0, rel=1e-10)
    assert steady_lean_for_radius(DEFAULTS, 3.0, 10.0, 1500.0) == pytest.approx(-math.radians(16.7375), abs=1e-6)


@pytest.mark.parametrize("name", ["ctrl_balance", "ctrl_heading90", "ctrl_circle3m", "ctrl_circle3m_noise_delay"])
def test_builtin_designs_are_stable_in_the_sampled_model(name):
    for d in scenarios.load(name).controller.designs:
        assert d.closed_loop_radius < 1.0 - 1e-4, (name, d.closed_loop_radius)
        assert np.all(np.isfinite(d.K)) and np.max(np.abs(d.K)) > 0
