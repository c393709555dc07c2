"""The two verdicts of each engine run: **accurate** and **unchanged**, side by side.

*accurate*: every error the model's accuracy targets name (``models/<model>/targets.toml``,
gyrowheel.harness.targets: physically motivated, per scenario, overridable with ``--target``) is
at most its target. *unchanged*: the run is judged by the tolerance suite (every model's
``cross_validation*.toml``, one ``[[case]]`` per engine, scenario and horizon: the settings it was
measured with, the measurement and a tolerance of a few times it), i.e. nothing moved since the
recorded measurement. The two answer different questions: an engine can be unchanged and
inaccurate (Drake's discrete plant at 1 ms), or accurate with no recorded case yet.

A run of the reference engine (``kane``) is a *self-check*: the reference's equations at the
engine's default tolerance against the same equations at the reference's, reported with its
numbers but never counted as a pass. A run without a target or a case is reported as such.
The cause sentence of each row is the engine's own declaration (``EngineSpec.error_source``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["suite_files", "load_suite", "judge", "Verdict", "error_source", "summary_counts", "lines", "markdown",
           "of_comparison"]


def error_source(engine: str) -> str:
    """Where the engine's error comes from: its declaration's sentence."""
    from .. import engines

    try:
        return engines.spec(engine).error_source or "No reading of this engine's error is declared."
    except ValueError:
        return "Not a registered engine."


def suite_files(suite_dir=None) -> list[Path]:
    """The suite's files: those of ``suite_dir``, else every model's (check.default_case_dirs)."""
    from .check import CASE_GLOB, default_case_dirs

    dirs = [Path(suite_dir)] if suite_dir is not None else default_case_dirs()
    return [f for d in dirs if d.is_dir() for f in sorted(d.glob(CASE_GLOB))]


def load_suite(files) -> list[dict]:
    """Every [[case]] of the files, each with the file it came from (``file``) and its model
    (the case's ``model``, else the model whose package holds the file, else the default)."""
    from .check import load_cases

    cases = []
    for c in load_cases(files):  # validated: one line naming the file, case and key
        f = Path(c["file"])
        cases.append(dict(c, file=f.name, model=c.get("model", _model_of(f))))
    return cases


def _model_of(f: Path) -> str:
    from .. import models

    parts = f.resolve().parts
    if "models" in parts and parts.index("models") + 1 < len(parts) and parts[parts.index("models") + 1] in models.MODELS:
        return parts[parts.index("models") + 1]
    return models.DEFAULT


@dataclass
class Verdict:
    """One engine run's two verdicts.

    ``accurate``: "yes", "no", "no target" (the model has none for this scenario), "not run" or
    "self-check"; ``accuracy``: (metric, measured, target, ok), a metric the run lacks marked
    with measured None and ok None (not measured, not counted). ``outcome`` (unchanged): "pass",
    "fail", "no case", "not run" or "self-check"; ``checks``: (metric, measured, tolerance, ok).
    """

    engine: str
    scenario: str
    outcome: str  # the unchanged verdict
    checks: list = field(default_factory=list)
    case_file: str = ""
    why: str = ""
    note: str = ""
    accurate: str = "no target"
    accuracy: list = field(default_factory=list)
    target_source: str = ""
    target_why: str = ""

    @property
    def unchanged(self) -> str:
        return {"pass": "yes", "fail": "no"}.get(self.outcome, self.outcome)

    @property
    def source(self) -> str:
        return error_source(self.engine)

    def as_dict(self) -> dict:
        return {"engine": self.engine, "scenario": self.scenario,
                "accurate": self.accurate, "accuracy": [list(c) for c in self.accuracy],
                "targets": self.target_source, "targets_why": self.target_why,
                "unchanged": self.unchanged, "checks": [list(c) for c in self.checks],
                "case_file": self.case_file, "case_why": self.why, "note": self.note, "cause": self.source}


def _g(v) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def lines(verdicts) -> list[str]:
    """One line per run: both verdicts and what decided them (the terminal's and compare.md's)."""
    out = []
    for v in verdicts:
        miss = [f"{k} {_g(m)} > {_g(t)}" for k, m, t, ok in v.accuracy if ok is False]
        acc = {"yes": "accurate", "no": "NOT accurate (" + ", ".join(miss) + ")"}.get(v.accurate, v.accurate)
        bad = [f"{k} {_g(m)} > {_g(t)}" for k, m, t, ok in v.checks if not ok]
        unch = {"pass": "unchanged", "fail": "CHANGED (" + ", ".join(bad) + ")"}.get(v.outcome, v.outcome)
        extra = f" [{v.note}]" if v.outcome in ("no case", "not run") and v.note else ""
        out.append(f"{v.engine:10s} {acc}; {unch}{extra}")
    return out


def markdown(verdicts) -> str:
    """The verdict table of compare.md."""
    rows = ["| engine | accurate | error <= target | unchanged | measured <= tolerance |", "|---|---|---|---|---|"]
    for v in verdicts:
        acc = "; ".join(f"{k} {_g(m)} <= {_g(t)} {'ok' if ok else 'MISSES'}" if ok is not None else f"{k} not measured"
                        for k, m, t, ok in v.accuracy)
        chk = "; ".join(f"{k} {_g(m)} <= {_g(t)} {'ok' if ok else 'FAILS'}" for k, m, t, ok in v.checks)
        rows.append(f"| {v.engine} | {v.accurate} | {acc or '-'} | {v.unchanged} | {chk or v.note or '-'} |")
    src = next((v.target_source for v in verdicts if v.target_source), "no targets")
    return ("\n".join(rows) + f"\n\nTargets: {src}. Unchanged: against the tolerance suite "
            "(models/<model>/cases/cross_validation*.toml). The reference engine's row is a self-check.\n")


def summary_counts(verdicts) -> dict:
    """{"accurate": {outcome: n}, "unchanged": {outcome: n}}."""
    out = {"accurate": {}, "unchanged": {}}
    for v in verdicts:
        out["accurate"][v.accurate] = out["accurate"].get(v.accurate, 0) + 1
        out["unchanged"][v.unchanged] = out["unchanged"].get(v.unchanged, 0) + 1
    return out


from .targets import accuracy as _accuracy  # noqa: E402 - kept under its old name


def _same_settings(case: dict, run: dict) -> bool:
    for k, v in case.items():
        if k not in run:
            return False
        r = run[k]
        if isinstance(v, (int, float)) and isinstance(r, (int, float)):
            if not math.isclose(float(v), float(r), rel_tol=1e-12, abs_tol=0.0):
                return False
        elif v != r:
            return False
    return True


def judge(doc: dict, cases: list[dict], overrides: dict | None = None) -> list[Verdict]:
    """Both verdicts per engine of a comparison (compare.json as a dict); ``overrides``: the
    user's accuracy targets (metric -> value) over the model's."""
    from .. import engines
    from .. import metrics as mx
    from .. import models
    from .targets import targets_for

    sc = doc["scenario"]
    name, horizon = sc["name"], float(sc["duration"])
    model = sc.get("model") or models.DEFAULT
    targets = targets_for(model, name, overrides)
    out = []
    for e in doc["engines"]:
        base = dict(target_source=targets.source, target_why=targets.why)
        if e["status"] != "ok":
            out.append(Verdict(e["engine"], name, "not run", note=f"{e['status']}: {e.get('message', '')}",
                               accurate="not run", **base))
            continue
        m = e.get("metrics", {})
        accurate, accuracy = _accuracy(m, targets, model)
        is_reference = e["engine"] in engines.ENGINES and engines.spec(e["engine"]).reference
        mine = [c for c in cases if c.get("engine") == e["engine"] and c.get("scenario") == name
                and c.get("model", model) == model]
        at_h = [c for c in mine if math.isclose(float(c.get("horizon", -1)), horizon)]
        match = [c for c in at_h if _same_settings(c.get("settings", {}), e.get("settings", {}))]
        if not match:
            why = ("no case for this engine and scenario" if not mine else
                   f"the suite's cases are for horizons {sorted({c.get('horizon') for c in mine})} s" if not at_h else
                   "the suite's case uses other settings: " + ", ".join(
                       f"{k}={v}" for c in at_h for k, v in c.get("settings", {}).items()))
            v = Verdict(e["engine"], name, "no case", note=why, accurate=accurate, accuracy=accuracy, **base)
        else:
            c = match[0]
            checks = []
            for k, tol in c.get("tolerance", {}).items():
                val = mx.get_metric(m, k, model, None)
                ok = isinstance(val, (int, float)) and math.isfinite(val) and val <= tol
                checks.append((k, val, tol, ok))
            if "stop" in c:
                checks.append(("stop", m.get("stop"), c["stop"], m.get("stop") == c["stop"]))
            outcome = "pass" if checks and all(ch[3] for ch in checks) else "fail"
            v = Verdict(e["engine"], name, outcome, checks, c["file"], c.get("why", ""), accurate=accurate,
                        accuracy=accuracy, **base)
        if is_reference:  # the reference against itself: numbers shown, never a pass
            v.note = (v.note + "; " if v.note else "") + "self-check: the reference's equations against themselves"
            v.outcome, v.accurate = "self-check", "self-check"
        out.append(v)
    return out


def of_comparison(doc: dict, targets: dict | None = None) -> list[Verdict]:
    """Both verdicts of a stored comparison (compare.json as a dict), against every model's suite."""
    files = suite_files()
    return judge(doc, load_suite(files) if files else [], targets)
