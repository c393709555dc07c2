"""``gyrowheel scenarios | engines | simulate | plot | codegen | models | demo``."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from .common import (DEFAULT_REPEATS, CLIError, LazyHelp, add_budget_options, add_engine_options, add_force,
                     add_parents, add_quiet, budgets, count, default_engines, engine_settings, load_scenario,
                     out_dir, out_file, positive)

__all__ = ["add_commands"]


def cmd_scenarios(args) -> int:
    """The built-ins from their TOML files' name, model, duration and description: no scenario is
    built and no controller designed (scenarios.listing)."""
    from .. import models
    from ..scenarios.listing import summaries

    if args.model is not None and args.model not in models.MODELS:
        raise CLIError(f"--model: unknown model {args.model!r}; known: {', '.join(models.names())}")
    print(f"{'scenario':24s} {'model':10s} {'duration':>8s}  description")
    for s in summaries(args.model):
        print(f"{s['name']:24s} {s['model']:10s} {s['duration']:6.3g} s  {s['description']}")
    return 0


def cmd_engines(args) -> int:
    from .. import engines
    from ..harness.capabilities import FEATURES
    from ..harness import capabilities
    from ..settings import format_value

    if args.markdown:
        print(capabilities.markdown(), end="")
        return 0
    for name in engines.ENGINES:
        sp = engines.spec(name)
        ok, info = engines.is_available(name)
        named = "" if sp.in_default_set else " (runs only when named: not in the default engine set)"
        print(f"{name:11s} {'available ' + info if ok else 'missing: ' + info}{named}")
        if args.verbose:
            print(f"    {sp.summary}; accuracy knob {sp.knob}; doc {sp.doc}")
            if sp.batch is not None:
                print(f"    batched: steps many scenarios at once (a sweep sends {sp.batch_worlds} grid points a "
                      "call; docs/engine_contract.md#batched-runs)")
            print(f"    supports: {', '.join(f for f in FEATURES if f in sp.supports) or 'none'}"
                  f"; not: {', '.join(f for f in FEATURES if f not in sp.supports) or 'none'}")
            for k, s in sp.settings.items():
                print(f"    {k:24s} default {format_value(s.default):12s} {s.help}")
            for m, knobs in sp.model_settings.items():
                print(f"    building model {m!r}:")
                for k, s in knobs.items():
                    print(f"    {k:24s} default {format_value(s.default):12s} {s.help}")
    from .. import models

    names = list(engines.ENGINES)
    print("\nbenchmark models each engine builds (x; docs/model_contract.md):")
    w = max(len(m) for m in models.names())
    print(" " * w + "  " + "  ".join(f"{n:>9s}" for n in names))
    for m in models.names():
        print(f"{m:{w}s}  " + "  ".join(f"{'x' if engines.spec(n).builds(m) else '-':>9s}" for n in names))
    print("\nscenario features each engine runs (x; docs/capabilities.md):")
    print(capabilities.text_table())
    return 0


def cmd_simulate(args) -> int:
    from .. import engines
    from ..progress import Progress

    if args.engine not in engines.ENGINES:
        raise CLIError(f"--engine: unknown engine {args.engine!r}; known: {', '.join(engines.ENGINES)}")
    out = out_file(args.out, args)
    sc = load_scenario(args)
    settings = engine_settings(args, [args.engine])[args.engine]
    prog = Progress(f"{args.engine} {sc.name}", sc.duration, enabled=not args.quiet)
    with budgets(args):
        traj = engines.simulate(args.engine, sc, settings, sample=args.sample, progress=prog)
    prog.close()
    traj.write_csv(out, parents=args.parents)
    tm = traj.meta["timing"]
    stop = traj.stop
    print(f"{args.engine}: {sc.name}, {len(traj)} samples to {out} (wall time: set-up {tm['setup_s']:.3g} s, "
          f"run {tm['run_s']:.3g} s for {tm['simulated_s']:.3g} s simulated)")
    if stop.reason != "end":
        print(f"stopped early ({stop.reason}): {stop.message}")
    return 0


def cmd_plot(args) -> int:
    from ..harness.figures import model_figures
    from ..trajectory import Trajectory

    p = Path(args.file)
    if not p.is_file():
        raise CLIError(f"trajectory file {str(p)!r}: not found")
    try:
        traj = Trajectory.read_csv(p)
        if len(traj) < 2:
            raise CLIError(f"{p}: {len(traj)} row(s); the figures need two or more")
    except (ValueError, OSError) as e:
        raise CLIError(str(e)) from None
    out = out_dir(args.out, args)
    for path in model_figures(traj, out):
        print(path)
    return 0


def cmd_codegen(args) -> int:
    import importlib

    from .. import models

    if args.model is not None and args.model not in models.MODELS:
        raise CLIError(f"--model: unknown model {args.model!r}; known: {', '.join(models.names())}")
    names = [args.model] if args.model else [m for m in models.names() if models.get(m).codegen]
    if args.model and not models.get(args.model).codegen:
        raise CLIError(f"--model {args.model!r}: its equations are not generated (no ModelSpec.codegen)")
    differ = 0
    for name in names:
        try:
            codegen = importlib.import_module(models.get(name).codegen)
        except ModuleNotFoundError as e:
            raise CLIError(f"codegen needs the derivation's packages ({e.name}): pip install 'gyrowheel[derive]'") from None
        if args.check:
            if codegen.GENERATED_PATH.read_text() != codegen.generate_source():
                print(f"{codegen.GENERATED_PATH} differs from a fresh derivation; run `gyrowheel codegen --model {name}`")
                differ += 1
            else:
                print(f"{codegen.GENERATED_PATH} matches a fresh derivation")
            continue
        print(codegen.write())
    return 1 if differ else 0


def _is_repo(root: Path) -> bool:
    """``root`` is a gyrowheel checkout (its pyproject.toml names the project)."""
    f = root / "pyproject.toml"
    try:
        return f.is_file() and 'name = "gyrowheel"' in f.read_text()
    except OSError:
        return False


_KEYFRAME_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def _what(path: str) -> str:
    """``mujoco MJCF`` etc.: the engine that declares ``path`` and the file's format."""
    from .. import engines

    fmt = {".xml": "MJCF", ".urdf": "URDF", ".sdf": "SDF"}.get(Path(path).suffix, Path(path).suffix.lstrip("."))
    owner = next((n for n in engines.ENGINES if path in engines.spec(n).description_files), "?")
    return f"{owner} {fmt}"


