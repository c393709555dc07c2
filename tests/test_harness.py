"""compare, bench and report: interfaces, resumable tables, plots from stored results only."""

import csv
import json

import pytest

from gyrowheel import engines, metrics, scenarios
from gyrowheel.cli import main
from gyrowheel.harness import bench as bn
from gyrowheel.harness.compare import run_compare, write_compare


def test_metrics_on_a_known_offset(reference):
    """A trajectory shifted by known amounts gives exactly those errors."""
    ref = reference("paper_robot", 2.0)
    from gyrowheel.trajectory import Trajectory

    q = ref.q.copy()
    q[:, 1] += 1e-3
    q[:, 3] += 3e-3
    q[:, 4] += 4e-3
    tr = Trajectory(ref.t, q, ref.u, extra=dict(ref.extra), meta=dict(ref.meta))
    m = metrics.trajectory_errors(tr, ref)
    assert m["err_q2_max"] == pytest.approx(1e-3, rel=1e-9)
    assert m["err_path_max"] == pytest.approx(5e-3, rel=1e-9)
    assert m["err_q1_max"] == 0.0
    assert metrics.nutation_frequency(ref.t, ref["q2"]) == pytest.approx(19.35, abs=0.05)


def test_linearised_nutation_matches_the_motion(reference):
    """The reference's nutation (FFT of 10 s) and the linearisation about the steady turn agree
    (measured 19.3503 vs 19.3529 Hz for the robot; the disk's 5-deg wobble 3.302 vs 3.277 Hz)."""
    sc = scenarios.load("paper_robot")
    ref = reference("paper_robot", 10.0)
    f = metrics.nutation_frequency(ref.t, ref["q2"])
    assert f == pytest.approx(metrics.linearised_nutation(sc), rel=1e-3)


def test_compare_with_missing_and_failing_engines(tmp_path, monkeypatch):
    import sys
    import types

    from gyrowheel.contract import EngineSpec

    ghost = types.ModuleType("ghost_engine_for_test")  # an engine whose package is not installed
    ghost.ENGINE = EngineSpec(name="ghost", summary="ghost", packages=(("ghost-solver", "ghost_solver_missing"),))
    monkeypatch.setitem(sys.modules, "ghost_engine_for_test", ghost)
    monkeypatch.setitem(engines.ENGINES, "ghost", "ghost_engine_for_test")
    sc = scenarios.load("paper_disk")
    cmp = run_compare(sc, ["kane", "ghost"], duration=1.0, repeats=2, quiet=True,
                      settings={"kane": {"rtol": 1e-8}})
    st = {r.engine: r for r in cmp.results}
    assert st["ghost"].status == "missing" and "pip install" in st["ghost"].message
    k = st["kane"]
    assert k.status == "ok" and k.metrics["repeats"] == 2
    assert 0 < k.metrics["err_q2_max"] < 1e-7  # rtol 1e-8 against the 1e-12 reference
    out = write_compare(cmp, tmp_path / "cmp")
    doc = json.loads((out / "compare.json").read_text())
    assert doc["provenance"]["machine"]["cpus"] >= 1
    assert {e["engine"]: e["status"] for e in doc["engines"]} == {"kane": "ok", "ghost": "missing"}
    assert (out / "trajectories" / "reference.csv").is_file() and (out / "trajectories" / "kane.csv").is_file()
    assert sorted(p.name for p in (out / "plots").iterdir()) == [
        "overlay_contact_path.png", "overlay_errors.png", "overlay_invariant_drift.png", "overlay_lean_heading.png"]
    assert "| kane |" in (out / "compare.md").read_text()


