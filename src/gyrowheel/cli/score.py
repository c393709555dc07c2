"""``gyrowheel score`` (a trajectory from any program against the reference) and ``gyrowheel advise``
(which engine and settings meet my accuracy targets, from the work-precision bench)."""

from __future__ import annotations

import json
import sys

from .common import CLIError, add_target_option, engine_list, out_dir, targets

__all__ = ["add_commands"]


def cmd_score(args) -> int:
    from ..harness.score import ScoreError, parse_columns, score, write_score
    from ..harness.verdict import lines

    try:
        cols = parse_columns(args.columns)
    except ScoreError as e:
        raise CLIError(str(e)) from None
    out = out_dir(args.out, args)
    try:
        s = score(args.file, args.scenario, columns=cols, targets=targets(args))
    except ScoreError as e:
        raise CLIError(str(e)) from None
    path = write_score(s, out, parents=args.parents)
    print(f"{s.source} as {s.scenario} ({s.model}) over {s.horizon_s:g} s; columns "
          + ", ".join(f"{k}<-{v}" for k, v in s.columns.items()))
    for k in sorted(k for k in s.metrics if k.startswith("err_") and k.endswith("_max")):
        print(f"  {k:24s} {s.metrics[k]:.3g}")
    for k in ("drift_max_rel", "slip_max"):
        if k in s.metrics:
            print(f"  {k:24s} {s.metrics[k]:.3g}")
    if s.missing:
        print("  not computed: " + "; ".join(f"{k} needs {', '.join(c)}" for k, c in sorted(s.missing.items())
                                            if k.endswith("_max") or k == "drift_max_rel"))
    print("verdicts: " + lines([s.verdict])[0].split(None, 1)[1])
    print(f"results: {path}, {path.with_name('score.md')}")
    return 0


def cmd_advise(args) -> int:
    from ..harness.advise import advise, lines

    names = engine_list(args.engines, None) if args.engines else None
    advice, tg = advise(args.scenario, targets(args), names, bench_dir=args.bench, run=args.run,
                        repeats=args.repeats, quiet=args.quiet)
    for line in lines(advice, tg):
        print(line)
    if args.out:
        from ..output import write_file

        o = out_dir(args.out, args)
        doc = {"kind": "gyrowheel-advise", "scenario": args.scenario, "targets": tg.values, "targets_source": tg.source,
               "advice": [a.as_dict() for a in advice]}
        print(write_file(o / "advise.json", json.dumps(doc, indent=1, sort_keys=True) + "\n"))
    return 0 if any(a.outcome == "meets" for a in advice) else 1


def add_commands(sub) -> None:
    p = sub.add_parser("score", help="score a trajectory from any program (CSV, NPZ, Parquet) against the reference",
                       description="Read a plain CSV (header row), NPZ or Parquet table from any program, align it "
                       "to the reference in time, compute every metric its columns allow (and say which column "
                       "each missing one needs) and both verdicts; write score.json, score.md and an overlay "
                       "plot into --out.")
    p.add_argument("file", help="the table: .csv (a header row), .npz (one array per column) or .parquet")
    p.add_argument("--scenario", required=True, help="the scenario the table is a run of (a built-in name or a TOML file)")
    p.add_argument("--columns", help="MODEL_NAME=TABLE_COLUMN,... (e.g. t=time,q2=lean); default: the model's names")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--parents", action="store_true", help="create the output folder's missing parents")
    add_target_option(p)
    p.set_defaults(func=cmd_score)

    p = sub.add_parser("advise", help="which engine and settings meet my accuracy targets, from the bench",
                       description="From the work-precision bench (BENCH/bench.csv), per engine the cheapest "
                       "settings whose every error meets every target (the model's targets.toml, --target over "
                       "it), with their cost; or 'cannot at any tried setting' with the closest. Exit 0 when some "
                       "engine meets them, 1 otherwise.")
    p.add_argument("--scenario", required=True, help="a built-in name or a TOML file")
    p.add_argument("--engines", help="comma-separated (default: every engine that runs the scenario)")
    p.add_argument("--bench", default="out/bench", help="the bench folder (its bench.csv; default out/bench)")
    p.add_argument("--run", action="store_true", help="run the engines' sweeps the bench lacks first (into --bench)")
    p.add_argument("--repeats", type=int, default=1, help="timed repeats per setting when --run sweeps (default 1)")
    p.add_argument("--out", help="also write advise.json here")
    p.add_argument("--parents", action="store_true", help="create the output folder's missing parents")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    add_target_option(p)
    p.set_defaults(func=cmd_advise)
