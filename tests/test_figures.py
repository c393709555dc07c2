"""The figures read without the text: no solid-block panel, the reference on every per-engine
figure, styles that keep coincident engines apart, a colour per integrator, and the
work-corrected invariant that the drift panels show.

Solid blocks are measured on the rendered PNGs: each PNG records its main axes' pixel boxes
(harness/drawing._save), and a panel is a block when most of its pixel columns are mostly
dark ink (a 19 Hz nutation drawn as a plain line over 10 s: ~190 periods in ~500 px).
"""

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from gyrowheel import engines, metrics, scenarios  # noqa: E402
from gyrowheel.harness import drawing as pf  # noqa: E402
from gyrowheel.harness.figures import gyrover as robot_figures  # noqa: E402
from gyrowheel.harness import plots  # noqa: E402

# a column counts as inked where more than this fraction of the panel's height is dark; a panel
# is a solid block where more than BLOCK_COLUMNS of its columns are. The plain 19 Hz line over
# 10 s below inks ~85 % of the height in ~100 % of the columns; an envelope (a light band, its
# middle and edges as lines) inks a few %.
INK_HEIGHT = 0.35
BLOCK_COLUMNS = 0.3


def column_ink(png) -> list[float]:
    """Per main axes of the PNG: the fraction of its pixel columns that are mostly dark ink."""
    im = Image.open(png)
    boxes = json.loads(im.text["gyrowheel:axes"])
    a = np.asarray(im.convert("RGB"), dtype=float)
    dark = a.min(axis=2) < 140  # lines (C0..C9, black); light bands and grids stay above
    out = []
    for x0, y0, x1, y1 in boxes:
        sub = dark[y0 + 3:y1 - 3, x0 + 3:x1 - 3]  # inside the frame
        if sub.size == 0:
            continue
        out.append(float(np.mean(sub.mean(axis=0) > INK_HEIGHT)))
    return out


def test_the_block_detector_sees_a_solid_block(tmp_path):
    """The measurement is real: a plain line of the robot's nutation over 10 s is a block."""
    t = np.linspace(0, 10, 10001)
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot(t, 20 + 0.07 * np.sin(2 * np.pi * 19.35 * t), lw=1.0)
    p = pf._save(fig, tmp_path / "block.png")
    assert column_ink(p)[0] > 0.9
    # the same signal through draw_series is an envelope, not a block
    fig, ax = plt.subplots(figsize=(5, 3))
    assert pf.draw_series(ax, t, 20 + 0.07 * np.sin(2 * np.pi * 19.35 * t), {"color": "C0"}, "x")
    p = pf._save(fig, tmp_path / "envelope.png")
    assert column_ink(p)[0] < BLOCK_COLUMNS


@pytest.fixture(scope="module")
def runs(reference):
    """The 10 s reference of paper_robot and kane at a looser rtol (an "engine" that differs)."""
    ref = reference("paper_robot", 10.0)
    eng = engines.simulate("kane", scenarios.load("paper_robot"), {"rtol": 1e-7}, duration=10.0, sample=1e-3)
    return ref, eng


def test_the_robots_figures_have_no_solid_block_and_show_the_reference(runs, tmp_path):
    ref, eng = runs
    paths = robot_figures.figures(eng, tmp_path, prefix="kane_", reference=ref)
    assert [p.name for p in paths] == ["kane_fig2_coordinates.png", "kane_fig3_contact_path.png", "kane_fig4_rates.png"]
    counts = []
    for p in paths:
        ink = column_ink(p)
        counts.append(len(ink))
        assert max(ink) < BLOCK_COLUMNS, (p.name, ink)
    assert counts == [4, 1, 8]  # every panel measured
    # the reference is drawn under the engine: grey pixels of REFERENCE_STYLE are in the lean panel
    a = np.asarray(Image.open(paths[0]).convert("RGB")).astype(int)
    grey = (np.abs(a[..., 0] - a[..., 1]) < 6) & (np.abs(a[..., 1] - a[..., 2]) < 6) & (a[..., 0] > 150) & (a[..., 0] < 215)
    assert grey.sum() > 2000


