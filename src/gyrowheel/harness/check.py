"""The tolerance suite outside pytest: every case of every model's cross_validation*.toml
(``gyrowheel/models/<model>/cases/``, shipped with the package) on the engines installed here,
with the measured value of each metric (``gyrowheel check``).

A case runs ``engine`` on ``scenario`` for ``horizon`` s with ``settings`` and compares every
metric named in ``tolerance`` (gyrowheel.metrics, docs/metrics.md) with the Kane reference at
``REFERENCE_SETTINGS``; the stop reason must be the case's ``stop`` (default ``end``) for both,
and, for a model with a heading, the run must have turned at least half as far as the reference
did (the same checks as tests/test_cross_validation.py). Nothing is installed: point a venv with another engine
version at it (docs/engine_versions.md). :func:`versions_table` sets stored runs side by side.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["CASE_GLOB", "default_case_dirs", "case_files", "load_cases", "CaseResult", "run_case",
           "run_check", "summary_line", "case_line", "versions_table", "versions_summary", "installed_versions",
           "read_report", "failed"]

CASE_GLOB = "cross_validation*.toml"
_FAILING = ("fail", "error")


def default_case_dirs() -> list[Path]:
    """Every registered model's tolerance suite folder (``<package>/cases``), installed with the
    package, so that ``check`` works from a wheel as from a checkout."""
    from importlib import resources

    from .. import models

    out = []
    for m in models.names():
        d = resources.files(models.get(m).package).joinpath("cases")
        if d.is_dir():
            out.append(Path(str(d)))
    return out


def case_files(paths=None) -> list[Path]:
    """The case files: each path a file or a folder (its cross_validation*.toml); default every
    model's suite. ValueError (one line) when none is found."""
    paths = default_case_dirs() if not paths else [Path(p) for p in paths]
    out = []
    for p in paths:
        if p.is_dir():
            found = sorted(p.glob(CASE_GLOB))
            if not found:
                raise ValueError(f"--cases {str(p)!r}: no {CASE_GLOB} in this folder")
            out += found
        elif p.is_file():
            out.append(p)
        else:
            raise ValueError(f"--cases {str(p)!r}: no such file or folder (each model's suite is "
                             "gyrowheel/models/<model>/cases/; give --cases PATH)")
    return out


CASE_KEYS = ("engine", "scenario", "horizon", "tolerance", "settings", "measured", "stop", "why")
MAX_HORIZON_S = 3600.0  # a case is a test: an hour of simulated time is far past any suite's


def _number(v, where: str, *, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where}: expected a finite number, got {v!r}")
    if positive and not v > 0:
        raise ValueError(f"{where}: must be positive, got {v!r}")
    if v < 0:
        raise ValueError(f"{where}: must not be negative, got {v!r}")
    return float(v)


def _numbers(v, where: str) -> dict:
    if not isinstance(v, dict):
        raise ValueError(f"{where}: expected a table of metric = number, got {v!r}")
    return {str(k): _number(x, f"{where}.{k}") for k, x in v.items()}


def check_case(c, where: str) -> dict:
    """One ``[[case]]`` table validated: every key known and of its type (ValueError naming the
    file, the case and the key)."""
    from ..trajectory import STOP_REASONS

    if not isinstance(c, dict):
        raise ValueError(f"{where}: expected a table ([[case]]), got {c!r}")
    for k in c:
        if k not in CASE_KEYS:
            raise ValueError(f"{where}: unknown key {k!r}; known: {', '.join(CASE_KEYS)}")
    for key in ("engine", "scenario", "horizon", "tolerance"):
        if key not in c:
            raise ValueError(f"{where}: missing {key!r}")
    for key in ("engine", "scenario", "why", "stop"):
        if key in c and not (isinstance(c[key], str) and c[key]):
            raise ValueError(f"{where}.{key}: expected a non-empty string, got {c[key]!r}")
    horizon = _number(c["horizon"], f"{where}.horizon", positive=True)
    if horizon > MAX_HORIZON_S:
        raise ValueError(f"{where}.horizon: at most {MAX_HORIZON_S:g} s, got {horizon!r}")
    tol = _numbers(c["tolerance"], f"{where}.tolerance")
    if not tol:
        raise ValueError(f"{where}.tolerance: empty (a case asserts at least one metric)")
    measured = _numbers(c.get("measured", {}), f"{where}.measured")
    settings = c.get("settings", {})
    if not isinstance(settings, dict) or not all(
            isinstance(v, (int, float, str, bool)) and not isinstance(v, dict) for v in settings.values()):
        raise ValueError(f"{where}.settings: expected a table of setting = number or string, got {settings!r}")
    if "stop" in c and c["stop"] not in STOP_REASONS:
        raise ValueError(f"{where}.stop: expected one of {', '.join(STOP_REASONS)}, got {c['stop']!r}")
    return dict(c, horizon=horizon, tolerance=tol, measured=measured, settings=dict(settings))


