"""Property-based tests over the scenario space (hypothesis): every input either refused in one
line or run to a clean end.

Generated TOML documents, valid (inside the validated ranges), mutated (one value made huge,
tiny, negative, NaN, of the wrong type, an unknown key, deep nesting) and garbage (random text
and bytes, non-UTF-8), go through ``gyrowheel simulate`` for every installed engine and through
``gyrowheel compare``, in-process (``gyrowheel.cli.main``). Every case must end as

- exit 0, a whole trajectory file whose stop reason is stated (``end``, ``fall``, ``domain``,
  ``error`` or ``budget``; said on stdout when not ``end``) and no NaN unless the stop is
  ``domain`` or ``error``; or
- exit 2 with exactly one ``gyrowheel: error:`` line and no output file;

never an exception (a traceback), a run past its wall budget plus set-up slack (a hang), or a
partial or temporary file left behind. The cases run short (duration <= 0.05 s) under
``--max-wall`` and ``--max-steps``. This is the bounded profile (fixed seed, derandomized, a
few dozen cases per engine, ~60 s in all); bench/fuzz.py runs the long one and records counts.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from gyrowheel import engines
from gyrowheel.cli import main
from gyrowheel.trajectory import Trajectory

MAX_WALL = 1.0  # s: --max-wall of every case
MAX_STEPS = 200_000  # --max-steps of every case
# a case that takes longer than its wall budget plus this is a hang (set-up is not budgeted:
# engine imports and compilation on the first case of an engine take a few seconds)
HANG_SLACK_S = 60.0
STOPS = ("end", "fall", "domain", "error", "budget")
# diagnostics whose NaN is a documented value, not a failure: PyBullet's contact_depth is NaN
# while Bullet has no contact point (docs/engines/pybullet.md); every other column must be finite
NAN_MEANS = {"contact_depth": "pybullet: no contact point this step"}
FUZZ_ENGINES = ("kane", "mujoco", "pybullet", "pinocchio", "exudyn")

# --- generating TOML ---------------------------------------------------------------------------


def toml_value(v) -> str:
    """A TOML literal for a Python value (floats keep nan/inf, tables inline)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_document(doc: dict) -> str:
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def _f(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _signal(level: float):
    return st.one_of(
        _f(-level, level),
        st.fixed_dictionaries({"type": st.just("step"), "t0": _f(0, 0.05), "after": _f(-level, level),
                               "rise": _f(1e-3, 0.05)}),
        st.fixed_dictionaries({"type": st.just("sine"), "amplitude": _f(-level, level), "frequency": _f(0, 20)}),
        st.fixed_dictionaries({"type": st.just("ramp"), "t0": _f(0, 0.02), "t1": _f(0.03, 0.06),
                               "start": _f(-level, level), "end": _f(-level, level)}),
    )


@st.composite
def valid_docs(draw) -> dict:
    """A scenario document inside the validated ranges (models/gyrover/limits.py), short."""
    doc = {"name": draw(st.sampled_from(["fz", "fuzz case", "ünïcode"])),
           "duration": draw(_f(0.005, 0.05))}
    params = draw(st.fixed_dictionaries({}, optional={
        "g": _f(0, 30), "Mw": _f(0.05, 50), "Mp": st.one_of(st.just(0.0), _f(1e-3, 100)),
        "Mg": st.one_of(st.just(0.0), _f(1e-3, 50)), "Rw": _f(0.02, 2),
        "Rg": st.one_of(st.just(0.0), _f(1e-3, 1))}))
    if params:
        doc["params"] = params
    ini = draw(st.fixed_dictionaries({}, optional={
        "q2_deg": _f(-60, 60), "q1": _f(-100, 100), "q3": _f(-100, 100), "q4": _f(-1000, 1000),
        "u1": _f(-50, 50), "u2": st.one_of(_f(-50, 50), st.just("steady")), "u3": _f(-100, 100),
        "Omega": _f(-1e4, 1e4)}))
    if ini.get("u2") == "steady":
        ini["u1"] = 0.0
    if ini:
        doc["initial"] = ini
    inputs = draw(st.fixed_dictionaries({}, optional={"T1eq": _signal(1.0), "T2": _signal(5.0)}))
    if inputs:
        doc["inputs"] = inputs
    fr = draw(st.one_of(st.just(None),
                        st.fixed_dictionaries({"model": st.just("bearing"), "mu": _f(0, 1)}),
                        st.fixed_dictionaries({"model": st.just("rolling"), "mu": _f(0, 1)}),
                        st.fixed_dictionaries({"model": st.just("yaw_pitch"), "mu_yaw": _f(0, 1),
                                               "mu_pitch": _f(0, 1)})))
    if fr:
        doc["friction"] = fr
    if draw(st.booleans()):
        doc["events"] = {"fall_angle_deg": draw(_f(65, 85))}
    return doc


WEIRD_NUMBERS = [1e308, -1e308, 1e300, 1e-300, -1e-300, 5e-324, 0.0, -0.0, -1.0, 1e9, -1e9, 1e12, 1e-9,
                 1e-15, 1e6, float("nan"), float("inf"), float("-inf"), 10**30, -(10**19), 0, 1, 2**63 - 1]
WRONG_TYPES = ["text", "", True, False, [], [1.0, 2.0], {}, {"a": 1}, "1.5", "nan"]
FIELDS = [("duration",), ("params", "g"), ("params", "Mw"), ("params", "Mp"), ("params", "Mg"),
          ("params", "Rw"), ("params", "Rg"), ("initial", "q2"), ("initial", "q2_deg"), ("initial", "q4"),
          ("initial", "u1"), ("initial", "u2"), ("initial", "u3"), ("initial", "Omega"), ("initial", "q7"),
          ("inputs", "T1eq"), ("inputs", "T2"), ("friction", "mu"), ("events", "fall_angle_deg"), ("name",)]


@st.composite
def mutated_docs(draw) -> dict:
    """A valid document with one thing broken."""
    doc = draw(valid_docs())
    kind = draw(st.sampled_from(["number", "type", "unknown", "nesting", "drop"]))
    path = draw(st.sampled_from(FIELDS))
    if kind == "drop":
        doc.pop(draw(st.sampled_from(["name", "duration", "params", "initial"])), None)
        return doc
    if kind == "unknown":
        tab = draw(st.sampled_from([None, "params", "initial", "inputs", "friction", "events"]))
        key = draw(st.sampled_from(["Rw ", "mass", "q9", "omega", "type", "x" * 200]))
        (doc if tab is None else doc.setdefault(tab, {}))[key] = 1.0
        return doc
    if kind == "number":
        val = draw(st.sampled_from(WEIRD_NUMBERS))
    elif kind == "type":
        val = draw(st.sampled_from(WRONG_TYPES))
    else:  # deep nesting
        val = 1.0
        for _ in range(draw(st.integers(2, 60))):
            val = {"deeper": val}
    if path[0] == "inputs" and kind == "number" and draw(st.booleans()):
        val = {"type": "sine", "amplitude": val, "frequency": draw(st.sampled_from([1.0, 1e9, 1e300]))}
    if len(path) == 1:
        doc[path[0]] = val
    else:
        tab = doc.setdefault(path[0], {})
        if path == ("initial", "q2_deg"):
            tab.pop("q2", None)
        if path == ("initial", "q2"):
            tab.pop("q2_deg", None)
        tab[path[1]] = val
    if path[0] == "friction" and "model" not in doc["friction"]:
        doc["friction"]["model"] = "rolling"
    return doc


def garbage() -> st.SearchStrategy:
    """Bytes that are not a scenario: random bytes (mostly not UTF-8), text, broken TOML."""
    return st.one_of(
        st.binary(min_size=0, max_size=300),
        st.text(max_size=300).map(lambda s: s.encode("utf-8", "surrogatepass")),
        st.sampled_from([b"\xff\xfe\x00name = 'x'", b"name = 'x'\nduration = 0.01\n\x80\x81", b"[[[[",
                         b"name = \"x\"\nduration = 0.01\n[params\n", b"duration = 1e999999\n",
                         b"name = 'x'\nduration = 0.01\n" + b"[a]\n" * 3 + b"[a]\n",
                         b"a = " + b"[" * 3000 + b"]" * 3000, b"a = " + b"{b = " * 500 + b"1" + b"}" * 500]),
    )


@st.composite
def cases(draw):
    """(family, TOML bytes, --force?)."""
    fam = draw(st.sampled_from(["valid", "mutated", "mutated", "garbage"]))
    if fam == "valid":
        data = toml_document(draw(valid_docs())).encode()
    elif fam == "mutated":
        try:
            data = toml_document(draw(mutated_docs())).encode("utf-8", "surrogatepass")
        except TypeError:
            data = b"not = [toml"
    else:
        data = draw(garbage())
    return fam, data, draw(st.booleans())


# --- running a case -----------------------------------------------------------------------------


def run_cli(argv) -> tuple:
    """(exit code, stdout, stderr, exception or None, wall s) of ``gyrowheel argv`` in-process."""
    out, err = io.StringIO(), io.StringIO()
    exc = None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy's overflow warnings: not the CLI's own lines
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as e:
                rc = e.code if isinstance(e.code, int) else 1
            except BaseException as e:  # noqa: BLE001 - any exception is a traceback for the user
                rc, exc = None, e
    return rc, out.getvalue(), err.getvalue(), exc, time.perf_counter() - t0


def _error_lines(err: str) -> list:
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("gyrowheel: warning:",
                                                                                 "gyrowheel: notice:"))]


