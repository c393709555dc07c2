"""``gyrowheel compare``, ``bench`` and ``report``."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_commands", "parse_engine_sets", "DEMO"]


def parse_engine_sets(items) -> dict:
    """``--set ENGINE.KEY=VALUE`` (repeatable) -> {engine: {key: value}}."""
    from ..cli import CLIError, _parse_value

    out = {}
    for kv in items or []:
        if "=" not in kv or "." not in kv.split("=", 1)[0]:
            raise CLIError(f"--set {kv!r}: expected ENGINE.KEY=VALUE, e.g. mujoco.dt=0.0005")
        k, v = kv.split("=", 1)
        engine, key = k.split(".", 1)
        out.setdefault(engine.strip(), {})[key.strip()] = _parse_value(v.strip())
    return out


def _engines_arg(s: str | None, default):
    from .. import engines as eng

    if not s:
        return list(default)
    names = [x.strip() for x in s.split(",") if x.strip()]
    for n in names:
        if n not in eng.ENGINES:
            raise ValueError(f"unknown engine {n!r}; known: {', '.join(eng.ENGINES)}")
    return names


def cmd_compare(args) -> int:
    from .. import scenarios
    from .compare import DEFAULT_ENGINES, run_compare, text_table, to_doc, write_compare

    sc = scenarios.load(args.scenario)
    names = _engines_arg(args.engines, DEFAULT_ENGINES)
    sets = parse_engine_sets(args.set)
    unknown = [e for e in sets if e not in names]
    if unknown:
        raise ValueError(f"--set {unknown[0]}.*: engine {unknown[0]!r} is not in --engines")
    cmp = run_compare(sc, names, duration=args.duration, sample=args.sample, settings=sets,
                      repeats=args.repeats, quiet=args.quiet)
    cmp.command = ["gyrowheel"] + sys.argv[1:]
    out = write_compare(cmp, args.out)
    print(text_table(to_doc(cmp)))
    print(f"results: {out}/compare.md, compare.csv, compare.json, trajectories/, plots/")
    return 0


def cmd_bench(args) -> int:
    from .bench import SWEEPS, load_rows, run_bench, summary_markdown, wide
    from .plots import work_precision_plots

    names = _engines_arg(args.engines, SWEEPS)
    scen = [x.strip() for x in args.scenarios.split(",") if x.strip()]
    counts = run_bench(args.out, scen, names, duration=args.duration, repeats=args.repeats,
                       sample=args.sample, quiet=args.quiet)
    rec = wide(load_rows(Path(args.out) / "bench.csv"))
    work_precision_plots(rec, Path(args.out) / "plots")
    (Path(args.out) / "bench_summary.md").write_text(summary_markdown(rec))
    print(summary_markdown(rec))
    print(f"configurations: {counts['configurations']}, run now: {counts['run']}, already done: "
          f"{counts['skipped_done']}, failed: {counts['failed']}; results: {args.out}/bench.csv")
    if counts.get("interrupted"):
        print("interrupted: finished rows are kept; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


def cmd_report(args) -> int:
    from .report import write_report

    p = write_report(args.results, args.out)
    print(p)
    return 0


DEMO = {"scenario": "paper_robot", "duration": 3.0}


def add_commands(sub, add_engine_options) -> None:
    p = sub.add_parser("compare", help="run several engines on one scenario against the Kane reference",
                       description="Run engines side by side on a scenario, print and store the comparison "
                       "(CSV, Markdown, JSON with provenance, trajectories) and draw overlay plots.")
    p.add_argument("--scenario", required=True, help="built-in name or .toml file")
    p.add_argument("--engines", help="comma-separated (default: kane,mujoco,pybullet,pinocchio,exudyn)")
    p.add_argument("--duration", type=float, help="override the scenario's duration, s")
    p.add_argument("--sample", type=float, default=1e-3, help="sample interval, s (default 0.001)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats per engine (default 3)")
    p.add_argument("--set", action="append", metavar="ENGINE.KEY=VALUE",
                   help="an engine setting, e.g. mujoco.dt=0.0005 (repeatable)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("bench", help="work-precision sweeps of each engine's accuracy knob",
                       description="Sweep each engine's accuracy knob against the reference; append to (or "
                       "resume) OUT/bench.csv and draw work-precision and convergence plots.")
    p.add_argument("--scenarios", default="paper_robot,paper_disk", help="comma-separated (default paper_robot,paper_disk)")
    p.add_argument("--engines", help="comma-separated (default: all)")
    p.add_argument("--duration", type=float, default=3.0, help="simulated time per run, s (default 3)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats per setting (default 3)")
    p.add_argument("--sample", type=float, default=1e-3, help="sample interval, s")
    p.add_argument("--out", required=True, help="output directory (bench.csv is appended to)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("report", help="regenerate plots and a Markdown report from stored results",
                       description="Read compare.json and bench.csv files under RESULTS and write a report "
                       "with every validation plot, without simulating.")
    p.add_argument("results", help="directory with results of compare and/or bench")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_report)
