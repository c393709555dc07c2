"""The model contract (docs/model_contract.md), shown by a stub model added by its checklist
alone: a planar pendulum (tests/stub/pendulum/), registered with one line, runs through
scenarios, simulate, the run loop's events and compare, with no line of the core naming it."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.special import ellipk

from gyrowheel import engines, models, scenarios
from gyrowheel.harness import compare as cmp_mod
from gyrowheel.modelspec import ModelSpec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def pendulum(monkeypatch):
    """The checklist's registry line, for this test only."""
    monkeypatch.syspath_prepend(str(ROOT / "tests" / "stub"))
    monkeypatch.setitem(models.MODELS, "pendulum", "pendulum.spec")
    return models.get("pendulum")


def test_registry_lists_the_robot_and_refuses_an_unknown_model():
    assert "gyrover" in models.names() and models.DEFAULT == "gyrover"
    spec = models.get("gyrover")
    assert isinstance(spec, ModelSpec) and spec.state == ("q1", "q2", "q3", "q4", "q5", "q7", "u1", "u2", "u3")
    assert spec.role("lean") == "q2" and spec.role("path") == ("q4", "q5")
    with pytest.raises(ValueError, match=r"unknown model 'bicycle'; known: gyrover"):
        models.get("bicycle")
    with pytest.raises(scenarios.ScenarioError, match=r"model: unknown model 'bicycle'; known: gyrover"):
        scenarios.from_dict({"model": "bicycle", "name": "x", "duration": 1.0})


def test_scenarios_without_a_model_are_the_robot():
    sc = scenarios.load("paper_robot")
    assert sc.model == "gyrover" and sc.to_dict()["model"] == "gyrover"
    assert scenarios.from_dict(sc.to_dict(), source="builtin") == sc  # the model key round-trips


def test_stub_model_scenarios_and_keys(pendulum):
    assert scenarios.builtin_models()["pendulum_swing"] == "pendulum"
    assert "pendulum_swing" in scenarios.builtin_names("pendulum")
    assert "paper_robot" not in scenarios.builtin_names("pendulum")
    sc = scenarios.load("pendulum_swing")
    assert sc.model == "pendulum" and sc.initial.theta == pytest.approx(math.radians(60))
    # keys are validated against the model's own names
    with pytest.raises(scenarios.ScenarioError, match=r"initial\.q2: unknown key; known: theta, theta_deg, omega"):
        scenarios.from_dict({"model": "pendulum", "name": "x", "duration": 1.0, "initial": {"q2": 0.1}})
    with pytest.raises(scenarios.ScenarioError, match=r"friction: unknown key; known for model 'pendulum'"):
        scenarios.from_dict({"model": "pendulum", "name": "x", "duration": 1.0, "friction": {}})


def test_stub_model_simulates_with_its_own_state_and_invariant(pendulum):
    sc = scenarios.load("pendulum_swing")
    tr = engines.simulate("kane", sc, {"rtol": 1e-11, "atol": 1e-12})
    assert tr.columns[:3] == ("t", "theta", "omega") and tr.meta["model"] == "pendulum"
    assert tr.stop.reason == "end" and tr.t[-1] == pytest.approx(2.0)
    # something happened: it swung through the bottom and back
    assert tr["theta"].min() < -0.9 * math.radians(60)
    # the exact period of a pendulum released at theta0: 4 sqrt(l/g) K(sin^2(theta0/2))
    p = sc.params
    T = 4 * math.sqrt(p.l / p.g) * ellipk(math.sin(math.radians(30)) ** 2)
    w = tr["omega"]
    k = np.flatnonzero((w[:-1] > 0) & (w[1:] <= 0))  # omega + -> -: theta at its maximum, once a period
    t_cross = tr.t[k] - w[k] * (tr.t[k + 1] - tr.t[k]) / (w[k + 1] - w[k])
    assert len(t_cross) >= 1
    # within the 1 ms sample's linear interpolation of omega near its zero (error ~ dt^2 w''/w' ~ 1e-7 s)
    np.testing.assert_allclose(t_cross[0], T, rtol=0, atol=1e-6)
    # the invariant column and its drift (DOP853 at rtol 1e-11 over 2 s: ~1e-11; 1e-9 bounds it)
    E = tr["energy"]
    assert tr.meta["invariant"] == "energy"
    np.testing.assert_allclose(E, E[0], rtol=1e-9, atol=0)
    # the CSV round trip keeps the model's column names
    back = type(tr).read_csv(_tmp_csv(tr))
    assert back.coordinates == ("theta",) and back.speeds == ("omega",)
    np.testing.assert_array_equal(back["omega"], tr["omega"])


def _tmp_csv(tr):
    import tempfile

    d = Path(tempfile.mkdtemp())
    return tr.write_csv(d / "p.csv")


def test_stub_model_event_stops_with_the_models_message(pendulum):
    sc = scenarios.load("pendulum_over")
    tr = engines.simulate("kane", sc)
    assert tr.stop.reason == "fall", tr.stop.message
    assert tr.stop.message.startswith("the pendulum swung over: |theta| reached 170 deg at t = ")
    np.testing.assert_allclose(abs(tr["theta"][-1]), math.radians(170), rtol=0, atol=1e-9)


def test_an_engine_that_does_not_build_the_model_refuses_it_in_one_line(pendulum):
    sc = scenarios.load("pendulum_swing")
    name = next(n for n in engines.names() if n != "kane" and engines.is_available(n)[0])
    with pytest.raises(engines.EngineError, match=rf"engine '{name}' does not build model 'pendulum'"):
        engines.simulate(name, sc)


