"""The verdict: each stored comparison's engines judged against the tolerance suite.

The suite is every model's ``cross_validation*.toml`` file (``gyrowheel/models/<model>/cases/``) (one ``[[case]]`` per engine, scenario
and horizon: the settings it was measured with, the measurement, the tolerance and why). An
engine run of a comparison is judged by the case with its engine and scenario, the same horizon
and settings that contain the case's; each metric of the case's ``tolerance`` must be at most
the tolerance (and the run must stop for the case's ``stop`` reason, when it names one).
A run without a matching case is reported as such, never as passed.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["suite_files", "load_suite", "judge", "Verdict", "ERROR_SOURCE"]

# where each engine's error comes from (the README's reading of the numbers, docs/engines/)
ERROR_SOURCE = {
    "kane": "The reference's own equations at rtol 1e-10: it agrees with the rtol 1e-12 reference to the "
            "integrator's tolerance.",
    "pinocchio": "A constraint engine (Lagrange + the paper's projection): it agrees with the reference to the "
                 "integrator's tolerance.",
    "exudyn": "Exact rolling constraints (ObjectJointRollingDisc); its error is its trapezoidal rule's, O(h^2) "
              "(the same rule on the Kane equations gives the same numbers).",
    "mujoco": "Its contact model's: frictional contact on a knife-edge rim, first order in the contact time "
              "constant, not its integrator's.",
    "pybullet": "Its contact model's: frictional contact with a 1 mm collision margin, with a floor from its "
                "explicit gyroscopic terms.",
    "drake": "Its contact model's: compliant frictional contact on the rim (docs/engines/drake.md).",
}


def suite_files(suite_dir=None) -> list[Path]:
    """The suite's files: those of ``suite_dir``, else every model's (check.default_case_dirs)."""
    from .check import CASE_GLOB, default_case_dirs

    dirs = [Path(suite_dir)] if suite_dir is not None else default_case_dirs()
    return [f for d in dirs if d.is_dir() for f in sorted(d.glob(CASE_GLOB))]


def load_suite(files) -> list[dict]:
    """Every [[case]] of the files, each with the file it came from (``file``) and its model
    (the case's ``model``, else the model whose package holds the file, else the default)."""
    cases = []
    for f in files:
        doc = tomllib.loads(Path(f).read_text())
        model = _model_of(Path(f))
        for c in doc.get("case", []):
            cases.append(dict(c, file=Path(f).name, model=c.get("model", model)))
    return cases


def _model_of(f: Path) -> str:
    from .. import models

    parts = f.resolve().parts
    if "models" in parts and parts.index("models") + 1 < len(parts) and parts[parts.index("models") + 1] in models.MODELS:
        return parts[parts.index("models") + 1]
    return models.DEFAULT


@dataclass
class Verdict:
    engine: str
    scenario: str
    outcome: str  # "pass", "fail", "no case" (no tolerance for this run), "not run"
    checks: list = field(default_factory=list)  # (metric, measured, tolerance, ok)
    case_file: str = ""
    why: str = ""
    note: str = ""

    @property
    def source(self) -> str:
        return ERROR_SOURCE.get(self.engine, "No reading of this engine's error is recorded yet.")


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


def judge(doc: dict, cases: list[dict]) -> list[Verdict]:
    """A Verdict per engine of a comparison (compare.json as a dict)."""
    from .. import metrics as mx
    from .. import models

    sc = doc["scenario"]
    name, horizon = sc["name"], float(sc["duration"])
    model = sc.get("model") or models.DEFAULT
    out = []
    for e in doc["engines"]:
        if e["status"] != "ok":
            out.append(Verdict(e["engine"], name, "not run", note=f"{e['status']}: {e.get('message', '')}"))
            continue
        mine = [c for c in cases if c.get("engine") == e["engine"] and c.get("scenario") == name
                and c.get("model", model) == model]
        at_h = [c for c in mine if math.isclose(float(c.get("horizon", -1)), horizon)]
        match = [c for c in at_h if _same_settings(c.get("settings", {}), e.get("settings", {}))]
        if not match:
            why = ("no case for this engine and scenario" if not mine else
                   f"the suite's cases are for horizons {sorted({c.get('horizon') for c in mine})} s" if not at_h else
                   "the suite's case uses other settings: " + ", ".join(
                       f"{k}={v}" for c in at_h for k, v in c.get("settings", {}).items()))
            out.append(Verdict(e["engine"], name, "no case", note=why))
            continue
        c = match[0]
        m = e.get("metrics", {})
        checks = []
        for k, tol in c.get("tolerance", {}).items():
            v = mx.get_metric(m, k, model, None)
            ok = isinstance(v, (int, float)) and math.isfinite(v) and v <= tol
            checks.append((k, v, tol, ok))
        if "stop" in c:
            checks.append(("stop", m.get("stop"), c["stop"], m.get("stop") == c["stop"]))
        outcome = "pass" if checks and all(ch[3] for ch in checks) else "fail"
        out.append(Verdict(e["engine"], name, outcome, checks, c["file"], c.get("why", "")))
    return out