def load_cases(files) -> list[dict]:
    """Every ``[[case]]`` of the files, validated (:func:`check_case`), each with ``file`` and a
    unique ``id``."""
    cases, seen = [], {}
    for f in files:
        try:
            doc = tomllib.loads(Path(f).read_text())
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{f}: not valid TOML: {e}") from None
        except (OSError, UnicodeDecodeError) as e:
            raise ValueError(f"{f}: cannot be read ({e})") from None
        for k in doc:
            if k != "case":
                raise ValueError(f"{f}: unknown top-level key {k!r}; a case file holds [[case]] tables only")
        raw = doc.get("case", [])
        if not isinstance(raw, list):
            raise ValueError(f"{f}: 'case' must be an array of tables ([[case]]), got {raw!r}")
        for i, c in enumerate(raw):
            c = check_case(c, f"{f}: case {i + 1}")
            cid = f"{c['engine']}-{c['scenario']}-{c['horizon']:g}s"
            seen[cid] = seen.get(cid, 0) + 1
            if seen[cid] > 1:
                cid += f"-{seen[cid]}"
            cases.append(dict(c, file=str(f), id=cid))
    return cases


@dataclass
class CaseResult:
    id: str
    engine: str
    scenario: str
    horizon: float
    status: str  # pass, fail, error (the engine raised), missing (not installed)
    message: str = ""
    # metric -> {"value", "tolerance", "measured" (the file's), "ok"}
    values: dict = field(default_factory=dict)
    stop: str = ""
    wall_s: float = 0.0
    file: str = ""
    # the accurate verdict beside it: "yes", "no", "no target", "self-check" (the reference)
    accurate: str = ""
    accuracy: dict = field(default_factory=dict)  # metric -> {"value", "target", "ok"} (ok None: not measured)


def _ok(v, tol) -> bool:
    return v is not None and v <= tol  # NaN compares False: a failure


TURN_MIN_RAD = 0.3  # a heading turn that shows the run did something (0.01 for a run that stops at an event)
SWING_MIN_RAD = 0.05  # else a lean swing, peak to peak (a bicycle running straight: its weave)


def moved(tr, ref, expect: str, spec) -> str | None:
    """None when the case tests something and the run did it too, else why not: the reference's
    heading turned more than TURN_MIN_RAD (0.01 rad for a run that stops at an event) and the
    run's at least half of it; or, where the heading hardly turns (the bicycle on its straight
    runs), the reference's lean swung more than SWING_MIN_RAD peak to peak and the run's at
    least half of it."""
    heading, lean = spec.role("heading"), spec.role("lean")
    need = TURN_MIN_RAD if expect == "end" else 0.01
    if heading:
        turned, ref_turned = abs(tr[heading][-1] - tr[heading][0]), abs(ref[heading][-1] - ref[heading][0])
        if ref_turned > need:
            return None if turned > 0.5 * ref_turned else f"turned {turned:.3g} rad, the reference {ref_turned:.3g} rad"
    if lean:
        swing, ref_swing = float(np.ptp(tr[lean])), float(np.ptp(ref[lean]))
        if ref_swing > SWING_MIN_RAD:
            return None if swing > 0.5 * ref_swing else f"{lean} swung {swing:.3g} rad, the reference {ref_swing:.3g} rad"
    return (f"the reference turned less than {need:g} rad and its lean swung less than {SWING_MIN_RAD:g} rad: "
            "the case tests nothing")