def check_simulate(engine: str, data: bytes, force: bool, folder: Path) -> str:
    """Run one case; returns its outcome (``exit0_<stop>`` or ``exit2``); AssertionError otherwise."""
    folder.mkdir(parents=True, exist_ok=True)
    scen = folder / "case.toml"
    scen.write_bytes(data)
    out = folder / "out.csv"
    if out.exists():
        out.unlink()
    argv = ["simulate", "--engine", engine, "--scenario", str(scen), "--out", str(out), "--quiet",
            "--max-wall", str(MAX_WALL), "--max-steps", str(MAX_STEPS)] + (["--force"] if force else [])
    rc, so, se, exc, wall = run_cli(argv)
    what = f"{engine} case {data[:400]!r} force={force}"
    assert exc is None, f"traceback: {type(exc).__name__}: {exc} ({what})"
    assert "Traceback" not in se and "Traceback" not in so, f"a traceback was printed ({what}): {se[-2000:]}"
    assert wall <= MAX_WALL + HANG_SLACK_S, f"hang: {wall:.1f} s ({what})"
    left = [p.name for p in folder.iterdir() if p.name not in ("case.toml", "out.csv")]
    assert not left, f"temporary or partial files left: {left} ({what})"
    if rc == 2:
        lines = _error_lines(se)
        assert len(lines) == 1 and lines[0].startswith("gyrowheel: error:"), f"not one error line: {se!r} ({what})"
        assert not out.exists(), f"exit 2 but {out} was written ({what})"
        return "exit2"
    assert rc == 0, f"exit {rc}: {se[-1000:]} ({what})"
    assert not _error_lines(se), f"exit 0 with error output {se!r} ({what})"
    tr = Trajectory.read_csv(out)  # whole: it parses, with its metadata line
    stop = tr.stop
    assert stop.reason in STOPS, f"stop reason {stop.reason!r} ({what})"
    assert len(tr) >= 1
    if stop.reason != "end":
        assert f"stopped early ({stop.reason})" in so and stop.message, f"stop not stated: {so!r} ({what})"
    assert tr.meta["stop"]["reason"] == stop.reason
    if stop.reason not in ("domain", "error"):
        bad = [c for c in tr.columns if c not in NAN_MEANS and not np.all(np.isfinite(tr[c]))]
        assert not bad, f"NaN/inf in {bad} with stop {stop.reason!r} ({what})"
    return f"exit0_{stop.reason}"