def test_compare_rejects_unknown_engine(tmp_path, capsys):
    assert main(["compare", "--scenario", "paper_robot", "--engines", "kane,odee", "--out", str(tmp_path / "x")]) == 2
    assert "unknown engine 'odee'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_bench_appends_resumes_and_keeps_rows_on_interrupt(tmp_path, monkeypatch):
    sweeps = {"kane": [("dop853", {}, "rtol", [1e-4, 1e-6, 1e-8])]}
    c1 = bn.run_bench(tmp_path, ["paper_disk"], ["kane"], duration=1.0, repeats=1, sweeps=sweeps, quiet=True)
    assert c1["run"] == 3 and c1["skipped_done"] == 0
    rows = bn.load_rows(tmp_path / "bench.csv")
    rec = bn.wide(rows)
    assert len(rec) == 3
    errs = sorted((r["knob_value"], r["err_q2_max"]) for r in rec)
    assert errs[0][1] < errs[1][1] < errs[2][1]  # tighter rtol, smaller error
    # a second run with one more setting only runs that one
    sweeps["kane"][0] = ("dop853", {}, "rtol", [1e-4, 1e-6, 1e-8, 1e-10])
    c2 = bn.run_bench(tmp_path, ["paper_disk"], ["kane"], duration=1.0, repeats=1, sweeps=sweeps, quiet=True)
    assert c2["run"] == 1 and c2["skipped_done"] == 3
    # Ctrl-C after the first new configuration keeps it
    sweeps["kane"][0] = ("dop853", {}, "rtol", [1e-4, 1e-6, 1e-8, 1e-10, 1e-5, 1e-7])
    real = bn._measure
    calls = {"n": 0}

    def interrupting(*a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(bn, "_measure", interrupting)
    with pytest.raises(KeyboardInterrupt):  # the interrupt goes on to the caller (the CLI exits 130)
        bn.run_bench(tmp_path, ["paper_disk"], ["kane"], duration=1.0, repeats=1, sweeps=sweeps, quiet=True)
    assert len(bn.wide(bn.load_rows(tmp_path / "bench.csv"))) == 5  # the finished one kept, the interrupted not
    with open(tmp_path / "bench.csv") as fh:
        assert next(csv.reader(fh)) == bn.FIELDS  # one header, appended rows
    summ = bn.summary(bn.wide(bn.load_rows(tmp_path / "bench.csv")))
    assert summ[0][1e-3] is not None


def test_report_from_stored_results_never_simulates(tmp_path, monkeypatch):
    sc = scenarios.load("paper_robot")
    cmp = run_compare(sc, ["kane"], duration=1.0, repeats=1, quiet=True)
    write_compare(cmp, tmp_path / "res" / "cmp")
    disk = engines.simulate("kane", scenarios.load("paper_disk"), duration=1.0)
    (tmp_path / "res" / "single").mkdir(parents=True)
    disk.write_csv(tmp_path / "res" / "single" / "disk.csv")
    bn.run_bench(tmp_path / "res" / "bench", ["paper_robot"], ["kane"], duration=1.0, repeats=1,
                 sweeps={"kane": [("dop853", {}, "rtol", [1e-5, 1e-7])]}, quiet=True)

    def no(*a, **k):
        raise AssertionError("report must not simulate")

    monkeypatch.setattr(engines, "simulate", no)
    monkeypatch.setattr(engines, "get", no)
    assert main(["report", str(tmp_path / "res"), "--out", str(tmp_path / "rep")]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "## paper_robot" in text and "Work-precision" in text and "The bracket belongs to n2" in text
    assert text.index("## Verdict") < text.index("## paper_robot") < text.index("## Appendix B: the derivation")
    assert (tmp_path / "rep" / "report.html").stat().st_size > 1_000_000  # plotly.js embedded
    assert "single/disk.csv" in text and "fig5_coordinates" in text  # a stored lone trajectory
    pngs = list((tmp_path / "rep").rglob("*.png"))
    assert len(pngs) >= 4 + 6 + 2 + 3  # overlays, paper figures (reference + kane), bench, the disk
    for p in pngs:
        assert p.stat().st_size > 5000


def test_report_on_empty_dir_is_an_error(tmp_path, capsys):
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "rep")]) == 2
    assert "no compare.json, bench.csv, sweep, modes result or trajectory" in capsys.readouterr().err


def test_bench_keeps_horizons_apart(tmp_path, capsys):
    """A bench.csv with runs of two durations: summaries, fitted orders and plots per horizon."""
    from gyrowheel.harness.plots import work_precision_plots

    sweeps = {"kane": [("dop853", {}, "rtol", [1e-5, 1e-7])]}
    bn.run_bench(tmp_path, ["paper_disk"], ["kane"], duration=1.0, repeats=1, sweeps=sweeps, quiet=True)
    bn.run_bench(tmp_path, ["paper_disk"], ["kane"], duration=0.5, repeats=1, sweeps=sweeps)
    assert "kept apart" in capsys.readouterr().err
    rec = bn.wide(bn.load_rows(tmp_path / "bench.csv"))
    assert len(rec) == 4 and bn.horizons(rec) == [0.5, 1.0]
    summ = bn.summary(rec)
    assert sorted(r["duration"] for r in summ) == [0.5, 1.0]  # one row per horizon, never mixed
    md = bn.summary_markdown(rec)
    assert "| kane | paper_disk | 0.5 |" in md and "| kane | paper_disk | 1 |" in md
    names = sorted(p.name for p in work_precision_plots(rec, tmp_path / "plots"))
    assert names == ["convergence_paper_disk_0.5s.png", "convergence_paper_disk_1s.png",
                     "work_precision_paper_disk_0.5s.png", "work_precision_paper_disk_1s.png"]
