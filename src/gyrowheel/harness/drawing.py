"""Drawing helpers shared by every figure (harness/plots.py, harness/figures/, harness/sweep_plots.py,
the modes plot): they keep fast oscillations readable, and they never simulate.

Each model's own figures are in harness/figures/<model>.py (the robot's: the paper's figures
2-7); a model without such a module gets harness/figures' generic figures.

Two rules, the same for every engine and every figure (they read the trajectory, never the
size of the panel it lands in):

- **Envelope or samples** (:func:`is_envelope`): a series with more than
  ``ENVELOPE_MIN_SAMPLES`` samples (2 per bin of ``ENVELOPE_BINS`` bins across the time axis,
  about the pixel width of a panel) is drawn as its envelope: the min..max of every bin as a
  shaded band (a PolyCollection, never two lines) and its middle as the run's line; fewer samples
  are drawn as a line through every sample (on log axes, an error's or drift's, the envelope is
  the max per bin: one line). Where a fast oscillation (below) dominates a series on linear axes,
  a bin is at least 1.5 of its periods wide, so that the band's edges and middle do not beat.
- **Fast oscillation** (:func:`fast_oscillation`): a periodic part with more than
  ``FAST_PERIODS`` periods over the run (the robot's 19 Hz nutation over 10 s: ~190 in a few
  hundred pixels, a solid block as a line). Where it dominates a panel (its peak-to-peak is more
  than a quarter of the slow part's range), :func:`time_cell` draws, instead of a band whose
  scale hides everything slow, the running mean and the running amplitude, each on its own
  scale (both from every sample: a triple moving average over one period, and sqrt(2) times the
  rms about it), with a window of the last periods below them showing every sample.

Legends go outside the data (:func:`figure_legend`: below the panels; beside a contact path).
Each PNG records the pixel boxes of its main axes (text chunk ``gyrowheel:axes``; helper axes,
the amplitude and zoom panels, are left out), so that a test can measure the ink per pixel column
of every panel (tests/test_figures.py).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import MaxNLocator, ScalarFormatter  # noqa: E402

from ..output import savefig  # noqa: E402
from ..trajectory import Trajectory  # noqa: E402

__all__ = ["draw_series", "engine_style", "REFERENCE_STYLE", "DPI", "title", "panel", "save",
           "contact_path", "invariant_panel", "plain", "is_envelope", "fast_oscillation", "time_cell",
           "figure_legend", "path_figure", "key_unit", "key_label", "ENVELOPE_BINS", "ENVELOPE_MIN_SAMPLES",
           "FAST_PERIODS"]

DPI = 120
# the reference: a wide, light grey line under every engine's (drawn first)
REFERENCE_STYLE = dict(color="0.55", lw=3.2, alpha=0.55, linestyle="-", zorder=1)
# the envelope rule: bins across a time axis, and the samples above which a series is binned
ENVELOPE_BINS = 600
ENVELOPE_MIN_SAMPLES = 2 * ENVELOPE_BINS
# an oscillation with more periods than this over the run is "fast" (time_cell)
FAST_PERIODS = 20
# it dominates a panel when its peak-to-peak is more than this fraction of the slow part's range
DOMINATES = 0.25
# a window of the fast oscillation is shown when its amplitude is at least this fraction of the range
ZOOM_MIN_REL = 0.005
# the running mean's and amplitude's axes span at least this fraction of the amplitude: the filter's
# residue (~1e-11 of it on the reference) and round-off are never magnified into a drift
FLOOR_REL = 1e-6
ENVELOPE_LABEL = "band: a run's min..max per time bin (runs of > 2 samples per bin)"
# helper axes (zoom windows, amplitude panels, legend boxes) carry this attribute: not main panels
AUX = "_gw_inset"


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


def key_unit(key: str) -> str:
    """The unit of a scenario key or engine setting as a sweep names it (``initial.u3`` -> rad/s,
    ``initial.q2_deg`` -> deg, ``params.Rw`` -> m, ``mujoco.dt`` -> s); "" where it has none or
    is not known."""
    key = str(key)
    if key.endswith("_deg"):
        return "deg"
    try:
        from ..models.gyrover.limits import RANGES as robot

        if key in robot:
            return robot[key].unit
    except ImportError:  # pragma: no cover
        pass
    try:
        from ..models.whipple.params import TABLE
        from ..models.whipple.scenario import RANGES as bike

        if key in bike:
            return bike[key][2]
        table, _, name = key.partition(".")
        if table == "params" and name in TABLE:
            return TABLE[name].unit
    except ImportError:  # pragma: no cover
        pass
    last = key.rsplit(".", 1)[-1]
    if last in ("dt", "time_step", "timestep", "h", "max_step", "sample", "duration"):
        return "s"
    return ""


def key_label(key: str) -> str:
    """An axis label for a swept key: the key and its unit in brackets."""
    u = key_unit(key)
    return f"{plain(key)} [{u}]" if u else plain(key)


def _title(traj: Trajectory, what: str) -> str:
    sc = plain(traj.meta.get("scenario", {}).get("name", "?"))
    eng = plain(traj.meta.get("engine", "?"))
    stop = traj.stop
    s = f"{what}\n{sc}, engine {eng}"
    if stop.reason != "end":
        s += f" (stopped: {stop.reason} at t = {stop.t:.3g} s)"
    return s


def _axes_boxes(fig) -> list:
    """Pixel boxes [x0, y0, x1, y1] (origin top left, at the figure's dpi) of its main axes."""
    H = fig.bbox.height
    out = []
    for a in fig.axes:
        if getattr(a, AUX, False) or not a.get_visible() or not a.has_data():
            continue
        b = a.get_window_extent()
        out.append([round(b.x0), round(H - b.y1), round(b.x1), round(H - b.y0)])
    return out


def _save(fig, path: Path, dpi: int = DPI) -> Path:
    """Lay the figure out (its layout engine, else tight_layout), record its main axes' pixel
    boxes in the PNG and write it; closes the figure."""
    try:
        fig.set_dpi(dpi)
        engine = fig.get_layout_engine()
        if engine is None:
            fig.tight_layout()
        else:  # lay it out once, here, and keep it so (the positions the boxes record)
            engine.execute(fig)
            fig.set_layout_engine("none")
        boxes = _axes_boxes(fig)
        savefig(fig, path, dpi=dpi, metadata={"gyrowheel:axes": json.dumps(boxes)})
    finally:
        plt.close(fig)
    return Path(path)


# ---------------------------------------------------------------- the two rules

def is_envelope(t) -> bool:
    """The envelope rule: more than ENVELOPE_MIN_SAMPLES samples (2 per bin)."""
    return len(t) > ENVELOPE_MIN_SAMPLES


@dataclass(frozen=True)
class Fast:
    """A series' fast oscillation: its period (s), its median amplitude, and the running mean and
    amplitude on (tm) where the moving averages are whole (1.5 periods in from each end)."""

    period: float
    amplitude: float
    tm: np.ndarray
    mean: np.ndarray
    amp: np.ndarray

    def slow_range(self) -> float:
        return float(np.ptp(self.mean)) if self.mean.size else 0.0

    def dominates(self) -> bool:
        return 2.0 * self.amplitude > DOMINATES * self.slow_range()


def _uniform(t, y):
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    d = np.diff(t)
    if d.size == 0 or not np.all(d > 0):
        return None
    dt = float(np.median(d))
    if np.ptp(d) > 1e-6 * dt:
        n = int(round((t[-1] - t[0]) / dt)) + 1
        tu = t[0] + dt * np.arange(n)
        return tu, np.interp(tu, t, y), dt
    return t, y, dt


def _box(y: np.ndarray, L: float) -> tuple[np.ndarray, int]:
    """The mean of the linear interpolant of y (unit sample spacing) over a window of L samples
    (not necessarily whole) centred on each sample; returns the means where the window lies
    inside the data and the index of the first."""
    n = len(y)
    c = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]))])  # the integral at each sample
    h = 0.5 * L
    s = int(math.ceil(h))
    j = np.arange(s, n - s)

    def integral(x):
        k = np.clip(np.floor(x).astype(int), 0, n - 2)
        d = x - k
        return c[k] + y[k] * d + 0.5 * (y[k + 1] - y[k]) * d * d

    return (integral(j + h) - integral(j - h)) / L, s