def test_u3_axis_has_no_offset(runs):
    """u3 ~ 15 rad/s moving by 1e-3 reads as plain numbers, not "+1.5e1" with ticks 0..0.0012."""
    ref, _ = runs
    fig, ax = plt.subplots()
    pf._panel(ax, ref.t, [(ref.t, ref["u3"], {"color": "C0"}, "u3")], "u3 [rad/s]")
    fig.canvas.draw()
    assert ax.yaxis.get_offset_text().get_text() == ""
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert labels and all(float(x.replace("\u2212", "-")) > 14 for x in labels)
    plt.close(fig)


def test_overlays_no_block_log_errors_and_named_invariant(runs, tmp_path):
    ref, eng = runs
    paths = plots.overlay_plots(ref, {"kane": eng, "pinocchio": eng}, tmp_path, "paper_robot")
    for p in paths:
        assert max(column_ink(p)) < BLOCK_COLUMNS, p.name
    # coincident engines stay apart: their declared styles differ in line style and marker
    sk, sp = pf.engine_style("kane"), pf.engine_style("pinocchio")
    assert sk["linestyle"] != sp["linestyle"] and sk["marker"] != sp["marker"]
    order = [n for n, _ in plots.plot_order(ref, {"a_coarse": eng, "b_exact": ref})]
    assert order == ["a_coarse", "b_exact"]  # the most accurate is drawn last, on top


def test_work_precision_colours_one_per_integrator():
    keys = [("mujoco", v, "dt") for v in ("Euler", "RK4", "implicit", "implicitfast")] + [("kane", "dop853", "rtol")]
    st = plots._series_styles(keys)
    colours = {tuple(np.round(s["color"], 4)) for s in st.values()}
    assert len(colours) == len(keys)


def _scenario(tmp_path, name, inputs):
    p = tmp_path / f"{name}.toml"
    p.write_text(f'name = "{name}"\ndescription = "test"\nduration = 3.0\n[initial]\nq2_deg = 20.0\n'
                 f'u3 = 15.0\nOmega = 1500.0\n[inputs]\n{inputs}\n')
    return scenarios.load(str(p))


@pytest.mark.parametrize("inputs", [
    'T2 = {type = "sine", amplitude = 0.1, frequency = 0.5, phase = 0.0, offset = 0.05}',
    'T1eq = {type = "step", t0 = 1.0, before = 0.0, after = 0.2, rise = 0.05}',
], ids=["drive", "tilt"])
def test_work_corrected_invariant_on_driven_runs(tmp_path, inputs):
    """Inputs move h by ~1e-3 of h(0); after subtracting their work (from the trajectory) an
    exact solution leaves roundoff. Measured at rtol 1e-12: drive 7.5e-13, drive + tilt 7.5e-13
    (friction: 3.4e-14); the bound 1e-10 leaves the spline quadrature's 1 ms error room."""
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    sc = _scenario(tmp_path, "driven", inputs)
    tr = engines.simulate("kane", sc, REFERENCE_SETTINGS, sample=1e-3)
    raw = metrics.invariant_drift(tr)["drift_max_rel"]
    wc = metrics.work_corrected_invariant(tr)
    assert raw > 1e-5 and wc["input_work_max_rel"] > 1e-5  # the inputs did work
    assert wc["work_corrected_drift_max_rel"] < 1e-10
    assert wc["work_corrected_drift_max_rel"] < 1e-5 * raw


def test_work_corrected_equals_raw_drift_when_conservative(reference):
    ref = reference("paper_robot", 10.0)
    wc = metrics.work_corrected_invariant(ref)
    assert wc["input_work_max_rel"] == 0.0
    assert wc["work_corrected_drift_max_rel"] == pytest.approx(metrics.invariant_drift(ref)["drift_max_rel"], rel=1e-12)


def test_friction_work_is_subtracted():
    """paper_robot_friction: the bearing's Coulomb torque drains h (1.3e-3 of h(0) in 3 s);
    measured after the work: 3.4e-14 (rtol 1e-12)."""
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    tr = engines.simulate("kane", scenarios.load("paper_robot_friction"), REFERENCE_SETTINGS, duration=3.0)
    m = metrics.all_metrics(tr, tr)
    assert m["drift_max_rel"] > 1e-4
    assert m["work_corrected_drift_max_rel"] < 1e-11
