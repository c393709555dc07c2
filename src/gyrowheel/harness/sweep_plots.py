"""Error maps over a sweep's grid, from the stored sweep.csv alone (never simulates).

:func:`heatmaps` draws, per engine (and engine-setting combination), the lean and heading
errors against the reference over the first two grid axes, beside the reference's own
conditioning at the same points: ``gain_q2`` (how much the exact physics amplifies an initial
lean difference over the horizon) and ``err_q2_equiv_init`` (the engine's lean error divided by
that gain: the initial difference the physics would have needed to make it). Cells where the
reference itself fell are marked with a dot, missing or failed runs are blank. One grid axis
gives line plots; axes beyond the second give one figure per value combination (at most 12).

Every engine's map of a metric is drawn on one colour scale, shared by all the engines and
facets of the sweep (kane's 1e-12 and MuJoCo's 1e-5 read off the same colour bar): errors on a
log scale, the gain (a ratio near 1) on a linear one unless it spans more than two decades, its
value written in each cell. Colour bars carry the metric's unit, axes the swept keys' units
(harness.drawing.key_unit), ticks sit on the grid values.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..output import mkdirs  # noqa: E402
from .cluster import read_rows  # noqa: E402
from .drawing import AUX, key_label, plain  # noqa: E402
from .drawing import save as _save  # noqa: E402

__all__ = ["heatmaps", "PANELS", "grid_columns"]

# (column, title with its unit, log colour scale, colour map); the gain's scale is linear unless
# its values span more than GAIN_LOG_RATIO (then log, its ticks still the gains themselves)
LEAN_ERR = "max |lean error| [rad]"
HEADING_ERR = "max |heading error| [rad]"
GAIN = "reference gain of an initial lean difference [ratio]"
EQUIV = "lean error / gain [rad at t = 0]"
PANELS = (
    ("err_q2_max", LEAN_ERR, True, "magma"),
    ("err_q1_max", HEADING_ERR, True, "magma"),
    ("gain_q2", GAIN, False, "viridis"),
    ("err_q2_equiv_init", EQUIV, True, "cividis"),
)
GAIN_LOG_RATIO = 100.0
MAX_TICKS = 10
ANNOTATE_MAX = 12  # cells per axis up to which the gain is written in each
MAX_FACETS = 12


def panels(rows: list[dict]) -> tuple:
    """PANELS for the rows' model (its lean and heading columns; the robot's are PANELS)."""
    from .. import models

    name = next((r.get("model") for r in rows if r.get("model")), None) or models.DEFAULT
    spec = models.get(name) if name in models.MODELS else models.get(models.DEFAULT)
    lean, heading = spec.role("lean"), spec.role("heading")
    out = [(f"err_{lean}_max", LEAN_ERR, True, "magma")] if lean else []
    if heading:
        out.append((f"err_{heading}_max", HEADING_ERR, True, "magma"))
    if lean:
        out += [(f"gain_{lean}", GAIN, False, "viridis"), (f"err_{lean}_equiv_init", EQUIV, True, "cividis")]
    return tuple(out)


def grid_columns(rows: list[dict], sweep_csv=None) -> list[str]:
    """The scenario grid columns in the order given: a row's ``grid_axes``, else the ``columns``
    of the sweep's JSON beside the CSV, else the keys of a row's ``point``."""
    for r in rows:
        ax = r.get("grid_axes")
        if isinstance(ax, list) and ax:
            return [str(a) for a in ax]
    if sweep_csv is not None:
        side = Path(sweep_csv).with_suffix(".json")
        try:
            cols = json.loads(side.read_text()).get("columns")
            if isinstance(cols, list) and cols:
                return [c for c in cols if any(c in r for r in rows[:1])]
        except (OSError, ValueError):
            pass
    for r in rows:
        p = r.get("point")
        if isinstance(p, dict):
            return list(p)
        if isinstance(p, str):
            try:
                return list(json.loads(p))
            except ValueError:
                pass
    return []


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", s).lstrip(".").strip("_")[:80] or "x"


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _settings_label(s) -> str:
    if isinstance(s, dict):
        return " ".join(f"{k}={v}" for k, v in sorted(s.items())) or "defaults"
    return str(s) if s not in (None, "", "{}") else "defaults"


def _values(rows, col, log):
    v = np.array([_num(r.get(col)) for r in rows if r.get("status") == "ok"], float)
    v = v[np.isfinite(v)]
    return v[v > 0] if log else v


def shared_norms(rows: list[dict], pan=PANELS) -> dict:
    """One colour scale per metric over every engine, setting and facet of the sweep: column ->
    Normalize or LogNorm (errors; the gain when it spans more than GAIN_LOG_RATIO)."""
    out = {}
    for col, _, log, _ in pan:
        v = _values(rows, col, log)
        if not log and v.size and v.min() > 0 and v.max() / v.min() > GAIN_LOG_RATIO:
            log = True
        if not v.size:
            out[col] = LogNorm(1e-16, 1.0) if log else Normalize(0.0, 1.0)
            continue
        lo, hi = float(v.min()), float(v.max())
        if log:
            if hi <= lo * 1.0001:
                lo, hi = lo / 10.0, hi * 10.0
            out[col] = LogNorm(lo, hi)
        else:
            if hi <= lo:
                d = 0.1 * abs(lo) or 0.5
                lo, hi = lo - d, hi + d
            out[col] = Normalize(lo, hi)
    return out


def heatmaps(sweep_csv, out_dir, prefix: str = "sweep") -> list[Path]:
    """Draw the maps of every engine in ``sweep_csv`` into ``out_dir`` (files ``PREFIX_SCENARIO_ENGINE*.png``),
    each metric on one colour scale shared by all of them (:func:`shared_norms`); returns the PNG paths."""
    rows = read_rows(sweep_csv)
    if not rows:
        return []
    cols = grid_columns(rows, sweep_csv)
    # an axis with one value is a fixed setting of the sweep (in the title), not a plot axis
    fixed = [c for c in cols if len({repr(r.get(c)) for r in rows}) == 1]
    cols = [c for c in cols if c not in fixed]
    note = ", ".join(f"{c}={rows[0].get(c)}" for c in fixed)
    out = Path(out_dir)
    mkdirs(out)
    scen = rows[0].get("scenario", "")
    pan = panels(rows)
    norms = shared_norms(rows, pan)
    groups: dict = {}
    for r in rows:
        groups.setdefault((r.get("engine"), json.dumps(r.get("settings"), sort_keys=True)), []).append(r)
    paths = []
    for (engine, st_key), rs in sorted(groups.items(), key=lambda kv: (str(kv[0][0]), kv[0][1])):
        label = f"{engine} ({_settings_label(json.loads(st_key))})"
        extra = cols[2:]
        facets = sorted({tuple(_num(r.get(c)) for c in extra) for r in rs})[:MAX_FACETS] if extra else [()]
        for fv in facets:
            sel = [r for r in rs if all(_num(r.get(c)) == v or (math.isnan(v) and math.isnan(_num(r.get(c))))
                                        for c, v in zip(extra, fv))]
            tag = "_".join(f"{c}={v:g}" for c, v in zip(extra, fv))
            name = _slug(f"{prefix}_{scen}_{engine}_{json.loads(st_key) and _settings_label(json.loads(st_key))}"
                         + (f"_{tag}" if tag else "")) + ".png"
            title = plain(f"{scen}: {label}" + (f", {tag}" if tag else "") + (f" ({note})" if note else ""))
            title += "\n(each metric on one colour scale shared by every engine of the sweep)"
            if len(cols) >= 2:
                paths.append(_map2d(sel, cols[0], cols[1], out / name, title, pan, norms))
            else:
                paths.append(_lines1d(sel, cols[0] if cols else None, out / name, title, pan, rows))
    return paths


def _grid_ticks(axis, values) -> None:
    """Ticks on the grid values (every k-th where there are more than MAX_TICKS)."""
    k = max(1, math.ceil(len(values) / MAX_TICKS))
    v = list(values[::k])
    axis.set_ticks(v)
    axis.set_ticklabels([f"{x:g}" for x in v])


def _map2d(rs, cx, cy, path: Path, title: str, pan=PANELS, norms: dict | None = None) -> Path:
    xs = np.array(sorted({_num(r.get(cx)) for r in rs}))
    ys = np.array(sorted({_num(r.get(cy)) for r in rs}))
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    norms = norms if norms is not None else shared_norms(rs, pan)
    fig, axes = plt.subplots(1, len(pan), figsize=(4.9 * len(pan), 4.9), layout="constrained", squeeze=False)
    fell = np.zeros((len(ys), len(xs)), bool)
    for r in rs:
        if r.get("ref_stop") not in (None, "end"):
            fell[iy[_num(r.get(cy))], ix[_num(r.get(cx))]] = True
    blank = False
    for a, (col, ttl, log, cmap) in zip(axes[0], pan):
        Z = np.full((len(ys), len(xs)), np.nan)
        for r in rs:
            v = _num(r.get(col)) if r.get("status") == "ok" else math.nan
            Z[iy[_num(r.get(cy))], ix[_num(r.get(cx))]] = v
        norm = norms[col]
        if isinstance(norm, LogNorm):
            Z = np.where(Z > 0, Z, np.nan)
        blank |= bool(np.isnan(Z).any())
        m = a.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(Z), cmap=cmap, norm=norm, shading="flat")
        cb = fig.colorbar(m, ax=a, shrink=0.9)
        setattr(cb.ax, AUX, True)
        cb.set_label(ttl + (", log scale" if isinstance(norm, LogNorm) else ""), fontsize=8)
        cb.ax.tick_params(labelsize=7)
        if col.startswith("gain_") and len(xs) <= ANNOTATE_MAX and len(ys) <= ANNOTATE_MAX:
            cm = plt.get_cmap(cmap)
            ey = _edges(ys)
            for j, yv in enumerate(ys):
                for i, xv in enumerate(xs):
                    if np.isfinite(Z[j, i]):
                        dark = sum(cm(norm(Z[j, i]))[:3]) < 1.5
                        # below the dot where the reference fell (the dot at the middle of the cell)
                        y = yv - 0.3 * (ey[j + 1] - ey[j]) if fell[j, i] else yv
                        a.text(xv, y, f"{Z[j, i]:.3g}", ha="center", va="center", fontsize=6,
                               color="white" if dark else "black")
        if fell.any():
            yy, xx = np.nonzero(fell)
            a.plot(xs[xx], ys[yy], "o", color="white", ms=5, mec="black", mew=0.8)
        a.set_xlabel(key_label(cx))
        a.set_ylabel(key_label(cy))
        _grid_ticks(a.xaxis, xs)
        _grid_ticks(a.yaxis, ys)
        a.tick_params(labelsize=8)
        a.set_title(ttl.split(" [")[0], fontsize=9)
    handles = []
    if fell.any():
        handles.append(Line2D([], [], ls="none", marker="o", color="white", ms=5, mec="black", mew=0.8,
                              label="the reference fell at this point"))
    if blank:
        handles.append(Patch(facecolor="white", edgecolor="0.5", label="blank: no run, failed, or zero"))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path, dpi=110)


def _lines1d(rs, cx, path: Path, title: str, pan=PANELS, all_rows=None) -> Path:
    """One grid axis: the errors on a log axis and the gain on a linear one below, their ranges
    shared by every engine of the sweep (``all_rows``)."""
    rs = sorted(rs, key=lambda r: _num(r.get(cx)) if cx else 0.0)
    x = np.array([_num(r.get(cx)) if cx else i for i, r in enumerate(rs)])
    gains = [p for p in pan if p[0].startswith("gain_")]
    errs = [p for p in pan if not p[0].startswith("gain_")]
    fig, axes = plt.subplots(1 + bool(gains), 1, figsize=(8, 4.4 + 2.6 * bool(gains)), sharex=True, squeeze=False,
                             layout="constrained", height_ratios=[1.6, 1.0][:1 + bool(gains)])
    a, g = axes[0, 0], (axes[1, 0] if gains else None)
    entries = []
    for (col, ttl, _, _), mk in zip(errs, itertools.cycle("osd^")):
        y = np.array([_num(r.get(col)) if r.get("status") == "ok" else math.nan for r in rs])
        y = np.where(y > 0, y, np.nan)
        if np.isfinite(y).any():
            (ln,) = a.semilogy(x, y, marker=mk, ms=3, label=ttl)
            entries.append(ln)
    rows = all_rows if all_rows is not None else rs
    ev = np.concatenate([_values(rows, c, True) for c, _, _, _ in errs] or [np.array([])])
    if ev.size:
        a.set_ylim(ev.min() / 2, ev.max() * 2)
    a.set_ylabel("error [rad]")
    if g is not None:
        for col, ttl, _, _ in gains:
            y = np.array([_num(r.get(col)) if r.get("status") == "ok" else math.nan for r in rs])
            (ln,) = g.plot(x, y, "o-", ms=3, color="C4", label=ttl)
            entries.append(ln)
            gv = _values(rows, col, False)
            if gv.size and gv.max() > 0 and gv.min() > 0 and gv.max() / gv.min() > GAIN_LOG_RATIO:
                g.set_yscale("log")
            if gv.size and gv.max() > gv.min():
                pad = 0.05 * (gv.max() - gv.min())
                if g.get_yscale() == "linear":
                    g.set_ylim(gv.min() - pad, gv.max() + pad)
        g.set_ylabel("gain [ratio]")
    bottom = g if g is not None else a
    fall = [xi for xi, r in zip(x, rs) if r.get("ref_stop") not in (None, "end")]
    if fall:
        (ln,) = a.plot(fall, [a.get_ylim()[0]] * len(fall), "k|", ms=10, label="the reference fell")
        entries.append(ln)
    bottom.set_xlabel(key_label(cx) if cx else "run")
    if cx:
        _grid_ticks(bottom.xaxis, np.array(sorted(set(x[np.isfinite(x)]))))
    for b in axes[:, 0]:
        b.grid(alpha=0.3, which="both")
    if entries:
        fig.legend(handles=entries, loc="outside lower center", ncol=2, fontsize=7)
    a.set_title(title, fontsize=10)
    return _save(fig, path, dpi=110)
