"""Side-by-side comparison: every engine against the Kane reference on one scenario.

The reference is the Kane engine at rtol = atol = 1e-12 (its error there is ~1e-11, docs/kane.md),
sampled on the same grid as the engines. Each engine runs ``repeats`` times for timing (the
trajectory of the first run is kept); an engine that is not installed, or fails, is reported
as such and the others still run.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import engines as eng
from .. import metrics as mx
from . import closed_loop
from ..kane.engine import REFERENCE_SETTINGS
from ..provenance import provenance
from ..output import OutputDir, mkdirs, safe_stem
from ..trajectory import Trajectory, _jsonable, write_atomic

__all__ = ["REFERENCE_SETTINGS", "EngineResult", "Comparison", "run_compare",
           "write_compare", "settings_summary", "TABLE_COLUMNS", "to_doc", "markdown_table",
           "text_table"]


# (metric key, column title, format)
TABLE_COLUMNS = [
    ("err_lean_max", "lean err max [rad]", "{:.2e}"),
    ("err_heading_max", "heading err max [rad]", "{:.2e}"),
    ("err_path_max", "path err max [m]", "{:.2e}"),
    ("err_spin_rate_max", "{spin_rate} err max [rad/s]", "{:.2e}"),
    ("work_corrected_drift_max_rel", "invariant err after work W (rel)", "{:.1e}"),
    ("drift_max_rel", "raw invariant drift (rel)", "{:.1e}"),
    ("input_work_max_rel", "work W of inputs, friction (rel)", "{:.1e}"),
    ("slip_max", "slip max [m/s]", "{:.1e}"),
    ("penetration_max", "penetration max [m]", "{:.1e}"),
    ("residual_max", "constraint residual", "{:.1e}"),
    ("nutation_hz", "nutation [Hz]", "{:.3f}"),
    ("turn_rate", "turn rate [rad/s]", "{:.4f}"),
    ("wall_per_sim_s_median", "wall / sim s [ms]", "ms"),
]


@dataclass
class EngineResult:
    engine: str
    status: str  # "ok", "missing" or "error"
    message: str = ""
    settings: dict = field(default_factory=dict)
    versions: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    traj: Trajectory | None = None


@dataclass
class Comparison:
    scenario: object
    reference: Trajectory
    results: list
    linear_nutation_hz: float
    command: list = field(default_factory=list)
    targets: dict = field(default_factory=dict)  # the user's accuracy targets over the model's

    def verdicts(self, targets: dict | None = None):
        """Both verdicts per engine (gyrowheel.harness.verdict): accurate against the model's
        targets (``targets`` or this comparison's override some), unchanged against the suite."""
        from . import verdict

        return verdict.of_comparison(to_doc(self, provenance_too=False), {**self.targets, **(targets or {})})


def settings_summary(engine: str, settings: dict) -> str:
    """The settings a reader needs to tell runs apart: the engine's knob and what it declares shown."""
    try:
        sp = eng.spec(engine)
        inert = sp.unused(settings)
        keys = [k for k in (sp.knob,) + tuple(sp.shown) if k in settings and k not in inert]
    except ValueError:  # stored results of an engine this build does not have
        keys = [k for k in ("dt", "rtol") if k in settings]
    return " ".join(f"{k}={settings[k]}" for k in keys if settings[k] is not None)


def used_settings(engine: str, settings: dict) -> dict:
    """The settings the run's configuration reads (EngineSpec.unused left out)."""
    try:
        inert = eng.spec(engine).unused(settings)
    except ValueError:
        inert = frozenset()
    return {k: v for k, v in settings.items() if k not in inert}


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def run_compare(scenario, engine_names=None, *, duration: float | None = None,
                sample: float = 1e-3, settings: dict | None = None, repeats: int = 3,
                quiet: bool = False) -> Comparison:
    """Run the reference and each engine; ``settings`` maps engine name -> its settings."""
    settings = settings or {}
    # not named: every engine that builds the scenario's model
    engine_names = list(engine_names or [n for n in eng.names() if eng.spec(n).builds(scenario.model)])
    for name in engine_names:
        if name not in eng.ENGINES:
            raise ValueError(f"unknown engine {name!r}; known: {', '.join(eng.ENGINES)}")
    if duration is not None:
        scenario = scenario.with_duration(duration)
    _log(f"reference: kane at rtol = atol = 1e-12, {scenario.name}, {scenario.duration:g} s", quiet)
    ref = eng.simulate("kane", scenario, REFERENCE_SETTINGS, sample=sample)
    check_reference(ref)
    results = []
    for i, name in enumerate(engine_names):
        st = dict(settings.get(name, {}))
        try:
            versions = eng.spec(name).versions()
        except eng.EngineUnavailable as e:
            _log(f"[{i + 1}/{len(engine_names)}] {name}: not installed: {e}", quiet)
            results.append(EngineResult(name, "missing", str(e), st))
            continue
        _log(f"[{i + 1}/{len(engine_names)}] {name}: {repeats} run(s) of {scenario.duration:g} s", quiet)
        walls, setups, traj = [], [], None
        try:
            for r in range(repeats):
                t0 = time.perf_counter()
                tr = eng.simulate(name, scenario, st, sample=sample)
                walls.append(tr.meta["timing"]["run_s"])
                setups.append(tr.meta["timing"]["setup_s"])
                if traj is None:
                    traj = tr
                total = time.perf_counter() - t0
                rest = total - tr.meta["timing"]["setup_s"] - tr.meta["timing"]["run_s"]
                _log(f"    run {r + 1}: set-up {tr.meta['timing']['setup_s']:.3g} s, "
                     f"simulation {tr.meta['timing']['run_s']:.3g} s, energies and provenance {rest:.3g} s "
                     f"({total:.3g} s wall in all)", quiet)
        except (eng.EngineError, eng.SettingsError, ValueError, RuntimeError) as e:
            _log(f"    {name} failed: {e}", quiet)
            results.append(EngineResult(name, "error", f"{type(e).__name__}: {e}", st, versions))
            continue
        m = mx.all_metrics(traj, ref, walls, setups)
        m.update(closed_loop.compare_metrics(traj, ref))  # {} unless the scenario has a controller
        results.append(EngineResult(name, "ok", traj.stop.message, traj.meta["settings"], versions, m, traj))
    return Comparison(scenario, ref, results, mx.linearised_nutation(scenario))


def check_reference(ref) -> None:
    """ValueError (one line) when the reference stopped early for a budget: every engine would be
    judged against a shorter run than the one asked for (a fall or a domain stop is physics, and
    the engines must stop there too)."""
    if ref.stop.reason == "budget":
        raise ValueError(f"the reference stopped early ({ref.stop.message}); no comparison is made against a "
                         "truncated reference: raise --max-wall or --max-steps")


def _fmt(key: str, fmt: str, v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, str):
        return "-" if v in ("nan", "inf", "-inf") else v
    if fmt == "ms":
        return f"{1e3 * v:.3g}"
    return fmt.format(v)


def _role_metric(ref, role: str, fn):
    """``fn(t, column)`` on the reference's column of ``role``; NaN where the model has none."""
    col = ref_spec(ref).role(role)
    return fn(ref.t, ref[col]) if col else math.nan


def ref_spec(ref):
    from .. import models

    return models.get(ref.meta.get("model") or models.DEFAULT)


def to_doc(cmp: Comparison, provenance_too: bool = True) -> dict:
    """The stored form of a comparison (compare.json), from which every table and plot is made."""
    doc = {
        "kind": "gyrowheel-compare",
        "scenario": cmp.scenario.to_dict(),
        "reference": {"engine": "kane", "settings": cmp.reference.meta["settings"],
                      "trajectory": "trajectories/reference.csv",
                      "nutation_hz": _role_metric(cmp.reference, "lean", lambda t, y: mx.nutation_frequency(
                          t, y, ref_spec(cmp.reference).lean_frequency_min_hz)),
                      "nutation_hz_linearised": cmp.linear_nutation_hz,
                      "turn_rate": _role_metric(cmp.reference, "heading", mx.turn_rate),
                      "stop": cmp.reference.meta["stop"]},
        "engines": [
            {"engine": r.engine, "status": r.status, "message": r.message, "settings": r.settings,
             "versions": r.versions, "metrics": r.metrics,
             "trajectory": f"trajectories/{safe_stem(r.engine)}.csv" if r.traj is not None else None}
            for r in cmp.results
        ],
        "command": cmp.command,
        "targets": dict(cmp.targets),
    }
    if provenance_too:  # the versions of every engine's packages in this comparison (no engine named here)
        doc["provenance"] = provenance(tuple(dict.fromkeys(
            dist for r in cmp.results if r.engine in eng.ENGINES for dist, _ in eng.spec(r.engine).packages)))
    return doc


# ------------------------------------------------------------------- reading compare.json back
STATUSES = ("ok", "missing", "error")
TEXT_METRICS = ("stop", "invariant")  # the metrics that are words (metrics.all_metrics); the rest are numbers


class ResultsError(ValueError):
    """A stored result that does not have its schema; the message names the file and the field."""


def _need(cond: bool, where: str, msg: str) -> None:
    if not cond:
        raise ResultsError(f"{where}: {msg}")


def _is_num(v, none: bool = True) -> bool:
    """A number as stored: int, float, or the strings _jsonable writes for the non-finite ones."""
    return ((v is None and none) or (isinstance(v, (int, float)) and not isinstance(v, bool))
            or v in ("nan", "inf", "-inf"))


def check_doc(doc, where: str) -> dict:
    """compare.json as a dict, checked field by field against the schema ``to_doc`` writes (the
    fields every table, plot, verdict and report reads); ResultsError naming the file and field."""
    from .. import models

    _need(isinstance(doc, dict), where, f"must be a JSON object (a comparison), got {type(doc).__name__}")
    for k in ("scenario", "reference", "engines"):
        _need(k in doc, where, f"missing {k!r} (not a compare.json written by gyrowheel compare)")
    sc = doc["scenario"]
    _need(isinstance(sc, dict), where, "'scenario' must be an object")
    _need(isinstance(sc.get("name"), str) and sc["name"] != "", where, "scenario.name must be a non-empty string")
    _need(_is_num(sc.get("duration"), none=False) and sc["duration"] > 0, where,
          "scenario.duration must be a positive number")
    _need(isinstance(sc.get("description", ""), str), where, "scenario.description must be a string")
    model = sc.get("model", models.DEFAULT)
    _need(model in models.MODELS, where, f"scenario.model {model!r} is not a known model ({', '.join(models.MODELS)})")
    ref = doc["reference"]
    _need(isinstance(ref, dict), where, "'reference' must be an object")
    _need(isinstance(ref.get("trajectory"), str), where, "reference.trajectory must be a file name")
    stop = ref.get("stop")
    _need(isinstance(stop, dict) and isinstance(stop.get("reason"), str) and _is_num(stop.get("t"), none=False),
          where, "reference.stop must be an object with a reason (string) and t (number)")
    for k in ("nutation_hz", "nutation_hz_linearised", "turn_rate"):
        _need(_is_num(ref.get(k)), where, f"reference.{k} must be a number or null")
    engines_ = doc["engines"]
    _need(isinstance(engines_, list), where, "'engines' must be a list")
    for i, e in enumerate(engines_):
        at = f"engines[{i}]"
        _need(isinstance(e, dict), where, f"{at} must be an object")
        _need(isinstance(e.get("engine"), str) and e["engine"] != "", where, f"{at}.engine must be a non-empty string")
        _need(e.get("status") in STATUSES, where, f"{at}.status must be one of {', '.join(STATUSES)}, "
                                                  f"got {e.get('status')!r}")
        _need(isinstance(e.get("message", ""), (str, type(None))), where, f"{at}.message must be a string")
        for k in ("settings", "versions", "metrics"):
            _need(isinstance(e.get(k, {}), dict), where, f"{at}.{k} must be an object")
        for k, v in e.get("metrics", {}).items():
            ok = _is_num(v) or isinstance(v, bool) or (k in TEXT_METRICS and isinstance(v, str))
            _need(ok, where, f"{at}.metrics.{k} must be a number or null" + (" or a string" if k in TEXT_METRICS else "")
                  + f", got {v!r}"[:80])
        _need(e.get("trajectory") is None or isinstance(e["trajectory"], str), where,
              f"{at}.trajectory must be a file name or null")
        if e["status"] == "ok":
            _need(isinstance(e.get("trajectory"), str), where, f"{at}: an ok run needs its trajectory file")
    cmd = doc.get("command")
    _need(cmd is None or (isinstance(cmd, list) and all(isinstance(c, str) for c in cmd)), where,
          "'command' must be a list of strings")
    tg = doc.get("targets", {})
    _need(isinstance(tg, dict) and all(_is_num(v, none=False) for v in tg.values()), where,
          "'targets' must be an object of metric = number")
    prov = doc.get("provenance", {})
    _need(isinstance(prov, dict), where, "'provenance' must be an object")
    for k in ("machine", "git", "versions"):
        _need(isinstance(prov.get(k, {}), dict), where, f"provenance.{k} must be an object")
    return doc


def load_doc(path) -> dict:
    """compare.json read and checked (:func:`check_doc`); ResultsError naming the file."""
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ResultsError(f"{where}: cannot be read ({e})") from None
    try:
        doc = json.loads(text)
    except ValueError as e:
        raise ResultsError(f"{where}: not valid JSON ({e})") from None
    return check_doc(doc, where)


# the two tables of markdown_table: accuracy against the reference, then physics and cost
ACCURACY_KEYS = ("err_lean_max", "err_heading_max", "err_path_max", "err_spin_rate_max", "work_corrected_drift_max_rel")


def _model(doc: dict) -> str | None:
    sc = doc.get("scenario")
    return sc.get("model") if isinstance(sc, dict) else None


def _metric(doc: dict, r: dict, key: str):
    """A run's metric by its role name, or the column name it was stored under (compare.json
    files written before the role names: ``err_q2_max`` for the robot's lean)."""
    return mx.get_metric(r["metrics"], key, _model(doc), None)


def _has(doc: dict, key: str) -> bool:
    return any(r["status"] == "ok" and isinstance(_metric(doc, r, key), (int, float))
               and math.isfinite(_metric(doc, r, key)) for r in doc["engines"])


def _label(doc: dict, title: str) -> str:
    """A column title with the model's column names filled in (``{spin_rate}`` -> ``u3``)."""
    if "{" not in title:
        return title
    from .. import models

    name = _model(doc) or models.DEFAULT
    spec = models.get(name) if name in models.MODELS else models.get(models.DEFAULT)
    return title.format(**{r: spec.role(r) or r for r in ("spin_rate", "lean", "heading", "spin")})


def _md_rows(doc: dict, cols, with_settings: bool) -> list[str]:
    head = ["engine"] + (["settings"] if with_settings else []) + [_label(doc, c) for _, c, _ in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["engines"]:
        lead = [r["engine"]] + ([settings_summary(r["engine"], r["settings"]) if r["status"] == "ok"
                                 else f"{r['status']}: {r['message']}"] if with_settings else [])
        if r["status"] != "ok":
            row = lead + ["-"] * len(cols)
        else:
            row = lead + [_fmt(k, f, _metric(doc, r, k)) for k, _, f in cols]
        lines.append("| " + " | ".join(str(x) for x in row) + " |")
    return lines


def markdown_table(doc: dict) -> str:
    """Two tables (accuracy; physics and cost), columns without a value in any run left out,
    stops and the reference's numbers below."""
    acc = [c for c in TABLE_COLUMNS if c[0] in ACCURACY_KEYS and _has(doc, c[0])]
    rest = [c for c in TABLE_COLUMNS if c[0] not in ACCURACY_KEYS and _has(doc, c[0])]
    lines = _md_rows(doc, acc, True) + [""] + _md_rows(doc, rest, False)
    stops = [f"{r['engine']} stopped: {r['metrics'].get('stop')} at {r['metrics'].get('stop_t', 0):.3g} s"
             for r in doc["engines"] if r["status"] == "ok" and r["metrics"].get("stop", "end") != "end"]
    ref = doc["reference"]
    lines.append("")
    if stops:
        lines += ["Stops: " + "; ".join(stops) + ".", ""]
    lines.append(f"Reference (kane, rtol = atol = 1e-12): nutation {_fmt('', '{:.4f}', ref['nutation_hz'])} Hz "
                 f"(linearised about the steady turn: {_fmt('', '{:.4f}', ref['nutation_hz_linearised'])} Hz), "
                 f"turn rate {_fmt('', '{:.4f}', ref['turn_rate'])} rad/s, "
                 f"stop: {ref['stop']['reason']} at {ref['stop']['t']:g} s. Errors are maxima over the run "
                 f"against the reference. I is the invariant: {_invariants_text(doc)}; raw drift = max |I - I(0)| / |I(0)|; "
                 "invariant err after work W = "
                 f"max |I - I(0) - W| / |I(0)|, where W(t) is the work of the inputs ({_inputs_text(doc)}) and of "
                 "friction computed from the engine's own trajectory, so I - I(0) - W is zero for an exact "
                 "solution in every scenario, driven or not (docs/metrics.md). Wall time is the median of "
                 "the repeats, simulation only (set-up excluded).")
    return "\n".join(lines) + "\n"


def _spec_of(doc: dict):
    from .. import models

    name = _model(doc) or models.DEFAULT
    return models.get(name) if name in models.MODELS else models.get(models.DEFAULT)


def _invariants_text(doc: dict) -> str:
    return " or ".join(_spec_of(doc).invariant_names.values()) or "none declared"


def _inputs_text(doc: dict) -> str:
    return ", ".join(f"{i.doc or i.name} {i.name}" for i in _spec_of(doc).inputs) or "none"


def text_table(doc: dict) -> str:
    keys = ["err_lean_max", "err_heading_max", "err_path_max", "work_corrected_drift_max_rel", "slip_max",
            "wall_per_sim_s_median"]
    cols = [(k, t, f) for k, t, f in TABLE_COLUMNS if k in keys and _has(doc, k)]
    head = ["engine", "settings"] + [_label(doc, t) for _, t, _ in cols]
    rows = []
    for r in doc["engines"]:
        if r["status"] != "ok":
            rows.append([r["engine"], f"{r['status']}: {r['message']}"] + [""] * len(cols))
        else:
            rows.append([r["engine"], settings_summary(r["engine"], r["settings"])]
                        + [_fmt(k, f, _metric(doc, r, k)) for k, _, f in cols])
    width = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    out = ["  ".join(str(x).ljust(w) for x, w in zip(head, width))]
    out += ["  ".join(str(x).ljust(w) for x, w in zip(row, width)) for row in rows]
    return "\n".join(out)


def write_compare(cmp: Comparison, out_dir, plots: bool = True, parents: bool = True) -> Path:
    """trajectories/*.csv, compare.json (metrics + provenance), compare.csv, compare.md, plots/.

    Through :class:`gyrowheel.output.OutputDir`: names from data become safe file stems, every
    write stays inside ``out_dir`` and follows no symlink, a second run into the same folder
    refuses while this one runs. The folder is made consistent: the trajectories and plots that
    an earlier compare there wrote (its manifest) and this one did not are removed, and nothing
    else; compare.json goes first and is written last, so an interrupted rerun leaves no result
    that mixes two runs. ``parents``: create missing parent folders of ``out_dir``."""
    with OutputDir(out_dir, parents=parents) as od:
        out = od.root
        od.forget("compare.json")
        mkdirs(out / "trajectories")
        cmp.reference.write_csv(out / "trajectories" / "reference.csv")
        for r in cmp.results:
            if r.traj is not None:
                r.traj.write_csv(out / "trajectories" / f"{safe_stem(r.engine)}.csv")
        od.remove_stale("trajectories")
        doc = to_doc(cmp)
        head = ["engine", "status", "settings"] + [k for k, _, _ in TABLE_COLUMNS]
        lines = [",".join(head)]
        for r in cmp.results:
            vals = [r.engine, r.status, _csv_cell(json.dumps(used_settings(r.engine, r.settings), sort_keys=True))]
            vals += ["" if not isinstance(mx.get_metric(r.metrics, k, cmp.scenario.model, None), (int, float))
                     else repr(float(mx.get_metric(r.metrics, k, cmp.scenario.model))) for k, _, _ in TABLE_COLUMNS]
            lines.append(",".join(vals))
        write_atomic(out / "compare.csv", "\n".join(lines) + "\n")
        from . import verdict

        md = (f"# {cmp.scenario.name}: engines against the Kane reference over {cmp.scenario.duration:g} s\n\n"
              + markdown_table(doc) + "\n## Verdicts\n\n" + verdict.markdown(verdict.of_comparison(doc, cmp.targets)))
        md += closed_loop.compare_section(cmp.reference, {r.engine: r.traj for r in cmp.results if r.traj is not None},
                                          out / "plots", cmp.scenario.name) if plots else ""
        write_atomic(out / "compare.md", md)
        if plots:
            from .plots import overlay_plots

            overlay_plots(cmp.reference, {r.engine: r.traj for r in cmp.results if r.traj is not None},
                          out / "plots", cmp.scenario.name)
        od.remove_stale("plots")
        write_atomic(out / "compare.json", json.dumps(_jsonable(doc), indent=1, sort_keys=True) + "\n")
    return out


def _csv_cell(text: str) -> str:
    """One CSV field (RFC 4180: quoted, quotes doubled), so that a JSON cell reads back as JSON."""
    return '"' + text.replace('"', '""') + '"'