def cmd_models(args) -> int:
    from ..harness import descriptions
    from ..trajectory import write_atomic

    root = Path(args.root)
    gens = descriptions.available()
    if args.only:
        known = descriptions.paths()
        unknown = [o for o in args.only if o not in known]
        if unknown:
            raise CLIError(f"--only {unknown[0]!r}: not a generated model; known: {', '.join(known)}")
        gens = {k: v for k, v in gens.items() if k in args.only}
    if args.scenario and args.check:
        raise CLIError("--check compares the repository's models/ with each model's default parameters; "
                       "it takes no --scenario")
    if args.scenario and not args.out:
        raise CLIError("--out: required with --scenario (the repository's models/ hold each model's default "
                       "parameters)")
    if args.keyframe is not None:
        if not args.out:
            raise CLIError("--keyframe: only with --out (the repository's models/ keep their default scenarios' keyframes)")
        if not _KEYFRAME_NAME.match(args.keyframe):
            raise CLIError(f"--keyframe {args.keyframe!r}: 1 to 64 letters, digits, '_', '.' or '-'")
    sc = None
    if args.scenario:  # one scenario: its model's files, with its parameters and initial state
        sc = load_scenario(args)
        gens = {k: v for k, v in gens.items() if descriptions.model_of(k) == sc.model}
        params_of = {sc.model: sc.params}
    else:
        params_of = {m: descriptions.default_params(m) for m in {descriptions.model_of(k) for k in gens}}
    if args.scenario and not gens:
        raise CLIError(f"--scenario: no engine writes description files for model {sc.model!r}")
    keyframe = args.keyframe
    if sc is not None and keyframe is None:
        keyframe = re.sub(r"[^A-Za-z0-9_.-]+", "_", sc.name)[:64] or "initial"

    def render(path, fn):
        return fn(params_of[descriptions.model_of(path)], **descriptions.render_kwargs(fn, sc, keyframe))

    if args.check:
        bad = 0
        for path, fn in gens.items():
            f = root / path
            if not f.is_file() or f.read_text() != render(path, fn):
                print(f"{f}: differs from the generated model; run `gyrowheel models`")
                bad += 1
        if not bad:
            print(f"models: {len(gens)} file(s) under {root / 'models'} match the generated models")
        return 1 if bad else 0
    if args.out:
        # DIR/mjcf/scene.xml, DIR/urdf/...: the layout of models/ (scene.xml includes gyrowheel.xml
        # by its name, so the two stay side by side)
        out = out_dir(args.out, args)
        # models/<model>/mjcf/x.xml -> OUT/mjcf/x.xml
        files = {out / Path(*Path(path).parts[2:]): (path, fn) for path, fn in gens.items()}
    else:
        if not _is_repo(root):
            raise CLIError(f"--out: required outside the gyrowheel repository ({str(root.resolve())!r} has no "
                           "gyrowheel pyproject.toml; give --out DIR, or --root REPO)")
        files = {root / path: (path, fn) for path, fn in gens.items()}
    texts = {f: render(path, fn) for f, (path, fn) in files.items()}  # every text before the first write
    for f, text in texts.items():
        path, fn = files[f]
        model = descriptions.model_of(path)
        source = (f"the parameters of scenario {sc.name!r}" if sc is not None else
                  f"the default parameters (scenario {_models_default_scenario(model)})")
        if descriptions.render_kwargs(fn, None, "x"):  # a file with a keyframe
            source += (f", keyframe {keyframe!r} at its initial state" if sc is not None
                       else f", the default scenario's initial state as its keyframe")
        written = write_atomic(f, text, parents=True)
        print(f"wrote {written} ({_what(path)}, model {model}): {source}")
    return 0


