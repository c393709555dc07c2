"""The engine contract (docs/engine_contract.md), one test per clause, for every registered engine
and for a stub engine added by following the checklist (tests/stub/stub_engine.py).

Tolerances: the mapping round trip is exact up to rounding (1e-12); the stop row sits on the fall
angle to the run loop's bisection tolerance (1e-13 s times |q2dot| < 10 rad/s, so 1e-9 rad); a
controller that replays constant inputs must reproduce the open-loop run to rounding (1e-9).
"""

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines, scenarios
from gyrowheel.contract import EngineSpec, EngineUnavailable, load_ref
from gyrowheel.harness.capabilities import FEATURES
from gyrowheel.settings import SettingsError, format_value

ROOT = Path(__file__).resolve().parents[1]
NAMES = list(engines.ENGINES) + ["stub"]


@pytest.fixture
def spec(request, monkeypatch):
    name = request.param
    if name == "stub":  # the checklist: a module exposing ENGINE, and one registry line
        monkeypatch.syspath_prepend(str(ROOT / "tests" / "stub"))
        monkeypatch.setitem(engines.ENGINES, "stub", "stub_engine")
        return engines.spec("stub")
    return require_engine(name)


def engine_param(f):
    return pytest.mark.parametrize("spec", NAMES, indirect=True)(f)


@engine_param
def test_declaration(spec):
    assert isinstance(spec, EngineSpec) and spec.name in engines.ENGINES
    assert spec.knob in spec.schema() and set(spec.shown) <= set(spec.schema())
    assert spec.summary and "color" in spec.style
    assert (ROOT / spec.doc).is_file(), spec.doc
    assert spec.supports <= set(FEATURES)
    assert all(len(p) == 2 for p in spec.packages)
    assert callable(spec.build)
    for label, held, knob, values in spec.sweep:
        assert knob in spec.schema() and set(held) <= set(spec.schema()) and len(values) >= 2
        spec.resolve({**held, knob: values[0]})
    for path, ref in spec.description_files.items():
        assert (ROOT / path).is_file() and callable(load_ref(ref))
    if not spec.reference:  # every model it builds has a mapping round trip and a body read-back
        assert set(spec.mapping_roundtrip) == set(spec.models) == set(spec.bodies)


@engine_param
def test_every_setting_parses_its_own_default(spec):
    for k, s in spec.schema().items():
        if s.default is None:
            continue
        v = s.parse(format_value(s.default), k)
        assert v == s.default or (isinstance(v, tuple)), (k, v, s.default)


@engine_param
def test_bad_settings_are_refused_in_one_line(spec):
    with pytest.raises(SettingsError, match="unknown setting 'no_such_setting'") as e:
        spec.resolve({"no_such_setting": "1"})
    assert "\n" not in str(e.value)
    for k, s in spec.schema().items():
        bad = []
        if s.type in (float, int) and s.parse_fn is None:
            bad += ["nan", "abc"]
        if s.type is int and s.parse_fn is None:
            bad += ["1.5"]
        if s.choices:
            bad += ["no-such-choice"]
        if s.positive:
            bad += ["-1"]
        for b in bad:
            with pytest.raises(SettingsError, match=k):
                spec.resolve({k: b})


@engine_param
def test_missing_package_is_one_line_naming_it(spec, monkeypatch):
    if not spec.packages:
        pytest.skip("needs no package")
    dist, module = spec.packages[0]
    for m in [m for m in sys.modules if m == module or m.startswith(module + ".")]:
        monkeypatch.delitem(sys.modules, m)
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(EngineUnavailable) as e:
        engines.simulate(spec.name, scenarios.load("paper_disk"), duration=0.01)
    assert f"pip install {dist}" in str(e.value) and "\n" not in str(e.value)


@engine_param
def test_fall_stops_at_the_event_with_the_shared_message(spec):
    sc = scenarios.load("falling_disk")
    tr = engines.simulate(spec.name, sc)
    fall = sc.events.fall_angle_deg
    assert tr.stop.reason == "fall", tr.stop.message
    # the model's one wording of its fall event (ModelSpec.events), the same for every engine
    fall_event = next(ev for ev in sc.spec.events if ev.reason == "fall")
    assert tr.stop.message == fall_event.message(fall, tr.stop.t)
    assert tr.stop.message.startswith("the robot fell: |q2| reached 60 deg")
    assert tr.t[-1] == tr.stop.t and 0.2 < tr.stop.t < 0.3  # the reference falls at 0.254 s
    np.testing.assert_allclose(abs(tr["q2"][-1]), math.radians(fall), rtol=0, atol=1e-9)
    assert np.all(np.abs(tr["q2"][:-1]) < math.radians(fall))


@engine_param
def test_mapping_round_trip(spec):
    if not spec.mapping_roundtrip:
        pytest.skip("the reference's state is the paper's")
    from gyrowheel import models

    for model in spec.models:  # every model the engine builds: its built-ins, each mapped and back
        f = load_ref(spec.mapping_roundtrip[model])
        names = scenarios.builtin_names(model)
        assert names
        for name in names:
            sc = scenarios.load(name)
            if getattr(sc, "controller", None) is not None:
                continue  # the closed-loop scenarios start from the open-loop ones' states
            err = f(sc)
            assert err <= 1e-12, (model, name, err)
        assert models.get(model)


class Replay:
    """A controller that holds the scenario's own constant inputs: closed loop = open loop."""

    rate_hz = 100.0

    def __init__(self, T1eq, T2):
        self.T1eq, self.T2, self.calls = T1eq, T2, 0

    def __call__(self, t, x):
        self.calls += 1
        return self.T1eq, self.T2


