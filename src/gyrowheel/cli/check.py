"""``gyrowheel check``: the tolerance suite on the engines installed here (docs/engine_versions.md)."""

from __future__ import annotations

import json
import sys

from .common import (CLIError, add_budget_options, add_quiet, add_target_option, budgets, engine_list, out_file,
                     targets)

__all__ = ["add_commands"]


def cmd_check(args) -> int:
    from ..harness import check
    from ..trajectory import _jsonable, write_atomic

    if args.table:
        try:
            reports = [check.read_report(p) for p in args.table]
        except (OSError, ValueError) as e:
            raise CLIError(f"--table: {e}") from None
        names = list(dict.fromkeys(c["engine"] for r in reports for c in r["cases"]))
        print(check.versions_summary(reports, names))
        for n in names:
            print(f"\n### {n}\n")
            print(check.versions_table(reports, n))
        return 0
    from .. import engines

    names = engine_list(args.engines, None) if args.engines else None
    try:
        files = check.case_files(args.cases)
        cases = check.load_cases(files)
    except ValueError as e:
        raise CLIError(str(e)) from None
    out = out_file(args.out, args) if args.out else None
    wanted = names or list(dict.fromkeys(c["engine"] for c in cases))
    print("installed:")
    for n, v in check.installed_versions([n for n in wanted if n in engines.ENGINES]).items():
        print(f"  {n:10s} {', '.join(f'{d} {ver}' for d, ver in v.items()) if v else 'not installed'}")
    progress = None if args.quiet else (lambda line: print(line, flush=True))
    with budgets(args):  # --max-wall, --max-steps, --max-samples for every run of every case
        report = check.run_check(files, names, progress=progress, targets=targets(args))
    if args.quiet:
        for c in report["cases"]:
            print(check.case_line(c))
    print(check.summary_line(report))
    if out is not None:
        print(write_atomic(out, json.dumps(_jsonable(report), indent=1) + "\n", parents=args.parents))
    missing = report["counts"]["missing"]
    if check.failed(report):
        return 1
    inaccurate = report["counts"]["accurate"]["no"]
    if inaccurate and args.require_accurate:
        print(f"gyrowheel: {inaccurate} case(s) miss their accuracy targets (--require-accurate)", file=sys.stderr)
        return 1
    if missing and args.require_all:
        print(f"gyrowheel: {missing} case(s) need an engine that is not installed (--require-all)", file=sys.stderr)
        return 1
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("check", help="run the tolerance suite (every model's cases/cross_validation*.toml) on the installed engines",
                       description="Run every case of each model's cases/cross_validation*.toml against the Kane reference on the "
                       "engines installed in this environment, print the installed versions and each case's measured "
                       "values against its tolerances (unchanged) and its accuracy targets (accurate); exit 1 when a "
                       "case fails. Installs nothing: to test another "
                       "engine version, install it in a venv and run this there (docs/engine_versions.md).")
    p.add_argument("--cases", action="append", metavar="PATH", help="a case file or a folder of "
                   "cross_validation*.toml (repeatable; default: the checkout's tests/)")
    p.add_argument("--engines", help="only these engines' cases, comma-separated")
    p.add_argument("--out", help="also write the results (with versions and provenance) as JSON (its folder must "
                   "exist, or --parents)")
    p.add_argument("--require-all", action="store_true", help="a case whose engine is not installed fails")
    p.add_argument("--require-accurate", action="store_true", help="a case whose run misses an accuracy target "
                   "fails too (by default the exit status is the unchanged verdict, the regression check)")
    add_target_option(p)
    p.add_argument("--table", nargs="+", metavar="JSON", help="print a Markdown table of stored --out results "
                   "side by side (one column per file) and run nothing")
    add_budget_options(p, force=False)  # --max-wall, --max-steps, --max-samples, --parents
    add_quiet(p, "check prints no line per case while running, and every case's line at the end")
    p.set_defaults(func=cmd_check)
