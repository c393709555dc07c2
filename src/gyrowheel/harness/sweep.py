"""``gyrowheel sweep``: a grid of scenario keys times engines (and engine settings) -> tidy rows.

A grid axis is ``KEY=START:STOP:N`` (N values, both ends included) or ``KEY=V1,V2,...``. A
scenario key is a dotted path into the scenario's TOML form (``initial.u3``,
``initial.q2_deg``, ``params.Rw``, ``events.fall_angle_deg``, ``inputs.T2``, ``duration``),
set on :meth:`Scenario.to_dict` and validated by :func:`scenarios.from_dict`, so that the
scenario's own checks (unknown keys, |lean| < 90 deg, ...) are the only ones. An axis whose
key starts with an engine's name (``mujoco.dt=1e-3,5e-4``) is a grid over that engine's
setting and multiplies only that engine's runs.

One row per engine and grid point (:func:`point_task`): the grid columns named as given, the
engine, its settings, every metric of :func:`metrics.all_metrics` against the Kane reference
at rtol 1e-12 on the same sample grid, and the conditioning beside them (:mod:`.conditioning`:
how much the reference itself amplifies a perturbation of the size of the engine's
initial-state mapping error over the same horizon). Rows go through
:func:`.cluster.run_tasks` (Dask, resumable) into ``OUT/sweep.csv``; ``OUT/sweep.json`` holds
the grid, the command and the provenance.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
import time
import traceback
from pathlib import Path

import numpy as np

from .. import engines as eng
from .. import metrics as mx
from ..kane.engine import REFERENCE_SETTINGS
from ..provenance import provenance
from ..scenarios import Scenario, ScenarioError, from_dict
from ..output import OutputDir, safe_stem
from ..trajectory import _jsonable, write_atomic
from . import conditioning as cond
from .cluster import LocalStart, RowsError, default_workers, read_rows, run_tasks

__all__ = ["parse_grid", "set_key", "scenario_at", "sweep_tasks", "point_task", "run_sweep", "TASK_KEY",
           "write_sweep_json", "check_horizon", "warm_tasks", "Warm",
           "point_tasks", "batched_batch"]

# the fields that identify a sweep task (a rerun skips the ones already in sweep.csv)
TASK_KEY = ("model", "scenario", "duration", "sample", "probe_rad", "point", "engine", "settings")
MAX_POINTS = 100_000  # a grid larger than this is refused before anything runs (a 10,000-point atlas is the use)
# a grid of at least this many points starts its local cluster before building its tasks (the
# build, ~0.2 ms a point, then overlaps the workers' start); a smaller one first builds them, so
# that a grid refused on a point (GridError) starts nothing
EARLY_START_POINTS = 500
WARM_DURATION = 0.05  # simulated s of each engine's warm-up run on a fresh worker


class GridError(ValueError):
    """A malformed --grid; the message names it."""


def _number_or_text(s: str):
    """A number (always a float, as START:STOP:N gives) or the text itself (``RK4``, ``steady``)."""
    s = s.strip()
    try:
        return float(s)
    except ValueError:
        return s


def _setting_text(v) -> str:
    """A grid value as a setting's string (``4`` for an integer setting, ``0.0005``, ``RK4``)."""
    if isinstance(v, float):
        return str(int(v)) if v.is_integer() and abs(v) < 2 ** 53 else repr(v)
    return str(v)


def parse_grid(text: str) -> tuple[str, list]:
    """``KEY=START:STOP:N`` or ``KEY=V1,V2,...`` -> (key, values); GridError naming the axis."""
    if "=" not in text:
        raise GridError(f"--grid {text!r}: expected KEY=START:STOP:N or KEY=V1,V2,...")
    key, spec = (s.strip() for s in text.split("=", 1))
    if not key or any(not p for p in key.split(".")):
        raise GridError(f"--grid {text!r}: empty key")
    if ":" in spec:
        parts = spec.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise GridError(f"--grid {key}: expected START:STOP:N (N a whole number), got {spec!r}") from None
        if n < 1 or not (math.isfinite(a) and math.isfinite(b)):
            raise GridError(f"--grid {key}: N must be >= 1 and START, STOP finite, got {spec!r}")
        if n > MAX_POINTS:  # before the values are made (a 1e9-point axis is 7.5 GiB)
            raise GridError(f"--grid {key}: {n} values is more than {MAX_POINTS}; split the sweep")
        values = [float(v) for v in np.linspace(a, b, n)]
    else:
        values = [_number_or_text(v) for v in spec.split(",") if v.strip()]
        if not values:
            raise GridError(f"--grid {key}: no values in {spec!r}")
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise GridError(f"--grid {key}: values must be finite, got {v!r}")
    if len(set(map(repr, values))) != len(values):
        raise GridError(f"--grid {key}: a value is given twice")
    return key, values


