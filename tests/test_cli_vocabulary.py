"""One option vocabulary across the subcommands (docs/cli.md): the table there against the parser,
the aliases, one default engine set and one default for repeats, help texts generated from the
engines' declarations, a parser that imports nothing numerical, the engines' own warnings under
--quiet, and `gyrowheel scenarios` from the TOML files alone."""

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import require_engine

from gyrowheel.cli import build_parser, main
from gyrowheel.cli.common import CLIError, DEFAULT_REPEATS, scenario_list

ROOT = Path(__file__).resolve().parents[1]
EXE = Path(sys.executable).with_name("gyrowheel")


def _subparsers() -> dict:
    ap = build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def _action(parser, option):
    return next((a for a in parser._actions if option in a.option_strings), None)


def _doc_table() -> tuple[list, dict]:
    """docs/cli.md's table: (subcommands, {option: [cell per subcommand]})."""
    lines = [x for x in (ROOT / "docs" / "cli.md").read_text().splitlines() if x.startswith("|")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = {}
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0].strip("`")] = cells[1:]
    return head[1:], rows


def test_the_documented_table_is_the_parser():
    cmds, rows = _doc_table()
    parsers = _subparsers()
    assert set(rows) >= {"--scenario", "--grid", "--engines", "--repeats", "--parents", "--force", "--max-wall",
                         "--quiet"}
    for option, cells in rows.items():
        for cmd, cell in zip(cmds, cells):
            a = _action(parsers[cmd], option)
            if cell == "-":
                assert a is None, f"{cmd} takes {option}, docs/cli.md says it does not"
                continue
            assert a is not None, f"{cmd} lacks {option} (docs/cli.md: {cell})"
            if cell == "required":
                assert a.required, (cmd, option)
            elif re.fullmatch(r"[0-9.e+]+", cell):
                assert float(a.default) == float(cell), (cmd, option, a.default)
    # the budget companions go with --max-wall, everywhere
    for cmd, p in parsers.items():
        has = {o for a in p._actions for o in a.option_strings}
        if "--max-wall" in has:
            assert {"--max-steps", "--max-samples"} <= has, cmd


def test_aliases_are_the_same_option():
    ap = build_parser()
    a = ap.parse_args(["bench", "--scenarios", "paper_robot,paper_disk", "--out", "o"])
    b = ap.parse_args(["bench", "--scenario", "paper_robot", "--scenario", "paper_disk", "--out", "o"])
    c = ap.parse_args(["bench", "--scenario", "paper_robot,paper_disk", "--out", "o"])
    assert scenario_list(a.scenario, ()) == scenario_list(b.scenario, ()) == scenario_list(c.scenario, ()) == \
        ["paper_robot", "paper_disk"]
    assert scenario_list(ap.parse_args(["bench", "--out", "o"]).scenario, ("paper_robot", "paper_disk")) == \
        ["paper_robot", "paper_disk"]
    with pytest.raises(CLIError, match="--scenario"):
        scenario_list([" , "], ())
    m1 = ap.parse_args(["modes", "--scenario", "paper_disk", "--sweep", "initial.u3=1,2", "--out", "o"])
    m2 = ap.parse_args(["modes", "--scenario", "paper_disk", "--grid", "initial.u3=1,2", "--out", "o"])
    assert m1.grid == m2.grid == ["initial.u3=1,2"]
    for cmd, alias in (("bench", "--scenarios"), ("modes", "--sweep")):
        assert alias in _subparsers()[cmd].format_help()  # documented in --help