def _models_default_scenario(model: str) -> str:
    from .. import models

    return models.get(model).default_scenario


def cmd_demo(args) -> int:
    """The README's main job: the paper's figures from the reference (robot and disk, 10 s), every
    installed engine against the reference on paper_robot and paper_disk over --duration (3 s)
    and on the bicycle benchmark (whipple_benchmark) over 5 s (the horizon of its goals, issue
    20; --duration when given), the report with both models' verdicts."""
    from .. import engines, scenarios
    from ..harness.compare import run_compare, text_table, to_doc, write_compare
    from ..harness.figures import model_figures
    from ..harness.report import write_report

    out = out_dir(args.out, args)
    args.duration_given = args.duration is not None
    if args.duration is None:
        args.duration = 3.0
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        traj = engines.simulate("kane", sc)
        f = traj.write_csv(out / "reference" / f"{name}_kane.csv", parents=True)  # inside the tool's own folder
        figs = model_figures(traj, out / "reference" / "figures", prefix=f"{name}_")
        print(f"{f}: {traj.stop.reason} at {traj.stop.t:g} s; figures {', '.join(p.name for p in figs)}")
    for name, horizon in (("paper_robot", args.duration), ("paper_disk", args.duration),
                          ("whipple_benchmark", args.duration if args.duration_given else 5.0)):
        sc = scenarios.load(name)
        with budgets(args):
            cmp = run_compare(sc, default_engines(sc, args.quiet), duration=horizon,
                              repeats=args.repeats, quiet=args.quiet)
        cmp.command = ["gyrowheel"] + sys.argv[1:]
        write_compare(cmp, out / f"compare_{name}")
        print(f"{name}, {cmp.scenario.duration:g} s:")
        print(text_table(to_doc(cmp)))
    rep = write_report(out, out / "report")
    print(f"report: {rep}")
    return 0


def _model_names() -> list:
    from .. import models

    return sorted(models.MODELS)


def _engine_names() -> str:
    from .. import engines

    return ", ".join(engines.ENGINES)