def set_key(doc: dict, key: str, value) -> dict:
    """A copy of the scenario's TOML form with the dotted ``key`` set to ``value`` (an angle's
    ``_deg`` form replaces the radian form and back)."""
    doc = json.loads(json.dumps(doc))
    parts = key.split(".")
    node = doc
    for i, p in enumerate(parts[:-1]):
        nxt = node.get(p, {})
        if not isinstance(nxt, dict):
            # a signal given as a number becomes the table it would be written as
            raise ScenarioError(f"--grid {key}: {'.'.join(parts[:i + 1])} is a value, not a table")
        node[p] = nxt = dict(nxt)
        node = nxt
    leaf = parts[-1]
    if leaf.endswith("_deg"):
        node.pop(leaf[:-4], None)
    else:
        node.pop(leaf + "_deg", None)
    node[leaf] = value
    return doc


def scenario_at(sc: Scenario, point: dict) -> Scenario:
    """The scenario with every ``key: value`` of ``point`` set, validated like a file. A steady
    initial turn (``u2 = "steady"``) is solved again at the new point."""
    d = sc.to_dict()
    for k, v in point.items():
        d = set_key(d, k, v)
    if sc.steady_u2 and "initial.u2" not in point:
        d["initial"] = dict(d["initial"], u2="steady")
    name = sc.name
    try:
        return from_dict(d, source=sc.source or "sweep")
    except ScenarioError as e:
        at = ", ".join(f"{k}={v!r}" for k, v in point.items())
        raise ScenarioError(f"{e} (grid point {at} of {name!r})") from None


def _split_axes(axes: list[tuple[str, list]], engine_names) -> tuple[list, dict]:
    """(scenario axes, {engine: [(setting, values)]}); a setting axis names a command engine."""
    scen, sets = [], {}
    seen = set()
    for k, vals in axes:
        if k in seen:
            raise GridError(f"--grid {k}: given twice")
        seen.add(k)
        head, _, rest = k.partition(".")
        if head in eng.ENGINES:
            if head not in engine_names:
                raise GridError(f"--grid {k}: engine {head!r} is not among --engines ({', '.join(engine_names)})")
            if rest not in eng.spec(head).schema():
                raise GridError(f"--grid {k}: engine {head!r} has no setting {rest!r}; known: "
                                f"{', '.join(eng.spec(head).schema())}")
            sets.setdefault(head, []).append((rest, [_setting_text(v) for v in vals]))
        else:
            scen.append((k, vals))
    return scen, sets


