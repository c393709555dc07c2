"""``gyrowheel compare``, ``bench`` and ``report``."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import (CLIError, add_budget_options, add_engine_options, budgets, count, engine_list,
                     engine_settings, load_scenario, out_dir, positive)

__all__ = ["add_commands"]


def cmd_compare(args) -> int:
    from .. import engines
    from ..harness import capabilities
    from ..harness.compare import run_compare, text_table, to_doc, write_compare

    out = out_dir(args.out, args)
    sc = load_scenario(args)
    names = engine_list(args.engines, engines.names())
    if args.engines:  # named engines must run the scenario: refused before the reference runs
        capabilities.preflight(sc, names)
    else:  # every engine that runs it; the others are named once
        skipped = [n for n in names if n not in capabilities.supporting(sc)]
        names = [n for n in names if n not in skipped]
        if skipped and not args.quiet:
            print(f"not run (the scenario needs features they lack; docs/capabilities.md): {', '.join(skipped)}",
                  file=sys.stderr)
    sets = engine_settings(args, names)
    with budgets(args):
        cmp = run_compare(sc, names, sample=args.sample, settings=sets, repeats=args.repeats, quiet=args.quiet)
    cmp.command = ["gyrowheel"] + sys.argv[1:]
    out = write_compare(cmp, out)
    print(text_table(to_doc(cmp)))
    print(f"results: {out}/compare.md, compare.csv, compare.json, trajectories/, plots/")
    return 0


def cmd_bench(args) -> int:
    from .. import engines
    from ..harness.bench import load_rows, run_bench, summary_markdown, wide
    from ..harness.plots import work_precision_plots
    from ..output import write_file as write_atomic

    names = engine_list(args.engines, engines.names())
    sets = engine_settings(args, names)
    for e, st in sets.items():
        knob = engines.spec(e).knob
        if knob in st:
            raise CLIError(f"--set {e}.{knob}: {knob} is {e}'s accuracy knob, which bench sweeps; it cannot be "
                           "swept and held fixed at once")
    scen = [x.strip() for x in args.scenarios.split(",") if x.strip()]
    for name in scen:  # every scenario against the validated ranges before anything runs
        load_scenario(args, name)
    out_dir(args.out, args)
    with budgets(args):
        counts = run_bench(args.out, scen, names, duration=args.duration, repeats=args.repeats,
                           sample=args.sample, quiet=args.quiet, fixed=sets)
    rec = wide(load_rows(Path(args.out) / "bench.csv"))
    work_precision_plots(rec, Path(args.out) / "plots")
    write_atomic(Path(args.out) / "bench_summary.md", summary_markdown(rec))
    print(summary_markdown(rec))
    print(f"configurations: {counts['configurations']}, run now: {counts['run']}, already done: "
          f"{counts['skipped_done']}, failed: {counts['failed']}; results: {args.out}/bench.csv")
    return 0


def cmd_report(args) -> int:
    from ..harness.report import write_report

    p = write_report(args.results, out_dir(args.out, args))
    print(p)
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("compare", help="run several engines on one scenario against the Kane reference",
                       description="Run engines side by side on a scenario, print and store the comparison "
                       "(CSV, Markdown, JSON with provenance, trajectories) and draw overlay plots.")
    add_engine_options(p)
    p.add_argument("--engines", help="comma-separated (default: every engine)")
    p.add_argument("--sample", type=positive("--sample"), default=1e-3, help="sample interval, s (default 0.001)")
    p.add_argument("--repeats", type=count("--repeats"), default=3, help="timed repeats per engine (default 3)")
    add_budget_options(p)
    p.add_argument("--out", required=True, help="output directory (made if missing; its parent must exist, or "
                   "--parents); files of an earlier compare there are replaced, stale ones removed")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("bench", help="work-precision sweeps of each engine's accuracy knob",
                       description="Sweep each engine's accuracy knob against the reference; append to (or "
                       "resume) OUT/bench.csv and draw work-precision and convergence plots.")
    p.add_argument("--scenarios", default="paper_robot,paper_disk", help="comma-separated (default paper_robot,paper_disk)")
    p.add_argument("--engines", help="comma-separated (default: all)")
    p.add_argument("--duration", type=positive("--duration"), default=3.0, help="simulated time per run, s (default 3)")
    p.add_argument("--repeats", type=count("--repeats"), default=3, help="timed repeats per setting (default 3)")
    p.add_argument("--sample", type=positive("--sample"), default=1e-3, help="sample interval, s")
    p.add_argument("--set", action="append", metavar="[ENGINE.]KEY=VALUE",
                   help="a setting held fixed in every run of the sweep (repeatable)")
    add_budget_options(p)
    p.add_argument("--out", required=True, help="output directory (bench.csv is appended to)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("report", help="regenerate plots and a Markdown report from stored results",
                       description="Read compare.json and bench.csv files under RESULTS and write a report "
                       "with every validation plot, without simulating.")
    p.add_argument("results", help="directory with results of compare and/or bench")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--parents", action="store_true", help="create the output folder's missing parents")
    p.set_defaults(func=cmd_report)
