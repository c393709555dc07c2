"""Work-precision sweeps: each engine's accuracy knob against the Kane reference at rtol 1e-12.

Results are a tidy CSV table, one row per (engine, variant, setting, scenario, metric), that a
second run appends to or resumes: a configuration whose rows are already there (same engine
version, settings, scenario and duration) is not run again. Each finished configuration is
written at once, so Ctrl-C keeps every finished row.
"""

from __future__ import annotations

import csv
import io
import datetime as _dt
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from .. import engines as eng
from .. import metrics as mx
from ..progress import Progress
from ..provenance import provenance
from ..output import OutputDir, check_target
from .compare import check_reference
from ..trajectory import write_atomic
from ..kane.engine import REFERENCE_SETTINGS

__all__ = ["declared_sweeps", "run_bench", "load_rows", "wide", "summary", "FIELDS", "BENCH_METRICS",
           "horizons", "split_by_horizon", "complete_keys"]

FIELDS = ["run_key", "engine", "engine_version", "variant", "knob", "knob_value", "settings", "scenario",
          "duration", "metric", "value", "note", "created_utc", "model"]

# errors by role (the robot's err_lean_max is err_q2_max; both read, metrics.with_aliases)
BENCH_METRICS = ["err_lean_max", "err_heading_max", "err_path_max", "err_spin_rate_max", "drift_max_rel",
                 "work_corrected_drift_max_rel", "slip_max",
                 "penetration_max", "residual_max", "wall_per_sim_s_median", "wall_per_sim_s_min",
                 "setup_s_median", "nutation_hz"]


def declared_sweeps(engine_names) -> dict:
    """engine -> [(variant label, fixed settings, knob, knob values)], as each engine declares it."""
    return {e: list(eng.spec(e).sweep) for e in engine_names}


def _settings_for(knob: str, value: float, fixed: dict) -> dict:
    s = dict(fixed)
    s[knob] = value
    if knob == "rtol":
        s.setdefault("atol", value * 1e-2)
    return s


def _run_key(engine, version, settings, scenario, duration, model=None) -> str:
    """What identifies a configuration (a rerun skips it). The model joins the key for every
    model but the default one, so that the robot's rows stored before the model axis still count."""
    from .. import models

    parts = [engine, version, settings, scenario, duration]
    if model is not None and model != models.DEFAULT:
        parts.append(model)
    return json.dumps(parts, sort_keys=True)


def _upgrade(table: Path) -> None:
    """A bench.csv from before the model column gets it (the default model), rewritten whole."""
    from .. import models

    if not table.is_file() or table.stat().st_size == 0:
        return
    with open(table, newline="") as fh:
        head = next(csv.reader(fh), [])
    if "model" in head or not head:
        return
    rows = load_rows(table)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({**r, "model": r.get("model") or models.DEFAULT})
    write_atomic(table, buf.getvalue())


# the fields every stored row needs (a file from before the model column lacks only "model")
_REQUIRED = [f for f in FIELDS if f != "model"]


def load_rows(path, warn=None) -> list[dict]:
    """The rows of a bench.csv that are whole: a torn line (cut by a kill or a full disk), a row
    with NUL bytes or with a non-numeric knob value, duration or value is dropped, and ``warn``
    (default: stderr) gets one line naming the file and the lines dropped; never half-trusted."""
    path = Path(path)
    if not path.is_file():
        return []
    out, bad = [], []
    with open(path, newline="", errors="replace") as fh:
        text = fh.read()
    if "\0" in text:
        lines = text.split("\n")
        bad += [i + 1 for i, ln in enumerate(lines) if "\0" in ln]
        text = "\n".join(ln for ln in lines if "\0" not in ln)
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None or not set(_REQUIRED) <= set(reader.fieldnames):
        raise ValueError(f"{path}: not a bench table (its header must name {', '.join(_REQUIRED)})")
    for r in reader:
        # every field of the file's header present (a torn line lacks its last ones), no extra field
        ok = all(r.get(k) is not None for k in reader.fieldnames) and None not in r
        if ok:
            try:
                float(r["knob_value"]), float(r["duration"]), float(r["value"])
            except (TypeError, ValueError):
                ok = False
        if ok:
            out.append(r)
        else:
            bad.append(reader.line_num)
    if bad:
        msg = (f"{path}: {len(bad)} damaged row(s) dropped (line(s) {', '.join(map(str, bad[:5]))}"
               f"{', ...' if len(bad) > 5 else ''}); their configurations run again")
        (warn or (lambda m: print(f"gyrowheel: warning: {m}", file=sys.stderr)))(msg)
    return out


