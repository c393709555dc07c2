"""Cross-validation suite for users: every engine x scenario inside documented tolerances.

The cases, their tolerances and the measurements behind them are data in each model's package,
gyrowheel/models/<model>/cases/cross_validation*.toml (the robot's: open loop, Drake, closed
loop), shipped with the package so that `gyrowheel check` reads the same files. Re-measure with
`python bench/cross_validation_measure.py`.
"""

import tomllib

import pytest
from conftest import require_engine

from gyrowheel import engines, metrics, scenarios
from gyrowheel.harness import check

FILES = check.case_files()
CASES = [c for f in FILES for c in tomllib.loads(f.read_text())["case"]]


def test_every_model_with_cases_is_read():
    assert {f.parent.parent.name for f in FILES} >= {"gyrover"} and len(CASES) >= 30


def _id(c):
    return f"{c['engine']}-{c['scenario']}-{c['horizon']:g}s"


@pytest.mark.parametrize("case", CASES, ids=_id)
def test_engine_against_reference(case, reference):
    require_engine(case["engine"])
    assert set(case["tolerance"]) <= set(case["measured"]), "every tolerance needs its measurement"
    for k, tol in case["tolerance"].items():
        assert case["measured"][k] <= tol, f"{k}: the measurement is already outside the tolerance"
    sc = scenarios.load(case["scenario"])
    ref = reference(case["scenario"], case["horizon"])
    tr = engines.simulate(case["engine"], sc, dict(case.get("settings", {})), duration=case["horizon"])
    expect = case.get("stop", "end")
    assert ref.stop.reason == expect, ref.stop.message
    assert tr.stop.reason == expect, tr.stop.message
    m = metrics.all_metrics(tr, ref)
    got = {k: metrics.get_metric(m, k, sc.model) for k in case["tolerance"]}
    failures = {k: (got[k], tol) for k, tol in case["tolerance"].items() if not (got[k] <= tol)}
    assert not failures, f"outside tolerance (value, tolerance): {failures}; measured before: {case['measured']}"
    # something happened: the robot really turned (or fell), the bicycle really weaved, as the
    # reference did (harness.check.moved: the same rule as `gyrowheel check`)
    from gyrowheel.harness.check import moved

    why = moved(tr, ref, expect, sc.spec)
    assert why is None, why
