"""Validation plots from stored results (never simulates): overlays and work-precision."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import metrics as mx  # noqa: E402
from ..output import mkdirs  # noqa: E402
from .drawing import (REFERENCE_STYLE, _contact_path, _save, draw_series, engine_style,  # noqa: E402
                      figure_legend, path_figure, plain, time_cell)

__all__ = ["overlay_plots", "work_precision_plots", "fit_order", "plot_order"]

REF_LABEL = "reference (Kane, rtol 1e-12)"


def _engine_style(name: str) -> dict:
    """The line style an engine declares (EngineSpec.style), marker included; none for unknown names."""
    return engine_style(name)


def _roles(ref):
    """The reference's model's (lean, heading, path) columns (None where it has none)."""
    from .. import models

    spec = models.get(ref.meta.get("model") or models.DEFAULT)
    return spec.role("lean"), spec.role("heading"), spec.role("path")


def plot_order(ref, trajs: dict) -> list:
    """Engines from the largest lean error to the smallest, so the most accurate are drawn last
    (on top) and a coarse engine never hides the others."""
    lean = _roles(ref)[0] or (ref.coordinates[0] if ref.coordinates else None)

    def err(item):
        try:
            return -float(np.nanmax(np.abs(mx.error_series(item[1], ref)[lean])))
        except (ValueError, KeyError):
            return 0.0
    return sorted(trajs.items(), key=err)


def _time_series(ref, items, col, scale):
    series = [(ref.t, scale(ref[col]), dict(REFERENCE_STYLE), REF_LABEL)]
    return series + [(tr.t, scale(tr[col]), _engine_style(n), n) for n, tr in items]


def _entries(items):
    return [(REF_LABEL, dict(REFERENCE_STYLE))] + [(n, _engine_style(n)) for n, _ in items]


def overlay_plots(ref, trajs: dict, out_dir, scenario: str) -> list[Path]:
    """Each engine against the reference: lean and heading (envelopes when the nutation is
    too fast for the pixels, with a zoom), the contact path (start, end, zoom), the errors
    (engine minus reference) on log axes, and the invariant's |drift| on a log axis."""
    out = Path(out_dir)
    mkdirs(out)
    scenario = plain(scenario)
    paths = []
    items = plot_order(ref, trajs)
    lean, heading, path = _roles(ref)
    angles = [(c, f"{role} {c} [deg]") for c, role in ((lean, "lean"), (heading, "heading")) if c]

    if angles:
        fig = plt.figure(figsize=(11, 4.0 + 4.4 * len(angles)), layout="constrained")
        gs = fig.add_gridspec(len(angles), 1, height_ratios=[1.7] + [1.0] * (len(angles) - 1))
        cells = [time_cell(fig, gs[k], _time_series(ref, items, c, np.degrees), lab)
                 for k, (c, lab) in enumerate(angles)]
        figure_legend(fig, _entries(items), envelope=any(c.envelope for c in cells),
                      window=any(c.zoom is not None for c in cells), ncol=4)
        fig.suptitle(f"{scenario}: {' and '.join(lab.split()[0] for _, lab in angles)}, every engine on the "
                     "reference (grey)")
        paths.append(_save(fig, out / "overlay_lean_heading.png"))

    if path:
        fig, a, z, lg = path_figure(figsize=(12, 8))
        _contact_path(a, [(ref, dict(REFERENCE_STYLE), REF_LABEL)] + [(tr, _engine_style(n), n) for n, tr in items],
                      cols=path, labels=(f"{path[0]} (along a_x) [m]", f"{path[1]} (along a_y) [m]"), zoom_ax=z,
                      legend_ax=lg)
        a.set_title(f"{scenario}: contact path ({path[0]}, {path[1]}),\nevery engine on the reference (grey)")
        paths.append(_save(fig, out / "overlay_contact_path.png"))

    panels = [(c, f"|{role} error| [rad]") for c, role in ((lean, "lean"), (heading, "heading")) if c]
    if path:
        panels.append(("path", "contact path error [m]"))
    fig, ax = plt.subplots(max(1, len(panels)), 1, figsize=(11, 10.5 if len(panels) == 3 else 4 * max(1, len(panels))),
                           sharex=True, squeeze=False, layout="constrained")
    ax = ax[:, 0]
    floor = 1e-17
    binned = False
    for i, (name, tr) in enumerate(items):
        es = mx.error_series(tr, ref)
        st = _engine_style(name)
        for a, (c, _) in zip(ax, panels):
            binned |= draw_series(a, es["t"], np.abs(es[c]) + floor, st, name, log=True, markers=12, marker_offset=i)
    for a, (_, lab) in zip(ax, panels):
        a.set_ylabel(lab + ("\nmax per time bin" if binned else ""))
    ax[-1].set_xlabel("time t [s]")
    for a in ax:
        a.grid(alpha=0.3, which="both")
    figure_legend(fig, [(n, _engine_style(n)) for n, _ in items], ncol=4)
    fig.suptitle(f"{scenario}: |engine - reference| over time, log axes\n"
                 "(engines that agree to roundoff overlap: told apart by line style and marker)")
    paths.append(_save(fig, out / "overlay_errors.png"))

    paths.append(_drift_plot(ref, items, out, scenario))
    return paths


