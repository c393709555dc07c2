"""Error maps over a sweep's grid, from the stored sweep.csv alone (never simulates).

:func:`heatmaps` draws, per engine (and engine-setting combination), the lean and heading
errors against the reference over the first two grid axes, beside the reference's own
conditioning at the same points: ``gain_q2`` (how much the exact physics amplifies an initial
lean difference over the horizon) and ``err_q2_equiv_init`` (the engine's lean error divided by
that gain: the initial difference the physics would have needed to make it). Cells where the
reference itself fell are marked with a dot, missing or failed runs are blank. One grid axis
gives line plots; axes beyond the second give one figure per value combination (at most 12).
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
from matplotlib.colors import Normalize  # noqa: E402

from ..output import mkdirs, savefig  # noqa: E402
from .cluster import read_rows  # noqa: E402

__all__ = ["heatmaps", "PANELS", "grid_columns"]

# (column, title, log10, colour map)
PANELS = (
    ("err_q2_max", "lean error max [rad]", True, "magma"),
    ("err_q1_max", "heading error max [rad]", True, "magma"),
    ("gain_q2", "reference gain of an initial lean difference", True, "viridis"),
    ("err_q2_equiv_init", "lean error / gain [rad at t = 0]", True, "cividis"),
)
MAX_FACETS = 12


def panels(rows: list[dict]) -> tuple:
    """PANELS for the rows' model (its lean and heading columns; the robot's are PANELS)."""
    from .. import models

    name = next((r.get("model") for r in rows if r.get("model")), None) or models.DEFAULT
    spec = models.get(name) if name in models.MODELS else models.get(models.DEFAULT)
    lean, heading = spec.role("lean"), spec.role("heading")
    out = [(f"err_{lean}_max", "lean error max [rad]", True, "magma")] if lean else []
    if heading:
        out.append((f"err_{heading}_max", "heading error max [rad]", True, "magma"))
    if lean:
        out += [(f"gain_{lean}", "reference gain of an initial lean difference", True, "viridis"),
                (f"err_{lean}_equiv_init", "lean error / gain [rad at t = 0]", True, "cividis")]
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


def heatmaps(sweep_csv, out_dir, prefix: str = "sweep") -> list[Path]:
    """Draw the maps of every engine in ``sweep_csv`` into ``out_dir`` (files ``PREFIX_SCENARIO_ENGINE*.png``);
    returns the PNG paths."""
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
            title = f"{scen}: {label}" + (f", {tag}" if tag else "") + (f" ({note})" if note else "")
            if len(cols) >= 2:
                paths.append(_map2d(sel, cols[0], cols[1], out / name, title, panels(rows)))
            else:
                paths.append(_lines1d(sel, cols[0] if cols else None, out / name, title, panels(rows)))
    return paths


def _map2d(rs, cx, cy, path: Path, title: str, pan=PANELS) -> Path:
    xs = np.array(sorted({_num(r.get(cx)) for r in rs}))
    ys = np.array(sorted({_num(r.get(cy)) for r in rs}))
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    fig, axes = plt.subplots(1, len(pan), figsize=(4.6 * len(pan), 4.0))
    fig.subplots_adjust(left=0.05, right=0.97, bottom=0.14, top=0.85, wspace=0.5)
    fell = np.zeros((len(ys), len(xs)), bool)
    for r in rs:
        if r.get("ref_stop") not in (None, "end"):
            fell[iy[_num(r.get(cy))], ix[_num(r.get(cx))]] = True
    for a, (col, ttl, log, cmap) in zip(np.atleast_1d(axes), pan):
        Z = np.full((len(ys), len(xs)), np.nan)
        for r in rs:
            v = _num(r.get(col)) if r.get("status") == "ok" else math.nan
            if log:
                v = math.log10(v) if v > 0 else math.nan
            Z[iy[_num(r.get(cy))], ix[_num(r.get(cx))]] = v
        fin = Z[np.isfinite(Z)]
        norm = Normalize(float(fin.min()), float(fin.max()) if fin.max() > fin.min() else float(fin.min()) + 1) \
            if fin.size else Normalize(0, 1)
        m = a.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(Z), cmap=cmap, norm=norm, shading="flat")
        cb = fig.colorbar(m, ax=a, shrink=0.85)
        cb.set_label(("log10 " if log else "") + ttl, fontsize=8)
        if fell.any():
            yy, xx = np.nonzero(fell)
            a.plot(xs[xx], ys[yy], "o", color="white", ms=5, mec="black", mew=0.8, label="reference fell")
            a.legend(loc="upper right", fontsize=6)
        a.set_xlabel(cx)
        a.set_ylabel(cy)
        a.set_title(ttl, fontsize=9)
    fig.suptitle(title, fontsize=10)
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def _lines1d(rs, cx, path: Path, title: str, pan=PANELS) -> Path:
    rs = sorted(rs, key=lambda r: _num(r.get(cx)) if cx else 0.0)
    x = np.array([_num(r.get(cx)) if cx else i for i, r in enumerate(rs)])
    fig, a = plt.subplots(figsize=(7, 4.2))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.13, top=0.9)
    for (col, ttl, _, _), mk in zip(pan, itertools.cycle("osd^")):
        y = np.array([_num(r.get(col)) if r.get("status") == "ok" else math.nan for r in rs])
        y = np.where(y > 0, y, np.nan)
        if np.isfinite(y).any():
            a.semilogy(x, y, marker=mk, ms=3, label=ttl)
    fall = [xi for xi, r in zip(x, rs) if r.get("ref_stop") not in (None, "end")]
    if fall:
        a.plot(fall, [a.get_ylim()[0]] * len(fall), "k|", ms=10, label="reference fell")
    a.set_xlabel(cx or "run")
    a.grid(alpha=0.3, which="both")
    a.legend(fontsize=7)
    a.set_title(title, fontsize=10)
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path