def check_compare(engine_names, data: bytes, force: bool, folder: Path) -> str:
    """One case through ``gyrowheel compare`` (repeats 1, no progress)."""
    folder.mkdir(parents=True, exist_ok=True)
    scen = folder / "case.toml"
    scen.write_bytes(data)
    out = folder / "cmp"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    argv = ["compare", "--scenario", str(scen), "--engines", ",".join(engine_names), "--repeats", "1",
            "--out", str(out), "--quiet", "--max-wall", str(MAX_WALL), "--max-steps", str(MAX_STEPS)]
    argv += ["--force"] if force else []
    rc, so, se, exc, wall = run_cli(argv)
    what = f"compare case {data[:400]!r} force={force}"
    assert exc is None, f"traceback: {type(exc).__name__}: {exc} ({what})"
    assert "Traceback" not in se, f"a traceback was printed ({what})"
    assert wall <= (len(engine_names) + 1) * MAX_WALL + HANG_SLACK_S, f"hang: {wall:.1f} s ({what})"
    if rc == 2:
        lines = _error_lines(se)
        assert len(lines) == 1 and lines[0].startswith("gyrowheel: error:"), f"not one error line: {se!r} ({what})"
        assert not out.exists(), f"exit 2 but {out} was made ({what})"
        return "exit2"
    assert rc == 0, f"exit {rc}: {se[-1000:]} ({what})"
    doc = json.loads((out / "compare.json").read_text())
    assert doc["reference"]["stop"]["reason"] in STOPS
    for r in doc["engines"]:
        assert r["status"] in ("ok", "error", "missing"), r
        assert r["status"] != "error" or r.get("message"), r
    # no temporary file left behind; the one hidden file is the tool's manifest (gyrowheel.output)
    tmp = [p for p in out.rglob(".*") if p.is_file() and p.name != ".gyrowheel-manifest.json"]
    assert not tmp, f"temporary files left: {tmp}"
    assert not (out / ".gyrowheel.lock").exists()  # the lock is released, whatever the outcome
    return "exit0_compare"