def test_stub_model_compares_and_writes_its_result(pendulum, tmp_path):
    sc = scenarios.load("pendulum_swing")
    c = cmp_mod.run_compare(sc, None, settings={"kane": {"rtol": 1e-5, "atol": 1e-8}}, repeats=1, quiet=True)
    # only the engines that build the model run (here the reference engine itself)
    assert [r.engine for r in c.results] == ["kane"]
    m = c.results[0].metrics
    # rtol 1e-5 against the rtol 1e-12 reference: an error well above roundoff, well below the swing
    assert 1e-12 < m["err_theta_max"] < 1e-4 and m["err_lean_max"] == m["err_theta_max"]
    out = cmp_mod.write_compare(c, tmp_path / "cmp")
    assert (out / "compare.json").is_file() and (out / "compare.md").read_text().count("kane") >= 1


def test_stub_model_sweeps_with_its_own_conditioning(pendulum, tmp_path):
    from gyrowheel.harness import sweep

    sc = scenarios.load("pendulum_swing")
    axes = [sweep.parse_grid("initial.theta=0.2:1.0:3")]
    res = sweep.run_sweep(sc, axes, ["kane"], tmp_path / "sw", settings={"kane": {"rtol": 1e-6}},
                          duration=1.0, workers=0, quiet=True)
    rows = res["rows"]
    assert len(rows) == 3 and all(r["status"] == "ok" and r["model"] == "pendulum" for r in rows)
    # the conditioning is the model's: named after its lean column
    for r in rows:
        g = float(r["gain_theta"])
        # a pendulum's lean difference grows with the amplitude (the period depends on it), but stays
        # of order 1 over one second: between 0.5 and 10 rad/rad at these amplitudes
        assert 0.5 < g < 10.0, g
        assert "gain_q2" not in r
    again = sweep.run_sweep(sc, axes, ["kane"], tmp_path / "sw", settings={"kane": {"rtol": 1e-6}},
                            duration=1.0, workers=0, quiet=True)["rows"]
    # resumed: nothing reruns (the stored wall times come back as they were)
    assert [(r["err_theta_max"], r["task_wall_s"]) for r in again] == [(r["err_theta_max"], r["task_wall_s"]) for r in rows]


def test_stub_model_report_from_its_stored_compare(pendulum, tmp_path):
    from gyrowheel.harness import report

    sc = scenarios.load("pendulum_swing")
    c = cmp_mod.run_compare(sc, None, settings={"kane": {"rtol": 1e-5, "atol": 1e-8}}, repeats=1, quiet=True)
    cmp_mod.write_compare(c, tmp_path / "res" / "cmp")
    md = report.write_report(tmp_path / "res", tmp_path / "rep")
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "pendulum_swing" in text and "lean err max" in text


def test_engine_knobs_and_model_build_knobs_are_apart():
    """Each engine's settings split into its own knobs and each model's build knobs
    (EngineSpec.settings, EngineSpec.model_settings); a run's settings are both (schema(model))."""
    mj = engines.spec("mujoco")
    assert "dt" in mj.settings and "chain" not in mj.settings  # the step is the engine's, the chain the robot's
    assert "chain" in mj.model_settings["gyrover"] and "chain" in mj.schema("gyrover")
    assert set(mj.schema()) == set(mj.settings) | set(mj.model_settings["gyrover"])
    for n in engines.names():  # no knob is both
        sp = engines.spec(n)
        for m, knobs in sp.model_settings.items():
            assert not set(knobs) & set(sp.settings), (n, m)
            assert sp.builds(m)


def test_a_build_knob_of_another_model_is_refused(pendulum):
    from gyrowheel.contract import SettingsError

    kane = engines.spec("kane")
    with pytest.raises(SettingsError, match=r"engine 'kane': unknown setting 'chain'"):
        kane.resolve({"chain": "ball"}, "pendulum")
    mj = engines.spec("mujoco")
    with pytest.raises(SettingsError, match=r"engine 'mujoco': unknown setting 'chain'"):
        mj.resolve({"chain": "ball"}, "pendulum")
    assert mj.resolve({"chain": "hinge"}, "gyrover")["chain"] == "hinge"


def test_stub_model_modes_through_its_hook(pendulum, tmp_path):
    """``modes`` reads the model's hook: the pendulum's pair +-i sqrt(g / l) and its boundary
    where g changes sign (a linear zero: exact on this grid)."""
    from gyrowheel.harness import modes

    sc = scenarios.load("pendulum_swing")
    res = modes.run_modes(sc, "down", "params.g", [-2.0, 1.0, 4.0, 9.81])
    swing = [r for r in res["reference_rows"] if r["mode"] == "swing+" and r["params.g"] == 9.81][0]
    assert swing["im"] == pytest.approx(math.sqrt(9.81 / 0.5), rel=1e-14) and swing["re"] == 0.0
    assert [b["value"] for b in res["boundaries"]] == pytest.approx([0.0], abs=1e-15)
    out = modes.write_modes(res, tmp_path / "m")
    assert (out / "modes.png").is_file() and (out / "modes.json").is_file()
    with pytest.raises(ValueError, match=r"operating points of model 'pendulum' are down"):
        modes.run_modes(sc, "upright", "params.g", [1.0])