def run_case(case: dict, reference, targets: dict | None = None) -> CaseResult:
    """One case; ``reference(scenario_name, horizon)`` returns the cached reference Trajectory;
    ``targets``: the user's accuracy targets over the model's (the accurate verdict)."""
    from .. import engines, metrics, scenarios

    r = CaseResult(case["id"], case["engine"], case["scenario"], float(case["horizon"]), "pass", file=case["file"])
    try:
        engines.spec(case["engine"]).versions()
    except engines.EngineUnavailable as e:
        r.status, r.message = "missing", str(e)
        return r
    except Exception as e:  # noqa: BLE001 - an unknown engine, or a package that is there but does not import
        r.status, r.message = "error", f"{type(e).__name__}: {e}"
        return r
    expect = case.get("stop", "end")
    t0 = time.perf_counter()
    try:
        sc = scenarios.load(case["scenario"])
        ref = reference(case["scenario"], float(case["horizon"]))
        tr = engines.simulate(case["engine"], sc, dict(case.get("settings", {})), duration=float(case["horizon"]))
    except Exception as e:  # noqa: BLE001 - any engine failure is this case's result, the rest still run
        r.status, r.message, r.wall_s = "error", f"{type(e).__name__}: {e}", time.perf_counter() - t0
        return r
    r.wall_s = time.perf_counter() - t0
    r.stop = tr.stop.reason
    m = metrics.all_metrics(tr, ref)
    measured = case.get("measured", {})
    for k, tol in case["tolerance"].items():
        v = metrics.get_metric(m, k, sc.model, None)
        v = None if v is None else float(v)
        r.values[k] = {"value": v, "tolerance": float(tol), "measured": measured.get(k), "ok": _ok(v, tol)}
    problems = []
    if ref.stop.reason != expect:
        problems.append(f"the reference stopped with {ref.stop.reason!r}, the case expects {expect!r}")
    if tr.stop.reason != expect:
        problems.append(f"stopped with {tr.stop.reason!r} ({tr.stop.message}), the case expects {expect!r}")
    bad = [k for k, d in r.values.items() if not d["ok"]]
    if bad:
        problems.append("outside tolerance: " + ", ".join(bad))
    why = moved(tr, ref, expect, sc.spec)
    if why:
        problems.append(why)
    stale = [k for k, tol in case["tolerance"].items() if k not in measured or not measured[k] <= tol]
    if stale:
        problems.append("the file's measurement is missing or already outside the tolerance: " + ", ".join(stale))
    if problems:
        r.status, r.message = "fail", "; ".join(problems)
    from .targets import accuracy as _accuracy
    from .targets import targets_for

    r.accurate, rows = _accuracy(m, targets_for(sc.model, case["scenario"], targets), sc.model)
    r.accuracy = {k: {"value": v, "target": t, "ok": ok} for k, v, t, ok in rows}
    if engines.spec(case["engine"]).reference:
        r.accurate = "self-check"
    return r


def installed_versions(names) -> dict:
    """{engine: {distribution: version}, None when not installed, or {"error": why} when the
    package is installed but does not import}."""
    from .. import engines
    from ..provenance import package_version

    out = {}
    for n in names:
        try:
            out[n] = engines.spec(n).versions()
        except engines.EngineUnavailable:
            out[n] = None
        except Exception as e:  # noqa: BLE001 - e.g. a wheel whose shared libraries do not match
            dists = {d: package_version(d) for d, _ in engines.spec(n).packages}
            out[n] = dict(dists, error=f"{type(e).__name__}: {str(e).splitlines()[0][:160]}")
    return out


