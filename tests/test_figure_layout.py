"""The figures' layout, one test per defect a reader reported (each checked on the drawn figure,
not on the code that drew it):

- a fast oscillation (the robot's 19 Hz nutation over 10 s) hides every slow change at its
  band's scale: it is drawn as its running mean and amplitude, each on its own scale, with a
  window of every sample;
- an envelope is a filled band (a PolyCollection) and one line, never two lines like signals;
- legends cover no data: none overlaps an axes that shows data;
- every drawn text (tick labels, axis labels, titles, legends) lies inside the canvas;
- the contact path's zoom covers none of the paths and lies inside the figure, its box inside
  the axes;
- one rule for drawing an envelope, by samples, the same in every figure and for every signal;
- the sweep's heatmaps share one colour scale per metric across engines, with units, a linear
  gain scale and ticks on the grid values;
- the modes plot's swept key has a unit and the stability boundary a label.

Figures are caught as they are saved (harness/drawing.savefig is the one writer of them all).
"""

import csv
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.collections import PolyCollection, QuadMesh  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.text import Text  # noqa: E402

import gyrowheel  # noqa: E402
from gyrowheel.harness import drawing, modes, plots, sweep_plots  # noqa: E402
from gyrowheel.harness.figures import gyrover as robot_figures  # noqa: E402


def _keeper(figs: dict, real):
    def keep(fig, path, *a, **k):
        out = real(fig, path, *a, **k)
        figs[f"{path.parent.name}/{path.name}"] = fig
        return out
    return keep


@pytest.fixture
def saved(monkeypatch):
    """Every figure saved while the test runs: {"folder/file name": Figure}."""
    figs = {}
    monkeypatch.setattr(drawing, "savefig", _keeper(figs, drawing.savefig))
    return figs


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    """Every trajectory figure once, from cheap reference runs (10 s of the robot and of the disk,
    the exact reference and kane at rtol 1e-7 as "the engine"; 3 s of the bicycle):
    r/ the robot's paper figures on the reference, rr/ the reference's alone, d/ the disk's,
    o/ and od/ the overlays of the robot and the disk, w/ the bicycle's generic figures."""
    from gyrowheel.harness.figures import model_figures

    out = tmp_path_factory.mktemp("gallery")
    figs = {}
    runs = {}
    for sc in ("paper_robot", "paper_disk"):
        runs[sc] = (gyrowheel.reference(sc, duration=10.0), gyrowheel.simulate(sc, "kane", duration=10.0, rtol=1e-7))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(drawing, "savefig", _keeper(figs, drawing.savefig))
        ref, eng = runs["paper_robot"]
        robot_figures.figures(eng, out / "r", reference=ref)
        robot_figures.figures(ref, out / "rr")
        plots.overlay_plots(ref, {"kane": eng, "pinocchio": eng}, out / "o", "paper_robot")
        ref, eng = runs["paper_disk"]
        robot_figures.figures(eng, out / "d", reference=ref)
        plots.overlay_plots(ref, {"kane": eng}, out / "od", "paper_disk")
        model_figures(gyrowheel.simulate("whipple_weave", "kane", duration=3.0), out / "w")
    return figs


def _drawn_texts(fig):
    """The texts the figure draws: tick labels of ticks inside the view only (matplotlib keeps
    labels of ticks outside the limits, not drawn), and every other visible non-empty text."""
    ticklabels, drawn = set(), []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for axis in (ax.xaxis, ax.yaxis):
            tr = axis.get_transform()
            lo, hi = sorted(tr.transform(np.asarray(axis.get_view_interval(), float)))
            tol = 1e-6 * (hi - lo)
            for tk in axis.get_major_ticks() + axis.get_minor_ticks():
                p = tr.transform(np.array([tk.get_loc()], float))[0]
                for lab in (tk.label1, tk.label2):
                    ticklabels.add(id(lab))
                    if lab.get_visible() and tk.get_visible() and lab.get_text() and lo - tol <= p <= hi + tol:
                        drawn.append(lab)
    for t in fig.findobj(Text):
        ax = t.axes
        if id(t) in ticklabels or (ax is not None and not ax.get_visible()):
            continue
        if t.get_visible() and t.get_text().strip():
            drawn.append(t)
    return drawn