def _box3(y: np.ndarray, L: float) -> tuple[np.ndarray, int]:
    """Three moving averages over L samples (:func:`_box`): an oscillation of period L samples and
    its harmonics are left at ~1e-6 of their amplitude; returns them and the first index."""
    off = 0
    for _ in range(3):
        y, s = _box(y, L)
        off += s
    return y, off


def fast_oscillation(t, y) -> Fast | None:
    """The dominant oscillation faster than FAST_PERIODS periods over the run (the largest peak of
    the windowed spectrum of y less a cubic fit), with the running mean (three moving averages
    over one period: the oscillation and its harmonics left at ~1e-6 of their amplitude) and
    amplitude (sqrt(2) x the rms about that mean, same averages); None when there is none, or it
    is below 1e-3 of the series' range."""
    if len(t) < 64:
        return None
    u = _uniform(t, y)
    if u is None:
        return None
    tu, yu, dt = u
    if not np.all(np.isfinite(yu)):
        return None
    span = tu[-1] - tu[0]
    rng = float(np.ptp(yu))
    if span <= 0 or rng == 0.0:
        return None
    x = (tu - tu[0]) / span
    r = yu - np.polyval(np.polyfit(x, yu, 3), x)
    win = np.hanning(len(r))
    F = np.abs(np.fft.rfft(r * win))
    f = np.fft.rfftfreq(len(r), dt)
    ok = f > FAST_PERIODS / span
    if not ok.any():
        return None
    k = int(np.flatnonzero(ok)[np.argmax(F[ok])])
    a_fft = 2.0 * F[k] / win.sum()
    if a_fft < 1e-3 * rng or k + 1 >= len(F):
        return None
    # the peak's frequency from a parabola through the log magnitudes around it
    lo, mid, hi = np.log(F[k - 1:k + 2] + 1e-300)
    den = lo - 2 * mid + hi
    fk = f[k] + (0.5 * (lo - hi) / den if den < 0 else 0.0) * (f[1] - f[0])
    period = 1.0 / fk
    L = period / dt
    if L < 4 or 3 * L >= len(yu) - 8:
        return None
    c = float(np.mean(yu))
    m, s = _box3(yu - c, L)
    m2, _ = _box3((yu - c) ** 2, L)
    tm = tu[s:s + len(m)]
    amp = np.sqrt(2.0 * np.maximum(m2 - m * m, 0.0))
    return Fast(period, float(np.median(amp)), tm, m + c, amp)


