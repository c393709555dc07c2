"""Sizes and types checked at the boundary (issue 17, items 11, 16, 18 and 19): a controller
table that would take minutes or gigabytes to design, values that overflow the design, a
damaged tolerance-suite file and wrong API argument types each get one line naming the field,
before any work; numpy scalars are taken wherever Python numbers are."""

import copy
import time
import tomllib
from importlib import resources

import numpy as np
import pytest

import gyrowheel as g
from gyrowheel import scenarios
from gyrowheel.cli import main
from gyrowheel.scenarios import ScenarioError


def _ctrl_scenario():
    path = resources.files("gyrowheel.models.gyrover") / "scenarios" / "ctrl_circle3m_noise_delay.toml"
    return tomllib.loads(path.read_text())


@pytest.mark.parametrize("change, field", [
    ({"delay_ticks": 300}, "controller.delay_ticks: at most 50"),       # took 77 s at load
    ({"delay_ticks": 10**8}, "controller.delay_ticks: at most 50"),     # ArrayMemoryError
    ({"delay_ticks": 10**10}, "controller.delay_ticks: at most 50"),    # was blamed on controller.u3
    ({"rate_hz": 1e300}, "controller.rate_hz: must lie in [1, 10000] Hz"),
    ({"rate_hz": 1e-9}, "controller.rate_hz: must lie in [1, 10000] Hz"),
    ({"schedule_u3": [float(x) for x in range(5, 5005)]}, "controller.schedule_u3: at most 20"),  # 107 s
    ({"bryson": {"q2_deg": 1e-300}}, "controller.bryson.q2_deg: must lie in [1e-06, 1e+06]"),   # ZeroDivisionError
])
def test_a_controller_table_too_big_or_extreme_is_refused_before_the_design(change, field):
    d = _ctrl_scenario()
    d["controller"].update(copy.deepcopy(change))
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]").replace("+", r"\+")):
        scenarios.from_dict(d, "crafted.toml")
    assert time.perf_counter() - t0 < 30.0  # a generous bound on a refusal, not a timing claim


def test_the_largest_controller_table_allowed_still_designs():
    """The bounds are not tighter than the designs need: 50 ticks of delay design (the augmented
    Riccati equation has 2 x 50 more states) and the scenario still loads."""
    d = _ctrl_scenario()
    d["controller"]["delay_ticks"] = 50
    sc = scenarios.from_dict(d, "crafted.toml")
    assert sc.controller.delay_ticks == 50 and sc.controller.designs


CASE = ('[[case]]\nengine = "kane"\nscenario = "paper_robot"\nhorizon = 0.1\n'
        'tolerance = { err_q2_max = 1e-9 }\nmeasured = { err_q2_max = 1e-12 }\n')


@pytest.mark.parametrize("text, what", [
    (CASE.replace("tolerance = { err_q2_max = 1e-9 }", "tolerance = 5"), "case 1.tolerance: expected a table"),
    ("case = 5\n", "'case' must be an array of tables"),
    (CASE.replace("horizon = 0.1", 'horizon = "abc"'), "case 1.horizon: expected a finite number, got 'abc'"),
    (CASE.replace("horizon = 0.1", "horizon = inf"), "case 1.horizon: expected a finite number"),
    (CASE.replace("horizon = 0.1", "horizon = -1.0"), "case 1.horizon: must be positive"),
    (CASE.replace("1e-9", "-1.0"), "case 1.tolerance.err_q2_max: must not be negative"),
    (CASE + "colour = 1\n", "case 1: unknown key 'colour'"),
    (CASE + 'stop = "crash"\n', "case 1.stop: expected one of end, fall"),
    (CASE.replace('engine = "kane"', "engine = 5"), "case 1.engine: expected a non-empty string"),
    (CASE + "settings = 3\n", "case 1.settings: expected a table"),
    ("[[case]\n", "not valid TOML"),
])
def test_a_damaged_case_file_is_one_line_naming_the_case_and_key(tmp_path, capsys, text, what):
    f = tmp_path / "cases.toml"
    f.write_text(text)
    assert main(["check", "--cases", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert what in err and str(f) in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("call, exc, what", [
    (lambda: g.compare("paper_robot", ["kane"], duration=0.01, repeats=0), ValueError, "repeats: must be at least 1"),
    (lambda: g.compare("paper_robot", ["kane"], duration=0.01, repeats=-1), ValueError, "repeats"),
    (lambda: g.compare("paper_robot", ["kane"], duration=0.01, repeats=1.5), TypeError, "repeats: expected a whole"),
    (lambda: g.compare("paper_robot", 5, duration=0.01), TypeError, "engines: expected an engine name"),
    (lambda: g.compare("paper_robot", ["kane"], duration=0.01, out=5), TypeError, "out: expected a folder path"),
    (lambda: g.compare("paper_robot", ["kane"], duration=0.01, settings=[1]), TypeError, "settings: expected a dict"),
    (lambda: g.compare("paper_robot", ["kane"], duration=0.01, settings={"kane": 3}), TypeError, "settings['kane']"),
    (lambda: g.simulate("paper_robot", settings=[1], duration=0.01), TypeError, "settings: expected a dict"),
    (lambda: g.simulate("paper_robot", max_wall_s="x", duration=0.01), TypeError, "max_wall_s: expected a number"),
    (lambda: g.simulate("paper_robot", max_wall_s=-1, duration=0.01), ValueError, "max_wall_s: must be a finite positive"),
    (lambda: g.simulate("paper_robot", controller="x", duration=0.01), TypeError, "controller: expected a controller"),
    (lambda: g.simulate("paper_robot", 5, duration=0.01), TypeError, "engine: expected an engine name"),
    (lambda: g.simulate("paper_robot", duration="1"), TypeError, "duration: expected a number"),
    (lambda: g.simulate("paper_robot", duration=float("nan")), ValueError, "duration: must be a finite positive"),
    (lambda: g.simulate("paper_robot", duration=0.01, sample=True), TypeError, "sample: expected a number"),
])
def test_api_arguments_are_checked_at_the_boundary(call, exc, what):
    with pytest.raises(exc, match=what.replace("[", r"\[").replace("]", r"\]")):
        call()


def test_numpy_scalars_are_taken_wherever_python_numbers_are():
    plain = g.simulate("paper_robot", duration=0.02, sample=1e-3, rtol=1e-8)
    for kw in ({"duration": np.float32(0.02)}, {"duration": np.float64(0.02)},
               {"duration": 0.02, "sample": np.float32(1e-3)}, {"duration": 0.02, "rtol": np.float32(1e-8)}):
        tr = g.simulate("paper_robot", **{"sample": 1e-3, "rtol": 1e-8, **kw})
        assert len(tr.t) == len(plain.t) and tr.t[-1] == pytest.approx(0.02, abs=1e-9)
    tr = g.simulate("paper_robot", duration=np.int64(1), rtol=1e-8)
    assert tr.t[-1] == pytest.approx(1.0)
    sc = g.load_scenario({"name": "np", "duration": np.float64(0.5), "initial": {"u3": np.float32(12.0)}})
    assert sc.initial.u3 == 12.0 and sc.duration == 0.5


def test_a_huge_value_in_an_error_is_cut_to_one_short_line():
    d = {"name": "x", "duration": 0.1, "inputs": {"T2": list(np.full(2_000_000, 1e-300))}}
    with pytest.raises(ScenarioError) as e:
        g.load_scenario(d)
    msg = str(e.value)
    assert msg.startswith("scenario 'x' (dict): inputs.T2:") and len(msg) <= 400 and "characters cut" in msg
