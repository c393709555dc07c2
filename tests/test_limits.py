"""Limits before anything runs (validated ranges, hard ranges, the sample budget), the run
budgets (wall time, engine steps), the stiffness notice, and engine set-up errors in the
project's terms (one line, exit 2, naming the parameter)."""

from __future__ import annotations


import pytest

from conftest import require_engine
from gyrowheel import engines, scenarios
from gyrowheel.cli import main
from gyrowheel.contract import EngineError
from gyrowheel.runloop import MAX_SAMPLES, SampleGridError, sample_times
from gyrowheel.models.gyrover.limits import HARD, RANGES, LimitError

ROBOT = scenarios.load("paper_robot")


def _sc(**changes):
    """paper_robot, 20 ms, with [params] / [initial] changes ({"params.Rw": 1e-9, ...})."""
    doc = ROBOT.to_dict()
    doc["duration"] = 0.02
    for k, v in changes.items():
        tab, key = k.split(".")
        doc[tab][key] = v
    return scenarios.from_dict(doc)


def _cli(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, [ln for ln in cap.err.splitlines() if ln.strip()]


# --- the tables ---------------------------------------------------------------------------------

def test_every_builtin_is_inside_the_validated_ranges():
    names = scenarios.builtin_names()
    assert len(names) >= 7
    for n in names:
        assert scenarios.builtin(n).check_limits() == [], n


def test_validated_ranges_lie_inside_the_hard_ranges():
    assert set(RANGES) == set(HARD)
    for k, r in RANGES.items():
        h = HARD[k]
        assert h.lo <= r.lo <= r.hi <= h.hi, k


def test_outside_the_validated_range_is_refused_or_forced():
    sc = _sc(**{"initial.Omega": 1e9})
    with pytest.raises(LimitError, match=r"initial\.Omega = 1e\+09 rad/s is outside the validated range .*--force"):
        sc.check_limits()
    lines = sc.check_limits(force=True)
    assert len(lines) == 1 and "initial.Omega" in lines[0] and "(--force)" in lines[0]


def test_outside_the_hard_range_is_refused_even_forced():
    sc = _sc(**{"params.Rw": 1e-200})
    with pytest.raises(LimitError, match=r"params\.Rw = 1e-200 m .*refused even with --force"):
        sc.check_limits(force=True)


def test_signal_levels_and_frequencies_are_checked():
    doc = ROBOT.to_dict()
    doc["inputs"]["T2"] = {"type": "sine", "amplitude": 1.0, "frequency": 1e7}
    with pytest.raises(LimitError, match=r"inputs\.T2\.frequency = 1e\+07 Hz"):
        scenarios.from_dict(doc).check_limits(force=True)


def test_cli_refuses_in_one_line_and_writes_nothing(tmp_path, capsys):
    f = tmp_path / "om.toml"
    f.write_text('name = "om"\nduration = 0.01\n[initial]\nOmega = 1e9\n')
    out = tmp_path / "o.csv"
    rc, _, err = _cli(capsys, "simulate", "--scenario", str(f), "--out", str(out), "--quiet")
    assert rc == 2 and len(err) == 1 and "initial.Omega" in err[0] and "--force" in err[0]
    assert not out.exists()


# --- the sample budget --------------------------------------------------------------------------

def test_sample_grid_refused_before_allocating():
    with pytest.raises(SampleGridError, match=r"duration: 1e\+09 s .* more than the limit of .*--max-samples"):
        sample_times(1e9, 1e-3)
    assert len(sample_times(1.0, 1e-3, max_samples=1003)) == 1001
    with pytest.raises(SampleGridError, match="is 1001 rows"):
        sample_times(1.0, 1e-3, max_samples=1000)
    assert MAX_SAMPLES >= 100_001  # 100 s (the longest validated duration) at the default 1 ms sample


def test_cli_max_samples_is_a_budget(tmp_path, capsys):
    out = tmp_path / "r.csv"
    rc, _, err = _cli(capsys, "simulate", "--scenario", "paper_robot", "--duration", "0.5", "--out", str(out),
                      "--quiet", "--max-samples", "100")
    assert rc == 2 and len(err) == 1 and "--max-samples" in err[0] and not out.exists()
    rc, so, _ = _cli(capsys, "simulate", "--scenario", "paper_robot", "--duration", "0.5", "--out", str(out),
                     "--quiet", "--max-samples", "1000")
    assert rc == 0 and "501 samples" in so


def test_huge_duration_forced_is_refused_by_the_sample_budget(tmp_path, capsys):
    f = tmp_path / "d.toml"
    f.write_text('name = "d"\nduration = 1e6\n')  # inside the hard range: 1e9 rows
    rc, _, err = _cli(capsys, "simulate", "--scenario", str(f), "--out", str(tmp_path / "d.csv"), "--quiet",
                      "--force")
    err = [e for e in err if not e.startswith("gyrowheel: warning:")]
    assert rc == 2 and len(err) == 1 and "--max-samples" in err[0]


# --- the run budgets ------------------------------------------------------------------------------

@pytest.mark.parametrize("engine", ["kane", "mujoco", "pybullet", "pinocchio", "exudyn"])
def test_step_budget_is_a_clean_stop(engine):
    require_engine(engine)
    tr = engines.simulate(engine, ROBOT, duration=0.5, max_steps=60)
    assert tr.stop.reason == "budget"
    assert "--max-steps" in tr.stop.message
    assert 0.0 < tr.stop.t < 0.5 and len(tr) >= 2
    # checked after every advance; with a budget set a fixed-step engine advances at most the
    # steps left, an error-controlled one at most the steps left at its last mean step
    assert tr.meta["stats"]["steps"] <= 60 + 10
    assert tr.t[-1] == pytest.approx(tr.stop.t)


def test_wall_budget_is_a_clean_stop():
    tr = engines.simulate("kane", ROBOT, duration=1.0, max_wall_s=1e-9)
    assert tr.stop.reason == "budget" and "--max-wall" in tr.stop.message
    assert 0.0 < tr.stop.t < 1.0 and len(tr) >= 2


def test_budgets_block_reaches_simulate():
    with engines.budgets(max_steps=40):
        tr = engines.simulate("kane", ROBOT, duration=0.5)
    assert tr.stop.reason == "budget" and tr.meta["budgets"]["max_steps"] == 40


def test_budget_does_not_change_a_run_that_fits():
    require_engine("mujoco")
    a = engines.simulate("mujoco", ROBOT, duration=0.2)
    b = engines.simulate("mujoco", ROBOT, duration=0.2, max_steps=10**7, max_wall_s=3600.0)
    assert a.stop.reason == b.stop.reason == "end" and len(a) == len(b) == 201
    # a fixed-step engine takes the same steps in the same chunks (20,000 steps > its chunk)
    assert (a.table() == b.table()).all()


def test_stiffness_notice():
    sc = _sc(**{"initial.Omega": 1e9})
    seen = []
    tr = engines.simulate("kane", sc, duration=0.01, max_steps=300_000, notice=seen.append)
    assert tr.stop.reason in ("budget", "end")
    assert len(seen) == 1 and seen[0].startswith("kane: stiff: the step size collapsed to")
    assert tr.meta["notices"] == [seen[0][len("kane: "):]]
    plain = engines.simulate("kane", ROBOT, duration=0.1, notice=seen.append)
    assert plain.meta["notices"] == [] and len(seen) == 1


# --- engine set-up errors in the project's terms ---------------------------------------------------

def _one_line_refusal(capsys, tmp_path, engine, body, *match):
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nduration = 0.01\n' + body)
    out = tmp_path / "s.csv"
    rc, _, err = _cli(capsys, "simulate", "--engine", engine, "--scenario", str(f), "--out", str(out), "--quiet",
                      "--force")
    err = [e for e in err if not e.startswith(("gyrowheel: warning:", "gyrowheel: notice:"))]
    assert rc == 2 and len(err) == 1, err
    for m in match:
        assert m in err[0], err[0]
    assert not out.exists()
    return err[0]


def test_mujoco_minimum_inertia_named(capsys, tmp_path):
    require_engine("mujoco")
    # I_C = Mw Rw^2 / 4 = 2.5e-16 kg m^2 < mjMINVAL = 1e-15
    _one_line_refusal(capsys, tmp_path, "mujoco", "[params]\nMw = 1e-9\nRw = 1e-3\n",
                      "body 'wheel'", "mjMINVAL", "params.Mw, params.Rw")


def test_pybullet_margin_against_tiny_radius(capsys, tmp_path):
    require_engine("pybullet")
    _one_line_refusal(capsys, tmp_path, "pybullet", "[params]\nRw = 5e-3\n", "params.Rw = 0.005 m", "collision margin")


def test_exudyn_first_step_failure_named(capsys, tmp_path):
    require_engine("exudyn")
    _one_line_refusal(capsys, tmp_path, "exudyn", "[params]\ng = 1e6\n", "engine 'exudyn'", "first step",
                      "g 1e+06", "--dt")


def test_pinocchio_singular_mass_matrix_named():
    require_engine("pinocchio")
    # below the hard range (the CLI refuses it first): the wheel's inertia Mw Rw^2 / 4 underflows to 0
    sc = _sc(**{"params.Rw": 1e-200})
    with pytest.raises(EngineError, match=r"engine 'pinocchio': the chain's mass matrix is singular .*Rw 1e-200"):
        engines.simulate("pinocchio", sc)


def test_every_engine_runs_or_refuses_the_issues_nanometre_wheel(capsys, tmp_path):
    """Rw = 1e-9 m (inside the hard range) with --force: each engine runs it or refuses in one line."""
    seen = {}
    for e in ("kane", "mujoco", "pybullet", "pinocchio", "exudyn"):
        if not engines.is_available(e)[0]:
            continue
        f = tmp_path / "r.toml"
        f.write_text('name = "r"\nduration = 0.01\n[params]\nRw = 1e-9\n')
        rc, so, err = _cli(capsys, "simulate", "--engine", e, "--scenario", str(f), "--out",
                           str(tmp_path / f"{e}.csv"), "--quiet", "--force", "--max-wall", "5")
        err = [x for x in err if not x.startswith(("gyrowheel: warning:", "gyrowheel: notice:"))]
        seen[e] = rc
        assert rc in (0, 2) and (rc == 0 or len(err) == 1), (e, err)
        if rc == 2:
            assert "Rw" in err[0] or "params" in err[0], err[0]
    assert seen.get("mujoco", 2) == 2 and seen.get("pybullet", 2) == 2 and seen["kane"] == 0