# --- the bounded CI profile -------------------------------------------------------------------

COUNTS: dict = {}
CI = settings(max_examples=int(os.environ.get("GYROWHEEL_FUZZ_EXAMPLES", "24")), deadline=None,
              derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.function_scoped_fixture])


def _engines():
    return [e for e in FUZZ_ENGINES if engines.is_available(e)[0]]


@pytest.mark.parametrize("engine", FUZZ_ENGINES)
def test_simulate_fuzz(engine, tmp_path):
    from conftest import require_engine

    require_engine(engine)
    seen = {}

    @CI
    @given(case=cases())
    def one(case):
        fam, data, force = case
        k = check_simulate(engine, data, force, tmp_path / "case")
        seen[k] = seen.get(k, 0) + 1

    one()
    COUNTS[engine] = seen
    # the generator reaches both ends: refusals and runs
    assert seen.get("exit2", 0) > 0 and sum(v for k, v in seen.items() if k.startswith("exit0")) > 0, seen


def test_compare_fuzz(tmp_path):
    names = [e for e in ("mujoco", "exudyn") if engines.is_available(e)[0]] or ["kane"]
    seen = {}

    @settings(CI, max_examples=4)
    @given(case=cases())
    def one(case):
        fam, data, force = case
        k = check_compare(names, data, force, tmp_path / "c")
        seen[k] = seen.get(k, 0) + 1

    one()
    assert sum(seen.values()) == 4, seen


def test_known_bad_cases_end_cleanly(tmp_path):
    """The issue's cases: huge duration, huge Omega, a nanometre wheel, each through every engine."""
    docs = {
        "duration": b'name = "d"\nduration = 1e9\n',
        "omega": b'name = "o"\nduration = 0.01\n[initial]\nOmega = 1e9\n',
        "tiny_wheel": b'name = "r"\nduration = 0.01\n[params]\nRw = 1e-9\n',
    }
    seen = {}
    for e in _engines():
        for name, data in docs.items():
            for force in (False, True):
                seen[(e, name, force)] = check_simulate(e, data, force, tmp_path / "k")
    for e in _engines():
        # without --force every one is refused in one line (outside the validated ranges)
        assert all(seen[(e, n, False)] == "exit2" for n in docs), seen
        assert seen[(e, "duration", True)] == "exit2"  # the sample grid: 1e12 rows > --max-samples
    assert seen[("kane", "omega", True)].startswith("exit0")