def sweep_tasks(sc: Scenario, axes: list[tuple[str, list]], engine_names, *, settings: dict | None = None,
                duration: float | None = None, sample: float = 1e-3, probe_rad: float = cond.DEFAULT_PROBE_RAD,
                force: bool = False, max_wall_s: float | None = None, warn=None, max_steps: int | None = None,
                batched: bool = True) -> tuple[list[dict], list[str]]:
    """Every (grid point, engine, setting combination) as a task, point-major (so that a batch
    holds the engines of one point and shares its reference runs), and the grid's column names.
    Every point's scenario and every engine's settings are validated here, before anything runs."""
    settings = settings or {}
    if duration is not None:
        sc = sc.with_duration(duration)
    scen_axes, set_axes = _split_axes(axes, list(engine_names))
    n_points = math.prod(len(v) for _, v in scen_axes) if scen_axes else 1
    n_tasks = n_points * sum(math.prod(len(v) for _, v in set_axes.get(e, [])) for e in engine_names)
    if n_tasks > MAX_POINTS:
        raise GridError(f"--grid: {n_tasks} runs is more than {MAX_POINTS}; split the sweep")
    cols = [k for k, _ in scen_axes] + [f"{e}.{k}" for e in engine_names for k, _ in set_axes.get(e, [])]
    combos = {}
    for e in engine_names:
        ax = set_axes.get(e, [])
        combos[e] = []
        for vals in itertools.product(*[v for _, v in ax]):
            grid_st = dict(zip([k for k, _ in ax], vals))
            st = {**settings.get(e, {}), **grid_st}
            eng.spec(e).resolve(st, sc.model)  # SettingsError names the setting now
            combos[e].append(({f"{e}.{k}": v for k, v in grid_st.items()}, st))
    tasks = []
    for vals in itertools.product(*[v for _, v in scen_axes]):
        point = dict(zip([k for k, _ in scen_axes], vals))
        sp = scenario_at(sc, point)
        try:  # the validated and hard ranges, as simulate applies them (issue 17, item 12)
            for line in sp.check_limits(force):
                if warn is not None:
                    warn(line)
        except ValueError as e:
            at = ", ".join(f"{k}={v!r}" for k, v in point.items())
            raise GridError(f"{e} (grid point {at})") from None
        doc = sp.to_dict()
        ref_doc = json.dumps(doc, sort_keys=True)
        for e in engine_names:
            for grid_st, st in combos[e]:
                tasks.append({"model": sc.model, "scenario": sc.name, "duration": float(sp.duration), "sample": float(sample),
                              "probe_rad": float(probe_rad), "point": json.dumps(point, sort_keys=True),
                              "engine": e, "settings": json.dumps(st, sort_keys=True),
                              "grid": {**point, **grid_st}, "scenario_doc": ref_doc, "max_wall_s": max_wall_s,
                              "max_steps": max_steps, "batched": bool(batched),
                              "grid_axes": [k for k, _ in scen_axes]})
    return tasks, cols


@functools.lru_cache(maxsize=8)
def _reference(doc: str, sample: float, probe_rad: float, max_wall_s: float | None = None):
    """(reference, conditioning probe) at one grid point, cached in the worker process so that
    the engines of one point share them; wall time spent."""
    t0 = time.perf_counter()
    sp = from_dict(json.loads(doc), source="sweep")
    ref = eng.simulate("kane", sp, REFERENCE_SETTINGS, sample=sample, max_wall_s=max_wall_s)
    # the conditioning probe, under the same budget (none when the reference itself ran out of it)
    probe = None if ref.stop.reason == "budget" else cond.probe(sp, ref, probe_rad, sample=sample, max_wall_s=max_wall_s)
    return sp, ref, probe, time.perf_counter() - t0


def _point(task: dict, refs: dict | None = None):
    """(scenario, reference, probe, the row so far) of a task's grid point: the reference and its
    conditioning probe shared by the engines of one point (``_reference``'s cache in this worker,
    or ``refs``, a batch's own)."""
    key = (task["scenario_doc"], task["sample"], task["probe_rad"], task.get("max_wall_s"))
    if refs is not None and key in refs:
        sp, ref, probe, ref_wall = refs[key]
        shared = True
    else:
        cached = _reference.cache_info().hits
        sp, ref, probe, ref_wall = _reference(*key)
        shared = _reference.cache_info().hits > cached
        if refs is not None:
            refs[key] = (sp, ref, probe, ref_wall)
    row = dict(task["grid"])
    row.update(grid_axes=task.get("grid_axes", list(json.loads(task["point"]))), engine=task["engine"], settings=task["settings"],
               model=task.get("model", sp.model), scenario=task["scenario"],
               duration=task["duration"], ref_stop=ref.stop.reason, ref_stop_t=float(ref.stop.t),
               ref_wall_s=0.0 if shared else ref_wall)
    return sp, ref, probe, row


def _finish(task: dict, sp, ref, probe, row: dict, tr, sim_wall: float) -> list[dict]:
    """The task's row from its engine run ``tr`` (a Trajectory, or the exception the run raised)."""
    if isinstance(tr, eng.EngineUnavailable):
        return [dict(row, status="missing", message=str(tr))]
    if isinstance(tr, (eng.EngineError, eng.SettingsError, ValueError, RuntimeError, FloatingPointError)):
        return [dict(row, status="error", message=f"{type(tr).__name__}: {tr}"[:300])]
    if isinstance(tr, BaseException):
        raise tr
    t0 = time.perf_counter()
    m = mx.all_metrics(tr, ref)
    m.pop("repeats", None)
    row.update(status="ok", message=tr.stop.message, **m)
    row.update(cond.engine_conditioning(task["engine"], sp, tr, ref, probe, m))
    row.update(sim_wall_s=sim_wall, settings_effective=json.dumps(tr.meta["settings"], sort_keys=True, default=str),
               task_wall_s=sim_wall + time.perf_counter() - t0 + row["ref_wall_s"])
    return [row]


