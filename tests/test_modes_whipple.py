"""The bicycle's engine modes (``gyrowheel modes`` on model whipple): each engine's monodromy
about the upright straight run (models/whipple/modes.py, ``measure``), its eigenvalues mode by
mode against the reference's linearisation, and its weave and capsize speeds by Brent's method
on its own measured real parts (harness/modes.py, ``refine_task``).

Tolerances from the measurements behind DEFAULT_AMPLITUDE_DEG (whipple_benchmark, v from 4 to
6.5 m/s, Pinocchio at its defaults, this 2-core machine): at 0.01 deg the weave and capsize speeds
came within 5.4e-10 and 1.9e-8 m/s of the reference's, the eigenvalues within 8.2e-6 1/s (castor,
the fastest-decaying; 3.5e-7 capsize, 9.3e-8 weave); at 0.2 deg the speeds moved to 2.1e-7 and
9.2e-6 m/s (the central differences' error goes as the amplitude squared). The bounds below are
the issue's goal for a constraint engine (1e-6 m/s) and 10x the measured eigenvalue errors.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines
from gyrowheel.cli import main
from gyrowheel.harness.modes import run_modes, scenario_at
from gyrowheel.models.whipple import linear
from gyrowheel.models.whipple import modes as wm
from gyrowheel.scenarios import from_dict, load


@pytest.fixture(scope="module")
def pin():
    return require_engine("pinocchio")


@pytest.fixture(scope="module")
def bicycle_modes(pin):
    sc = load("whipple_benchmark")
    return run_modes(sc, "upright", "initial.v", [4.0, 4.5, 6.0, 6.5], ["pinocchio"], workers=0)


def test_the_engines_weave_and_capsize_speeds_by_root_finding(bicycle_modes):
    b = {x["name"]: x for x in bicycle_modes["engines"]["pinocchio"]["boundaries"]}
    assert set(b) == {"weave", "capsize"}
    for name, want in (("weave", linear.weave_speed()), ("capsize", linear.capsize_speed())):
        assert b[name]["refine_status"] == "refined", b[name]
        assert abs(b[name]["reference"] - want) < 1e-12
        assert abs(b[name]["refined"] - want) < 1e-6, (name, b[name])  # the goal (measured 5.4e-10, 1.9e-8)
        assert b[name]["refine_evaluations"] >= 3  # Brent really iterated on the engine's runs
        # the grid's interpolation alone is far coarser: root finding is what makes the number
        assert abs(b[name]["interpolation_abs_error"]) > 10 * abs(b[name]["refined_abs_error"])


def test_each_mode_against_the_reference(bicycle_modes):
    worst = bicycle_modes["engines"]["pinocchio"]["eig_abs_error_max"]
    assert set(worst) == {"castor", "capsize", "weave+", "weave-"}
    bounds = {"castor": 8.2e-5, "capsize": 3.5e-6, "weave+": 9.3e-7, "weave-": 9.3e-7}  # 10x measured
    for nm, x in worst.items():
        assert x < bounds[nm], (nm, x)
    rows = [r for r in bicycle_modes["engine_rows"] if r["status"] == "fitted"]
    assert len(rows) == 4 * 4 * 2  # four modes at four speeds and two amplitudes


def test_fast_weave_is_not_aliased(pin):
    """At 9 m/s the weave turns at 8.4 rad/s: over the default 0.5 s log(mu) would wrap (|w| T > pi);
    the horizon is shortened to 2 / w and the frequency comes out right."""
    s9 = scenario_at(load("whipple_benchmark"), "initial.v", 9.0)
    ref = {m.name: m.eig for m in wm.reference_at(s9, "upright")[3]}
    assert ref["weave+"].imag * wm.MONODROMY_T > np.pi  # the case really needs the shorter horizon
    m = wm.measure(s9, "upright", np.radians(wm.DEFAULT_AMPLITUDE_DEG),
                   lambda d: engines.simulate("pinocchio", from_dict(d), None, sample=1e-3))
    got = {md.name: md.eig for md in m["modes"]}
    assert m["status"] == "fitted" and m["duration"] < wm.MONODROMY_T
    np.testing.assert_allclose(got["weave+"].imag, ref["weave+"].imag, rtol=1e-6)
    np.testing.assert_allclose(got["weave+"].real, ref["weave+"].real, atol=1e-5)


def test_modes_command_on_the_bicycle(pin, tmp_path):
    out = tmp_path / "m"
    rc = main(["modes", "--scenario", "whipple_benchmark", "--about", "upright", "--grid", "initial.v=5.5,6.5",
               "--engines", "pinocchio", "--workers", "0", "--out", str(out), "--quiet"])
    assert rc == 0
    doc = json.loads((out / "modes.json").read_text())
    assert "monodromy" in doc["fit"] and doc["amplitude_deg"] == wm.DEFAULT_AMPLITUDE_DEG
    cap = [b for b in doc["engines"]["pinocchio"]["boundaries"] if b["name"] == "capsize"]
    assert cap and abs(cap[0]["refined"] - linear.capsize_speed()) < 1e-6
    assert (out / "modes.png").stat().st_size > 10_000
