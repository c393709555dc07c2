"""The command line: outputs, exit codes, one-line errors, no half-written files."""

import subprocess
import sys
import tempfile
from pathlib import Path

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
                "compare", "bench", "report", "modes", "check", "animate", "view", "sweep"):
        assert cmd in r.stdout
        rc = run(cmd, "--help")
        assert rc.returncode == 0 and "usage" in rc.stdout, cmd


def test_scenarios_lists_builtins(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "paper_robot " in out and "steady_turn_disk" in out
    assert main(["scenarios", "--model", "whipple"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["scenario", "model", "duration", "description"]
    assert out[1:] and all(x.split()[1] == "whipple" for x in out[1:])
    assert main(["scenarios", "--model", "nope"]) == 2
    assert "--model: unknown model 'nope'" in capsys.readouterr().err


def test_version_and_help_are_quick_imports():
    """--version is the installed distribution's; --help lists every subcommand (the parser imports
    nothing numerical: tests/test_cli_vocabulary.py)."""
    from importlib import metadata

    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"gyrowheel {metadata.version('gyrowheel')}"
    r = run("simulate", "--help")
    assert "--dt DT" in r.stdout and "drake" in r.stdout  # the engines with a dt, from their declarations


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
    (["--scenario", "paper_robot", "--dt", "0.001"], "has a setting 'dt'"),
    (["--scenario", "paper_robot", "--h", "inf"], "h='inf': must be finite"),
    (["--scenario", "paper_robot", "--set", "h=inf"], "h='inf': must be finite"),
    (["--scenario", "paper_robot", "--set", "kane.h=-1"], "must be >= 1e-09"),  # kane's smallest step
    (["--scenario", "paper_robot", "--set", "mujoco.dt=1e-3"], "not among this command's engines"),
    (["--scenario", "paper_robot", "--set", "nosuch.dt=1e-3"], "unknown engine 'nosuch'"),
    (["--scenario", "paper_robot", "--set", "rtol"], "expected [ENGINE.]KEY=VALUE"),
    (["--engine", "mujoco", "--scenario", "paper_robot", "--set", "iterations=1.5"], "expected an integer"),
    (["--engine", "mujoco", "--scenario", "paper_robot", "--set", "noslip_iterations=-3"], "noslip_iterations"),
    (["--engine", "mujoco", "--scenario", "paper_robot", "--set", "solref=0.002,-1"], "solref"),
    (["--scenario", "paper_robot", "--sample", "0"], "--sample"),
    (["--scenario", "paper_robot", "--duration", "1e9"], "more than the limit"),
    (["--scenario", "paper_robot", "--bogus-option"], "unrecognized arguments"),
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


@pytest.mark.parametrize("args,needle", [
    (["compare", "--scenario", "paper_disk", "--engines", "kane", "--repeats", "0"], "--repeats"),
    (["compare", "--scenario", "paper_disk", "--engines", "kane,nope"], "unknown engine 'nope'"),
    (["compare", "--scenario", "paper_disk", "--engines", "kane", "--set", "kane.rtol=nan"], "rtol"),
    (["compare", "--scenario", "paper_disk", "--engines", "kane", "--set", "dt=1e-3"], "has a setting 'dt'"),
    (["bench", "--engines", "kane", "--set", "kane.rtol=1"], "cannot be swept"),
    (["bench", "--engines", "kane", "--repeats", "-1"], "--repeats"),
])
def test_harness_commands_refuse_bad_input_in_one_line(tmp_path, args, needle):
    r = run(*args, "--out", str(tmp_path / "o"), "--quiet")
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "o").exists()


def test_one_set_grammar_for_every_command(tmp_path):
    """ENGINE.KEY for one engine, a bare KEY for every engine of the command that has it."""
    out = tmp_path / "a.csv"
    assert main(["simulate", "--scenario", "paper_disk", "--duration", "0.1", "--set", "kane.rtol=1e-7",
                 "--out", str(out), "--quiet"]) == 0
    assert Trajectory.read_csv(out).meta["settings"]["rtol"] == 1e-7
    from gyrowheel.cli.common import engine_settings

    class A:
        set = ["rtol=1e-8", "pinocchio.method=rk45"]
        rtol = atol = dt = h = method = integrator = None

    st = engine_settings(A, ["kane", "pinocchio"])
    assert st == {"kane": {"rtol": "1e-8"}, "pinocchio": {"rtol": "1e-8", "method": "rk45"}}


def test_missing_engine_package_is_one_line(monkeypatch):
    """An engine whose package is absent: one line naming the package, exit 3, rest unharmed."""
    import types

    from gyrowheel import engines, scenarios
    from gyrowheel.contract import EngineSpec

    mod = types.ModuleType("fake_engine_for_test")
    mod.ENGINE = EngineSpec(name="fake", summary="fake", packages=(("fake-solver", "fake_solver_missing"),))
    monkeypatch.setitem(sys.modules, "fake_engine_for_test", mod)
    monkeypatch.setitem(engines.ENGINES, "fake", "fake_engine_for_test")
    with pytest.raises(engines.EngineUnavailable, match="pip install fake-solver"):
        engines.simulate("fake", scenarios.load("paper_disk"), duration=0.1)
    ok, why = engines.is_available("fake")
    assert not ok and "\n" not in why and "pip install fake-solver" in why
    assert engines.is_available("kane")[0]
    assert main(["compare", "--scenario", "paper_disk", "--engines", "kane,fake", "--duration", "0.1",
                 "--repeats", "1", "--out", str(Path(tempfile.mkdtemp()) / "c"), "--quiet"]) == 0


def test_simulate_runs_without_sympy(tmp_path):
    """sympy is the derivation's (the derive extra): a run needs only the generated code."""
    out = tmp_path / "r.csv"
    code = ("import sys; sys.modules['sympy'] = None\n"
            "from gyrowheel.cli import main\n"
            f"rc = main(['simulate', '--engine', 'kane', '--scenario', 'paper_robot', '--duration', '0.2', "
            f"'--out', {str(out)!r}, '--quiet'])\n"
            "assert 'sympy' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
            "sys.exit(rc)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(Trajectory.read_csv(out)) == 201
