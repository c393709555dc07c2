"""The bicycle on the model axis: its scenarios, the reference through the run loop (simulate),
its events, compare and report, with the published linear numbers as the anchor of what the
nonlinear runs show (Meijaard et al. 2007, Table 2; numbers as in test_whipple_linear.py)."""

import math

import numpy as np
import pytest

from gyrowheel import engines, models, scenarios
from gyrowheel.cli import main

TIGHT = {"rtol": 1e-12, "atol": 1e-12}


def test_registered_with_its_scenarios():
    assert "whipple" in models.names()
    spec = models.get("whipple")
    assert spec.state[:8] == ("x", "y", "yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel")
    assert spec.role("lean") == "roll" and spec.role("heading") == "yaw"
    names = scenarios.builtin_names("whipple")
    assert set(names) == {"whipple_benchmark", "whipple_weave", "whipple_capsize", "whipple_large"}
    sc = scenarios.load("whipple_benchmark")
    assert sc.model == "whipple" and sc.initial.v == 5.0 and sc.params.lam == pytest.approx(math.pi / 10)
    assert scenarios.from_dict(sc.to_dict(), source="builtin") == sc


def test_scenario_keys_are_the_bicycles():
    with pytest.raises(scenarios.ScenarioError, match=r"initial\.q2: unknown key; known: v, roll, steer"):
        scenarios.from_dict({"model": "whipple", "name": "x", "duration": 1.0, "initial": {"q2": 0.1}})
    with pytest.raises(scenarios.ScenarioError, match=r"params\.Rw: unknown key; known: w, c, lam"):
        scenarios.from_dict({"model": "whipple", "name": "x", "duration": 1.0, "params": {"Rw": 0.1}})
    with pytest.raises(scenarios.ScenarioError, match=r"initial\.roll: \|roll\| 70 deg is already past"):
        scenarios.from_dict({"model": "whipple", "name": "x", "duration": 1.0, "initial": {"roll_deg": 70.0}})
    sc = scenarios.from_dict({"model": "whipple", "name": "x", "duration": 1.0, "initial": {"v": 50.0}})
    with pytest.raises(ValueError, match=r"initial\.v = 50 m/s is outside the validated range"):
        sc.check_limits()


def test_benchmark_run_decays_conserves_energy_and_keeps_the_constraints():
    """10 s at 5 m/s (between the weave and capsize speeds): the weave decays; the energy is
    conserved to 1e-12 (measured 8e-14 at rtol 1e-12); the contact constraint and the front
    contact's velocity stay at rounding (dynamics.residuals)."""
    from gyrowheel.models.whipple import pack, residuals

    sc = scenarios.load("whipple_benchmark")
    tr = engines.simulate("kane", sc, TIGHT)
    assert tr.stop.reason == "end" and tr.meta["model"] == "whipple"
    assert tr["v"][0] == pytest.approx(5.0, rel=1e-15)
    roll = tr["roll"]
    first, last = np.abs(roll[tr.t <= 2]).max(), np.abs(roll[tr.t >= 8]).max()
    assert first > 0.05 and last < 0.05 * first  # it swung, and the weave (decay -0.775 1/s) died out
    E = tr["energy"]
    np.testing.assert_allclose(E, E[0], rtol=1e-12, atol=0)
    p = pack(sc.params)
    out = np.empty(5)
    worst = np.zeros(5)
    for i in range(0, len(tr), 50):
        residuals(np.concatenate([tr.q[i], tr.u[i]]), p, out)
        worst = np.maximum(worst, np.abs(out))
    assert worst[1] < 1e-14 and worst[2:].max() < 1e-12, worst  # solved pitch (m), front contact velocity (m/s)


def test_weave_grows_below_the_weave_speed_and_capsize_leans_above_the_capsize_speed():
    """At 4 m/s (< 4.29) the weave grows (linear rate +0.413 1/s); at 8 m/s (> 6.02) the weave
    dies and the capsize root (+0.143 1/s) leans the bicycle over slowly."""
    w = engines.simulate("kane", scenarios.load("whipple_weave"), TIGHT)
    r = np.abs(w["roll"])
    assert r[w.t >= 8].max() > 5 * r[w.t <= 2].max()  # the built-in's weave visibly grows (and then saturates)
    # in the linear regime (a 1e-4 rad/s kick) the peaks grow at the weave eigenvalue's real part and
    # come every half period: Meijaard's linearisation at 4 m/s, 0.41325332 +- 3.07910819i (linear.py);
    # measured 0.41359 (8e-4 rel: the decaying capsize and castor modes left in the peaks) and 1.02014 s
    sc = scenarios.load("whipple_weave")
    d = sc.to_dict()
    d["initial"]["roll_rate"] = 1e-4
    w = engines.simulate("kane", scenarios.from_dict(d), {"rtol": 1e-12, "atol": 1e-14})
    roll, t = w["roll"], w.t
    k = np.flatnonzero((np.abs(roll[1:-1]) > np.abs(roll[:-2])) & (np.abs(roll[1:-1]) >= np.abs(roll[2:]))) + 1
    k = k[t[k] >= 2.0]
    growth = np.polyfit(t[k], np.log(np.abs(roll[k])), 1)[0]
    assert growth == pytest.approx(0.41325332, rel=5e-3)
    assert np.diff(t[k]).mean() == pytest.approx(math.pi / 3.07910819, rel=1e-3)
    c = engines.simulate("kane", scenarios.load("whipple_capsize"), TIGHT)
    roll = c["roll"]
    tail = roll[c.t >= 6]
    assert np.all(np.diff(np.abs(tail)) > 0)  # a monotonic lean in the last 4 s: the capsize mode
    rate = np.polyfit(c.t[c.t >= 6], np.log(np.abs(tail)), 1)[0]
    assert rate == pytest.approx(0.1432788, rel=0.05)  # the capsize eigenvalue at 8 m/s (linear.eigenvalues)