def _drift_plot(ref, items, out: Path, scenario: str) -> Path:  # scenario: already plain()
    """|I(t) - I(0)| / |I(0)| on a log axis, and, when inputs or friction do work W on the run,
    the work-corrected |I(t) - I(0) - W(t)| / |I(0)| below it (metrics.work_corrected_invariant)."""
    runs = [("reference", ref, dict(REFERENCE_STYLE), REF_LABEL)] + [(n, tr, _engine_style(n), n) for n, tr in items]
    wc = {}
    for n, tr, _, _ in runs:
        try:
            wc[n] = mx.work_corrected_invariant(tr)
        except (ValueError, KeyError):
            wc[n] = None
    driven = any(w is not None and w["input_work_max_rel"] > 0 for w in wc.values())
    invs = {tr.meta.get("invariant", "jacobi") for _, tr, _, _ in runs}
    names = mx.invariant_names(ref)
    iname = "; ".join(names.get(i, i) for i in sorted(invs))
    fig, ax = plt.subplots(2 if driven else 1, 1, figsize=(11, 8.5 if driven else 6), sharex=True, squeeze=False,
                           layout="constrained")
    ax = ax[:, 0]
    floor = 1e-17
    for i, (n, tr, st, lab) in enumerate(runs):
        inv = tr.meta.get("invariant", "jacobi")
        x = tr[inv]
        rel = np.abs(x - x[0]) / (abs(x[0]) or 1.0)
        draw_series(ax[0], tr.t, rel + floor, st, lab, log=True, markers=12, marker_offset=i)
        if driven and wc[n] is not None:
            draw_series(ax[1], tr.t, np.abs(wc[n]["corrected"]) + floor, st, lab, log=True, markers=12, marker_offset=i)
    entries = [(lab, st) for _, _, st, lab in runs]
    if driven:
        w = wc["reference"]
        if w is not None:
            wst = dict(color="k", lw=0.8, linestyle=(0, (1, 2)), zorder=6)
            ax[0].semilogy(w["t"], np.abs(w["work"]) + floor, **wst)
            entries.append(("|W(t)| / |I(0)|: work of inputs and friction", wst))
        ax[0].set_ylabel("raw |I(t) - I(0)| / |I(0)|")
        ax[1].set_ylabel("work-corrected\n|I(t) - I(0) - W(t)| / |I(0)|")
        ax[0].set_title(f"{scenario}: the invariant is driven (inputs or friction do work W): raw change, "
                        "and the error left after subtracting W")
    else:
        ax[0].set_ylabel("|I(t) - I(0)| / |I(0)|")
        ax[0].set_title(f"{scenario}: drift of the conserved invariant (no input or friction does work)")
    ax[-1].set_xlabel("time t [s]\n" f"I = {iname}; values below 1e-16 are roundoff (floor 1e-17 added to draw zeros)")
    for a in ax:
        a.grid(alpha=0.3, which="both")
    figure_legend(fig, entries, ncol=4)
    return _save(fig, out / "overlay_invariant_drift.png")


# below this the reference (Kane at rtol 1e-12, its own lean error ~1e-11 rad, docs/kane.md)
# cannot resolve an error, so such points are left out of a fitted slope
REFERENCE_FLOOR = 1e-10


def fit_order(steps, errors, finest: int = 3) -> float:
    """Least-squares slope of log(error) against log(step) over the ``finest`` smallest steps
    (the asymptotic range; coarse steps bend the line) whose error is finite and above the
    reference's floor."""
    s = np.asarray(steps, dtype=float)
    e = np.asarray(errors, dtype=float)
    ok = np.isfinite(e) & (e > REFERENCE_FLOOR) & np.isfinite(s) & (s > 0)
    if ok.sum() < 2:
        return math.nan
    s, e = s[ok], e[ok]
    idx = np.argsort(s)[:finest]
    return float(np.polyfit(np.log(s[idx]), np.log(e[idx]), 1)[0])


_LINES = ["-", "--", ":", "-."]
_MARKS = ["o", "s", "^", "D", "v", "P", "X", "*"]


