"""Score a trajectory from any program against the reference: ``gyrowheel score`` and ``gyrowheel.score``.

A user's own MuJoCo script, a lab's simulator or a measured run gives a table: a time column
and some of the model's state columns (the robot's q1..q7, u1..u3; the bicycle's x, y, yaw,
roll, ...), as a plain CSV (a header row), an NPZ (one array per column), a Parquet file
(pandas and pyarrow), a pandas DataFrame, a dict of arrays or a :class:`Trajectory`.
``columns`` maps the model's names to the table's (``{"t": "time", "q2": "lean"}``); a
column that is not given is missing, never guessed. Angles are in rad; the coordinates in rad
are unwrapped (a program that wraps its heading to [-pi, pi] scores as one that does not).

The reference runs the scenario to the table's last time (``REFERENCE_SETTINGS``); the table is
interpolated onto the reference's samples inside its own time range (``metrics.align``).
Every metric its columns allow is computed, each error metric from its own column; one that
needs a column the table lacks is listed under ``missing`` with the columns it needs (the
invariant's drift needs every state column: the model's invariant is computed from them).
Both verdicts follow: *accurate* against the model's targets (``--target`` overrides one), and
*unchanged* is "no case": a user's run has no recorded measurement.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..trajectory import Trajectory

__all__ = ["read_table", "score", "Score", "write_score", "parse_columns", "ScoreError"]

MAX_ROWS = 10_000_000  # rows of a scored table (a 10 M x 12 float table is ~1 GB)


class ScoreError(ValueError):
    """The table cannot be scored: the message names the file, column or argument."""


def parse_columns(text: str | None) -> dict:
    """``"t=time,q2=lean"`` -> {"t": "time", "q2": "lean"} (model name = table column)."""
    out = {}
    for part in (text or "").split(","):
        if not part.strip():
            continue
        k, sep, v = part.partition("=")
        if not sep or not k.strip() or not v.strip():
            raise ScoreError(f"--columns {part!r}: expected MODEL_NAME=TABLE_COLUMN, e.g. q2=lean")
        out[k.strip()] = v.strip()
    return out


def _csv(path: Path) -> dict:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(line for line in fh if not line.startswith("#")) if r]
    except (OSError, UnicodeDecodeError) as e:
        raise ScoreError(f"{path}: cannot be read ({e})") from None
    if len(rows) < 3:
        raise ScoreError(f"{path}: needs a header row and at least two data rows")
    head = [h.strip() for h in rows[0]]
    if len(rows) - 1 > MAX_ROWS:
        raise ScoreError(f"{path}: {len(rows) - 1} rows, more than {MAX_ROWS}")
    data = {h: [] for h in head}
    for n, r in enumerate(rows[1:], start=2):
        if len(r) != len(head):
            raise ScoreError(f"{path}: line {n}: {len(r)} values for {len(head)} columns")
        for h, v in zip(head, r):
            try:
                data[h].append(float(v))
            except ValueError:
                raise ScoreError(f"{path}: line {n}, column {h!r}: {v[:40]!r} is not a number") from None
    return {h: np.asarray(v) for h, v in data.items()}


def read_table(source) -> tuple[dict, str]:
    """({column: (N,) array}, where it came from) from a path (.csv, .npz, .parquet), a
    DataFrame, a dict of arrays or a Trajectory."""
    if isinstance(source, Trajectory):
        return {c: np.asarray(source[c], dtype=float) for c in source.columns}, "a Trajectory"
    if isinstance(source, dict):
        return {str(k): np.asarray(v, dtype=float).ravel() for k, v in source.items()}, "a dict of arrays"
    if hasattr(source, "to_dict") and hasattr(source, "columns"):  # a pandas DataFrame
        return {str(c): np.asarray(source[c], dtype=float) for c in source.columns}, "a DataFrame"
    if not isinstance(source, (str, Path)):
        raise TypeError(f"data: expected a file path, a DataFrame, a dict of arrays or a Trajectory, got "
                        f"{type(source).__name__}")
    path = Path(source)
    if not path.is_file():
        raise ScoreError(f"{path}: no such file")
    suf = path.suffix.lower()
    if suf == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: np.asarray(z[k], dtype=float).ravel() for k in z.files}, str(path)
        except (OSError, ValueError) as e:
            raise ScoreError(f"{path}: not a readable NPZ of numeric arrays ({e})") from None
    if suf in (".parquet", ".pq"):
        try:
            import pandas as pd

            df = pd.read_parquet(path)
        except ImportError as e:
            raise ScoreError(f"{path}: reading Parquet needs pandas and pyarrow ({e.name} is missing): "
                             "pip install pandas pyarrow") from None
        except Exception as e:  # noqa: BLE001 - pyarrow's errors: a damaged file
            raise ScoreError(f"{path}: not a readable Parquet file ({type(e).__name__}: {e})") from None
        return {str(c): np.asarray(df[c], dtype=float) for c in df.columns}, str(path)
    if suf in (".csv", ".txt", ""):
        try:  # a gyrowheel trajectory CSV (its metadata line) is read as such
            if path.read_text(errors="replace").startswith("# gyrowheel-trajectory "):
                tr = Trajectory.read_csv(path)
                return {c: np.asarray(tr[c], dtype=float) for c in tr.columns}, str(path)
        except OSError as e:
            raise ScoreError(f"{path}: cannot be read ({e})") from None
        return _csv(path), str(path)
    raise ScoreError(f"{path}: unknown format {suf!r} (.csv, .npz, .parquet)")


@dataclass
class Score:
    """A scored table: its metrics, what could not be computed and why, both verdicts."""

    scenario: str
    model: str
    source: str
    columns: dict  # model name -> table column used
    horizon_s: float
    metrics: dict = field(default_factory=dict)
    missing: dict = field(default_factory=dict)  # metric -> the columns it needs
    verdict: object = None  # gyrowheel.harness.verdict.Verdict
    reference: Trajectory | None = None
    trajectory: Trajectory | None = None

    def as_dict(self) -> dict:
        return {"kind": "gyrowheel-score", "scenario": self.scenario, "model": self.model, "source": self.source,
                "columns": self.columns, "horizon_s": self.horizon_s, "metrics": self.metrics,
                "missing": self.missing, "verdict": self.verdict.as_dict() if self.verdict else None}


def _unwrap_angles(spec, name: str, x: np.ndarray) -> np.ndarray:
    if name in spec.coordinates and spec.units.get(name) == "rad" and np.all(np.isfinite(x)):
        return np.unwrap(x)
    return x


def score(data, scenario, *, columns: dict | None = None, targets: dict | None = None,
          engine: str = "yours") -> Score:
    """Score ``data`` (see the module docstring) as a run of ``scenario`` (a name, a path, a
    dict or a Scenario): every metric its columns allow, and both verdicts."""
    from .. import engines
    from .. import metrics as mx
    from ..scenarios import coerce as load_scenario
    from ..kane.engine import REFERENCE_SETTINGS
    from .targets import accuracy as _accuracy
    from .targets import targets_for
    from .verdict import Verdict

    sc = load_scenario(scenario)
    spec = sc.spec
    table, source = read_table(data)
    cmap = dict(columns or {})
    known = set(spec.state) | {"t", "slip"} | set(spec.invariant_names)
    for k in cmap:
        if k not in known:
            raise ScoreError(f"--columns {k}={cmap[k]}: {k!r} is not a column of model {sc.model!r}; its "
                             f"columns: t, {', '.join(spec.state)}")
    tcol = cmap.get("t") or next((c for c in ("t", "time", "time_s") if c in table), None)
    if tcol is None or tcol not in table:
        raise ScoreError(f"{source}: no time column (name it t or time, or give --columns t=NAME); "
                         f"its columns: {', '.join(table) or 'none'}")
    t = table[tcol]
    n = t.shape[0]
    if n < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise ScoreError(f"{source}: column {tcol!r} must hold at least two finite, increasing times (s)")
    if abs(t[0]) > 1e-9 + 0.5 * float(np.min(np.diff(t))):
        raise ScoreError(f"{source}: the time starts at {t[0]:g} s; a run of scenario {sc.name!r} starts at 0 s")
    used = {"t": tcol}
    state = {}
    for name in spec.state:
        col = cmap.get(name, name)
        if col in table:
            x = table[col]
            if x.shape != (n,):
                raise ScoreError(f"{source}: column {col!r} has {x.shape[0]} rows, the time {n}")
            if not np.all(np.isfinite(x)):
                raise ScoreError(f"{source}: column {col!r} holds a NaN or inf")
            state[name] = _unwrap_angles(spec, name, x)
            used[name] = col
        elif name in cmap:
            raise ScoreError(f"--columns {name}={col}: {source} has no column {col!r}; its columns: {', '.join(table)}")
    if not state:
        raise ScoreError(f"{source}: none of model {sc.model!r}'s columns ({', '.join(spec.state)}) is in the table "
                         f"(its columns: {', '.join(table)}); map them with --columns NAME=COLUMN")
    nan = np.full(n, np.nan)
    q = np.column_stack([state.get(c, nan) for c in spec.coordinates])
    u = np.column_stack([state.get(c, nan) for c in spec.speeds])
    horizon = float(min(t[-1], sc.duration))
    sc_h = sc.with_duration(horizon)
    meta = {"engine": engine, "model": sc.model, "scenario": sc_h.to_dict(), "stop": {"reason": "end", "t": float(t[-1])},
            "state": {"coordinates": list(spec.coordinates), "speeds": list(spec.speeds)}}
    extra = {}
    complete = len(state) == len(spec.state)
    if complete and spec.invariants is not None:
        extra = {k: np.asarray(v, dtype=float) for k, v in spec.invariants(sc_h, t, q, u, None).items()}
    scol = cmap.get("slip", "slip")
    if scol in table and table[scol].shape == (n,) and np.all(np.isfinite(table[scol])):
        extra["slip"] = table[scol]  # the contact's slip speed (m/s), when the program reports it
        used["slip"] = scol
    traj = Trajectory(t, q, u, extra, meta)
    ref = engines.simulate("kane", sc_h, REFERENCE_SETTINGS, duration=horizon)
    m = {}
    missing = {}
    errs = mx.trajectory_errors(traj, ref)
    path = spec.role("path") or ()
    for k, v in errs.items():
        if isinstance(v, float) and math.isnan(v):
            col = k[4:].rsplit("_", 1)[0] if k.startswith("err_") else k
            col = spec.role(col) or col
            need = list(path) if col == "path" else [col]
            missing[k] = [c for c in need if c not in state] or need
            continue
        m[k] = v
    inv = next(iter(spec.invariant_names), None)
    if complete and inv in traj.extra:
        m.update(mx.invariant_drift(traj, ref, inv))
    elif inv:
        missing["drift_max_rel"] = [c for c in spec.state if c not in state]
    m.update(mx.constraint_quality(traj))
    if "slip_max" not in m:
        missing["slip_max"] = ["slip"]
    m["stop"], m["stop_t"] = "end", float(t[-1])
    m["stop_t_err"] = abs(float(t[-1]) - float(ref.stop.t)) if ref.stop.reason != "end" else 0.0
    tg = targets_for(sc.model, sc.name, targets)
    accurate, acc = _accuracy(m, tg, sc.model)
    v = Verdict(engine, sc.name, "no case", note="a user's run: no recorded measurement to compare with",
                accurate=accurate, accuracy=acc, target_source=tg.source, target_why=tg.why)
    return Score(sc.name, sc.model, source, used, horizon, m, missing, v, ref, traj)


def write_score(s: Score, out_dir, parents: bool = False) -> Path:
    """score.json, score.md and one overlay plot per present role under ``out_dir``."""
    import json

    from ..output import OutputDir, safe_stem
    from ..trajectory import _jsonable, write_atomic
    from .verdict import markdown

    with OutputDir(out_dir, parents=parents) as od:
        out = od.root
        od.forget("score.json")
        png = _overlay(s, out / f"score_{safe_stem(s.scenario)}.png")
        lines = [f"# {s.source} scored as {s.scenario} ({s.model}) over {s.horizon_s:g} s", "",
                 "Columns: " + ", ".join(f"{k} <- {v}" for k, v in s.columns.items()), "",
                 "| metric | value |", "|---|---|"]
        lines += [f"| {k} | {v:.3g} |" if isinstance(v, float) else f"| {k} | {v} |" for k, v in sorted(s.metrics.items())]
        if s.missing:
            lines += ["", "Not computed (the table lacks the columns): "
                      + "; ".join(f"{k} needs {', '.join(c)}" for k, c in sorted(s.missing.items()))]
        lines += ["", "## Verdicts", "", markdown([s.verdict])]
        if png:
            lines += [f"![overlay]({png.name})"]
        write_atomic(out / "score.md", "\n".join(lines) + "\n")
        done = write_atomic(out / "score.json", json.dumps(_jsonable(s.as_dict()), indent=1, sort_keys=True) + "\n")
        od.remove_stale()  # an earlier score's plot that this one did not draw
        return done


def _overlay(s: Score, path: Path):
    """The present roles (lean, heading) of the table over the reference's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import models
    from ..output import savefig

    spec = models.get(s.model)
    roles = [(r, spec.role(r)) for r in ("lean", "heading")
             if spec.role(r) and spec.role(r) in s.columns]
    if not roles:
        return None
    fig, axes = plt.subplots(len(roles), 1, figsize=(7, 2.6 * len(roles)), sharex=True, constrained_layout=True)
    axes = np.atleast_1d(axes)
    for ax, (role, col) in zip(axes, roles):
        ax.plot(s.reference.t, s.reference[col], color="0.2", lw=1.2, label="reference (Kane)")
        ax.plot(s.trajectory.t, s.trajectory[col], color="C1", lw=1.0, ls="--", label=s.verdict.engine)
        ax.set_ylabel(f"{role} {col} [rad]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[-1].set_xlabel("t [s]")
    savefig(fig, path)
    plt.close(fig)
    return path
