"""Scenarios as data: built-ins, user TOML files, and validation that names the key."""

import math

import numpy as np
import pytest

from gyrowheel.models.gyrover.params import DEFAULTS, Params, ParamsError
from gyrowheel.scenarios import (ScenarioError, Signal, SignalError, builtin, builtin_names,
                                 from_dict, load)


def test_paper_params_and_derived_inertias():
    p = DEFAULTS
    assert (p.g, p.Mw, p.Mp, p.Mg, p.Rw, p.Rg) == (9.81, 1.25, 4.4, 2.4, 0.17, 0.05)
    assert p.I_C == pytest.approx(1.25 * 0.17**2 / 4, rel=1e-15)
    assert p.I_G == pytest.approx(2.4 * 0.05**2 / 4, rel=1e-15)
    assert p.M == pytest.approx(8.05, rel=1e-15)
    with pytest.raises(Exception):
        p.Mw = 2.0  # frozen


@pytest.mark.parametrize("field,value,needle", [
    ("Mw", -1.0, "params.Mw"), ("Mp", float("nan"), "params.Mp"), ("Rw", 0.0, "params.Rw"),
    ("Rg", -0.01, "params.Rg"), ("g", float("inf"), "params.g"), ("Mg", "heavy", "params.Mg"),
])
def test_bad_params_name_the_field(field, value, needle):
    with pytest.raises(ParamsError, match=needle.replace(".", r"\.")):
        Params(**{field: value})


def test_builtins():
    names = builtin_names()
    for n in ("paper_robot", "paper_disk", "steady_turn_disk", "steady_turn_robot",
              "paper_robot_friction", "paper_disk_friction"):
        assert n in names
    r = builtin("paper_robot")
    assert r.initial.q2 == pytest.approx(math.radians(20))
    assert r.initial.u3 == 15.0 and r.initial.Omega == 1500.0
    assert r.params == DEFAULTS and r.conservative and r.params.has_rotor
    d = builtin("paper_disk")
    assert d.params.I_G == 0.0 and d.params.M == DEFAULTS.M and not d.params.has_rotor
    for n in names:
        s = builtin(n)
        assert s.duration > 0 and s.description
        # the JSON/TOML form rebuilds the same scenario
        again = from_dict(s.to_dict())
        assert again.to_dict() == s.to_dict()


def test_steady_turn_u2_is_solved():
    from gyrowheel.models.gyrover.steady import row1_residual

    for n in ("steady_turn_disk", "steady_turn_robot"):
        s = builtin(n)
        assert s.steady_u2 and s.initial.u1 == 0.0 and s.initial.u3 == 15.0
        assert s.initial.q2 == pytest.approx(math.radians(20))
        r = row1_residual(s.params, s.initial.q2, s.initial.q7, s.initial.u2, s.initial.u3, s.initial.Omega)
        assert abs(r) < 1e-12
        assert abs(s.initial.u2) > 0.1


def test_user_file(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nduration = 2.5\n[params]\nMp = 3.0\n[initial]\nq2_deg = 10\nu3 = 12\n'
                 '[inputs]\nT2 = {type = "step", t0 = 0.5, after = 0.2}\n')
    s = load(str(f))
    assert s.name == "mine" and s.duration == 2.5 and s.params.Mp == 3.0 and s.params.Mw == DEFAULTS.Mw
    assert s.initial.q2 == pytest.approx(math.radians(10)) and s.initial.u3 == 12.0
    assert s.initial.Omega == 1500.0  # missing = the paper's
    f_, F_, d_ = s.inputs.T2(np.array([0.0, 1.0]))
    assert list(f_) == [0.0, 0.2]


def _err(data, needle):
    with pytest.raises(ScenarioError) as e:
        from_dict(data)
    assert needle in str(e.value), str(e.value)
    return str(e.value)


BASE = {"name": "x", "duration": 1.0}