def _series_styles(keys) -> dict:
    """A distinct colour for every (engine, variant) series (tab10, then tab20 beyond ten),
    the engine's declared marker where it has one, line styles cycling within an engine."""
    keys = sorted(keys)
    cmap = plt.get_cmap("tab10" if len(keys) <= 10 else "tab20")
    nth = {}
    out = {}
    for i, key in enumerate(keys):
        j = nth.setdefault(key[0], 0)
        nth[key[0]] += 1
        mk = _engine_style(key[0]).get("marker") if j == 0 else None
        out[key] = {"color": cmap(i % cmap.N), "linestyle": _LINES[j % 4], "marker": mk or _MARKS[(i + j) % len(_MARKS)]}
    return out


def _label(engine, variant, rs, shown):
    lab = f"{engine} {variant}"
    hidden = len(rs) - len(shown)
    return lab + (f" ({hidden} run{'s' * (hidden > 1)} stopped early, not shown)" if hidden else "")


_METRIC_LABEL = {"err_lean_max": "max |lean error| over the run [rad]",
                 "err_q2_max": "max |lean error| over the run [rad]",
                 "err_q1_max": "max |heading error| over the run [rad]",
                 "err_path_max": "max contact path error over the run [m]"}


def _horizon(rec) -> float:
    """A bench record's simulated horizon (s); -1 where the row does not say."""
    try:
        d = float(rec.get("duration", "nan"))
    except (TypeError, ValueError):
        return -1.0
    return d if math.isfinite(d) else -1.0


def work_precision_plots(table, out_dir, metric: str = "err_lean_max") -> list[Path]:
    """From bench rows: error against wall time per simulated second (log-log), one line per
    engine and variant, per scenario; and error against the step size with the fitted order.
    Runs that stopped early (fell, failed) are left out of the lines and counted in the legend."""
    out = Path(out_dir)
    mkdirs(out)
    paths = []
    # one figure per scenario and horizon: errors over different durations are not comparable
    scen = sorted({(r["scenario"], _horizon(r)) for r in table})
    mixed = {sc for sc, _ in scen if sum(1 for s, _ in scen if s == sc) > 1}
    for sc, T in scen:
        rows = [r for r in table if r["scenario"] == sc and _horizon(r) == T]
        tag = f"{sc}_{T:g}s" if sc in mixed else sc
        hz = f"{sc}, {T:g} s horizon"
        series = {}
        for r in rows:
            series.setdefault((r["engine"], r["variant"], r["knob"]), []).append(r)
        styles = _series_styles(series)
        fig, a = plt.subplots(figsize=(12, 6.5), layout="constrained")
        for (engine, variant, knob), rs in sorted(series.items()):
            ok = [m for m in rs if not m.get("note") and np.isfinite(m.get(metric, np.nan))
                  and np.isfinite(m.get("wall_per_sim_s_median", np.nan))]
            pts = sorted((m["wall_per_sim_s_median"], m[metric], m["knob_value"]) for m in ok)
            if not pts:
                continue
            w, e, _ = zip(*pts)
            a.loglog(w, e, label=_label(engine, variant, rs, ok), **styles[(engine, variant, knob)])
        a.set_xlabel("wall time per simulated second [s]")
        a.set_ylabel(_METRIC_LABEL.get(metric, metric))
        a.grid(alpha=0.3, which="both")
        if a.lines:
            a.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)
        a.set_title(f"work-precision, {plain(hz)}: error against cost (lower left is better)")
        paths.append(_save(fig, out / f"work_precision_{tag}.png"))

        fig, ax = plt.subplots(1, 2, figsize=(13, 7.5), layout="constrained")
        for (engine, variant, knob), rs in sorted(series.items()):
            ok = [m for m in rs if not m.get("note") and np.isfinite(m.get(metric, np.nan))]
            pts = sorted((m["knob_value"], m[metric]) for m in ok)
            if not pts:
                continue
            s, e = zip(*pts)
            a = ax[0] if knob == "dt" else ax[1]
            p = fit_order(s, e)
            a.loglog(s, e, label=_label(engine, variant, rs, ok).replace(f"{engine} {variant}", f"{engine} {variant} (slope {p:.2f})", 1),
                     **styles[(engine, variant, knob)])
        ax[0].set_xlabel("time step dt [s]")
        ax[1].set_xlabel("relative tolerance rtol")
        for a in ax:
            a.set_ylabel(_METRIC_LABEL.get(metric, metric))
            a.grid(alpha=0.3, which="both")
            if a.lines:  # below the axes: outside the data
                a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=7, ncol=1, borderaxespad=0.0)
        ax[0].set_title("time steppers: error against step (slope over the 3 finest steps)")
        ax[1].set_title("error-controlled integrators: error against rtol")
        fig.suptitle(f"convergence, {plain(hz)}")
        paths.append(_save(fig, out / f"convergence_{tag}.png"))
    return paths