def point_task(task: dict) -> list[dict]:
    """One engine at one grid point: every compare metric, the conditioning, the wall times.
    Top-level and picklable (it runs on Dask workers). An engine that is missing or fails is a
    row with that status, not a crash of the sweep."""
    sp, ref, probe, row = _point(task)
    if ref.stop.reason == "budget":  # never an error against a truncated reference
        return [dict(row, status="budget", message=f"the reference: {ref.stop.message}"[:300])]
    t0 = time.perf_counter()
    try:
        tr = eng.simulate(task["engine"], sp, json.loads(task["settings"]), sample=task["sample"],
                          max_wall_s=task.get("max_wall_s"), max_steps=task.get("max_steps"))
    except (eng.EngineUnavailable, eng.EngineError, eng.SettingsError, ValueError, RuntimeError,
            FloatingPointError) as e:
        tr = e
    return _finish(task, sp, ref, probe, row, tr, time.perf_counter() - t0)


def point_tasks(tasks: list[dict]) -> list[tuple[bool, object]]:
    """A batch of tasks on one worker (cluster._run_batch): those of an engine that steps many
    scenarios at once (``EngineSpec.batch``) with equal settings go to one batched call
    (engines.batched.simulate_batch: the same rows as one by one; a row's ``sim_wall_s`` is its
    share of the batch's wall), the others one by one. [(ok, rows or the error's line)] in order."""
    from ..engines.batched import simulate_batch

    out: list = [None] * len(tasks)
    refs: dict = {}
    groups: dict = {}
    for j, t in enumerate(tasks):
        try:
            batched = t.get("batched", True) and eng.spec(t["engine"]).batch is not None
        except ValueError:
            batched = False
        if batched:
            groups.setdefault((t["engine"], t["settings"], t["sample"], t.get("max_wall_s"), t.get("max_steps")),
                              []).append(j)
        else:
            out[j] = _one(point_task, t)
    for (engine, settings, sample, max_wall_s, max_steps), idx in groups.items():
        if len(idx) == 1:
            out[idx[0]] = _one(point_task, tasks[idx[0]])
            continue
        try:
            points = {j: _point(tasks[j], refs) for j in idx}
            run = [j for j in idx if points[j][1].stop.reason != "budget"]
            for j in idx:
                if j not in run:
                    out[j] = (True, [dict(points[j][3], status="budget",
                                          message=f"the reference: {points[j][1].stop.message}"[:300])])
            t0 = time.perf_counter()
            trs = simulate_batch(engine, [points[j][0] for j in run], json.loads(settings), sample=sample,
                                 max_wall_s=max_wall_s, max_steps=max_steps)
            share = (time.perf_counter() - t0) / max(len(run), 1)
            for j, tr in zip(run, trs):
                out[j] = _one(lambda t, j=j, tr=tr: _finish(t, *points[j], tr, share), tasks[j])
        except Exception as e:  # noqa: BLE001 - the group's tasks fail as their one-by-one runs would
            line = traceback.format_exception_only(type(e), e)[-1].strip()
            for j in idx:
                if out[j] is None:
                    out[j] = (False, line)
    return out


def _one(fn, task):
    try:
        return True, list(fn(task) or [])
    except Exception as e:  # noqa: BLE001 - a failing task is reported, the batch goes on
        return False, traceback.format_exception_only(type(e), e)[-1].strip()


point_task.many = point_tasks  # cluster._run_batch hands a worker's whole batch to it


class Warm:
    """A worker's warm-up (picklable: :class:`.cluster.WarmPlugin` sends it to every worker): the
    base scenario's point for every engine of the sweep over WARM_DURATION, so that a fresh
    worker loads its numba caches and imports its engines once, before its first batch. What
    it computes is dropped (and the reference cache it filled is cleared)."""

    def __init__(self, tasks: list[dict]):
        self.tasks = tasks

    def __call__(self) -> None:
        try:
            for t in self.tasks:
                point_task(t)
        finally:
            _reference.cache_clear()