def complete_keys(rows: list[dict]) -> set:
    """The configurations whose rows are all there: each ends with its ``stop_t`` row, or is one
    ``status`` row (a failed configuration); a configuration cut short is not done."""
    return {r["run_key"] for r in rows if r.get("metric") in ("stop_t", "status")}


def wide(rows: list[dict]) -> list[dict]:
    """One record per configuration with its metrics as floats (for plots and summaries)."""
    recs = {}
    done = complete_keys(rows)  # a configuration cut short is not a result
    for r in rows:
        if r["run_key"] not in done:
            continue
        rec = recs.setdefault(r["run_key"], {
            "engine": r["engine"], "engine_version": r["engine_version"], "variant": r["variant"],
            "knob": r["knob"], "knob_value": float(r["knob_value"]), "settings": r["settings"],
            "scenario": r["scenario"], "duration": float(r["duration"]), "note": r.get("note", ""),
            "model": r.get("model") or None})
        try:
            rec[r["metric"]] = float(r["value"])
        except (TypeError, ValueError):
            rec[r["metric"]] = math.nan
        if r.get("note"):
            rec["note"] = r["note"]
    return [mx.with_aliases(rec, rec.get("model")) for rec in recs.values()]


def horizons(records: list[dict]) -> list[float]:
    """The simulated durations (s) present in bench records, sorted."""
    return sorted({r["duration"] for r in records})


def split_by_horizon(records: list[dict]) -> dict:
    """horizon (s) -> the records of that horizon: a file that mixes durations is read as
    one table per horizon (its errors, summaries and fitted orders are not comparable)."""
    return {h: [r for r in records if r["duration"] == h] for h in horizons(records)}


def summary(records: list[dict], thresholds=(1e-3, 1e-6), metric: str = "err_lean_max") -> list[dict]:
    """For each engine and scenario, the cheapest configuration (wall per simulated second)
    whose lean error over the run is within each threshold; None where none reaches it."""
    out = []
    # keyed by horizon too: errors grow with the simulated time, so runs of different
    # durations are never mixed in one summary row
    keys = sorted({(r["engine"], r["scenario"], r["duration"]) for r in records})
    for engine, scen, dur in keys:
        rs = [r for r in records if r["engine"] == engine and r["scenario"] == scen and r["duration"] == dur
              and np.isfinite(r.get(metric, np.nan)) and np.isfinite(r.get("wall_per_sim_s_median", np.nan))
              and not r.get("note")]  # runs that stopped early or failed do not count
        row = {"engine": engine, "scenario": scen, "duration": dur}
        for thr in thresholds:
            ok = [r for r in rs if r[metric] <= thr]
            best = min(ok, key=lambda r: r["wall_per_sim_s_median"]) if ok else None
            row[thr] = best
        out.append(row)
    return out


def summary_markdown(records, thresholds=(1e-3, 1e-6)) -> str:
    lines = ["| engine | scenario | horizon [s] | " + " | ".join(f"cheapest for lean err <= {t:g} rad (error, wall/sim s)" for t in thresholds) + " |",
             "|---|---|---|" + "---|" * len(thresholds)]
    for row in summary(records, thresholds):
        cells = []
        for t in thresholds:
            b = row[t]
            if b is None:
                cells.append("not reached")
            else:
                cells.append(f"{b['variant']} {b['knob']}={b['knob_value']:g} ({b['err_lean_max']:.1e} rad, "
                             f"{1e3 * b['wall_per_sim_s_median']:.3g} ms)")
        lines.append(f"| {row['engine']} | {row['scenario']} | {row['duration']:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run_bench(out_dir, scenario_names=("paper_robot", "paper_disk"), engine_names=None, *,
              duration: float = 3.0, repeats: int = 3, sample: float = 1e-3, sweeps: dict | None = None,
              fixed: dict | None = None, quiet: bool = False, parents: bool = True) -> dict:
    """Run the sweeps, appending to out_dir/bench.csv; returns counts (run, skipped, failed).

    ``sweeps``: engine -> variants (default: what each engine declares); ``fixed``: engine ->
    settings held in every run of that engine (``--set``)."""
    from .. import scenarios

    with OutputDir(out_dir, parents=parents) as od:
        return _run_bench(od.root, scenario_names, engine_names, duration=duration, repeats=repeats, sample=sample,
                          sweeps=sweeps, fixed=fixed, quiet=quiet)