def test_modes_takes_one_grid_axis(tmp_path, capsys):
    rc = main(["modes", "--scenario", "paper_disk", "--about", "upright", "--grid", "initial.u3=4,6",
               "--grid", "params.Rw=0.1,0.2", "--out", str(tmp_path / "m")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "modes sweeps one scenario key" in err[0]
    assert not (tmp_path / "m").exists()


def test_one_default_for_repeats():
    ap = build_parser()
    assert DEFAULT_REPEATS == 3
    for argv in (["compare", "--scenario", "x", "--out", "o"], ["bench", "--out", "o"], ["demo"]):
        assert ap.parse_args(argv).repeats == DEFAULT_REPEATS, argv[0]


def test_dt_help_comes_from_the_engine_declarations():
    from gyrowheel import engines

    with_dt = [n for n in engines.ENGINES if "dt" in engines.spec(n).schema()]
    assert "drake" in with_dt and "kane" not in with_dt  # the hand-written list had forgotten drake
    for cmd in ("simulate", "compare", "sweep"):
        text = " ".join(_subparsers()[cmd].format_help().split())
        m = re.search(r"--dt DT time step, s \(([^)]*)\)", text)
        assert m and m.group(1).split(", ") == with_dt, (cmd, text[:200])
        with_int = [n for n in engines.ENGINES if "integrator" in engines.spec(n).schema()]
        assert f"integrator ({', '.join(with_int)})" in text


def test_report_help_names_every_result_it_reads():
    text = " ".join(_subparsers()["report"].format_help().split())
    for what in ("compare.json", "bench.csv", "sweep.json", "sweep.csv", "modes.json", "trajectory CSVs"):
        assert what in text, what


def test_default_engine_help_says_what_it_is():
    for cmd in ("compare", "sweep", "bench"):
        text = " ".join(_subparsers()[cmd].format_help().split())
        assert "every installed engine that builds the scenario's model" in text, cmd


class _Stop(CLIError):
    pass


def _captured(monkeypatch, module, name):
    got = []

    def fake(*args, **kwargs):
        got.append(args)
        raise _Stop("stop")

    monkeypatch.setattr(module, name, fake)
    return got


def test_compare_sweep_and_bench_take_one_default_engine_set(monkeypatch, tmp_path, capsys):
    """Not named: every installed engine that builds the scenario's model and runs its features."""
    from gyrowheel import engines, scenarios
    from gyrowheel.cli.common import default_engines
    from gyrowheel.harness import bench, capabilities, compare, sweep

    def expect(name):  # an engine declared in_default_set=False (mujoco_warp) runs only when named
        sc = scenarios.load(name)
        return [n for n in capabilities.supporting(sc) if engines.is_available(n)[0] and engines.spec(n).in_default_set]

    robot, bike = expect("paper_robot"), expect("whipple_benchmark")
    assert robot and bike and "kane" in bike  # since issue 20 every engine builds both models
    assert default_engines(scenarios.load("paper_robot"), quiet=True) == robot
    assert "mujoco_warp" not in robot and not engines.spec("mujoco_warp").in_default_set
    for engines_opt in ([], ["--engines", "all"]):
        got = _captured(monkeypatch, compare, "run_compare")
        assert main(["compare", "--scenario", "paper_robot", "--out", str(tmp_path / "c"), "--quiet", *engines_opt]) == 2
        assert got[0][1] == robot
        got = _captured(monkeypatch, sweep, "run_sweep")
        assert main(["sweep", "--scenario", "whipple_benchmark", "--grid", "initial.v=4,5", "--out", str(tmp_path / "s"),
                     "--quiet", *engines_opt]) == 2
        assert got[0][2] == bike
        got = _captured(monkeypatch, bench, "run_bench")
        assert main(["bench", "--scenario", "paper_disk", "--out", str(tmp_path / "b"), "--quiet", *engines_opt]) == 2
        assert got[0][2] == expect("paper_disk")
    capsys.readouterr()
    # without --quiet the left-out engines are named once, with the reason: on a scenario whose
    # feature some engines lack (friction at the contact: MuJoCo and Drake have no such model)
    got = _captured(monkeypatch, compare, "run_compare")
    assert main(["compare", "--scenario", "paper_robot_friction", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.splitlines()
    lacking = [n for n in engines.ENGINES if n not in capabilities.supporting(scenarios.load("paper_robot_friction"))]
    assert lacking and got[0][1] == expect("paper_robot_friction")
    line = next(x for x in err if x.startswith("not run on paper_robot_friction"))
    assert line.endswith(": " + ", ".join(lacking)) and "lack a feature it uses" in line


def test_the_parser_imports_nothing_numerical():
    """`gyrowheel --help` and `--version` stay fast: building and using the parser imports no
    numpy, numba or engine package (docs/cli.md)."""
    heavy = ("numpy", "numba", "scipy", "mujoco", "pybullet", "pinocchio", "exudyn", "pydrake", "matplotlib")
    code = ("import sys, io, contextlib\n"
            "from gyrowheel.cli import build_parser, main\n"
            "build_parser()\n"
            "for argv in (['--help'], ['--version'], ['compare', '--help'], ['sweep', '--help'], ['bogus']):\n"
            "    try:\n"
            "        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):\n"
            "            main(argv)\n"
            "    except SystemExit:\n"
            "        pass\n"
            "    if argv == ['--version']:\n"
            "        print(sorted(m for m in sys.modules if m.split('.')[0] in %r))\n" % (heavy,))
    # compare --help renders the engine list (LazyHelp): checked at --version, before it
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[0] == "[]"
    r = subprocess.run([sys.executable, "-c", "import sys; from gyrowheel.cli import build_parser; build_parser(); "
                        "print('numba' in sys.modules, 'numpy' in sys.modules)"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split() == ["False", "False"], r.stdout + r.stderr
    from importlib import metadata

    r = subprocess.run([str(EXE), "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout == f"gyrowheel {metadata.version('gyrowheel')}\n"


def test_a_usage_error_is_one_clean_line():
    r = subprocess.run([str(EXE), "sim\x1b[31m"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "\x1b" not in r.stderr and "\\x1b" in r.stderr


def test_scenarios_lists_from_the_files_without_building_them():
    """The same rows as the full load of every built-in, but nothing compiled or designed."""
    from gyrowheel.scenarios import builtin, builtin_models
    from gyrowheel.scenarios.listing import summaries

    rows = summaries()
    assert [r["name"] for r in rows] == list(builtin_models())
    for r in rows:
        sc = builtin(r["name"])
        assert (r["model"], r["duration"], r["description"]) == (sc.model, sc.duration, sc.description)
    assert [r["name"] for r in summaries("whipple")] == [n for n, m in builtin_models().items() if m == "whipple"]
    code = ("import sys\nfrom gyrowheel.cli import main\nrc = main(['scenarios'])\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'numpy', 'scipy') "
            "or m.endswith('controller')))\nsys.exit(rc)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert out[-1] == "[]"
    assert out[0].split() == ["scenario", "model", "duration", "description"]
    assert any(x.startswith("ctrl_circle3m ") and " 20 s  Closed loop" in x for x in out)


def test_quiet_silences_the_engines_own_warnings_and_the_meta_keeps_them(tmp_path):
    """Drake warns about deformable contact on every build: one `gyrowheel: drake: warning:` line
    without --quiet, nothing with it; the trajectory's meta keeps it either way."""
    require_engine("drake")
    from gyrowheel.trajectory import Trajectory

    base = ["simulate", "--engine", "drake", "--scenario", "paper_disk", "--duration", "0.02"]
    loud = subprocess.run([str(EXE), *base, "--out", str(tmp_path / "a.csv")], capture_output=True, text=True)
    quiet = subprocess.run([str(EXE), *base, "--out", str(tmp_path / "b.csv"), "--quiet"], capture_output=True,
                           text=True)
    assert loud.returncode == 0 and quiet.returncode == 0, loud.stderr + quiet.stderr
    warned = [x for x in loud.stderr.splitlines() if "deformable" in x]
    assert warned and all(x.startswith("gyrowheel: drake: warning: ") for x in warned), loud.stderr
    assert "WARNING:drake" not in loud.stderr
    assert quiet.stderr == "", quiet.stderr
    for f in ("a.csv", "b.csv"):
        log = Trajectory.read_csv(tmp_path / f).meta["stats"]["engine_log"]
        assert any(x.startswith("warning: ") and "deformable" in x for x in log), log
    # a library user's logging is not touched: no handler left on the root logger
    code = ("import logging, gyrowheel\n"
            "t = gyrowheel.simulate('paper_disk', 'drake', duration=0.02)\n"
            "print(len(logging.getLogger().handlers), len(t.meta['stats']['engine_log']))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split()[0] == "0" and int(r.stdout.split()[1]) >= 1, r.stderr
    assert "WARNING:drake" not in r.stderr


def test_modes_checks_the_validated_ranges_and_wants_parents(tmp_path, capsys):
    f = tmp_path / "fast.toml"
    f.write_text('name = "fast"\nduration = 1\n[params]\nRg = 0\n[initial]\nu3 = 150\n')
    argv = ["modes", "--scenario", str(f), "--about", "upright", "--grid", "initial.u3=140,150"]
    assert main(argv + ["--out", str(tmp_path / "m")]) == 2
    assert "--force" in capsys.readouterr().err and not (tmp_path / "m").exists()
    assert main(argv + ["--out", str(tmp_path / "m"), "--force", "--quiet"]) == 0
    assert "running it anyway (--force)" in capsys.readouterr().err
    assert main(["modes", "--scenario", "paper_disk", "--about", "upright", "--grid", "initial.u3=4,6",
                 "--out", str(tmp_path / "no" / "m")]) == 2
    assert "--parents" in capsys.readouterr().err and not (tmp_path / "no").exists()
    assert main(["modes", "--scenario", "paper_disk", "--about", "upright", "--grid", "initial.u3=4,6",
                 "--out", str(tmp_path / "no" / "m"), "--parents", "--quiet"]) == 0
    assert json.loads((tmp_path / "no" / "m" / "modes.json").read_text())["sweep"]["key"] == "initial.u3"


def test_plot_and_report_want_parents(tmp_path, capsys):
    csv = tmp_path / "r.csv"
    assert main(["simulate", "--scenario", "paper_disk", "--duration", "0.1", "--out", str(csv), "--quiet"]) == 0
    assert main(["plot", str(csv), "--out", str(tmp_path / "a" / "figs")]) == 2
    assert "--parents" in capsys.readouterr().err and not (tmp_path / "a").exists()
    assert main(["plot", str(csv), "--out", str(tmp_path / "a" / "figs"), "--parents", "--quiet"]) == 0
    assert len(list((tmp_path / "a" / "figs").glob("*.png"))) == 3
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "b" / "rep"), "--quiet"]) == 2
    assert "--parents" in capsys.readouterr().err