@engine_param
def test_a_controller_replaying_the_inputs_reproduces_the_open_loop_run(spec):
    sc = scenarios.from_dict({"name": "driven", "duration": 0.3, "inputs": {"T1eq": 0.05, "T2": 0.3}})
    if "inputs.T1eq" not in spec.supports:
        pytest.skip("prescribed inputs are not supported")
    open_loop = engines.simulate(spec.name, sc)
    ctl = Replay(0.05, 0.3)
    closed = engines.simulate(spec.name, sc, controller=ctl)
    assert ctl.calls == 30  # ticks at 0, 0.01, ..., 0.29 s
    assert closed.stop.reason == open_loop.stop.reason == "end"
    np.testing.assert_allclose(closed.q, open_loop.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(closed.u, open_loop.u, rtol=0, atol=1e-9)
    assert abs(open_loop["q7"][-1] - 0.05 * 0.3) < 1e-3  # the tilt really moved


def _scenarios_of(model):
    """The model's default scenario at its default parameters and at uneven ones (a builder that
    reads a default instead of the scenario's parameters fails the second)."""
    import dataclasses

    from gyrowheel import models

    sc = scenarios.load(models.get(model).default_scenario)
    out = [sc]
    if model == "whipple":  # an uneven bicycle: every mass and inertia off its benchmark value
        out.append(dataclasses.replace(sc, params=sc.params.replace(
            mR=2.5, IRxx=0.08, IRyy=0.15, mB=70.0, IBxx=8.0, IByy=10.0, IBzz=2.5, IBxz=-2.0, mH=5.0,
            IHxx=0.06, IHyy=0.07, IHzz=0.01, IHxz=-0.005, mF=3.5, IFxx=0.09, IFyy=0.17)))
    if model == "gyrover":
        out.append(dataclasses.replace(sc, params=sc.params.replace(Mw=1.7, Mp=3.1, Mg=2.9, Rw=0.21, Rg=0.07)))
        out.append(scenarios.load("paper_disk"))
    return out


@engine_param
def test_the_engines_bodies_are_the_models_body_table(spec):
    """Masses and central inertias read back from the built engine (EngineSpec.bodies) equal the
    model's body table (ModelSpec.bodies), body by body: a part carrying several model bodies
    (welded) holds their sum, a massless helper holds nothing, and an inertia the engine needs
    where the model has none stays within its declared placeholder. Exact to roundoff: the
    builders write the table's numbers (repr) and the engines store them."""
    from gyrowheel import models

    if spec.reference:
        pytest.skip("the reference integrates the model's own equations")
    # float64 engines: 1e-14 (the repr'd numbers stored); float32 ones (EngineSpec.precision): each
    # number is rounded once to float32 (2^-24 relative) and the inertia rebuilt from rounded principal
    # moments and axes (a few roundings): 4 float32 ulps, 4 * 2^-23 = 4.8e-7 relative
    rt = 1e-14 if spec.precision == "float64" else 4 * 2.0**-23
    for model in spec.models:
        read = load_ref(spec.bodies[model])
        for sc in _scenarios_of(model):
            table = {b.name: b for b in load_ref(models.get(model).bodies)(sc.params)}
            stepper = spec.make(sc)
            try:
                parts = read(stepper)
            finally:
                getattr(stepper, "close", lambda: None)()
            groups = {}
            for part in parts:
                if not part.carries:
                    assert part.mass == 0.0, (part.name, part.mass)
                    np.testing.assert_allclose(part.inertia, 0.0, rtol=0, atol=part.placeholder, err_msg=part.name)
                    continue
                m, inertia, ph = groups.get(part.carries, (0.0, np.zeros((3, 3)), 0.0))
                groups[part.carries] = (m + part.mass, inertia + np.asarray(part.inertia), ph + part.placeholder)
            seen = [b for key in groups for b in key]
            assert sorted(seen) == sorted(table), (spec.name, model, seen)  # each model body in one group
            for key, (m, inertia, ph) in groups.items():
                want_m = sum(table[b].mass for b in key)
                want_I = sum(np.asarray(table[b].inertia) for b in key)
                np.testing.assert_allclose(m, want_m, rtol=rt, atol=0, err_msg=f"{spec.name} {key} mass")
                np.testing.assert_allclose(inertia, want_I, rtol=rt, atol=ph + 0.1 * rt * np.abs(want_I).max(),
                                           err_msg=f"{spec.name} {key} inertia")
            assert sum(g[0] for g in groups.values()) > 0.0  # something was read back


@pytest.mark.parametrize("name,scenario", [("kane", "paper_robot"), ("kane", "falling_disk"), ("kane", "ctrl_balance"),
                                           ("mujoco", "paper_robot"), ("kane", "whipple_benchmark")])
def test_the_run_loops_array_path_folds_segments_as_the_row_path(name, scenario, monkeypatch):
    """runloop._take_on_samples (a segment on the sample grid folded in a few array operations;
    issue 22) gives the rows, columns and stop of the row-by-row fold, bit for bit."""
    from gyrowheel import runloop

    require_engine(name)
    sc = scenarios.load(scenario)
    a = engines.simulate(name, sc, duration=min(sc.duration, 1.5))
    monkeypatch.setattr(runloop, "_take_on_samples", lambda *args: None)
    b = engines.simulate(name, sc, duration=min(sc.duration, 1.5))
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.u, b.u)
    assert list(a.extra) == list(b.extra)
    for k in a.extra:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert a.meta["stop"] == b.meta["stop"]
