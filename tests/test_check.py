"""`gyrowheel check`: the tolerance suite outside pytest, with the measured values and exit 1 on a failure."""

import json
import subprocess
import sys
from pathlib import Path

from gyrowheel.harness import check

EXE = Path(sys.executable).with_name("gyrowheel")
ROOT = Path(__file__).resolve().parents[1]

# kane at rtol 1e-10 against the reference (rtol 1e-12) over 1 s of paper_robot: err_q2_max is
# ~7e-12 (models/gyrover/cases/cross_validation.toml, 3 s: 6.9e-12), so 1e-9 passes and 1e-16 cannot
PASSING = """[[case]]
engine = "kane"
scenario = "paper_robot"
horizon = 1.0
settings = { rtol = 1e-10 }
measured = { err_q2_max = 6.9e-12, err_q1_max = 2.6e-11 }
tolerance = { err_q2_max = 1e-9, err_q1_max = 1e-8 }
why = "test_check.py"
"""
FAILING = PASSING.replace("err_q2_max = 6.9e-12,", "err_q2_max = 1e-17,").replace(
    "err_q2_max = 1e-9,", "err_q2_max = 1e-16,")


def _check(*args, cwd=None):
    return subprocess.run([str(EXE), "check", *args], capture_output=True, text=True, cwd=cwd)


def test_a_passing_and_a_failing_case(tmp_path):
    (tmp_path / "cross_validation_a.toml").write_text(PASSING)
    (tmp_path / "cross_validation_b.toml").write_text(FAILING)
    out = tmp_path / "check.json"
    r = _check("--cases", str(tmp_path), "--out", str(out))
    assert r.returncode == 1, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "installed:" and lines[1].split()[:2] == ["kane", "numba"]
    passed = next(x for x in lines if "PASS" in x)
    failed = next(x for x in lines if "FAIL" in x)
    assert "err_q2_max" in passed and "<= 1e-09" in passed
    assert "err_q2_max" in failed and "> 1e-16" in failed and "outside tolerance: err_q2_max" in failed
    assert "1 passed, 1 failed" in r.stdout
    rep = json.loads(out.read_text())
    assert rep["kind"] == "gyrowheel-check" and rep["versions"]["kane"]["numba"]
    assert [c["status"] for c in rep["cases"]] == ["pass", "fail"]
    v = rep["cases"][0]["values"]["err_q2_max"]
    assert 1e-13 < v["value"] < 1e-9 and v["ok"] and v["tolerance"] == 1e-9  # a real measurement
    assert rep["provenance"]  # where the numbers came from
    # the two stored runs side by side
    t = _check("--table", str(out), str(out))
    assert t.returncode == 0 and "| kane-paper_robot-1s | err_q2_max |" in t.stdout and "FAIL" in t.stdout


def test_all_passing_exits_0_and_bad_input_exits_2(tmp_path, capsys):
    from gyrowheel.cli import main

    f = tmp_path / "cases.toml"
    f.write_text(PASSING)
    assert main(["check", "--cases", str(f), "--quiet"]) == 0
    assert "1 passed, 0 failed" in capsys.readouterr().out
    assert main(["check", "--cases", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope.toml" in err
    assert main(["check", "--cases", str(f), "--engines", "nosuch"]) == 2
    assert "unknown engine" in capsys.readouterr().err


def test_a_case_of_an_unknown_engine_is_an_error_not_a_crash(tmp_path):
    f = tmp_path / "cases.toml"
    f.write_text(PASSING.replace('engine = "kane"', 'engine = "nosuch"'))
    cases = check.load_cases([f])
    res = check.run_case(cases[0], reference=lambda *a: None)
    assert res.status == "error" and "nosuch" in res.message


def test_the_default_cases_are_the_suites():
    files = check.case_files()
    # every model's suite, from the package (gyrowheel/models/<model>/cases/)
    from gyrowheel import models

    want = []
    for m in models.names():  # each model's folder in registry order, its files sorted
        pkg = ROOT / "src" / "gyrowheel" / "models" / m / "cases"
        want += sorted(p.resolve() for p in pkg.glob("cross_validation*.toml"))
    assert [f.resolve() for f in files] == want and len(want) >= 3
    cases = check.load_cases(files)
    assert len(cases) >= 30 and len({c["id"] for c in cases}) == len(cases)


def test_the_constraints_pin_versions_inside_the_engine_ranges():
    # pyproject gives ranges (docs/engine_versions.md), constraints.txt one tested set inside them
    import tomllib

    from packaging.requirements import Requirement

    extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["engines"]
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, version = line.partition("==")
            pins[name.strip().lower()] = version.strip()
    assert len(extra) >= 4
    for req in map(Requirement, extra):
        assert req.name.lower() in pins, f"constraints.txt pins no {req.name}"
        assert req.specifier.contains(pins[req.name.lower()]), f"{req.name} {pins[req.name.lower()]} not in {req.specifier}"
        assert not str(req.specifier).startswith("=="), f"{req.name}: a range, not a pin"