def _render(fig):
    """Draw the figure (a closed one gets an Agg canvas back) and return its renderer."""
    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _outside(fig) -> list:
    r = _render(fig)
    W, H = fig.canvas.get_width_height()
    bad = []
    for t in _drawn_texts(fig):
        b = t.get_window_extent(r)
        if b.x0 < -0.5 or b.y0 < -0.5 or b.x1 > W + 0.5 or b.y1 > H + 0.5:
            bad.append((t.get_text(), (round(b.x0), round(b.y0), round(b.x1), round(b.y1)), (W, H)))
    return bad


def _data_axes(fig):
    return [a for a in fig.axes if a.get_visible() and a.axison and a.has_data()]


def _legend_overlaps(fig) -> list:
    """(legend text, axes ylabel) for every legend that overlaps an axes showing data."""
    r = _render(fig)
    legends = list(fig.legends) + [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    out = []
    for lg in legends:
        lb = lg.get_window_extent(r)
        for a in _data_axes(fig):
            ab = a.get_window_extent(r)
            if min(lb.x1, ab.x1) - max(lb.x0, ab.x0) > 1 and min(lb.y1, ab.y1) - max(lb.y0, ab.y0) > 1:
                out.append((lg.get_texts()[0].get_text(), a.get_ylabel()))
    return out


def _points(line):
    xy = np.column_stack([np.asarray(line.get_xdata(orig=False), float), np.asarray(line.get_ydata(orig=False), float)])
    return line.get_transform().transform(xy) if len(xy) else xy


# ---------------------------------------------------------------- 1: the slow change is visible

def test_a_fast_oscillation_is_its_running_mean_and_amplitude_on_their_own_scales():
    """A 19 Hz oscillation of amplitude 1 whose mean drifts by 0.01 and amplitude grows by 1 %
    over 10 s: as a band the drift is 0.5 % of the height; the cell's mean axes show it over
    most of theirs, the amplitude axes the growth, and the window below shows every sample."""
    t = np.linspace(0.0, 10.0, 10001)
    y = 0.001 * t + (1.0 + 0.001 * t) * np.sin(2 * np.pi * 19.35 * t)
    fig = plt.figure(figsize=(6, 6), layout="constrained")
    cell = drawing.time_cell(fig, fig.add_gridspec(1, 1)[0], [(t, y, {"color": "C0"}, "x")], "x [1]")
    assert cell.split and cell.amp is not None and cell.zoom is not None
    fig.canvas.draw()
    (mean,) = cell.main.lines
    lo, hi = cell.main.get_ylim()
    m = np.asarray(mean.get_ydata()) + cell.mean_offset
    assert np.ptp(m) > 0.5 * (hi - lo)  # the drift fills the mean's axes
    assert abs(np.ptp(m) - 0.001 * np.ptp(np.asarray(mean.get_xdata()))) < 2e-4  # and is the drift
    (amp,) = cell.amp.lines
    a = np.asarray(amp.get_ydata()) + cell.amp_offset
    assert abs(a[0] - 1.0) < 2e-3 and np.ptp(a) > 0.5 * np.diff(cell.amp.get_ylim())[0]
    # the window: the last three periods, every sample
    (z,) = cell.zoom.lines
    t0, t1 = cell.zoom.get_xlim()
    assert t1 == pytest.approx(10.0) and t1 - t0 == pytest.approx(3 / 19.35, rel=1e-3)
    assert len(z.get_xdata()) == np.count_nonzero((t >= t0) & (t <= t1))
    plt.close(fig)


def test_the_robots_rates_are_drawn_as_mean_amplitude_and_window(gallery):
    """Figures 2 and 4 (and the disk's 5 and 7): the lean and the six rates and speeds the
    nutation dominates are split (an amplitude panel and a window each), the curves inside
    their axes; the contact velocity (a slow turn with a ripple) is drawn as it is."""
    for name, n_split in (("r/fig2_coordinates.png", 1), ("r/fig4_rates.png", 6), ("d/fig5_coordinates.png", 1),
                          ("d/fig7_rates.png", 6)):
        fig = gallery[name]
        amps = [a for a in fig.axes if a.get_ylabel().startswith("amplitude")]
        assert len(amps) == n_split, name
        means = [a for a in fig.axes if "running mean" in a.get_ylabel()]
        assert len(means) == n_split
        for a in means + amps:
            lo, hi = a.get_ylim()
            for ln in a.lines:
                y = np.asarray(ln.get_ydata(), float)
                assert lo <= y.min() and y.max() <= hi
        windows = [a for a in fig.axes if a.get_title().startswith("every sample")]
        assert len(windows) >= n_split
    fig = gallery["r/fig4_rates.png"]
    (cv,) = [a for a in fig.axes if a.get_ylabel().startswith("contact velocity")]
    assert "running mean" not in cv.get_ylabel() and len(cv.lines) == 4  # two runs, q4dot and q5dot


# ---------------------------------------------------------------- 2: an envelope is a band

def test_an_envelope_is_a_filled_band_and_one_line():
    t = np.linspace(0.0, 10.0, 10001)
    y = 20 + 0.07 * np.sin(2 * np.pi * 19.35 * t)
    for band in (True, False):  # the old two-line envelope (band=False) is gone
        fig, ax = plt.subplots()
        assert drawing.draw_series(ax, t, y, dict(drawing.engine_style("mujoco")), "mujoco", band=band)
        assert len(ax.lines) == 1 and "envelope" in ax.lines[0].get_label()
        assert len(ax.collections) == 1 and isinstance(ax.collections[0], PolyCollection)
        poly = ax.collections[0].get_paths()[0].vertices
        assert poly[:, 1].min() <= y.min() + 1e-12 and poly[:, 1].max() >= y.max() - 1e-12  # every sample inside
        plt.close(fig)


def test_no_figure_draws_an_envelope_as_two_lines(gallery):
    """In no panel of any figure do two lines of one style follow each other as a lower and an
    upper edge (one everywhere below the other)."""
    for name, fig in gallery.items():
        for a in fig.axes:
            ls = [ln for ln in a.lines if len(ln.get_xdata()) > 50]
            for i, p in enumerate(ls):
                for q in ls[i + 1:]:
                    same = (p.get_color(), p.get_linestyle(), p.get_lw()) == (q.get_color(), q.get_linestyle(), q.get_lw())
                    if not same or len(p.get_xdata()) != len(q.get_xdata()):
                        continue
                    d = np.asarray(q.get_ydata(), float) - np.asarray(p.get_ydata(), float)
                    assert not (np.all(d > 0) or np.all(d < 0)), (name, a.get_ylabel())


# ---------------------------------------------------------------- 3 and 4: legends, labels in the canvas

def test_legends_cover_no_data(gallery):
    assert len(gallery) >= 17
    for name, fig in gallery.items():
        assert _legend_overlaps(fig) == [], name


def test_every_label_lies_inside_the_canvas(gallery):
    for name, fig in gallery.items():
        assert _outside(fig) == [], name


# ---------------------------------------------------------------- 5: the contact path's zoom

@pytest.mark.parametrize("name", ["r/fig3_contact_path.png", "d/fig6_contact_path.png", "o/overlay_contact_path.png",
                                  "od/overlay_contact_path.png", "w/fig3_path.png"])
def test_the_path_zoom_covers_no_data_and_lies_inside(name, gallery):
    fig = gallery[name]
    r = _render(fig)
    zoom = [a for a in fig.axes if getattr(a, drawing.AUX, False) and a.axison and a.has_data()]
    (main,) = [a for a in fig.axes if not getattr(a, drawing.AUX, False)]
    assert len(zoom) == 1
    zb = zoom[0].get_tightbbox(r)  # with its title and tick labels
    W, H = fig.canvas.get_width_height()
    assert zb.x0 >= 0 and zb.y0 >= 0 and zb.x1 <= W and zb.y1 <= H
    mb = main.get_window_extent(r)
    assert min(zb.x1, mb.x1) <= max(zb.x0, mb.x0)  # beside the path's axes, not on them
    for ln in main.lines:  # the paths and the start and end markers
        p = _points(ln)
        p = p[(p[:, 0] >= mb.x0) & (p[:, 0] <= mb.x1) & (p[:, 1] >= mb.y0) & (p[:, 1] <= mb.y1)]
        inside = (p[:, 0] > zb.x0) & (p[:, 0] < zb.x1) & (p[:, 1] > zb.y0) & (p[:, 1] < zb.y1)
        assert not inside.any()
    # the box that marks the zoom on the path lies inside the axes' view, and is what the zoom shows
    (box,) = main.patches
    x0, x1 = main.get_xlim()
    y0, y1 = main.get_ylim()
    bx, by = box.get_xy()
    bw, bh = box.get_width(), box.get_height()
    assert x0 <= bx and bx + bw <= x1 and y0 <= by and by + bh <= y1
    assert zoom[0].get_xlim() == pytest.approx((bx, bx + bw)) and zoom[0].get_ylim() == pytest.approx((by, by + bh))


# ---------------------------------------------------------------- 6: one envelope rule

@pytest.mark.parametrize("n", [1001, drawing.ENVELOPE_MIN_SAMPLES, drawing.ENVELOPE_MIN_SAMPLES + 1, 3001, 10001])
def test_one_envelope_rule_by_samples_for_every_figure_and_signal(n):
    """Whether a run is an envelope depends on its samples only: not on the panel's width, the
    signal (a 19 Hz nutation, a smooth ramp, noise like a stiff contact's) or its place among
    the series."""
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, n / 1000.0, n)
    signals = [np.sin(2 * np.pi * 19.35 * t), 0.3 * t, rng.normal(size=n)]
    decided = set()
    for width in (3.0, 8.0, 16.0):
        for k, y in enumerate(signals):
            fig, ax = plt.subplots(figsize=(width, 3))
            ax.plot([0, 1], [0, 1])  # another series first
            decided.add(drawing.draw_series(ax, t, y, {"color": f"C{k}"}, "run"))
            plt.close(fig)
    assert decided == {n > drawing.ENVELOPE_MIN_SAMPLES}


