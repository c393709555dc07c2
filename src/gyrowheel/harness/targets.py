"""Accuracy targets: the *accurate* verdict's thresholds, per model and scenario (data).

Each model's package holds ``targets.toml``: a ``[default]`` table (metric = target, ``why``,
``horizon_s``) and ``[scenario.<name>]`` tables that add to or replace it for one scenario. A
user's ``--target KEY=VALUE`` (or ``targets={...}`` in the API) replaces one target for a run.
The file is validated when read: a number per metric (finite, >= 0), a metric name the
metrics know, no unknown table; ValueError naming the file and key otherwise.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources

__all__ = ["Targets", "targets_for", "parse_target", "accuracy", "TEXT_KEYS"]

TEXT_KEYS = ("why",)
META_KEYS = ("why", "horizon_s")


@dataclass(frozen=True)
class Targets:
    """The targets of one run: metric -> target (the metric's unit), and where they come from."""

    values: dict = field(default_factory=dict)
    why: str = ""
    horizon_s: float | None = None
    source: str = ""  # the file (and table) or "--target"
    overridden: tuple = ()  # the metrics a user set


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ValueError(f"{where}: a target is a finite number >= 0, got {v!r}")
    return float(v)


def _table(t, where: str) -> dict:
    if not isinstance(t, dict):
        raise ValueError(f"{where}: expected a table of metric = target")
    out = {}
    for k, v in t.items():
        if k == "why":
            if not isinstance(v, str):
                raise ValueError(f"{where}.why: expected a string")
            out[k] = v
        elif k == "horizon_s":
            out[k] = _number(v, f"{where}.horizon_s")
        else:
            _known_metric(k, where)
            out[k] = _number(v, f"{where}.{k}")
    return out


def _known_metric(key: str, where: str) -> None:
    if not (key.startswith(("err_", "slip_", "drift_", "work_corrected_", "penetration_", "stop_t_err",
                            "invariant_err"))):
        raise ValueError(f"{where}: {key!r} is not an error metric (err_*, slip_*, drift_*, "
                         "work_corrected_*, penetration_*, stop_t_err; docs/metrics.md)")


def _file(model: str):
    from .. import models

    spec = models.get(model)
    return resources.files(spec.package).joinpath("targets.toml")


def _load(model: str) -> tuple[dict, dict, str]:
    f = _file(model)
    where = f"{model}/targets.toml"
    try:
        doc = tomllib.loads(f.read_text())
    except FileNotFoundError:
        return {}, {}, ""
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{where}: not valid TOML: {e}") from None
    for k in doc:
        if k not in ("default", "scenario"):
            raise ValueError(f"{where}: unknown table {k!r}; known: default, scenario")
    default = _table(doc.get("default", {}), f"{where} [default]")
    per = doc.get("scenario", {})
    if not isinstance(per, dict):
        raise ValueError(f"{where}: 'scenario' must hold [scenario.<name>] tables")
    per = {n: _table(t, f"{where} [scenario.{n}]") for n, t in per.items()}
    return default, per, where


def targets_for(model: str, scenario: str, overrides: dict | None = None) -> Targets:
    """The targets of ``scenario`` (a name) of ``model``, with the user's ``overrides``."""
    default, per, where = _load(model)
    t = dict(default)
    src = f"{where} [default]" if default else ""
    if scenario in per:
        t.update(per[scenario])
        src = f"{where} [scenario.{scenario}]"
    over = {}
    for k, v in (overrides or {}).items():
        _known_metric(k, "--target")
        over[k] = _number(v, f"--target {k}")
    t.update(over)
    why = t.pop("why", "")
    horizon = t.pop("horizon_s", None)
    if over:
        src = (src + " and " if src else "") + "--target " + ", ".join(f"{k}={v:g}" for k, v in over.items())
    return Targets(t, why, horizon, src, tuple(over))


def parse_target(text: str) -> tuple[str, float]:
    """``"err_lean_max=1e-3"`` -> ("err_lean_max", 0.001); ValueError naming the option."""
    key, sep, val = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ValueError(f"--target {text!r}: expected METRIC=VALUE, e.g. err_lean_max=8.7e-4")
    _known_metric(key, f"--target {text!r}")
    try:
        v = float(val)
    except ValueError:
        raise ValueError(f"--target {text!r}: {val!r} is not a number") from None
    return key, _number(v, f"--target {key}")


def accuracy(metrics: dict, targets, model: str) -> tuple[str, list]:
    """The accurate verdict of a run's metrics: ("yes" | "no" | "no target", [(metric, value,
    target, ok)]), ok None for a metric the run does not have (not measured, not counted)."""
    from .. import metrics as mx

    if not targets.values:
        return "no target", []
    rows = []
    for k, target in targets.values.items():
        v = mx.get_metric(metrics, k, model, None)
        if not (isinstance(v, (int, float)) and not isinstance(v, bool)):
            rows.append((k, None, target, None))  # not measured by this run
            continue
        rows.append((k, float(v), target, math.isfinite(v) and v <= target))
    judged = [r for r in rows if r[3] is not None]
    if not judged:
        return "no target", rows
    return ("yes" if all(r[3] for r in judged) else "no"), rows
