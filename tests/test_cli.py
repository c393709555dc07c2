"""The command line: outputs, exit codes, one-line errors, no half-written files."""

import subprocess
import sys

import numpy as np
import pytest

from gyrowheel.cli import main
from gyrowheel.trajectory import STATE_COLUMNS, Trajectory


def run(*args):
    return subprocess.run([sys.executable, "-m", "gyrowheel.cli", *args], capture_output=True, text=True)


def test_help_on_every_subcommand():
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("scenarios", "engines", "simulate", "plot", "demo", "codegen", "models",
                "compare", "bench", "report"):
        assert cmd in r.stdout
        rc = run(cmd, "--help")
        assert rc.returncode == 0 and "usage" in rc.stdout, cmd


def test_scenarios_lists_builtins(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "paper_robot " in out and "steady_turn_disk" in out


def test_simulate_writes_trajectory(tmp_path, capsys):
    out = tmp_path / "robot.csv"
    assert main(["simulate", "--engine", "kane", "--scenario", "paper_robot", "--duration", "0.5",
                 "--rtol", "1e-9", "--out", str(out), "--quiet"]) == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# gyrowheel-trajectory {")
    assert lines[1].split(",")[:10] == list(STATE_COLUMNS)
    assert "energy" in lines[1] and "jacobi" in lines[1]
    tr = Trajectory.read_csv(out)
    assert len(tr) == 501  # default sampling 1 ms
    np.testing.assert_allclose(np.diff(tr.t), 1e-3, atol=1e-12)
    assert tr.meta["engine"] == "kane" and tr.meta["settings"]["rtol"] == 1e-9
    assert tr.meta["provenance"]["machine"]["cpus"] >= 1
    assert tr.meta["scenario"]["name"] == "paper_robot"
    # the same numbers as a direct call
    data = np.genfromtxt(out, delimiter=",", names=True, skip_header=1)
    np.testing.assert_allclose(data["q2"], tr["q2"])


def test_simulate_reports_a_fall(tmp_path, capsys):
    f = tmp_path / "slow.toml"
    f.write_text('name = "slow"\nduration = 10\n[params]\nRg = 0\n[initial]\nu3 = 2\n')
    out = tmp_path / "slow.csv"
    assert main(["simulate", "--scenario", str(f), "--out", str(out), "--quiet"]) == 0
    assert "fell" in capsys.readouterr().out
    assert Trajectory.read_csv(out).stop.reason == "fall"


@pytest.mark.parametrize("args,needle", [
    (["--scenario", "nope"], "unknown scenario 'nope'"),
    (["--scenario", "missing_file.toml"], "not found"),
    (["--engine", "ode", "--scenario", "paper_robot"], "unknown engine 'ode'; known: kane"),
    (["--scenario", "paper_robot", "--dt", "0.001"], "unknown setting 'dt'"),
    (["--scenario", "paper_robot", "--method", "euler"], "method"),
    (["--scenario", "paper_robot", "--set", "rtol=abc"], "rtol"),
])
def test_bad_input_exit_2_one_line_no_file(tmp_path, args, needle):
    out = tmp_path / "x.csv"
    r = run("simulate", *args, "--out", str(out), "--quiet")
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("bad", [
    'name = "x"\nduration = 1\n[params]\nMw = -1\n',
    'name = "x"\nduration = 1\n[initial]\nq2_deg = 90\n',
    'name = "x"\nduration = 1\n[initial]\nu3 = nan\n',
    'name = "x"\nduration = 0\n',
    'name = "x"\nduration = 1\nfoo = 2\n',
    'name = "x" duration = 1\n',
])
def test_bad_scenario_files(tmp_path, bad):
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    out = tmp_path / "x.csv"
    r = run("simulate", "--scenario", str(f), "--out", str(out), "--quiet")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not out.exists()


def test_negative_duration_is_rejected_by_argparse(tmp_path):
    r = run("simulate", "--scenario", "paper_robot", "--duration", "-1", "--out", str(tmp_path / "x.csv"))
    assert r.returncode == 2 and "--duration" in r.stderr


def test_plot_writes_the_papers_figures(tmp_path):
    robot = tmp_path / "r.csv"
    disk = tmp_path / "d.csv"
    assert main(["simulate", "--scenario", "paper_robot", "--duration", "1", "--out", str(robot), "--quiet"]) == 0
    assert main(["simulate", "--scenario", "paper_disk", "--duration", "1", "--out", str(disk), "--quiet"]) == 0
    assert main(["plot", str(robot), "--out", str(tmp_path / "fr")]) == 0
    assert main(["plot", str(disk), "--out", str(tmp_path / "fd")]) == 0
    names_r = sorted(p.name for p in (tmp_path / "fr").iterdir())
    names_d = sorted(p.name for p in (tmp_path / "fd").iterdir())
    assert names_r == ["fig2_coordinates.png", "fig3_contact_path.png", "fig4_rates.png"]
    assert names_d == ["fig5_coordinates.png", "fig6_contact_path.png", "fig7_rates.png"]
    for p in list((tmp_path / "fr").iterdir()) + list((tmp_path / "fd").iterdir()):
        assert p.stat().st_size > 10_000


def test_plot_bad_file(tmp_path):
    f = tmp_path / "junk.csv"
    f.write_text("a,b\n1,2\n")
    r = run("plot", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "not a gyrowheel trajectory" in r.stderr


def test_missing_engine_package_is_one_line(monkeypatch):
    """An engine whose package is absent: one line naming the package, exit 3, rest unharmed."""
    from gyrowheel import engines

    monkeypatch.setitem(engines.ENGINES, "fake", "tests_fake_engine_that_does_not_exist")
    with pytest.raises(engines.EngineUnavailable, match="pip install tests_fake_engine_that_does_not_exist"):
        engines.get("fake")
    ok, why = engines.is_available("fake")
    assert not ok and "\n" not in why
    assert engines.is_available("kane")[0]