def warm_tasks(sc: Scenario, engine_names, *, settings: dict | None = None, sample: float = 1e-3,
               probe_rad: float = cond.DEFAULT_PROBE_RAD) -> list[dict]:
    """The warm-up tasks: the base scenario (no grid value set) for every engine, short."""
    try:
        tasks, _ = sweep_tasks(sc, [], engine_names, settings=settings, duration=WARM_DURATION, sample=sample,
                               probe_rad=probe_rad, force=True)
    except (GridError, ScenarioError, ValueError):
        return []
    return tasks


def _fmt_s(values) -> str:
    return ", ".join(f"{v:g}" for v in sorted(values))


def check_horizon(csv_path, tasks: list[dict], axes: list[str]) -> None:
    """One output folder holds one horizon (docs/cli.md): GridError (one line) when ``csv_path``
    already holds rows over another duration than this sweep's and duration is not a grid axis
    of this sweep, or when this sweep has duration as a grid axis and the rows there came from
    a sweep at a fixed horizon. The rows are keyed by duration (TASK_KEY), but the heatmaps, the
    sweep's JSON and the report's atlas read the folder as one grid, and would mix the horizons."""
    p = Path(csv_path)
    if p.is_symlink() or not p.is_file():
        return  # nothing there (or something the writer refuses itself)
    try:
        rows = read_rows(p, warn=lambda m: None)
    except (RowsError, OSError):
        return  # a damaged table: the writer's own one-line refusal
    old = {float(r["duration"]) for r in rows if isinstance(r.get("duration"), (int, float))}
    if not old:
        return
    new = {float(t["duration"]) for t in tasks}
    if "duration" not in axes:
        if old - new:
            (d,) = new or {float("nan")}
            raise GridError(f"--duration: {p} holds rows over {_fmt_s(old)} s and this sweep's horizon is {d:g} s; "
                            f"one --out holds one horizon (its heatmaps and report would mix them): give another "
                            f"--out, or --duration {_fmt_s(old - new)}")
        return
    fixed = [r for r in rows if "duration" not in (r.get("grid_axes") if isinstance(r.get("grid_axes"), list)
                                                  else [])]
    if fixed:
        raise GridError(f"--grid duration: {p} holds rows of a sweep at the fixed horizon {_fmt_s(old)} s; one "
                        "--out holds one horizon unless duration is a grid axis of every sweep in it: give "
                        "another --out")


def batched_batch(tasks: list[dict], engine_names, n_workers: int) -> int | None:
    """Tasks per Dask task when an engine of the sweep steps many scenarios at once: enough for
    its ``batch_worlds`` grid points a call (tasks are point-major: a point's engines together),
    at most an even share per worker; None (automatic) when no engine does."""
    worlds = [eng.spec(e).batch_worlds for e in engine_names if eng.spec(e).batch is not None]
    if not worlds or not tasks:
        return None
    points = len({t["point"] for t in tasks})
    per_point = max(1, round(len(tasks) / max(points, 1)))
    return max(1, min(max(worlds) * per_point, math.ceil(len(tasks) / max(1, n_workers))))


def write_sweep_json(out_dir: Path, doc: dict, name: str = "sweep") -> Path:
    p = Path(out_dir) / f"{safe_stem(name)}.json"
    write_atomic(p, json.dumps(_jsonable(doc), indent=1, sort_keys=True, default=str) + "\n")
    return p


