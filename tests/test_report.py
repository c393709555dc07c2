"""The report: verdict first (against the tolerance suite), robot before disk, settings as
tables, appendix last; report.html self-contained and checked in a real headless Chromium
(no console errors, the plotly plots drawn, a screenshot of the verdict table and a plot)."""

import os
import re
import shutil
import subprocess

import pytest

from gyrowheel import engines, scenarios
from gyrowheel.harness import verdict as vd
from gyrowheel.harness.compare import run_compare, write_compare
from gyrowheel.harness.report import write_report


def _suite():
    files = vd.suite_files()
    assert files and files[0].name == "cross_validation.toml"
    return vd.load_suite(files)


def _doc(engine, scenario, horizon, settings, metrics):
    return {"scenario": {"name": scenario, "duration": horizon},
            "engines": [{"engine": engine, "status": "ok", "settings": settings, "metrics": metrics}]}


def test_verdict_passes_fails_and_says_when_there_is_no_case():
    """unchanged: against the suite's case (pass, fail, no case at another horizon or settings)."""
    cases = _suite()
    case = next(c for c in cases if c["engine"] == "pinocchio" and c["scenario"] == "paper_robot")
    good = dict(case["measured"])
    settings = dict(case["settings"])
    v = vd.judge(_doc("pinocchio", "paper_robot", case["horizon"], settings, good), cases)[0]
    assert v.outcome == "pass" and v.unchanged == "yes" and len(v.checks) == len(case["tolerance"])
    assert "integrator" in v.source
    bad = dict(good, err_q2_max=10 * case["tolerance"]["err_q2_max"])
    v = vd.judge(_doc("pinocchio", "paper_robot", case["horizon"], settings, bad), cases)[0]
    assert v.outcome == "fail" and [c[0] for c in v.checks if not c[3]] == ["err_q2_max"]
    v = vd.judge(_doc("pinocchio", "paper_robot", 1.0, settings, good), cases)[0]
    assert v.outcome == "no case" and "horizon" in v.note
    v = vd.judge(_doc("pinocchio", "paper_robot", case["horizon"], {"rtol": 1e-6}, good), cases)[0]
    assert v.outcome == "no case" and "other settings" in v.note
    assert "trapezoidal" in vd.error_source("exudyn") and "contact" in vd.error_source("mujoco")
    assert "gyroscopic terms explicitly" in vd.error_source("drake")  # the README's reading