def _run_bench(out: Path, scenario_names, engine_names, *, duration, repeats, sample, sweeps, fixed, quiet) -> dict:
    from .. import scenarios

    table = out / "bench.csv"
    engine_names = list(engine_names or eng.names())
    for e in engine_names:
        if e not in eng.ENGINES:
            raise ValueError(f"unknown engine {e!r}; known: {', '.join(eng.ENGINES)}")
    sweeps = sweeps or declared_sweeps(engine_names)
    fixed = fixed or {}
    scs = [scenarios.load(n).with_duration(duration) for n in scenario_names]
    _upgrade(table)
    old_rows = load_rows(table)
    have = complete_keys(old_rows)
    other = sorted({float(r["duration"]) for r in old_rows} - {float(duration)})
    if other and not quiet:
        print(f"bench: {table} also holds runs over {', '.join(f'{d:g}' for d in other)} s; this run's "
              f"{duration:g} s rows are kept apart (summaries, fitted orders and plots are per horizon)",
              file=sys.stderr)
    versions = {}
    for e in engine_names:
        try:
            versions[e] = eng.spec(e).versions()
        except eng.EngineUnavailable as err:
            versions[e] = None
            if not quiet:
                print(f"{e}: not installed, skipped: {err}", file=sys.stderr)
    jobs = []
    for sc in scs:
        for e in engine_names:
            if versions[e] is None:
                continue
            for variant, held, knob, values in sweeps.get(e, []):
                for v in values:
                    st = _settings_for(knob, v, {**held, **fixed.get(e, {})})
                    if not eng.spec(e).builds(sc.model):
                        continue
                    key = _run_key(e, versions[e], st, sc.name, duration, sc.model)
                    jobs.append((sc, e, variant, knob, v, st, key))
    todo = [j for j in jobs if j[6] not in have]
    counts = {"configurations": len(jobs), "skipped_done": len(jobs) - len(todo), "run": 0, "failed": 0}
    prov_path = out / "bench_provenance.jsonl"
    check_target(prov_path, "provenance")
    with open(prov_path, "a") as ph:
        ph.write(json.dumps({"created_utc": _now(), "command": sys.argv, "duration": duration, "repeats": repeats,
                             "provenance": provenance(tuple(d for e in engine_names for d, _ in eng.spec(e).packages))}, default=str) + "\n")
    refs = {}
    prog = Progress("bench", len(todo), unit="runs", enabled=not quiet)
    new_file = not table.is_file() or table.stat().st_size == 0
    check_target(table, "bench table")  # never appended through a symlink, into a FIFO or a device
    with open(table, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        if new_file:
            w.writeheader()
            fh.flush()
        try:
            for i, (sc, e, variant, knob, v, st, key) in enumerate(todo):
                if sc.name not in refs:
                    refs[sc.name] = eng.simulate("kane", sc, REFERENCE_SETTINGS, sample=sample)
                    check_reference(refs[sc.name])  # a budget-truncated reference would make every error 0
                if not quiet and not prog.tty:
                    print(f"bench [{i + 1}/{len(todo)}] {sc.name} {e} {variant} {knob}={v:g}", file=sys.stderr, flush=True)
                rows = _measure(refs[sc.name], sc, e, versions[e], variant, knob, v, st, key, duration, repeats, sample)
                w.writerows(rows)
                fh.flush()
                os.fsync(fh.fileno())
                counts["run"] += 1
                if rows and rows[0]["note"].startswith("error"):
                    counts["failed"] += 1
                prog(i + 1)
        except KeyboardInterrupt:  # the finished configurations are kept; the one under way is not written
            prog.close()
            raise
    prog.close()
    return counts


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _measure(ref, sc, e, version, variant, knob, v, st, key, duration, repeats, sample) -> list[dict]:
    base = {"run_key": key, "engine": e, "engine_version": json.dumps(version, sort_keys=True),
            "variant": variant, "knob": knob, "knob_value": repr(float(v)),
            "settings": json.dumps(st, sort_keys=True), "scenario": sc.name, "duration": repr(float(duration)),
            "created_utc": _now(), "model": sc.model}
    walls, setups, traj = [], [], None
    try:
        for _ in range(repeats):
            tr = eng.simulate(e, sc, st, sample=sample)
            walls.append(tr.meta["timing"]["run_s"])
            setups.append(tr.meta["timing"]["setup_s"])
            traj = traj or tr
            if tr.stop.reason != "end":
                break  # a run that left the domain is not timed again
    except Exception as err:  # a failed configuration is a result too (one row, with the reason)
        msg = f"error: {type(err).__name__}: {err}".replace("\n", " ")[:300]
        return [dict(base, metric="status", value="nan", note=msg)]
    m = mx.all_metrics(traj, ref, walls, setups)
    note = "" if traj.stop.reason == "end" else f"stopped: {traj.stop.reason} at {traj.stop.t:.4g} s"
    rows = []
    for k in BENCH_METRICS:
        val = m.get(k)
        if val is None:
            continue
        rows.append(dict(base, metric=k, value=repr(float(val)), note=note))
    rows.append(dict(base, metric="stop_t", value=repr(float(traj.stop.t)), note=note))
    return rows