def test_the_same_run_is_drawn_alike_in_every_figure(gallery):
    """The engine's lean in the paper's figure 2 and in the overlay: the same drawing (its
    running mean, split the same way), its heading an envelope in both."""
    kinds = {}
    for name in ("r/fig2_coordinates.png", "o/overlay_lean_heading.png"):
        for a in gallery[name].axes:
            lab = a.get_ylabel()
            if not getattr(a, drawing.AUX, False) and lab.startswith(("lean q2", "heading q1")):
                kinds.setdefault(lab.split(" [")[0], set()).add(("running mean" in lab, len(a.collections) > 0))
    assert kinds == {"lean q2": {(True, False)}, "heading q1": {(False, True)}}


# ---------------------------------------------------------------- 7: the sweep's heatmaps

def _sweep_csv(path):
    fields = ["scenario", "point", "engine", "settings", "initial.u3", "initial.Omega", "status", "ref_stop",
              "err_q2_max", "err_q1_max", "gain_q2", "err_q2_equiv_init"]
    rows = []
    for eng, scale in (("kane", 1e-12), ("mujoco", 1e-5)):
        for u3 in (0.0, 10.0, 20.0):
            for om in (0.0, 750.0, 1500.0):
                g = 1.0 + 0.5 * (om == 0.0) + 0.01 * u3
                e = scale * (1 + u3 + om / 100)
                rows.append({"scenario": "paper_robot", "point": json.dumps({"initial.u3": u3, "initial.Omega": om}),
                             "engine": eng, "settings": "{}", "initial.u3": u3, "initial.Omega": om, "status": "ok",
                             "ref_stop": "fall" if om == 0.0 and u3 == 0.0 else "end", "err_q2_max": e,
                             "err_q1_max": 2 * e, "gain_q2": g, "err_q2_equiv_init": e / g})
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    return path


