"""Drawing helpers shared by every figure (harness/plots.py, harness/figures/): they keep fast
oscillations readable, and they never simulate.

Each model's own figures are in harness/figures/<model>.py (the robot's: the paper's figures
2-7); a model without such a module gets harness/figures' generic figures.

The robot nutates at 19 Hz: over 10 s that is ~190 periods in a few hundred pixels, which a plain
line turns into a solid block. :func:`draw_series` then draws the envelope (min and max per
pixel-wide bin, shaded) and its mid line, and :func:`zoom_inset` shows a few periods unbinned.
Each PNG records the pixel boxes of its main axes (text chunk ``gyrowheel:axes``), so that a test
can measure the ink per pixel column of every panel (tests/test_figures.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import ScalarFormatter  # noqa: E402

from ..output import savefig  # noqa: E402
from ..trajectory import Trajectory  # noqa: E402

__all__ = ["draw_series", "zoom_inset", "engine_style", "REFERENCE_STYLE", "DPI", "title", "panel", "save",
           "contact_path", "invariant_panel", "plain"]

DPI = 120
# the reference: a wide, light grey line under every engine's (drawn first)
REFERENCE_STYLE = dict(color="0.55", lw=3.2, alpha=0.55, linestyle="-", zorder=1)
# an oscillation faster than one period per this many pixels is drawn as an envelope
DENSE_PX_PER_PERIOD = 12.0


def engine_style(name: str, with_marker: bool = True) -> dict:
    """The matplotlib style an engine declares (EngineSpec.style, read through
    gyrowheel.engines.spec); the reference's for "reference"; {} for an unknown name."""
    from .. import engines

    if name == "reference":
        return dict(REFERENCE_STYLE)
    try:
        st = dict(engines.spec(name).style)
    except (ValueError, KeyError):
        return {}
    st.setdefault("lw", 1.2)
    st.setdefault("zorder", 3)
    if not with_marker:
        st.pop("marker", None)
    return st


def plain(text) -> str:
    """Text from data (a scenario or engine name) for a matplotlib label: a ``$`` is shown, never
    read as mathtext (an odd one would fail the drawing)."""
    return str(text).replace("$", r"\$")


def _title(traj: Trajectory, what: str) -> str:
    sc = plain(traj.meta.get("scenario", {}).get("name", "?"))
    eng = plain(traj.meta.get("engine", "?"))
    stop = traj.stop
    s = f"{what}\n{sc}, engine {eng}"
    if stop.reason != "end":
        s += f" (stopped: {stop.reason} at t = {stop.t:.3g} s)"
    return s


def _axes_boxes(fig) -> list:
    """Pixel boxes [x0, y0, x1, y1] (origin top left, at DPI) of the figure's main axes."""
    k = DPI / fig.dpi  # positions are final after tight_layout: no extra draw needed
    H = fig.bbox.height * k
    out = []
    for a in fig.axes:
        if getattr(a, "_gw_inset", False) or not a.get_visible() or not a.has_data():
            continue
        b = a.get_window_extent()
        out.append([round(b.x0 * k), round(H - b.y1 * k), round(b.x1 * k), round(H - b.y0 * k)])
    return out


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    boxes = _axes_boxes(fig)
    try:
        savefig(fig, path, dpi=DPI, metadata={"gyrowheel:axes": json.dumps(boxes)})
    finally:
        plt.close(fig)
    return path


def _extrema(y: np.ndarray) -> int:
    d = np.diff(y)
    d = d[d != 0]
    return int(np.count_nonzero(np.diff(np.sign(d)))) if d.size > 1 else 0


def _period_guess(t: np.ndarray, y: np.ndarray) -> float:
    n = _extrema(y)
    return 2.0 * (t[-1] - t[0]) / n if n > 1 else math.inf


def _is_dense(ax, t, y) -> bool:
    if len(t) < 50 or not np.all(np.isfinite(y)):
        return False
    width = ax.get_window_extent().width * DPI / ax.figure.dpi
    span = t[-1] - t[0]
    per = _period_guess(t, y)
    return span > 0 and per < span and width * per / span < DENSE_PX_PER_PERIOD


def _bins(t, y, n):
    edges = np.linspace(t[0], t[-1], n + 1)
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n - 1)
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, idx, y)
    np.maximum.at(hi, idx, y)
    ok = np.isfinite(lo)
    mid = 0.5 * (edges[:-1] + edges[1:])
    return mid[ok], lo[ok], hi[ok]


