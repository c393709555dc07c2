"""``gyrowheel compare``, ``bench`` and ``report``."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import (DEFAULT_REPEATS, ENGINES_HELP, CLIError, add_budget_options, add_engine_options, add_engines,
                     add_parents, add_quiet, add_target_option, budgets, count, default_engines, engine_list,
                     engine_settings, load_scenario, out_dir, positive, scenario_list, targets)

# bench's scenarios when none is given
DEFAULT_BENCH_SCENARIOS = ("paper_robot", "paper_disk")

__all__ = ["add_commands"]


def cmd_compare(args) -> int:
    from ..harness import capabilities
    from ..harness.compare import run_compare, text_table, to_doc, write_compare

    out = out_dir(args.out, args)
    sc = load_scenario(args)
    if args.engines and args.engines.strip() != "all":  # named engines must run the scenario: refused
        names = engine_list(args.engines, [])           # before the reference runs
        capabilities.preflight(sc, names)
    else:  # the default set (common.default_engines); the others are named once
        names = default_engines(sc, args.quiet)
    sets = engine_settings(args, names)
    tg = targets(args)
    with budgets(args):
        cmp = run_compare(sc, names, sample=args.sample, settings=sets, repeats=args.repeats, quiet=args.quiet)
    cmp.command = ["gyrowheel"] + sys.argv[1:]
    cmp.targets = tg
    out = write_compare(cmp, out)
    print(text_table(to_doc(cmp)))
    from ..harness import verdict

    print("verdicts (accurate: against the model's accuracy targets; unchanged: against the recorded measurement):")
    for line in verdict.lines(cmp.verdicts()):
        print("  " + line)
    print(f"results: {out}/compare.md, compare.csv, compare.json, trajectories/, plots/")
    return 0


def cmd_bench(args) -> int:
    from .. import engines
    from ..harness.bench import load_rows, run_bench, summary_markdown, wide
    from ..harness.plots import work_precision_plots
    from ..output import write_file as write_atomic

    scen = scenario_list(args.scenario, DEFAULT_BENCH_SCENARIOS)
    # every scenario against the validated ranges before anything runs
    loaded = {name: load_scenario(args, name) for name in scen}
    named = bool(args.engines) and args.engines.strip() != "all"
    # each scenario's engines: the named ones, or its default set (common.default_engines)
    per = {name: (engine_list(args.engines, []) if named else default_engines(sc, args.quiet))
           for name, sc in loaded.items()}
    names = list(dict.fromkeys(n for ns in per.values() for n in ns))
    sets = engine_settings(args, names)
    for e, st in sets.items():
        knob = engines.spec(e).knob
        if knob in st:
            raise CLIError(f"--set {e}.{knob}: {knob} is {e}'s accuracy knob, which bench sweeps; it cannot be "
                           "swept and held fixed at once")
    out_dir(args.out, args)
    counts = {"configurations": 0, "run": 0, "skipped_done": 0, "failed": 0}
    with budgets(args):
        for name in scen:
            if not per[name]:
                continue
            c = run_bench(args.out, [name], per[name], duration=args.duration, repeats=args.repeats,
                          sample=args.sample, quiet=args.quiet, fixed={e: st for e, st in sets.items() if e in per[name]},
                          parents=args.parents)
            for k in counts:
                counts[k] += c.get(k, 0)
    rec = wide(load_rows(Path(args.out) / "bench.csv"))
    work_precision_plots(rec, Path(args.out) / "plots")
    write_atomic(Path(args.out) / "bench_summary.md", summary_markdown(rec))
    print(summary_markdown(rec))
    print(f"configurations: {counts['configurations']}, run now: {counts['run']}, already done: "
          f"{counts['skipped_done']}, failed: {counts['failed']}; results: {args.out}/bench.csv")
    return 0


def cmd_report(args) -> int:
    from ..harness.report import write_report

    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    p = write_report(args.results, out_dir(args.out, args), targets=targets(args), progress=progress)
    print(p)
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("compare", help="run several engines on one scenario against the Kane reference",
                       description="Run engines side by side on a scenario, print and store the comparison "
                       "(CSV, Markdown, JSON with provenance, trajectories) and draw overlay plots.")
    add_engine_options(p)
    add_engines(p)
    p.add_argument("--sample", type=positive("--sample"), default=1e-3, help="sample interval, s (default 0.001)")
    p.add_argument("--repeats", type=count("--repeats"), default=DEFAULT_REPEATS,
                   help=f"timed repeats per engine (default {DEFAULT_REPEATS})")
    add_budget_options(p)
    p.add_argument("--out", required=True, help="output directory (made if missing; its parent must exist, or "
                   "--parents); files of an earlier compare there are replaced, stale ones removed")
    add_quiet(p)
    add_target_option(p)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("bench", help="work-precision sweeps of each engine's accuracy knob",
                       description="Sweep each engine's accuracy knob against the reference; append to (or "
                       "resume) OUT/bench.csv and draw work-precision and convergence plots.")
    p.add_argument("--scenario", "--scenarios", dest="scenario", action="append", metavar="NAMES",
                   help="built-in names or .toml files, repeatable and/or comma-separated (default "
                   f"{','.join(DEFAULT_BENCH_SCENARIOS)}); --scenarios is the same option (its earlier spelling)")
    add_engines(p, f"for each scenario, {ENGINES_HELP} (the default)")
    p.add_argument("--duration", type=positive("--duration"), default=3.0, help="simulated time per run, s (default 3)")
    p.add_argument("--repeats", type=count("--repeats"), default=DEFAULT_REPEATS,
                   help=f"timed repeats per setting (default {DEFAULT_REPEATS})")
    p.add_argument("--sample", type=positive("--sample"), default=1e-3, help="sample interval, s")
    p.add_argument("--set", action="append", metavar="[ENGINE.]KEY=VALUE",
                   help="a setting held fixed in every run of the sweep (repeatable)")
    add_budget_options(p)
    p.add_argument("--out", required=True, help="output directory (bench.csv is appended to)")
    add_quiet(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("report", help="regenerate plots and a Markdown report from stored results",
                       description="Read every stored result under RESULTS (searched recursively) and write "
                       "report.md and report.html with every validation plot, without simulating: compare.json "
                       "with its trajectories/ (gyrowheel compare, demo), bench.csv with bench_provenance.jsonl "
                       "(gyrowheel bench), sweep.json with its sweep.csv (gyrowheel sweep: the atlas' error maps), "
                       "modes.json with modes.png (gyrowheel modes: eigenvalues and stability boundaries), and "
                       "trajectory CSVs of no comparison (gyrowheel simulate).")
    p.add_argument("results", help="directory with results of compare, bench, sweep, modes and/or simulate")
    p.add_argument("--out", required=True, help="output directory (made if missing; its parent must exist, or "
                   "--parents)")
    add_parents(p, "the output folder's")
    add_quiet(p, "report prints only the report's path (and warnings about damaged results)")
    add_target_option(p)
    p.set_defaults(func=cmd_report)