def test_heatmaps_share_one_colour_scale_per_metric_with_units(saved, tmp_path):
    paths = sweep_plots.heatmaps(_sweep_csv(tmp_path / "sweep.csv"), tmp_path / "plots")
    assert [p.name for p in paths] == ["sweep_paper_robot_kane.png", "sweep_paper_robot_mujoco.png"]
    norms = {}
    for p in paths:
        fig = saved[f"plots/{p.name}"]
        assert _outside(fig) == [] and _legend_overlaps(fig) == []
        for a in fig.axes:
            mesh = [c for c in a.collections if isinstance(c, QuadMesh)]
            if not mesh or getattr(a, drawing.AUX, False):  # the colour bars
                continue
            n = mesh[0].norm
            norms.setdefault(a.get_title(), []).append((type(n).__name__, n.vmin, n.vmax))
            assert a.get_xlabel() == "initial.u3 [rad/s]" and a.get_ylabel() == "initial.Omega [rad/s]"
            assert list(a.get_xticks()) == [0.0, 10.0, 20.0] and list(a.get_yticks()) == [0.0, 750.0, 1500.0]
    assert len(norms) == 4
    for ttl, ns in norms.items():
        assert len(ns) == 2 and ns[0] == ns[1], ttl  # kane's and mujoco's: one scale
    (lean,) = [v for k, v in norms.items() if "lean error" in k and "gain" not in k]
    assert lean[0][0] == "LogNorm" and lean[0][1] == pytest.approx(1e-12) and lean[0][2] == pytest.approx(1e-5 * 36)
    (gain,) = [v for k, v in norms.items() if "gain" in k and "/" not in k]
    assert gain[0][0] == "Normalize" and gain[0][1] == pytest.approx(1.0) and gain[0][2] == pytest.approx(1.7)
    # colour bars: labelled with units, never "log10 of" a value
    fig = saved[f"plots/{paths[0].name}"]
    labels = [a.get_ylabel() for a in fig.axes if getattr(a, drawing.AUX, False)]
    assert len(labels) == 4 and all("[" in s and "]" in s and "log10" not in s for s in labels)


