"""`gyrowheel sweep`: grid keys resolved on the scenario's TOML form, tidy rows, the conditioning.

These run in this process (``--workers 0``); the Dask paths are tests/test_cluster.py.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from gyrowheel import scenarios
from gyrowheel.cli import main
from gyrowheel.harness import conditioning as cond
from gyrowheel.harness import sweep
from gyrowheel.scenarios import ScenarioError

from conftest import require_engine


def test_parse_grid_forms_and_errors():
    assert sweep.parse_grid("initial.u3=5:20:4") == ("initial.u3", [5.0, 10.0, 15.0, 20.0])
    assert sweep.parse_grid(" initial.Omega = 500, 1500 ") == ("initial.Omega", [500.0, 1500.0])
    assert sweep.parse_grid("mujoco.integrator=RK4,Euler") == ("mujoco.integrator", ["RK4", "Euler"])
    for bad, field in (("initial.u3", "initial.u3"), ("initial.u3=1:2", "initial.u3"),
                       ("initial.u3=1:2:0", "initial.u3"),
                       ("initial.u3=1,1", "initial.u3"), ("initial.u3=nan,1", "initial.u3"), ("=1,2", "empty key")):
        with pytest.raises(sweep.GridError, match=field):
            sweep.parse_grid(bad)


def test_dotted_keys_resolve_on_the_scenario_form():
    sc = scenarios.load("paper_robot")
    p = sweep.scenario_at(sc, {"initial.q2_deg": 10.0, "params.Rw": 0.2, "events.fall_angle_deg": 60.0,
                               "inputs.T2": 0.5, "initial.Omega": 120.0})
    assert p.initial.q2 == pytest.approx(math.radians(10.0), abs=1e-15)
    assert (p.params.Rw, p.events.fall_angle_deg, p.initial.Omega) == (0.2, 60.0, 120.0)
    assert not p.inputs.T2.is_zero
    assert sweep.scenario_at(sc, {"initial.q2": 0.1}).initial.q2 == 0.1
    # validation stays in scenarios.from_dict: its messages name the key
    with pytest.raises(ScenarioError, match=r"initial\.u9"):
        sweep.scenario_at(sc, {"initial.u9": 1.0})
    with pytest.raises(ScenarioError, match=r"initial\.q2_deg.*90"):
        sweep.scenario_at(sc, {"initial.q2_deg": 95.0})
    with pytest.raises(ScenarioError, match=r"params\.Mw"):
        sweep.scenario_at(sc, {"params.Mw": -1.0})
    # a steady turn is solved again at each point: u2 follows u3
    st = scenarios.load("steady_turn_robot")
    a, b = (sweep.scenario_at(st, {"initial.u3": u}) for u in (10.0, 20.0))
    assert a.steady_u2 and b.steady_u2 and a.initial.u2 != b.initial.u2


def test_tasks_multiply_only_the_engine_of_a_setting_axis():
    sc = scenarios.load("paper_robot")
    axes = [sweep.parse_grid("initial.u3=5,10,15"), sweep.parse_grid("mujoco.dt=1e-3,5e-4")]
    tasks, cols = sweep.sweep_tasks(sc, axes, ["kane", "mujoco"], duration=0.5)
    assert cols == ["initial.u3", "mujoco.dt"]
    assert len(tasks) == 3 * (1 + 2)
    assert sorted({t["settings"] for t in tasks if t["engine"] == "mujoco"}) == ['{"dt": "0.0005"}', '{"dt": "0.001"}']
    with pytest.raises(sweep.GridError, match="pybullet"):
        sweep.sweep_tasks(sc, [sweep.parse_grid("pybullet.dt=1e-4")], ["kane"])
    with pytest.raises(sweep.GridError, match="no setting 'dtt'"):
        sweep.sweep_tasks(sc, [sweep.parse_grid("mujoco.dtt=1e-4")], ["mujoco"])


def test_cli_bad_grid_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["sweep", "--scenario", "paper_robot", "--grid", "initial.u9=1,2", "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "initial.u9" in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_cli_sweep_rows_resume_and_heatmaps(tmp_path, capsys):
    require_engine("mujoco")
    out = tmp_path / "s"
    argv = ["sweep", "--scenario", "paper_robot", "--grid", "initial.u3=10,15", "--grid", "initial.Omega=1000,1500",
            "--engines", "kane,mujoco", "--duration", "0.3", "--workers", "0", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    with open(out / "sweep.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 2 * 2
    assert {"initial.u3", "initial.Omega", "engine", "err_q2_max", "err_q1_max", "err_path_max", "drift_max_rel",
            "gain_q2", "ftle_per_s", "init_map_err", "phys_err_q2_max", "err_q2_equiv_init"} <= set(rows[0])
    mj = [r for r in rows if r["engine"] == "mujoco"]
    kn = [r for r in rows if r["engine"] == "kane"]
    # kane at its defaults against kane at 1e-12 (docs/kane.md: ~1e-11); mujoco's contact model is
    # first order in its time constant, ~1e-4 rad of lean over 3 s (README), far above round-off
    assert all(float(r["err_q2_max"]) < 1e-9 for r in kn)
    assert all(1e-8 < float(r["err_q2_max"]) < 1e-2 for r in mj)
    assert all(float(r["init_map_err"]) == 0.0 for r in kn) and all(0 < float(r["init_map_err"]) < 1e-12 for r in mj)
    assert (out / "sweep.json").is_file() and '"provenance"' in (out / "sweep.json").read_text()
    pngs = sorted((out / "plots").glob("*.png"))
    assert [p.name for p in pngs] == ["sweep_paper_robot_kane.png", "sweep_paper_robot_mujoco.png"]
    assert all(p.stat().st_size > 10_000 for p in pngs)
    before = (out / "sweep.csv").read_text()
    assert main(argv + ["--no-plots"]) == 0 and (out / "sweep.csv").read_text() == before


def test_conditioning_separates_a_stable_from_an_unstable_point():
    """The paper robot at 1500 rad/s of rotor is gyroscopically stable; standing upright (u3 = 0)
    with the rotor at 120 rad/s it is below the stability limit and falls away from a
    perturbation: the reference's own gain of an initial lean difference shows it."""
    from gyrowheel import engines
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    sc = scenarios.load("paper_robot")
    gain = {}
    for label, point in (("stable", {"initial.u3": 15.0, "initial.Omega": 1500.0}),
                         ("unstable", {"initial.u3": 0.0, "initial.Omega": 120.0, "initial.q2_deg": 0.0})):
        sp = sweep.scenario_at(sc, point).with_duration(1.0)
        ref = engines.simulate("kane", sp, REFERENCE_SETTINGS)
        g = [cond.gains(cond.probe(sp, ref, eps)) for eps in (cond.DEFAULT_PROBE_RAD, cond.DEFAULT_PROBE_RAD / 10)]
        # the gain does not depend on the probe's size: measured at most 3.5e-8 relative between
        # 1e-7 and 1e-8 rad at both points over 1 s (bench/results/atlas_probe.csv), so 1e-5 here
        assert g[0]["gain_q2"] == pytest.approx(g[1]["gain_q2"], rel=1e-5)
        gain[label] = g[0]
    # measured: stable gain 1.02, FTLE 0.02 /s; unstable gain 41, FTLE 3.7 /s (1 s horizon)
    assert 1.0 <= gain["stable"]["gain_q2"] < 1.1 and abs(gain["stable"]["ftle_per_s"]) < 0.1
    assert gain["unstable"]["gain_q2"] > 30.0 and gain["unstable"]["ftle_per_s"] > 3.0