def test_the_accurate_verdict_is_against_the_models_targets_not_the_measurement():
    """accurate: every error at most the model's physically motivated target (targets.toml),
    whatever was measured before; a user's target overrides one; the reference is a self-check."""
    cases = _suite()
    case = next(c for c in cases if c["engine"] == "pinocchio" and c["scenario"] == "paper_robot")
    m = dict(case["measured"], err_q2_max=5e-4, err_q1_max=1e-3, err_path_max=1e-4)
    v = vd.judge(_doc("pinocchio", "paper_robot", case["horizon"], case["settings"], m), cases)[0]
    assert v.accurate == "yes" and v.unchanged == "no"  # accurate, yet moved far from the measurement
    assert {k for k, *_ in v.accuracy} >= {"err_lean_max", "err_heading_max", "err_path_max"}
    assert "targets.toml" in v.target_source and "sensor" in v.target_why
    v = vd.judge(_doc("pinocchio", "paper_robot", case["horizon"], case["settings"], m), cases,
                 {"err_lean_max": 1e-4})[0]
    assert v.accurate == "no" and [k for k, _, _, ok in v.accuracy if ok is False] == ["err_lean_max"]
    assert "--target err_lean_max=0.0001" in v.target_source
    # a metric the run does not have (no slip column) is not measured, not failed
    assert any(k == "slip_max" and ok is None for k, _, _, ok in v.accuracy)
    kane = next(c for c in cases if c["engine"] == "kane" and c["scenario"] == "paper_robot")
    v = vd.judge(_doc("kane", "paper_robot", kane["horizon"], dict(kane["settings"], method="dop853"),
                      dict(kane["measured"])), cases)[0]
    assert v.accurate == "self-check" and v.unchanged == "self-check" and v.checks  # numbers kept


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A 3 s paper_robot comparison of kane (the suite's case: it must pass) and a 1 s disk one."""
    from gyrowheel.harness import report as rp

    root = tmp_path_factory.mktemp("rep")
    # compare's own plots and the per-engine paper figures are tested in test_figures.py; left
    # out here to keep the test short (the overlays the report draws and embeds stay)
    write_compare(run_compare(scenarios.load("paper_disk"), ["kane"], duration=1.0, repeats=1, quiet=True),
                  root / "res" / "a_disk", plots=False)
    robot = ["kane"] + (["pinocchio"] if engines.is_available("pinocchio")[0] else [])
    write_compare(run_compare(scenarios.load("paper_robot"), robot, duration=3.0, repeats=1, quiet=True),
                  root / "res" / "b_robot", plots=False)
    real, real_pf = engines.simulate, rp.model_figures

    def no(*a, **k):
        raise AssertionError("report must not simulate")

    engines.simulate = no
    rp.model_figures = lambda tr, out, prefix="", reference=None, label=None: []
    try:
        write_report(root / "res", root / "out")
    finally:
        engines.simulate, rp.model_figures = real, real_pf
    return root / "out"


def test_report_md_opens_with_the_verdict(report):
    md = (report / "report.md").read_text()
    heads = [line for line in md.splitlines() if line.startswith("## ")]
    assert heads[0] == "## Verdict"
    assert heads.index("## paper_robot: engines against the reference over 3 s") < heads.index(
        "## paper_disk: engines against the reference over 1 s")
    assert heads[-2:] == ["## Appendix A: provenance", "## Appendix B: the derivation"]
    verdict = md.split("## Verdict", 1)[1].split("\n## ", 1)[0]
    # the reference against itself: a self-check with its numbers, never a pass
    assert re.search(r"\| kane \| paper_robot \| self-check \| err_lean_max [0-9.e-]+ <= 0.00087 ok.*"
                     r"\| self-check \| err_q2_max [0-9.e-]+ <= 1e-10 ok", verdict)
    if engines.is_available("pinocchio")[0]:  # a constraint engine: accurate and unchanged
        assert re.search(r"\| pinocchio \| paper_robot \| YES \| .*\| YES \| err_q2_max", verdict)
    assert re.search(r"\| kane \| paper_disk \| self-check \| .* \| self-check \| the suite's cases are for "
                     r"horizons", verdict)  # 1 s: the suite's disk case is over 3 s
    assert "**Accurate**" in verdict and "**Unchanged**" in verdict
    assert vd.error_source("kane") in verdict  # each row's cause: the engine's own declaration
    assert "| note |" not in md and "{'" not in md  # no empty note column, no dict reprs
    assert "| kane | rtol | 1e-10 |" in md  # settings as a table


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("GYROWHEEL_REQUIRE_ENGINES") == "1":
            pytest.fail("chromium is not installed (`make test` installs it: scripts/ensure-chromium)")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    return exe


def _run_chromium(exe, url, tmp, *extra):
    cmd = [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
           f"--user-data-dir={tmp / 'profile'}", "--enable-logging=stderr", "--v=0",
           "--virtual-time-budget=20000", "--host-resolver-rules=MAP * ~NOTFOUND",  # offline: no name resolves
           *extra, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _console(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "CONSOLE" in line]


def test_report_html_in_headless_chromium(report, tmp_path):
    exe = _chromium()
    html = report / "report.html"
    text = html.read_text()
    # offline: plotly.js embedded, nothing loaded from the network (the bundle itself names a
    # CDN only for geo maps' topojson, which the report does not use)
    body = text.split("<body>", 1)[1]
    assert "<script src=" not in text and not re.search(r'src="https?://', body)
    assert "Plotly.newPlot" in text
    # the console capture is real: a page that logs an error shows it
    bad = tmp_path / "bad.html"
    bad.write_text("<html><body><script>console.error('gw-probe'); undefined_fn();</script></body></html>")
    r = _run_chromium(exe, bad.as_uri(), tmp_path, "--dump-dom")
    assert any("gw-probe" in x for x in _console(r.stderr)), r.stderr[-2000:]
    # the report: no console message at all, plotly drew its plots, the verdict table is in the DOM
    r = _run_chromium(exe, html.as_uri(), tmp_path, "--dump-dom")
    assert r.returncode == 0 and _console(r.stderr) == [], _console(r.stderr)
    dom = r.stdout
    assert dom.count('class="main-svg"') >= 3 * 2  # three interactive figures per comparison, drawn
    assert 'class="pass"' in dom and "Verdict" in dom
    shot = tmp_path / "report.png"
    r = _run_chromium(exe, html.as_uri(), tmp_path, "--window-size=1400,2400", f"--screenshot={shot}")
    assert shot.is_file() and shot.stat().st_size > 50_000
    from PIL import Image

    import numpy as np

    im = Image.open(shot).convert("RGB")
    assert im.size == (1400, 2400)
    px = np.asarray(im).reshape(-1, 3)

    def count(rgb):
        return int(np.all(px == rgb, axis=1).sum())

    assert count((217, 242, 217)) > 500  # the verdict's green PASS cell (#d9f2d9) on the first screen
    assert count((229, 236, 246)) > 20_000  # and a plotly plot: its plot area's background (#e5ecf6)
