"""The scenario's [controller] table (models/gyrover/controller.py): validation like the rest of the
schema (one line naming the key, exit 2 at the CLI), the built-in controlled scenarios, their
goals in the reference, and the closed-loop metrics (harness/closed_loop.py)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from gyrowheel import engines, scenarios
from gyrowheel.harness.closed_loop import metrics, versus
from gyrowheel.scenarios import ScenarioError

BUILTINS = ["ctrl_balance", "ctrl_heading90", "ctrl_circle3m", "ctrl_circle3m_mass_plus",
            "ctrl_circle3m_mass_minus", "ctrl_circle3m_noise_delay"]


def _sc(ctrl: dict, **initial):
    return {"name": "c", "duration": 1.0, "initial": {"q2_deg": 5.0, "u3": 10.0, **initial}, "controller": ctrl}


@pytest.mark.parametrize("ctrl,key", [
    ({"type": "balance", "gain": 1.0}, "controller.gain"),
    ({"type": "wobble"}, "controller.type"),
    ({"type": "balance", "rate_hz": -5.0}, "controller.rate_hz"),
    ({"type": "balance", "rate_hz": "fast"}, "controller.rate_hz"),
    ({"type": "balance", "u3": float("nan")}, "controller.u3"),
    ({"type": "balance", "delay_ticks": 1.5}, "controller.delay_ticks"),
    ({"type": "balance", "heading_deg": 90.0}, "controller.heading_deg"),
    ({"type": "heading", "path": {"type": "line"}}, "controller.path"),
    ({"type": "path"}, "controller.path"),
    ({"type": "path", "path": {"type": "spiral"}}, "controller.path.type"),
    ({"type": "path", "path": {"type": "circle"}}, "controller.path.radius"),
    ({"type": "path", "path": {"type": "circle", "radius": -3.0}}, "controller.path.radius"),
    ({"type": "path", "path": {"type": "circle", "radius": 3.0, "turn": "up"}}, "controller.path.turn"),
    ({"type": "path", "path": {"type": "line", "slope": 1.0}}, "controller.path.slope"),
    ({"type": "balance", "limits": {"q7_max_deg": 0.0}}, "controller.limits.q7_max_deg"),
    ({"type": "balance", "limits": {"T3_max": 1.0}}, "controller.limits.T3_max"),
    ({"type": "balance", "noise": {"q2_deg": -1.0}}, "controller.noise.q2_deg"),
    ({"type": "balance", "noise": {"seed": -1}}, "controller.noise.seed"),
    ({"type": "balance", "bryson": {"e": 1.0}}, "controller.bryson.e"),
    ({"type": "balance", "bryson": {"q2_deg": 0.0}}, "controller.bryson.q2_deg"),
    ({"type": "balance", "gains": [[1.0, 2.0]]}, "controller.gains"),
    ({"type": "balance", "design_mass_scale": 0.0}, "controller.design_mass_scale"),
    ({"type": "balance", "schedule_u3": []}, "controller.schedule_u3"),
    ({"type": "balance", "lean_deg": 75.0}, "controller.lean_deg"),
    ({"type": "path", "u3": 0.0, "path": {"type": "line"}}, "controller.u3"),  # not controllable
    ("balance", "controller"),
])
def test_bad_controller_tables_name_the_key(ctrl, key):
    with pytest.raises(ScenarioError) as e:
        scenarios.from_dict(_sc(ctrl))
    msg = str(e.value)
    assert "\n" not in msg and f"{key}:" in msg, msg


def test_path_standing_still_says_why():
    with pytest.raises(ScenarioError, match="controller.u3: the path model is not controllable at u3 = 0"):
        scenarios.from_dict(_sc({"type": "path", "u3": 0.0, "path": {"type": "line"}}))
    with pytest.raises(ScenarioError, match="controller.u3: no target motion .* no steady turn of radius 3 m"):
        scenarios.from_dict(_sc({"type": "path", "u3": 0.0, "path": {"type": "circle", "radius": 3.0}}))


def test_cli_bad_controller_exits_2_with_one_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\nduration = 1.0\n[controller]\ntype = "balance"\nrate_hz = 0.0\n')
    out = tmp_path / "o.csv"
    r = subprocess.run([sys.executable, "-m", "gyrowheel", "simulate", "--engine", "kane", "--scenario", str(f),
                        "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "controller.rate_hz" in lines[0], r.stderr
    assert not out.exists()


@pytest.mark.parametrize("name", BUILTINS)
def test_builtins_load_and_round_trip(name):
    sc = scenarios.load(name)
    assert sc.controller is not None and sc.controller.designs
    again = scenarios.from_dict(sc.to_dict(), source="round trip")
    for a, b in zip(sc.controller.designs, again.controller.designs):
        np.testing.assert_array_equal(a.K, b.K)
    assert sc.to_dict()["controller"]["type"] == sc.controller.type


def test_explicit_gains_and_a_wheel_rate_schedule():
    sc = scenarios.load("ctrl_balance")
    K = sc.controller.designs[0].K
    given = scenarios.from_dict(_sc({"type": "balance", "u3": 10.0, "gains": K.tolist()}))
    np.testing.assert_array_equal(given.controller.designs[0].K, K)
    sch = scenarios.from_dict(_sc({"type": "balance", "u3": 10.0, "schedule_u3": [5.0, 15.0]}))
    law = sch.controller.build().law
    K5, K15 = (d.K for d in sch.controller.designs)
    np.testing.assert_allclose(law.gains(10.0)[0], 0.5 * (K5 + K15))
    np.testing.assert_array_equal(law.gains(2.0)[0], K5)  # held outside the schedule
    assert np.max(np.abs(K5 - K15)) > 0.01 * np.max(np.abs(K5))  # the gains do depend on u3
    # the errors are taken from the target motion (u3 = 10), not from a scheduled design's
    sc = scenarios.from_dict({**_sc({"type": "balance", "u3": 10.0, "schedule_u3": [5.0, 15.0]}, u3=8.0),
                              "duration": 3.0})
    tr = engines.simulate("kane", sc)
    assert abs(tr["u3"][-1] - 10.0) < 0.05 and abs(tr["u3"][0] - 8.0) < 1e-12
    assert np.max(np.abs(np.degrees(tr["q2"][tr.t >= 2.0]))) < 0.5


def test_a_passed_controller_wins_over_the_scenarios():
    sc = scenarios.load("ctrl_balance").with_duration(0.1)
    from gyrowheel.models.gyrover.control import Controller, Replay

    c = Controller(Replay(lambda t: 0.0, lambda t: 0.0), 100.0)
    tr = engines.simulate("kane", sc, controller=c)
    assert np.all(tr["ctrl_T1eq"] == 0.0) and "controller" not in tr.meta


# The goals in the reference (kane, rtol 1e-10). Measured (bench/closed_loop_bench.py,
# docs/control.md): balance max |q2| after 2 s 0 (nominal; 0.046 deg with noise and delay),
# heading settles in 1.88 s (1.79 to 1.97 s with the mass mismatch), circle cross-track RMS
# 1.5e-3 m (+10 % design mass), 1.7e-3 m (-10 %), 9.7e-5 m (noise and delay). The asserted
# bounds are the goals themselves.
def test_balance_goal_in_the_reference():
    tr = engines.simulate("kane", scenarios.load("ctrl_balance"), {"rtol": 1e-10, "atol": 1e-10})
    m = metrics(tr)
    assert tr.stop.reason == "end" and m["max_lean_after_2s_deg"] < 0.5 and m["settle_lean_s"] < 2.0
    assert abs(tr["q2"][0]) == pytest.approx(math.radians(10.0))  # it really started leaning
    assert m["effort_T1eq_rms"] > 0.1 and m["saturated_s"] == 0.0


def test_heading_goal_in_the_reference():
    tr = engines.simulate("kane", scenarios.load("ctrl_heading90"), {"rtol": 1e-10, "atol": 1e-10})
    m = metrics(tr)
    assert tr.stop.reason == "end" and m["settle_heading_s"] < 3.0 and m["overshoot_pct"] < 2.0
    assert abs(math.degrees(tr["q1"][-1]) - 90.0) < 1.8 and m["max_lean_deg"] > 10.0  # it turned by leaning


@pytest.mark.parametrize("name", ["ctrl_circle3m_mass_plus", "ctrl_circle3m_noise_delay"])
def test_circle_goal_in_the_reference(name):
    tr = engines.simulate("kane", scenarios.load(name), {"rtol": 1e-10, "atol": 1e-10}, sample=5e-3)
    m = metrics(tr)
    assert tr.stop.reason == "end" and tr.t[-1] == 20.0
    assert m["xtrack_rms_m"] < 0.02 and m["xtrack_max_m"] < 0.05
    assert m["xtrack_max_m"] > 1e-5  # something to correct: mismatch or noise moved it off the path
    assert abs(tr["q1"][-1] - tr["q1"][0]) > 0.9 * 20.0 * 1.7 / 3.0  # about 1.8 laps


def test_closed_loop_metrics_on_a_known_trajectory():
    from gyrowheel.trajectory import Trajectory

    t = np.linspace(0.0, 5.0, 5001)
    q = np.zeros((t.size, 6))
    q[:, 0] = np.radians(90.0) * (1 - np.exp(-t / 0.5))  # heading: 2 % band reached at 0.5 ln 50 s
    u = np.zeros((t.size, 3))
    tr = Trajectory(t=t, q=q, u=u, extra={"ctrl_T1eq": np.ones_like(t), "ctrl_T2": np.zeros_like(t),
                                          "saturated": (t < 1.0).astype(float)},
                    meta={"controller": {"type": "heading"}, "scenario": {"controller": {"heading_deg": 90.0}},
                          "stop": {"reason": "end", "t": 5.0}})
    m = metrics(tr)
    assert m["settle_heading_s"] == pytest.approx(0.5 * math.log(50.0), abs=2e-3)
    assert m["overshoot_pct"] == 0.0 and m["effort_T1eq_rms"] == pytest.approx(1.0)
    assert m["saturated_s"] == pytest.approx(1.0, abs=2e-3)
    q2 = q.copy()
    q2[:, 1] = np.radians(0.1)
    v = versus(Trajectory(t=t, q=q2, u=u, meta=tr.meta), tr, horizon=2.0)
    assert v["d_lean_max_deg"] == pytest.approx(0.1) and v["horizon_s"] == pytest.approx(2.0)


def test_compare_section_and_report_blocks_from_stored_runs(tmp_path):
    """compare.md's and the report's closed-loop parts come from trajectories alone: tables with
    the cross-track error and the difference to the reference, two plots; nothing for open loop."""
    from gyrowheel.harness.closed_loop import compare_metrics, compare_section, report_blocks
    from gyrowheel.trajectory import Trajectory

    sc = scenarios.load("ctrl_circle3m_mass_plus").with_duration(0.3)
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("kane", sc)
    tr.write_csv(tmp_path / "kane.csv")
    tr = Trajectory.read_csv(tmp_path / "kane.csv")  # what a report reads
    m = compare_metrics(tr, ref)
    assert m["cl_xtrack_max_m"] > 0 and 0 <= m["cl_d_path_max_m"] < 1e-8
    md = compare_section(ref, {"kane": tr}, tmp_path / "plots", sc.name)
    assert "## Closed loop" in md and "xtrack_rms_m" in md and "d_lean_max_deg" in md
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [f"{sc.name}_closed_loop.png", f"{sc.name}_floor.png"]
    blocks = report_blocks(ref, {"kane": tr}, tmp_path / "figs", tmp_path)
    assert [b[0] for b in blocks] == ["h", "p", "md", "img", "img"]
    open_loop = engines.simulate("kane", scenarios.load("paper_robot"), duration=0.1)
    assert compare_metrics(open_loop, open_loop) == {} and compare_section(open_loop, {}, tmp_path, "x") == ""