def run_check(files=None, engine_names=None, progress=None, targets: dict | None = None) -> dict:
    """Run every case (of ``engine_names``, default all) and return the report: ``versions``,
    ``cases`` (CaseResult dicts), ``counts``, ``provenance``."""
    from .. import engines
    from ..kane.engine import REFERENCE_SETTINGS
    from ..provenance import provenance

    files = case_files(files)
    cases = load_cases(files)
    if engine_names:
        unknown = [n for n in engine_names if n not in engines.ENGINES]
        if unknown:
            raise ValueError(f"--engines: unknown engine {unknown[0]!r}; known: {', '.join(engines.ENGINES)}")
        cases = [c for c in cases if c["engine"] in engine_names]
    cache = {}

    def reference(name, horizon):
        if (name, horizon) not in cache:
            from .. import scenarios

            cache[(name, horizon)] = engines.simulate("kane", scenarios.load(name), REFERENCE_SETTINGS,
                                                      duration=horizon)
        return cache[(name, horizon)]

    results = []
    for i, c in enumerate(cases):
        res = run_case(c, reference, targets)
        results.append(res)
        if progress:
            progress(f"[{i + 1}/{len(cases)}] {case_line(res)}")
    names = list(dict.fromkeys(c["engine"] for c in cases))
    counts = {s: sum(r.status == s for r in results) for s in ("pass", "fail", "error", "missing")}
    counts["accurate"] = {a: sum(r.accurate == a for r in results) for a in ("yes", "no", "no target", "self-check")}
    dists = tuple(d for n in names if n in engines.ENGINES for d, _ in engines.spec(n).packages)
    return {"kind": "gyrowheel-check", "files": [str(f) for f in files], "versions": installed_versions(names),
            "cases": [asdict(r) for r in results], "counts": counts, "provenance": provenance(dists)}


def failed(report: dict) -> bool:
    return any(c["status"] in _FAILING for c in report["cases"])


def _g(v) -> str:
    return "nan" if v is None else f"{v:.3g}"


def case_line(r) -> str:
    """``PASS mujoco-paper_robot-3s  err_q2_max 6.6e-04 <= 1e-03, ...`` (a CaseResult or its dict)."""
    d = r if isinstance(r, dict) else asdict(r)
    head = f"{d['status'].upper():7s} {d['id']}"
    if d["status"] in ("missing", "error"):
        return f"{head}  {d['message']}"
    vals = ", ".join(f"{k} {_g(v['value'])} {'<=' if v['ok'] else '>'} {v['tolerance']:.3g}"
                     for k, v in d["values"].items())
    tail = f"  ({d['message']})" if d["status"] == "fail" else ""
    acc = d.get("accurate", "")
    if acc in ("yes", "no"):
        miss = [f"{k} {_g(v['value'])} > {v['target']:.3g}" for k, v in d.get("accuracy", {}).items() if v["ok"] is False]
        acc = "accurate" if acc == "yes" else "NOT accurate: " + ", ".join(miss)
    return f"{head}  {vals}{tail}" + (f"  | {acc}" if acc else "")


def summary_line(report: dict) -> str:
    c = report["counts"]
    a = c.get("accurate", {})
    acc = (f"; accurate against the targets: {a.get('yes', 0)} yes, {a.get('no', 0)} no, "
           f"{a.get('no target', 0)} without a target, {a.get('self-check', 0)} self-check(s)") if a else ""
    return (f"unchanged: {c['pass']} passed, {c['fail']} failed, {c['error']} errors, {c['missing']} not installed "
            f"({len(report['cases'])} cases from {len(report['files'])} file(s)){acc}")