def run_sweep(sc: Scenario, axes, engine_names, out_dir, *, settings: dict | None = None,
              duration: float | None = None, sample: float = 1e-3, probe_rad: float = cond.DEFAULT_PROBE_RAD,
              scheduler: str | None = None, workers: int | None = None, batch: int | None = None,
              quiet: bool = False, command=None, name: str = "sweep", extra: dict | None = None,
              parents: bool = True, force: bool = False, max_wall_s: float | None = None, warn=None,
              max_steps: int | None = None, close_later: bool = False, batched: bool = True) -> dict:
    """Build the tasks (validating everything), run what is not yet in OUT/NAME.csv, write
    OUT/NAME.json (``extra`` joins it); returns {rows, columns, tasks, wall_s}. Through
    gyrowheel.output.OutputDir: a second sweep into the same folder refuses while this one runs.

    On the local cluster (``scheduler`` None, ``workers`` not 0 or 1) a grid of at least
    EARLY_START_POINTS points starts the workers before its tasks are built, and every worker
    warms up once (:class:`Warm`); ``close_later``: the cluster closes in the background
    (:func:`.cluster.wait_closed`). ``batched``: an engine that steps many scenarios at once
    (``EngineSpec.batch``) gets up to its ``batch_worlds`` grid points per call (False: one by one,
    the same rows)."""
    name = safe_stem(name)
    start = None
    n_points = math.prod(len(v) for k, v in axes if k.partition(".")[0] not in eng.ENGINES) if axes else 1
    if scheduler is None and workers != 0 and (workers or default_workers()) >= 2 and n_points >= EARLY_START_POINTS:
        # the workers start (and warm up) while this process builds and validates the tasks
        start = LocalStart(workers or default_workers(),
                           warm=Warm(warm_tasks(sc, engine_names, settings=settings, sample=sample, probe_rad=probe_rad)))
    try:
        return _run_sweep(sc, axes, engine_names, out_dir, name, start, settings=settings, duration=duration,
                          sample=sample, probe_rad=probe_rad, scheduler=scheduler, workers=workers, batch=batch,
                          quiet=quiet, command=command, extra=extra, parents=parents, force=force,
                          max_wall_s=max_wall_s, warn=warn, max_steps=max_steps, close_later=close_later,
                          batched=batched)
    finally:
        if start is not None:
            start.close()  # (run_tasks closed it already on its way; a refusal before it did not)


def _run_sweep(sc, axes, engine_names, out_dir, name, start, *, settings, duration, sample, probe_rad, scheduler,
               workers, batch, quiet, command, extra, parents, force, max_wall_s, warn, max_steps,
               close_later=False, batched=True) -> dict:
    tasks, cols = sweep_tasks(sc, axes, engine_names, settings=settings, duration=duration, sample=sample,
                              probe_rad=probe_rad, force=force, max_wall_s=max_wall_s, warn=warn, max_steps=max_steps,
                              batched=batched)
    if batch is None and batched:
        batch = batched_batch(tasks, engine_names, 1 if scheduler is not None or workers in (0, 1)
                              else (workers or default_workers()))
    check_horizon(Path(out_dir) / f"{name}.csv", tasks, [k for k, _ in axes])  # before anything is written
    warm = None if workers == 0 and scheduler is None else Warm(
        warm_tasks(sc, engine_names, settings=settings, sample=sample, probe_rad=probe_rad))
    with OutputDir(out_dir, parents=parents) as od:
        out = od.root
        base = sc if duration is None else sc.with_duration(duration)
        doc = {"kind": "gyrowheel-sweep", "scenario": base.to_dict(),
               "grid": [{"key": k, "values": v} for k, v in axes], "columns": cols, "engines": list(engine_names),
               "settings": settings or {}, "sample": sample, "probe_rad": probe_rad, "n_tasks": len(tasks),
               "reference": {"engine": "kane", "settings": REFERENCE_SETTINGS}, "command": command or [],
               "scheduler": scheduler or f"local cluster ({workers if workers is not None else 'one per core'} workers)",
               "provenance": provenance(_packages(engine_names) + ("dask", "distributed")), "status": "running",
               "csv": f"{name}.csv", "batched": bool(batched), "tasks_per_batch": batch,
               **(extra or {})}
        had_rows = (out / f"{name}.csv").exists()
        write_sweep_json(out, doc, name)
        t0 = time.perf_counter()
        try:
            rows = run_tasks(point_task, tasks, out_csv=out / f"{name}.csv", key=TASK_KEY, scheduler=scheduler,
                             workers=workers, quiet=quiet, batch=batch, label="sweep", start=start, warm=warm,
                             overlap=True, close_later=close_later)
        except BaseException:
            if not had_rows and not (out / f"{name}.csv").exists():  # nothing ran (no cluster, say)
                od.abandon()  # leave nothing behind
            raise
        wall = time.perf_counter() - t0
        doc.update(status="complete", wall_s=wall, n_rows=len(rows))
        write_sweep_json(out, doc, name)
    return {"rows": rows, "columns": cols, "tasks": tasks, "wall_s": wall}


def _packages(names) -> tuple:
    out = []
    for n in names:
        try:
            out += [d for d, _ in eng.spec(n).packages]
        except ValueError:
            pass
    return tuple(dict.fromkeys(out))