def test_one_out_holds_one_horizon(tmp_path, capsys):
    """A rerun into the same --out with another --duration is refused in one line, nothing written
    (the heatmaps, sweep.json and the report read a folder as one grid; docs/cli.md); the same
    --duration resumes; duration as a grid axis is a column like any other."""
    out = tmp_path / "h"
    argv = ["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=5,6", "--engines", "kane", "--workers", "0",
            "--out", str(out), "--quiet", "--no-plots"]
    assert main(argv + ["--duration", "0.05"]) == 0
    before = {f: (out / f).read_text() for f in ("sweep.csv", "sweep.json")}
    capsys.readouterr()
    assert main(argv + ["--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "one --out holds one horizon" in err[0] and "--duration 0.05" in err[0], err
    assert {f: (out / f).read_text() for f in before} == before
    assert main(argv + ["--duration", "0.05"]) == 0  # the same horizon: a resume, nothing to do
    assert (out / "sweep.csv").read_text() == before["sweep.csv"]
    # a fixed-horizon folder refuses a sweep over duration, too
    assert main(argv + ["--grid", "duration=0.05,0.1"]) == 2
    assert "fixed horizon" in capsys.readouterr().err
    # duration as a grid axis: both horizons in one folder, each row its own
    g = tmp_path / "g"
    argv_g = ["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=5,6", "--grid", "duration=0.05,0.1",
              "--engines", "kane", "--workers", "0", "--out", str(g), "--quiet"]
    assert main(argv_g) == 0
    with open(g / "sweep.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 and sorted({float(r["duration"]) for r in rows}) == [0.05, 0.1]
    extended = [x if x != "duration=0.05,0.1" else "duration=0.05,0.1,0.15" for x in argv_g]
    assert main(extended) == 0  # the grid extended: only the new horizon runs
    with open(g / "sweep.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 6
    assert main(["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=5,6", "--engines", "kane",
                 "--workers", "0", "--duration", "0.05", "--out", str(g), "--quiet", "--no-plots"]) == 2


def test_a_bicycle_reference_restarted_mid_run_near_its_domain_edge_does_not_divide_by_zero():
    """A regression: the atlas point v = 1 m/s, roll rate 0.7 rad/s (the bicycle falls, |steer|
    reaching 90 deg at 0.68 s), its conditioning probe run under a wall budget (which makes the
    run loop restart the compiled integrator at 0.511 s): its initial-step trial state landed
    where the pitch's Newton derivative or the constraint matrix's pivot was exactly zero, a
    ZeroDivisionError from compiled code that failed the sweep's task. Now such a trial state is
    NaN, which the integrator rejects, and the run stops at its event."""
    from gyrowheel import engines, scenarios
    from gyrowheel.harness import conditioning as cond
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    d = scenarios.load("whipple_benchmark").to_dict()
    d["initial"].update(v=1.0, roll_rate=0.7)
    d["duration"] = 2.0
    sp = scenarios.from_dict(d)
    tp = engines.simulate("kane", cond.perturbed(sp, 1e-7), REFERENCE_SETTINGS, sample=1e-3, max_wall_s=3600.0)
    assert tp.stop.reason == "domain" and 0.6 < tp.stop.t < 0.7, tp.stop
    ref = engines.simulate("kane", sp, REFERENCE_SETTINGS, sample=1e-3, max_wall_s=3600.0)
    np.testing.assert_allclose(tp.stop.t, ref.stop.t, atol=1e-4)  # a 1e-7 rad probe moves the event little


def test_pinocchio_bicycle_near_its_domain_edge_does_not_divide_by_zero():
    """A regression from the bicycle atlas: Pinocchio at v = 2.5 m/s, roll rate 0.1 rad/s (the
    bicycle falls, |steer| reaching 90 deg at 1.82 s): a trial state with the front wheel lying
    flat divided by zero in its compiled pitch Newton step, contact point or mass-matrix
    Cholesky; now NaN, rejected by the integrator, and the run stops at the event as the
    reference does."""
    from gyrowheel import engines, scenarios
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    pytest.importorskip("pinocchio")
    d = scenarios.load("whipple_benchmark").to_dict()
    d["initial"].update(v=2.5, roll_rate=0.1)
    sp = scenarios.from_dict(d)
    tr = engines.simulate("pinocchio", sp, {}, sample=1e-3, max_wall_s=3600.0)
    ref = engines.simulate("kane", sp, REFERENCE_SETTINGS, sample=1e-3)
    assert tr.stop.reason == ref.stop.reason == "domain"
    np.testing.assert_allclose(tr.stop.t, ref.stop.t, atol=1e-6)  # measured 1.82032 s for both