def versions_table(reports: list, engine: str) -> str:
    """Markdown: one row per (case, metric) of ``engine``, one column per stored report that has
    the engine (its version, and numpy's), the tolerance last; FAIL marks a value outside it."""
    cols, reps = [], []
    for rep in reports:
        vers = rep["versions"].get(engine)
        if not vers or not any(c["engine"] == engine for c in rep["cases"]):
            continue
        npv = (rep.get("provenance", {}).get("versions") or {}).get("numpy")
        cols.append(", ".join(f"{d} {v}" for d, v in vers.items() if d != "error") + (f" (numpy {npv})" if npv else ""))
        reps.append(rep)
    rows = {}
    for j, rep in enumerate(reps):
        for c in rep["cases"]:
            if c["engine"] != engine:
                continue
            if c["status"] in ("missing", "error"):
                rows.setdefault((c["id"], c["status"]), {})[j] = c["message"].replace("|", "/")[:90]
                continue
            for k, v in c["values"].items():
                rows.setdefault((c["id"], k), {"tol": v["tolerance"]})[j] = (
                    f"{_g(v['value'])}{'' if v['ok'] else ' FAIL'}")
            if c["status"] == "fail" and all(v["ok"] for v in c["values"].values()):
                rows.setdefault((c["id"], "stop/turn"), {})[j] = "FAIL: " + c["message"].replace("|", "/")[:90]
    out = ["| case | metric | " + " | ".join(cols) + " | tolerance |", "|---|---|" + "---|" * (len(cols) + 1)]
    for (cid, k), cells in rows.items():
        tol = cells.get("tol")
        out.append(f"| {cid} | {k} | " + " | ".join(str(cells.get(j, "-")) for j in range(len(reps)))
                   + f" | {'' if tol is None else f'{tol:.3g}'} |")
    return "\n".join(out)


def versions_summary(reports: list, engines: list) -> str:
    """Markdown: per engine and stored report, the version, the cases passed / failed / errors,
    and how far its values moved from the first report that has the engine (the largest and
    smallest ratio value / first value over every metric of every case both ran)."""
    out = ["| engine | version | pass | fail | error | value / first column's value: range (case, metric of the extreme) |",
           "|---|---|---|---|---|---|"]
    for e in engines:
        base = None
        for rep in reports:
            vers = rep["versions"].get(e)
            cases = [c for c in rep["cases"] if c["engine"] == e]
            if not vers or not cases:
                continue
            label = ", ".join(f"{d} {v}" for d, v in vers.items() if d != "error")
            npv = (rep.get("provenance", {}).get("versions") or {}).get("numpy")
            label += f" (numpy {npv})" if npv else ""
            n = {s: sum(c["status"] == s for c in cases) for s in ("pass", "fail", "error")}
            vals = {(c["id"], k): v["value"] for c in cases for k, v in c["values"].items()
                    if v["value"] is not None}
            if base is None:
                base, moved = vals, "(the first column)"
            else:
                ratios = [(vals[key] / base[key], key) for key in vals if key in base
                          and base[key] > 1e-300 and vals[key] > 1e-300]
                if ratios:
                    lo, hi = min(ratios), max(ratios)
                    moved = (f"{lo[0]:.4g} ({lo[1][0]}, {lo[1][1]}) to {hi[0]:.4g} ({hi[1][0]}, {hi[1][1]}); "
                             f"{sum(abs(r - 1) < 1e-6 for r, _ in ratios)} of {len(ratios)} equal to 1e-6")
                else:
                    moved = "no value to compare"
            out.append(f"| {e} | {label} | {n['pass']} | {n['fail']} | {n['error']} | {moved} |")
    return "\n".join(out)


def read_report(path) -> dict:
    """A stored ``check --out`` result, checked: a regular file (a FIFO would block the read), JSON
    of the shape run_check writes; ValueError naming the file and the field."""
    import os
    import stat

    p = Path(path)
    try:
        if not stat.S_ISREG(os.stat(p).st_mode):
            raise ValueError(f"{path}: not a regular file")
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read ({e})") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(d, dict) or d.get("kind") != "gyrowheel-check":
        raise ValueError(f"{path}: not a `gyrowheel check --out` result")
    cases = d.get("cases")
    if not isinstance(cases, list) or not isinstance(d.get("versions", {}), dict):
        raise ValueError(f"{path}: 'cases' must be a list and 'versions' an object")
    for i, c in enumerate(cases):
        ok = (isinstance(c, dict) and all(isinstance(c.get(k), str) for k in ("id", "engine", "status", "message"))
              and isinstance(c.get("values"), dict)
              and all(isinstance(v, dict) and isinstance(v.get("tolerance"), (int, float)) and "value" in v
                      for v in c["values"].values()))
        if not ok:
            raise ValueError(f"{path}: cases[{i}] is not a case result (id, engine, status, message, values)")
    return d