# ---------------------------------------------------------------- one series on one axes

def _bins(t, y, n):
    edges = np.linspace(t[0], t[-1], n + 1)
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n - 1)
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, idx, y)
    np.maximum.at(hi, idx, y)
    ok = np.isfinite(lo) & np.isfinite(hi)
    mid = 0.5 * (edges[:-1] + edges[1:])
    return mid[ok], lo[ok], hi[ok]


def _n_bins(t, y, log: bool = False) -> int:
    n = ENVELOPE_BINS
    fo = fast_oscillation(t, y) if not log and np.all(np.isfinite(y)) else None
    if fo is not None and fo.dominates():  # bins narrower than its period would make the band beat
        n = min(n, int((t[-1] - t[0]) / (1.5 * fo.period)))
    return max(n, 20)


def _marker_kw(marker, n, markers, offset):
    if not (marker and markers and n > 2):
        return {}
    step = max(1, n // markers)
    return dict(marker=marker, markevery=(min(offset * step // 5, step - 1) % step, step), ms=5,
                markerfacecolor="none")


def draw_series(ax, t, y, style: dict, label: str | None = None, *, log: bool = False,
                markers: int = 0, marker_offset: int = 0, band: bool = True) -> bool:
    """Plot y(t) by the envelope rule (:func:`is_envelope`): a line through every sample, or the
    envelope: on linear axes the min..max per bin as a shaded band (a PolyCollection) with its
    middle as the run's line, on log axes the max per bin (the upper envelope, one line).
    ``markers``: this many markers along the line, shifted by ``marker_offset`` (so engines that
    coincide stay apart). ``band`` is kept for old callers and ignored: an envelope is always a
    band. Returns whether it drew an envelope."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    st = dict(style)
    marker = st.pop("marker", None)
    env = is_envelope(t) and len(t) > 1 and t[-1] > t[0]
    if env:
        n = _n_bins(t, y, log)
        tb, lo, hi = _bins(t, y, n)
        width = (t[-1] - t[0]) / n
        if log:
            xs, ys = tb, hi
            lab = None if label is None else f"{label} (max per {width * 1e3:.2g} ms)"
        else:
            ax.fill_between(tb, lo, hi, facecolor=st.get("color", "C0"), alpha=0.2, lw=0,
                            zorder=st.get("zorder", 2) - 0.5)
            xs, ys = tb, 0.5 * (lo + hi)
            lab = None if label is None else f"{label} (envelope: band min..max per {width * 1e3:.2g} ms, line its middle)"
    else:
        xs, ys, lab = t, y, label
    kw = _marker_kw(marker, len(xs), markers, marker_offset)
    (ax.semilogy if log else ax.plot)(xs, ys, label=lab, **st, **kw)
    return env


def _plain(ax) -> None:
    """No offset on the y ticks (u3 ~ 15 rad/s moving by 1e-3 otherwise reads "+1.5e1")."""
    ax.yaxis.set_major_formatter(ScalarFormatter(useOffset=False))


def _panel(ax, t, series, ylabel: str, zoom: bool = True):
    """series [(t, y, style, label)] on one axes by the envelope rule; returns whether any was an
    envelope. (A figure's panels are drawn by :func:`time_cell`, which also splits a fast
    oscillation into its running mean and amplitude and shows a window of every sample.)"""
    env = False
    for i, (tt, y, st, lab) in enumerate(series):
        env |= draw_series(ax, tt, y, st, lab, markers=12, marker_offset=i)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    _plain(ax)
    return env


# ---------------------------------------------------------------- a panel of a figure

@dataclass
class Cell:
    """The axes of one panel: ``main`` (the value, or its running mean), ``amp`` (the running
    amplitude, split panels only), ``zoom`` (a window of every sample), whether it is split, and
    the values subtracted from the drawn mean and amplitude (in their labels; 0 when none)."""

    main: object
    amp: object = None
    zoom: object = None
    split: bool = False
    envelope: bool = False
    mean_offset: float = 0.0
    amp_offset: float = 0.0


def _aux(ax):
    setattr(ax, AUX, True)
    return ax


def _floor(ax, span: float) -> None:
    lo, hi = ax.get_ylim()
    if hi - lo < span:
        c = 0.5 * (lo + hi)
        ax.set_ylim(c - 0.5 * span, c + 0.5 * span)


def _offset(curves, floor: float) -> float:
    """A round value to subtract from curves whose range is tiny beside their size (a running
    mean of 15.0004958 rad/s moving by 1e-9), so that the ticks read the change; 0 otherwise."""
    if not curves:
        return 0.0
    lo = min(float(np.min(c)) for c in curves)
    hi = max(float(np.max(c)) for c in curves)
    c = 0.5 * (lo + hi)
    S = max(hi - lo, floor, 1e-300)
    if S >= 1e-2 * abs(c):
        return 0.0
    prec = 10.0 ** (math.floor(math.log10(S)) + 1)
    return round(c / prec) * prec


def _signed(v: float, floor: float) -> str:
    """" - 15.2" for an offset of 15.2 subtracted, " + 0.59" for -0.59, "" for none."""
    if not v:
        return ""
    d = max(0, -math.floor(math.log10(max(floor, 1e-300))) + 1)
    txt = f"{abs(v):.{min(d, 14)}f}".rstrip("0").rstrip(".")
    return f" {'-' if v > 0 else '+'} {txt}"


def _decimate(x: np.ndarray, *ys):
    k = max(1, len(x) // (2 * ENVELOPE_BINS))
    return (x[::k],) + tuple(y[::k] for y in ys)


def time_cell(fig, spec, series, ylabel: str, *, log: bool = False, markers: int = 12,
              xlabel: str | None = "time t [s]") -> Cell:
    """One panel in the SubplotSpec ``spec``: series [(t, y, style, label)] against time.

    When a fast oscillation (:func:`fast_oscillation`) dominates a series, three stacked axes: the
    running mean of every series on its own scale (``main``), the running amplitude on its own
    scale (``amp``), and the last three periods with every sample (``zoom``); the window is shaded
    on the upper two. Otherwise one axes by the envelope rule (``main``), with the window below it
    when some series has a fast oscillation worth seeing. Log axes are never split."""
    fasts = [None if log else fast_oscillation(t, y) for t, y, _, _ in series]
    split = any(f is not None and f.dominates() for f in fasts)
    show = split or any(f is not None and f.amplitude >= ZOOM_MIN_REL * max(np.ptp(y), 1e-300)
                        for f, (_, y, _, _) in zip(fasts, series))
    sub = spec.subgridspec(3, 1, height_ratios=[1.3, 0.8, 1.0], hspace=0.0)
    cell = Cell(main=None, split=split)
    if split:
        cell.main = fig.add_subplot(sub[0])
        cell.amp = _aux(fig.add_subplot(sub[1], sharex=cell.main))
        cell.zoom = _aux(fig.add_subplot(sub[2]))
    elif show:
        cell.main = fig.add_subplot(sub[0:2])
        cell.zoom = _aux(fig.add_subplot(sub[2]))
    else:
        cell.main = fig.add_subplot(sub[:])
    a = cell.main
    if split:
        amax = max(f.amplitude for f in fasts if f is not None)
        floor = FLOOR_REL * amax
        m0 = cell.mean_offset = _offset([f.mean for f in fasts if f is not None], floor)
        a0 = cell.amp_offset = _offset([f.amp for f in fasts if f is not None], floor)
        for i, ((t, y, st, lab), f) in enumerate(zip(series, fasts)):
            s = dict(st)
            mk = s.pop("marker", None)
            if f is None:  # no oscillation of its own: the value itself
                cell.envelope |= draw_series(a, t, np.asarray(y, float) - m0, st, None, markers=markers,
                                             marker_offset=i)
                continue
            tm, mean, amp = _decimate(f.tm, f.mean, f.amp)
            a.plot(tm, mean - m0, **s, **_marker_kw(mk, len(tm), markers, i))
            cell.amp.plot(tm, amp - a0, **s, **_marker_kw(mk, len(tm), markers // 2 or 1, i))
        a.set_ylabel(f"{ylabel}\nrunning mean" + _signed(m0, floor), fontsize=9)
        cell.amp.set_ylabel("amplitude" + ("\n" + _signed(a0, floor).lstrip() if a0 else ""), fontsize=9)
        _floor(a, floor)
        _floor(cell.amp, floor)
        for b in (a, cell.amp):
            b.grid(alpha=0.3)
            _plain(b)
        a.tick_params(labelbottom=False)
        cell.amp.tick_params(labelsize=8)
        if xlabel:
            cell.amp.set_xlabel(xlabel, fontsize=9)
    else:
        for i, (t, y, st, lab) in enumerate(series):
            cell.envelope |= draw_series(a, t, y, st, None, log=log, markers=markers, marker_offset=i)
        a.set_ylabel(ylabel, fontsize=9)
        a.grid(alpha=0.3, which="both" if log else "major")
        if not log:
            _plain(a)
        if xlabel:
            a.set_xlabel(xlabel, fontsize=9)
    a.tick_params(labelsize=8)
    if cell.zoom is not None:
        per = next(f.period for f in fasts if f is not None)
        t1 = min(float(t[-1]) for t, _, _, _ in series)
        t0 = max(min(float(t[0]) for t, _, _, _ in series), t1 - 3 * per)
        z = cell.zoom
        for i, (t, y, st, _) in enumerate(series):
            t = np.asarray(t, float)
            m = (t >= t0) & (t <= t1)
            if not m.any():
                continue
            s = dict(st)
            mk = s.pop("marker", None)
            z.plot(t[m], np.asarray(y, float)[m], **s, **_marker_kw(mk, int(m.sum()), 8, i))
        z.set_xlim(t0, t1)
        z.grid(alpha=0.3)
        _plain(z)
        z.xaxis.set_major_formatter(ScalarFormatter(useOffset=False))
        z.tick_params(labelsize=7)
        z.set_title(f"every sample, the last 3 periods ({3 * per * 1e3:.3g} ms)", fontsize=7)
        z.set_ylabel(ylabel.split(" [")[0] if split else "", fontsize=8)
        for b in (a, cell.amp):
            if b is not None:
                b.axvspan(t0, t1, color="0.6", alpha=0.25, lw=0, zorder=0)
    return cell


def figure_legend(fig, entries, *, envelope: bool = False, window: bool = False, loc: str = "outside lower center",
                  ncol: int | None = None, ax=None, fontsize: int = 8):
    """One legend for a figure, outside every axes (below them by default; on ``ax``, an axes
    of its own, when given): entries [(label, style)] as lines with the style's marker, the band
    of an envelope and the shaded zoom window explained when drawn."""
    handles = []
    seen = set()
    for lab, st in entries:
        if lab is None or lab in seen:
            continue
        seen.add(lab)
        s = {k: v for k, v in st.items() if k not in ("zorder",)}
        if s.get("marker"):
            s.setdefault("markerfacecolor", "none")
        handles.append(Line2D([], [], label=lab, **s))
    if envelope:
        handles.append(Patch(facecolor="0.45", alpha=0.25, label=ENVELOPE_LABEL))
    if window:
        handles.append(Patch(facecolor="0.6", alpha=0.25, label="the window shown below, every sample"))
    if not handles:
        return None
    if ax is not None:
        ax.axis("off")
        return ax.legend(handles=handles, loc="upper left", fontsize=fontsize, frameon=False)
    return fig.legend(handles=handles, loc=loc, fontsize=fontsize, ncol=ncol or min(len(handles), 3))


# ---------------------------------------------------------------- the ground path

def path_figure(figsize=(11.0, 7.0)):
    """A figure for a ground path: the path axes on the left; on the right, outside the data, the
    zoom (top) and the legend (below it). Returns (fig, path_ax, zoom_ax, legend_ax)."""
    fig = plt.figure(figsize=figsize, layout="constrained")
    gs = fig.add_gridspec(1, 2, width_ratios=[1.9, 1.0])
    a = fig.add_subplot(gs[0])
    side = gs[1].subgridspec(2, 1, height_ratios=[1.15, 1.0])
    z = _aux(fig.add_subplot(side[0]))
    lg = _aux(fig.add_subplot(side[1]))
    return fig, a, z, lg


def _contact_path(a, series, cols=("q4", "q5"), labels=("q4 (along a_x) [m]", "q5 (along a_y) [m]"),
                  zoom_ax=None, legend_ax=None) -> None:
    """Ground paths (the model's ``path`` columns; the robot's (q4, q5)) with start and end
    markers; series [(traj, style, label)], the reference (when there is one) first. ``zoom_ax``
    (from :func:`path_figure`, beside the path so that it covers none of it): the end of the
    first run, box marked on the path, with every run that ends near it. ``legend_ax``: where the
    legend goes (else above the path, outside it)."""
    X, Y = cols
    entries = []
    for i, (tr, st, lab) in enumerate(series):
        s = dict(st)
        mk = s.pop("marker", None)
        kw = dict(marker=mk, markevery=(i * 37 % 150 + 1, 150), ms=5, markerfacecolor="none") if mk else {}
        a.plot(tr[X], tr[Y], **s, **kw)
        entries.append((lab, st))
    tr0 = series[-1][0]
    a.plot(tr0[X][:1], tr0[Y][:1], "o", color="green", ms=9, zorder=6)
    for tr, st, _ in series:
        a.plot(tr[X][-1:], tr[Y][-1:], "s", color=st.get("color", "red"), ms=8, zorder=6,
               markerfacecolor="none", mew=2)
    entries += [("start (t = 0)", dict(marker="o", color="green", ms=9, linestyle="none", markerfacecolor="green")),
                (f"end (t = {tr0.t[-1]:.3g} s), each run", dict(marker="s", color="k", ms=8, linestyle="none", mew=2))]
    a.set_xlabel(labels[0])
    a.set_ylabel(labels[1])
    a.grid(alpha=0.3)
    xs = np.concatenate([np.asarray(tr[X], float) for tr, _, _ in series])
    ys = np.concatenate([np.asarray(tr[Y], float) for tr, _, _ in series])
    ok = np.isfinite(xs) & np.isfinite(ys)
    span = float(max(np.ptp(xs[ok]), np.ptp(ys[ok]))) if ok.any() else 0.0
    # the zoom: the first run's end and every run that ends within a tenth of the path's size of it
    box = None
    tr = series[0][0]
    n = len(tr.t)
    seg = float(np.hypot(np.diff(tr[X]), np.diff(tr[Y])).sum()) if n > 1 else 0.0
    if zoom_ax is not None and n >= 10 and seg > 0 and span > 0:
        cx, cy = float(tr[X][-1]), float(tr[Y][-1])
        d = [math.hypot(float(t2[X][-1]) - cx, float(t2[Y][-1]) - cy) for t2, _, _ in series[1:]]
        near = [v for v in d if v < 0.1 * span]
        half = min(max(4 * max(near, default=0.0), 1e-3 * seg, 1e-3), 0.1 * span)
        box = (cx - half, cx + half, cy - half, cy + half)
        z = zoom_ax
        for i, (trr, st, _) in enumerate(series):
            s = dict(st)
            mk = s.pop("marker", None)
            m = (np.abs(trr[X] - cx) < 1.5 * half) & (np.abs(trr[Y] - cy) < 1.5 * half)
            kw = dict(marker=mk, markevery=(i % 5, 6), ms=4, markerfacecolor="none") if mk else {}
            z.plot(trr[X][m], trr[Y][m], **s, **kw)
            z.plot(trr[X][-1:], trr[Y][-1:], "s", color=st.get("color", "red"), ms=7, markerfacecolor="none", mew=2)
        z.set_xlim(box[0], box[1])
        z.set_ylim(box[2], box[3])
        z.set_aspect("equal", adjustable="box")
        z.tick_params(labelsize=7)
        z.grid(alpha=0.3)
        for ax_ in (z.xaxis, z.yaxis):
            ax_.set_major_formatter(ScalarFormatter(useOffset=False))
            ax_.set_major_locator(MaxNLocator(4))
        far = len(d) - len(near)
        z.set_title(f"zoom: the box at the end, +-{half * 1e3:.3g} mm" + (f"\n({far} run{'s' * (far > 1)} "
                    "ending farther away: on the left)" if far else ""), fontsize=8)
        z.set_xlabel(labels[0], fontsize=8)
        z.set_ylabel(labels[1], fontsize=8)
        from matplotlib.patches import Rectangle

        a.add_patch(Rectangle((box[0], box[2]), 2 * half, 2 * half, fill=False, edgecolor="0.2", lw=1.0, zorder=7))
    elif zoom_ax is not None:
        zoom_ax.set_visible(False)
    # the limits: every path and the zoom box inside, a margin round them, one scale on both axes
    if box is not None:
        a.update_datalim([(box[0], box[2]), (box[1], box[3])])
    a.margins(0.05)
    a.autoscale_view()
    a.set_aspect("equal", adjustable="datalim")
    if legend_ax is not None:
        figure_legend(a.figure, entries, ax=legend_ax)
    else:
        handles = [Line2D([], [], label=lab, **{k: v for k, v in st.items() if k != "zorder"}) for lab, st in entries]
        a.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.01), fontsize=7, ncol=2, frameon=False)


def _invariant_panel(a, series) -> None:
    """|I - I(0) - W| / |I(0)| on a log axis: the invariant's error after the work of the
    inputs and friction (metrics.work_corrected_invariant); the raw |I - I(0)| when the
    trajectory carries no scenario."""
    from .. import metrics as mx

    name = "I"
    env = False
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
        env |= draw_series(a, tr.t, np.maximum(y, 1e-17), st, lab, log=True, markers=10, marker_offset=i)
    inv = series[-1][0].meta.get("invariant", "jacobi")
    label = mx.invariant_names(series[-1][0]).get(inv, inv).split(" (")[0]
    a.set_ylabel(f"{name}" + (", max per time bin" if env else "") + f"\nI = {label}", fontsize=8)
    a.grid(alpha=0.3, which="both")
    a.tick_params(labelsize=8)


# public names of the helpers the figure modules use
title, panel, save, contact_path, invariant_panel = _title, _panel, _save, _contact_path, _invariant_panel