def test_a_falling_bicycle_stops_at_the_event():
    sc = scenarios.from_dict({"model": "whipple", "name": "falls", "duration": 10.0,
                              "initial": {"v": 2.0, "roll_rate": 0.3}, "events": {"fall_angle_deg": 30.0}})
    tr = engines.simulate("kane", sc, TIGHT)
    assert tr.stop.reason in ("fall", "domain"), tr.stop
    if tr.stop.reason == "fall":
        assert tr.stop.message.startswith("the bicycle fell: |roll| reached 30 deg at t = ")
        np.testing.assert_allclose(abs(tr["roll"][-1]), math.radians(30), rtol=0, atol=1e-9)
    assert tr.stop.t < 10.0


def test_the_reference_meets_the_speed_goal_shape():
    """Not a timing assertion: the 10 s benchmark at rtol 1e-12 takes a few hundred steps (the
    helper's measurement: 148 steps, 1925 evaluations), which is what keeps it well under 50 ms."""
    tr = engines.simulate("kane", scenarios.load("whipple_benchmark"), TIGHT)
    assert 50 < tr.meta["stats"]["steps"] < 2000


def test_compare_and_report_on_the_bicycle(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "whipple_benchmark", "--duration", "3", "--repeats", "1",
                 "--set", "kane.rtol=1e-6", "--set", "kane.atol=1e-9", "--out", str(out), "--quiet"]) == 0
    import json

    doc = json.loads((out / "compare.json").read_text())
    from gyrowheel import engines as _engines

    builds = [n for n in _engines.names() if _engines.spec(n).builds("whipple") and _engines.is_available(n)[0]
              and _engines.spec(n).in_default_set]  # (mujoco_warp runs only when named)
    assert [e["engine"] for e in doc["engines"]] == builds and "kane" in builds  # every engine that builds it
    m = doc["engines"][0]["metrics"]
    assert 1e-12 < m["err_lean_max"] == m["err_roll_max"] < 1e-4
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "rep")]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "whipple_benchmark" in text and "roll" in text


def test_modes_give_the_benchmark_speeds(tmp_path, capsys):
    """`gyrowheel modes --scenario whipple_benchmark --about upright --sweep initial.v=0:10:101`:
    the eigenvalues against speed (Meijaard fig. 3) and the bifurcation, weave and capsize speeds,
    0.68428307889246, 4.29238253634111, 6.02426201538837 m/s (hazelnusse/OBD
    whipple/tests/whipple-eigs-unittest.cpp, as test_whipple_linear.py), to 1e-10."""
    import json

    out = tmp_path / "modes"
    assert main(["modes", "--scenario", "whipple_benchmark", "--about", "upright", "--sweep", "initial.v=0:10:101",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "modes.json").read_text())
    b = {x["name"]: x["value"] for x in doc["boundaries"]["reference"]}
    assert b["bifurcation"] == pytest.approx(0.68428307889246, rel=1e-10)
    assert b["weave"] == pytest.approx(4.29238253634111, rel=1e-10)
    assert b["capsize"] == pytest.approx(6.02426201538837, rel=1e-10)
    rows = [r for r in (out / "modes.csv").read_text().splitlines()[1:] if r.startswith("reference,5.0,")]
    assert any(",weave+," in r for r in rows) and any(",castor," in r for r in rows)
    assert (out / "modes.png").stat().st_size > 10_000


def test_geometry_puts_the_front_wheel_on_the_ground():
    """models/whipple/geometry.py, written apart from the derivation: along a large-amplitude run
    the front contact it computes lies on the ground (the model's holonomic constraint) to
    rounding (measured 9e-16 m), each wheel centre a radius from its contact, and the steer
    axis meets the ground the trail c ahead of the front contact when upright."""
    from gyrowheel.models.whipple.geometry import bodies

    sc = scenarios.load("whipple_large")
    tr = engines.simulate("kane", sc, TIGHT, duration=3.0)
    X = np.hstack([tr.q, tr.u])
    p = sc.params
    worst = 0.0
    for i in range(0, len(tr), 25):
        b = bodies(X[i], p)
        worst = max(worst, abs(b["P_F"][2]))
        assert np.linalg.norm(b["C_R"] - b["P_R"]) == pytest.approx(p.rR, rel=1e-14)
        assert np.linalg.norm(b["C_F"] - b["P_F"]) == pytest.approx(p.rF, rel=1e-14)
    assert worst < 1e-13 and np.ptp(tr["roll"]) > 0.15 and np.ptp(tr["steer"]) > 0.05  # it did move a lot (0.19, 0.095 rad)
    up = bodies(np.zeros(11), p)
    np.testing.assert_allclose(up["P_F"], [p.w, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(up["S_ground"], [p.w + p.c, 0.0, 0.0], atol=1e-15)


def test_animation_draws_the_bicycle(tmp_path):
    from PIL import Image

    from gyrowheel.harness import animation

    tr = engines.simulate("kane", scenarios.load("whipple_benchmark"), duration=1.0)
    out, which, n = animation.animate([tr], tmp_path / "bike.gif", renderer="matplotlib", fps=4, duration=1.0)
    assert which == "matplotlib" and n == 5
    im = Image.open(out)
    assert im.n_frames == 5
    frame = np.asarray(im.convert("L"))
    assert (frame < 80).mean() > 0.002  # the wheels, frames and fork are drawn (dark ink)