def add_commands(sub) -> None:
    # nothing numerical is imported to build these parsers (docs/cli.md): help texts that need the
    # engine or model registry are LazyHelp
    p = sub.add_parser("scenarios", help="list the built-in scenarios",
                       description="List the built-in scenarios with their model (gyrowheel.models), duration and "
                       "description, read from their TOML files (nothing is built).")
    p.add_argument("--model", default=None, help="only this model's scenarios (e.g. gyrover)")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser("engines", help="list the engines and whether they are installed",
                       description="List the engines, their versions, and (-v) what they support and their settings.")
    p.add_argument("-v", "--verbose", action="store_true", help="also list every engine setting")
    p.add_argument("--markdown", action="store_true", help="print docs/capabilities.md (the engine x "
                   "scenario-feature table) and nothing else")
    p.set_defaults(func=cmd_engines)

    p = sub.add_parser("simulate", help="simulate one scenario with one engine, write a trajectory CSV",
                       description="Simulate a scenario with one engine and write the trajectory in the "
                       "paper's coordinates (t,q1..q5,q7,u1..u3, then diagnostics) as CSV.")
    p.add_argument("--engine", default="kane", help=LazyHelp(lambda: f"one of: {_engine_names()} (default kane)"))
    add_engine_options(p)
    p.add_argument("--sample", type=positive("--sample"), default=1e-3, help="output interval, s (default 0.001)")
    add_budget_options(p)
    p.add_argument("--out", required=True, help="output CSV file (its folder must exist, or --parents)")
    add_quiet(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("plot", help="draw the paper's figures from a trajectory CSV",
                       description="Draw the paper's figures 2-4 (robot) or 5-7 (disk) from a stored trajectory.")
    p.add_argument("file", help="trajectory CSV written by `gyrowheel simulate`")
    p.add_argument("--out", required=True, help="output directory for the PNG files (made if missing; its "
                   "parent must exist, or --parents)")
    add_parents(p, "--out's")
    add_quiet(p, "plot prints only the files it wrote")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("demo", help="the main job: the paper's robot and disk and the bicycle benchmark with every "
                       "engine, and the report",
                       description="Run the built-in default comparison and write trajectories, figures and report.")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--duration", type=positive("--duration"), default=None,
                   help="comparison horizon, s (default 3; the bicycle's 5)")
    p.add_argument("--repeats", type=count("--repeats"), default=DEFAULT_REPEATS,
                   help=f"timed repeats per engine (default {DEFAULT_REPEATS})")
    add_budget_options(p, force=False, parents=False)  # --max-wall, --max-steps, --max-samples of each run
    add_quiet(p)
    add_parents(p, "the output folder's")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("codegen", help="regenerate each model's compiled equations from its derivation",
                       description="Derive each model's equations with sympy and rewrite "
                       "gyrowheel/models/<model>/equations.py (needs the derive extra).")
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if they differ")
    p.add_argument("--model", metavar="MODEL", help=LazyHelp(lambda: f"one model, of {', '.join(_model_names())} "
                   "(default: every model whose equations are generated)"))
    p.set_defaults(func=cmd_codegen)

    p = sub.add_parser("models", help="write the engines' model files (MJCF, URDF, SDF): the repository's, or a scenario's",
                       description="Write every engine's model files (mjcf/, urdf/, sdf/) from the paper's parameters "
                       "into the repository's models/, or from a scenario's parameters and initial state "
                       "(--scenario) into --out: the files each engine builds for that scenario at its default "
                       "settings (the MJCF robot's keyframe is the scenario's initial state). One line per file "
                       "written: where, which engine's format, from what.")
    p.add_argument("--scenario", help="a built-in name or a .toml file: its parameters and initial state (needs --out)")
    p.add_argument("--out", help="output folder (mjcf/, urdf/, sdf/ inside); required with --scenario and "
                   "outside the repository")
    p.add_argument("--keyframe", metavar="NAME", help="the name of the MJCF keyframe holding the initial state "
                   "(with --out; default: the scenario's name, or paper for the paper's state)")
    add_parents(p, "--out's")
    add_force(p)
    p.add_argument("--root", default=".", help="repository root, written without --out (default: the current directory)")
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if a file differs")
    p.add_argument("--only", action="append", metavar="PATH", help="only this file (repeatable), e.g. models/gyrover/mjcf/scene.xml")
    add_quiet(p, "models prints only the files it wrote")
    p.set_defaults(func=cmd_models)