def draw_series(ax, t, y, style: dict, label: str | None = None, *, log: bool = False,
                markers: int = 0, marker_offset: int = 0, band: bool = True) -> bool:
    """Plot y(t); when it oscillates faster than one period per DENSE_PX_PER_PERIOD pixels draw
    its envelope instead (linear axes: the min..max band shaded and its mid line; log axes: the
    max per bin, i.e. the upper envelope). ``markers``: this many markers along the line,
    shifted by ``marker_offset`` (so engines that coincide stay apart). Returns whether it binned."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    st = dict(style)
    marker = st.pop("marker", None)
    dense = _is_dense(ax, t, y)
    if dense:
        # pixel-wide bins, but each at least 1.5 periods wide so the band's middle does not beat
        n = int(min(ax.get_window_extent().width * DPI / ax.figure.dpi / 2,
                    (t[-1] - t[0]) / (1.5 * _period_guess(t, y))))
        n = max(n, 20)
        tb, lo, hi = _bins(t, y, n)
        if log:
            xs, ys = tb, hi
            lab = None if label is None else f"{label} (max per {(t[-1] - t[0]) / n * 1e3:.2g} ms)"
        elif band:
            ax.fill_between(tb, lo, hi, color=st.get("color"), alpha=0.18,
                            lw=0, zorder=st.get("zorder", 2) - 0.5)
            xs, ys = tb, 0.5 * (lo + hi)
            lab = None if label is None else f"{label} (envelope and its middle)"
        else:  # the envelope's two edges as lines: several engines' envelopes stay apart
            ax.plot(tb, lo, **st)
            xs, ys = tb, hi
            lab = None if label is None else f"{label} (envelope: min and max)"
    else:
        xs, ys, lab = t, y, label
    kw = {}
    if marker and markers and len(xs) > 2:
        step = max(1, len(xs) // markers)
        kw = dict(marker=marker, markevery=(min(marker_offset * step // 5, step - 1) % step, step), ms=5,
                  markerfacecolor="none")
    (ax.semilogy if log else ax.plot)(xs, ys, label=lab, **st, **kw)
    return dense


def zoom_inset(ax, series, window, bounds=(0.58, 0.56, 0.4, 0.4), title: str | None = None):
    """An inset on ``ax`` showing ``series`` [(t, y, style, label)] unbinned over the time window
    (t0, t1), with a box on the main axes marking where it is. Returns the inset axes."""
    t0, t1 = window
    ins = ax.inset_axes(list(bounds))
    ins._gw_inset = True
    lo, hi = math.inf, -math.inf
    for i, (t, y, st, _) in enumerate(series):
        m = (t >= t0) & (t <= t1)
        if not m.any():
            continue
        s = dict(st)
        mk = s.pop("marker", None)
        kw = dict(marker=mk, markevery=(i % 7 + 1, 7 + i % 3), ms=4, markerfacecolor="none") if mk else {}
        ins.plot(t[m], y[m], **s, **kw)
        lo, hi = min(lo, y[m].min()), max(hi, y[m].max())
    ins.set_xlim(t0, t1)
    if math.isfinite(lo) and hi > lo:
        pad = 0.08 * (hi - lo)
        ins.set_ylim(lo - pad, hi + pad)
    ins.tick_params(labelsize=7)
    ins.grid(alpha=0.3)
    ins.yaxis.set_major_formatter(ScalarFormatter(useOffset=False))
    if title:
        ins.set_title(title, fontsize=7)
    ax.indicate_inset_zoom(ins, edgecolor="0.3")
    return ins


def _headroom(ax, frac: float = 0.75) -> None:
    """Raise the top of the y range so an upper inset covers no data."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + frac * (hi - lo))


def _plain(ax) -> None:
    """No offset on the y ticks (u3 ~ 15 rad/s moving by 1e-3 otherwise reads "+1.5e1")."""
    fmt = ScalarFormatter(useOffset=False)
    ax.yaxis.set_major_formatter(fmt)


def _panel(ax, t, series, ylabel: str, zoom: bool = True):
    """series: [(y, style, label)] on the time axis t_i (each its own); an inset zoom of three
    periods at the end when any is dense."""
    dense = False
    for i, (tt, y, st, lab) in enumerate(series):
        dense |= draw_series(ax, tt, y, st, lab, markers=12, marker_offset=i, band=(i == 0))
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    _plain(ax)
    if dense and zoom:
        tt, y = series[-1][0], series[-1][1]
        per = _period_guess(tt, y)
        t1 = tt[-1]
        _headroom(ax)
        zoom_inset(ax, series, (max(tt[0], t1 - 3 * per), t1), title="last 3 periods, every sample")
    return dense


