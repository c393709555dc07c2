"""The ``gyrowheel`` command.

Exit codes: 0 success (also when the robot falls: the stop is reported and recorded),
2 bad input (unknown or malformed scenario, unknown engine or setting, bad option values),
3 an engine package is not installed, 1 an unexpected failure. Nothing is left half-written.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_UNAVAILABLE = 3


class CLIError(Exception):
    pass


def _engine_settings(args) -> dict:
    """Options that map onto engine settings, only those given, plus --set K=V pairs."""
    st = {}
    for opt in ("rtol", "atol", "dt", "integrator", "method", "h"):
        v = getattr(args, opt, None)
        if v is not None:
            st[opt] = v
    for kv in getattr(args, "set", None) or []:
        if "=" not in kv:
            raise CLIError(f"--set {kv!r}: expected KEY=VALUE")
        k, v = kv.split("=", 1)
        st[k.strip()] = _parse_value(v.strip())
    return st


def _parse_value(v: str):
    low = v.lower()
    if low in ("true", "false"):
        return low == "true"
    for cast in (int, float):
        try:
            return cast(v)
        except ValueError:
            pass
    return v


def _positive(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {s!r}") from None
        if not v > 0 or v != v or v == float("inf"):
            raise argparse.ArgumentTypeError(f"{name}: must be a positive finite number, got {s!r}")
        return v
    return conv


def _add_engine_options(p, engines_help: str):
    p.add_argument("--scenario", required=True, help="built-in name (see `gyrowheel scenarios`) or a .toml file")
    p.add_argument("--duration", type=_positive("--duration"), help="override the scenario's duration, s")
    p.add_argument("--rtol", type=_positive("--rtol"), help="relative tolerance (kane, pinocchio)")
    p.add_argument("--atol", type=_positive("--atol"), help="absolute tolerance (kane, pinocchio)")
    p.add_argument("--dt", type=_positive("--dt"), help="time step, s (mujoco, pybullet, exudyn)")
    p.add_argument("--h", type=_positive("--h"), help="fixed step for kane's fixed-step methods, s")
    p.add_argument("--method", help="integrator: kane: dop853 | dop853-fixed | rk4; pinocchio: dop853 | scipy-dop853 | rk45 | radau | lsoda")
    p.add_argument("--integrator", help="engine integrator (e.g. mujoco: RK4, implicitfast, implicit, Euler)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="any other engine setting (repeatable); `gyrowheel engines -v` lists them")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def cmd_scenarios(args) -> int:
    from .scenarios import builtin, builtin_names

    for n in builtin_names():
        s = builtin(n)
        print(f"{n:24s} {s.duration:6.3g} s  {s.description}")
    return 0


def cmd_engines(args) -> int:
    from . import engines

    for name in engines.ENGINES:
        ok, info = engines.is_available(name)
        print(f"{name:10s} {'available ' + info if ok else 'missing: ' + info}")
        if ok and args.verbose:
            mod = engines.get(name)
            for k, s in mod.SETTINGS.items():
                print(f"    {k:20s} default {s.default!r:12}  {s.help}")
    return 0


def cmd_simulate(args) -> int:
    from . import engines, scenarios
    from .progress import Progress

    sc = scenarios.load(args.scenario)
    if args.duration:
        sc = sc.with_duration(args.duration)
    settings = _engine_settings(args)
    out = Path(args.out)
    if out.exists() and out.is_dir():
        raise CLIError(f"--out {str(out)!r} is a directory; give a file name ending in .csv")
    prog = Progress(f"{args.engine} {sc.name}", sc.duration, enabled=not args.quiet)
    traj = engines.simulate(args.engine, sc, settings, sample=args.sample, progress=prog)
    prog.close()
    traj.write_csv(out)
    tm = traj.meta["timing"]
    stop = traj.stop
    msg = f"{args.engine}: {sc.name}, {len(traj)} samples to {out}"
    msg += f" (set-up {tm['setup_s']:.3g} s, run {tm['run_s']:.3g} s for {tm['simulated_s']:.3g} s simulated)"
    print(msg)
    if stop.reason != "end":
        print(f"stopped early: {stop.message or stop.reason}")
    return 0


def cmd_plot(args) -> int:
    from .plots import paper_figures
    from .trajectory import Trajectory

    p = Path(args.file)
    if not p.is_file():
        raise CLIError(f"trajectory file {str(p)!r}: not found")
    try:
        traj = Trajectory.read_csv(p)
    except (ValueError, OSError) as e:
        raise CLIError(str(e)) from None
    for path in paper_figures(traj, args.out):
        print(path)
    return 0


def cmd_codegen(args) -> int:
    from .kane import codegen

    if args.check:
        current = codegen.GENERATED_PATH.read_text()
        fresh = codegen.generate_source()
        if current != fresh:
            print(f"{codegen.GENERATED_PATH} differs from a fresh derivation; run `gyrowheel codegen`")
            return 1
        print(f"{codegen.GENERATED_PATH} matches a fresh derivation")
        return 0
    print(codegen.write())
    return 0


def cmd_models(args) -> int:
    from . import models
    from .trajectory import write_atomic

    root = Path(args.root)
    gens = models.available()
    if args.only:
        unknown = [o for o in args.only if o not in models.GENERATED]
        if unknown:
            raise CLIError(f"--only {unknown[0]!r}: not a generated model; known: {', '.join(models.GENERATED)}")
        gens = {k: v for k, v in gens.items() if k in args.only}
    if args.check:
        bad = 0
        for path, fn in gens.items():
            f = root / path
            if not f.is_file() or f.read_text() != fn(models.PAPER):
                print(f"{f}: differs from the generated model; run `gyrowheel models`")
                bad += 1
        return 1 if bad else 0
    for path, fn in gens.items():
        print(write_atomic(root / path, fn(models.PAPER)))
    return 0


def cmd_demo(args) -> int:
    """The README's main job: the paper's figures from the reference (robot and disk, 10 s), every
    installed engine against the reference on paper_robot and paper_disk over 3 s, the report."""
    from . import engines, scenarios
    from .harness.compare import DEFAULT_ENGINES, run_compare, text_table, to_doc, write_compare
    from .harness.report import write_report
    from .plots import paper_figures

    out = Path(args.out)
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        traj = engines.simulate("kane", sc, {"rtol": 1e-10})
        f = traj.write_csv(out / "reference" / f"{name}_kane.csv")
        figs = paper_figures(traj, out / "reference" / "figures", prefix=f"{name}_")
        print(f"{f}: {traj.stop.reason} at {traj.stop.t:g} s; figures {', '.join(p.name for p in figs)}")
    for name in ("paper_robot", "paper_disk"):
        cmp = run_compare(scenarios.load(name), DEFAULT_ENGINES, duration=args.duration,
                          repeats=args.repeats, quiet=args.quiet)
        cmp.command = ["gyrowheel"] + sys.argv[1:]
        write_compare(cmp, out / f"compare_{name}")
        print(f"{name}, {cmp.scenario.duration:g} s:")
        print(text_table(to_doc(cmp)))
    rep = write_report(out, out / "report")
    print(f"report: {rep}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import engines

    ap = argparse.ArgumentParser(prog="gyrowheel", description="Cross-validation workbench for multibody engines "
                                 "on the Gyrover-type one-wheel robot (Kane reference).")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    names = ", ".join(engines.ENGINES)

    p = sub.add_parser("scenarios", help="list the built-in scenarios", description="List the built-in scenarios.")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser("engines", help="list the engines and whether they are installed",
                       description="List the engines, their versions, and (-v) their settings.")
    p.add_argument("-v", "--verbose", action="store_true", help="also list every engine setting")
    p.set_defaults(func=cmd_engines)

    p = sub.add_parser("simulate", help="simulate one scenario with one engine, write a trajectory CSV",
                       description="Simulate a scenario with one engine and write the trajectory in the "
                       "paper's coordinates (t,q1..q5,q7,u1..u3, then diagnostics) as CSV.")
    p.add_argument("--engine", default="kane", help=f"one of: {names} (default kane)")
    _add_engine_options(p, names)
    p.add_argument("--sample", type=_positive("--sample"), default=1e-3, help="output interval, s (default 0.001)")
    p.add_argument("--out", required=True, help="output CSV file")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("plot", help="draw the paper's figures from a trajectory CSV",
                       description="Draw the paper's figures 2-4 (robot) or 5-7 (disk) from a stored trajectory.")
    p.add_argument("file", help="trajectory CSV written by `gyrowheel simulate`")
    p.add_argument("--out", required=True, help="output directory for the PNG files")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("demo", help="the main job: the paper's robot and disk with every engine, and the report",
                       description="Run the built-in default comparison and write trajectories, figures and report.")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--duration", type=float, default=3.0, help="comparison horizon, s (default 3)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats per engine (default 3)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("codegen", help="regenerate the compiled Kane equations from the derivation",
                       description="Derive the equations with sympy and rewrite gyrowheel/kane/generated.py.")
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if they differ")
    p.set_defaults(func=cmd_codegen)

    p = sub.add_parser("models", help="regenerate the MJCF and URDF files under models/ from the parameters",
                       description="Write models/mjcf and models/urdf from gyrowheel.params (the paper's values).")
    p.add_argument("--root", default=".", help="repository root (default: the current directory)")
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if a file differs")
    p.add_argument("--only", action="append", metavar="PATH", help="only this file (repeatable), e.g. models/mjcf/scene.xml")
    p.set_defaults(func=cmd_models)

    try:
        from .harness import cli as hcli  # compare, bench, report
        hcli.add_commands(sub, _add_engine_options)
    except ModuleNotFoundError as e:  # pragma: no cover - during development only
        if not (e.name or "").startswith("gyrowheel.harness"):
            raise
    return ap


def main(argv=None) -> int:
    from .engines.base import EngineError, EngineUnavailable, SettingsError
    from .params import ParamsError
    from .scenarios import ScenarioError

    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except EngineUnavailable as e:
        print(f"gyrowheel: {e}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    except (CLIError, ScenarioError, SettingsError, ParamsError, EngineError, ValueError) as e:
        print(f"gyrowheel: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("gyrowheel: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