@pytest.mark.parametrize("patch,needle", [
    ({"durration": 1.0}, "durration"),
    ({"duration": 0.0}, "duration"),
    ({"duration": -1.0}, "duration"),
    ({"duration": float("nan")}, "duration"),
    ({"params": {"Mw": -1.0}}, "params.Mw"),
    ({"params": {"Rw": float("nan")}}, "params.Rw"),
    ({"params": {"mass": 1.0}}, "params.mass"),
    ({"initial": {"q2": math.pi / 2}}, "initial.q2"),
    ({"initial": {"q2_deg": -90.0}}, "initial.q2_deg"),
    ({"initial": {"q2_deg": 85.0}}, "fall angle"),
    ({"initial": {"q2": 0.1, "q2_deg": 5.0}}, "initial.q2_deg"),
    ({"initial": {"u3": float("inf")}}, "initial.u3"),
    ({"initial": {"u9": 1.0}}, "initial.u9"),
    ({"initial": {"u2": "fast"}}, "initial.u2"),
    ({"inputs": {"T3": 1.0}}, "inputs.T3"),
    ({"inputs": {"T2": {"type": "square"}}}, "inputs.T2.type"),
    ({"inputs": {"T2": {"type": "sine", "amplitude": 1.0}}}, "inputs.T2.frequency"),
    ({"inputs": {"T2": {"type": "ramp", "t0": 2.0, "t1": 1.0, "start": 0, "end": 1}}}, "inputs.T2.t1"),
    ({"inputs": {"T1eq": {"type": "step", "t0": 1.0, "after": 0.1}}}, "inputs.T1eq.rise"),
    ({"friction": {"model": "sticky"}}, "friction.model"),
    ({"friction": {"model": "bearing"}}, "friction.mu"),
    ({"friction": {"model": "bearing", "mu": -0.1}}, "friction.mu"),
    ({"friction": {"model": "none", "mu": 0.1}}, "friction.mu"),
    ({"events": {"fall_angle_deg": 90.0}}, "events.fall_angle_deg"),
    ({"events": {"falls": 1}}, "events.falls"),
    ({"params": 3}, "params"),
])
def test_validation_names_the_key(patch, needle):
    _err({**BASE, **patch}, needle)


def test_missing_name_and_duration():
    _err({"duration": 1.0}, "name")
    _err({"name": "x"}, "duration")


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        load(str(tmp_path / "missing.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\nduration = = 3\n")
    with pytest.raises(ScenarioError, match="bad TOML"):
        load(str(bad))
    nan = tmp_path / "nan.toml"
    nan.write_text("name = 'x'\nduration = 1.0\n[initial]\nq2 = nan\n")
    with pytest.raises(ScenarioError, match="initial.q2"):
        load(str(nan))
    with pytest.raises(ScenarioError, match="unknown scenario 'paper_robt'.*paper_robot"):
        load("paper_robt")


def test_steady_turn_picks_the_slow_root():
    """The residual is quadratic in u2; the built-ins use the root of smaller |u2| (the wide turn)."""
    from gyrowheel.models.gyrover.steady import row1_residual

    s = builtin("steady_turn_disk")
    r = lambda u2: row1_residual(s.params, s.initial.q2, 0.0, u2, 15.0, s.initial.Omega)  # noqa: E731
    c, b, a = r(0.0), 0.5 * (r(1.0) - r(-1.0)), 0.5 * (r(1.0) + r(-1.0)) - r(0.0)
    roots = np.roots([a, b, c])
    assert s.initial.u2 == pytest.approx(min(roots, key=abs), rel=1e-12)
    assert abs(max(roots, key=abs)) > 10 * abs(s.initial.u2)


@pytest.mark.parametrize("spec", [
    0.3,
    {"type": "step", "t0": 0.4, "before": 0.1, "after": -0.2, "rise": 0.3},
    {"type": "ramp", "t0": 0.2, "t1": 0.9, "start": 0.5, "end": -1.0},
    {"type": "sine", "amplitude": 0.7, "frequency": 1.3, "phase": 0.4, "offset": 0.1},
])
def test_signal_integral_and_derivative(spec):
    """F is the integral of f and f' its derivative (checked by quadrature and differences)."""
    s = Signal.from_spec(spec, "inputs.T1eq")
    t = np.linspace(0, 2, 20001)
    f, F, d = s(t)
    Fq = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    np.testing.assert_allclose(F, Fq, atol=1e-7)
    fd = np.gradient(f, t)
    kinks = [s.values.get(k) for k in ("t0", "t1") if s.kind == "ramp"]
    ok = np.ones_like(t, dtype=bool)
    ok[:5] = ok[-5:] = False
    for tk in kinks:
        ok &= np.abs(t - tk) > 1e-3  # a ramp's derivative jumps at its ends
    np.testing.assert_allclose(d[ok], fd[ok], atol=2e-3 * max(1.0, np.max(np.abs(d))))


def test_signal_rejects_bad_values():
    with pytest.raises(SignalError, match="inputs.T2.amplitude"):
        Signal.from_spec({"type": "sine", "amplitude": float("nan"), "frequency": 1.0}, "inputs.T2")
    with pytest.raises(SignalError, match="inputs.T2"):
        Signal.from_spec(True, "inputs.T2")