def test_shared_norms_go_log_only_for_gains_over_two_decades():
    rows = [{"status": "ok", "gain_q2": g} for g in (1.0, 2.0, 3.0)]
    assert not isinstance(sweep_plots.shared_norms(rows, sweep_plots.PANELS)["gain_q2"], LogNorm)
    rows.append({"status": "ok", "gain_q2": 1e4})
    assert isinstance(sweep_plots.shared_norms(rows, sweep_plots.PANELS)["gain_q2"], LogNorm)


def test_key_units():
    assert drawing.key_label("initial.u3") == "initial.u3 [rad/s]"
    assert drawing.key_unit("initial.Omega") == "rad/s"
    assert drawing.key_unit("initial.q2_deg") == "deg"
    assert drawing.key_unit("params.Rw") == "m"
    assert drawing.key_unit("initial.v") == "m/s"
    assert drawing.key_unit("mujoco.dt") == "s"


# ---------------------------------------------------------------- 8: the modes plot

def test_modes_plot_has_a_unit_and_a_labelled_boundary(saved, tmp_path):
    from gyrowheel.scenarios import load

    res = modes.run_modes(load("paper_disk"), "upright", "initial.u3", np.linspace(0.0, 20.0, 11))
    assert len(res["boundaries"]) == 1
    modes.modes_plot(res, tmp_path / "modes.png")
    fig = saved[f"{tmp_path.name}/modes.png"]
    (ax,) = [a for a in fig.axes if a.has_data()]
    assert ax.get_xlabel() == "initial.u3 [rad/s]"
    b = res["boundaries"][0]["value"]
    (line,) = [ln for ln in ax.lines if list(ln.get_xdata()) == [b, b]]
    assert "boundary" in line.get_label() and "rad/s" in line.get_label()
    assert line.get_label() in [t.get_text() for t in ax.get_legend().get_texts()]
    assert _outside(fig) == [] and _legend_overlaps(fig) == []