def _contact_path(a, series, cols=("q4", "q5"), labels=("q4 (along a_x) [m]", "q5 (along a_y) [m]")) -> None:
    """Ground paths (the model's ``path`` columns; the robot's (q4, q5)) with start and end markers and an inset zoom at the end, where the
    paths part most; series: [(traj, style, label)]."""
    X, Y = cols
    for i, (tr, st, lab) in enumerate(series):
        s = dict(st)
        mk = s.pop("marker", None)
        kw = dict(marker=mk, markevery=(i * 37 % 150 + 1, 150), ms=5, markerfacecolor="none") if mk else {}
        a.plot(tr[X], tr[Y], label=lab, **s, **kw)
    tr0 = series[-1][0]
    a.plot(tr0[X][:1], tr0[Y][:1], "o", color="green", ms=9, zorder=6, label="start (t = 0)")
    for tr, st, _ in series:
        a.plot(tr[X][-1:], tr[Y][-1:], "s", color=st.get("color", "red"), ms=8, zorder=6,
               markerfacecolor="none", mew=2)
    a.plot([], [], "s", color="k", markerfacecolor="none", mew=2, label=f"end (t = {tr0.t[-1]:.3g} s), each run")
    a.set_xlabel(labels[0])
    a.set_ylabel(labels[1])
    a.set_aspect("equal", adjustable="datalim")
    a.grid(alpha=0.3)
    a.legend(loc="lower left", fontsize=7)
    # the inset: the last 3 % of the path of every run, around the ends
    ends = np.array([[tr[X][-1], tr[Y][-1]] for tr, _, _ in series])
    tr = series[-1][0]
    n = len(tr.t)
    seg = np.hypot(np.diff(tr[X]), np.diff(tr[Y])).sum()
    if n < 10 or seg <= 0:
        return
    spread = float(np.ptp(ends, axis=0).max()) if len(ends) > 1 else 0.0
    half = max(4 * spread, 1e-3 * seg, 1e-3)
    cx, cy = ends.mean(axis=0)
    ins = a.inset_axes([0.6, 0.6, 0.38, 0.38])
    ins._gw_inset = True
    for i, (trr, st, _) in enumerate(series):
        s = dict(st)
        mk = s.pop("marker", None)
        m = (np.abs(trr[X] - cx) < half) & (np.abs(trr[Y] - cy) < half)
        kw = dict(marker=mk, markevery=(i % 5, 6), ms=4, markerfacecolor="none") if mk else {}
        ins.plot(trr[X][m], trr[Y][m], **s, **kw)
        ins.plot(trr[X][-1:], trr[Y][-1:], "s", color=st.get("color", "red"), ms=7, markerfacecolor="none", mew=2)
    ins.set_xlim(cx - half, cx + half)
    ins.set_ylim(cy - half, cy + half)
    ins.set_aspect("equal", adjustable="box")
    ins.tick_params(labelsize=6)
    ins.grid(alpha=0.3)
    ins.set_title(f"zoom at the end (+-{half * 1e3:.3g} mm)", fontsize=7)
    a.indicate_inset_zoom(ins, edgecolor="0.3")


def _invariant_panel(a, series) -> None:
    """|I - I(0) - W| / |I(0)| on a log axis: the invariant's error after the work of the
    inputs and friction (metrics.work_corrected_invariant); the raw |I - I(0)| when the
    trajectory carries no scenario."""
    from .. import metrics as mx

    name = "I"
    for i, (tr, st, lab) in enumerate(series):
        inv = tr.meta.get("invariant", "jacobi")
        if inv not in tr.columns and inv not in tr.extra:
            continue
        try:
            w = mx.work_corrected_invariant(tr)
            y = np.abs(w["corrected"])
            name = "|I - I(0) - W| / |I(0)|"
        except (ValueError, KeyError):
            x = tr[inv]
            y = np.abs(x - x[0]) / (abs(x[0]) or 1.0)
            name = "|I - I(0)| / |I(0)|"
        draw_series(a, tr.t, np.maximum(y, 1e-17), st, lab, log=True, markers=10, marker_offset=i)
    inv = series[-1][0].meta.get("invariant", "jacobi")
    label = mx.invariant_names(series[-1][0]).get(inv, inv).split(" (")[0]
    a.set_ylabel(f"{name}\nI = {label}", fontsize=8)
    a.grid(alpha=0.3, which="both")


# public names of the helpers the figure modules use
title, panel, save, contact_path, invariant_panel = _title, _panel, _save, _contact_path, _invariant_panel
