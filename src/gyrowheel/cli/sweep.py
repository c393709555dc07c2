"""``gyrowheel sweep``: a grid of scenario keys times engines on Dask, into OUT/sweep.csv."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import (CLIError, add_budget_options, add_engine_options, add_engines, add_quiet, count,
                     default_engines, engine_list, engine_settings, load_scenario, positive)

__all__ = ["add_commands"]


def _scheduler(text):
    if text is None:
        return None
    if not text.startswith(("tcp://", "tls://", "inproc://")) or text.count(":") < 2:
        raise CLIError(f"--scheduler: expected tcp://HOST:PORT, got {text!r}")
    return text


def _workers(s):
    import argparse

    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers: expected a whole number, got {s!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"--workers: must be 0 (this process) or more, got {s!r}")
    return v


def cmd_sweep(args) -> int:
    from ..harness.cluster import TaskError
    from ..harness.sweep import parse_grid, run_sweep

    sc = load_scenario(args)  # the base scenario against the validated ranges, as simulate does
    if args.engines and args.engines.strip() != "all":
        names = engine_list(args.engines, [])
    else:  # the default set of compare and bench (common.default_engines)
        names = default_engines(sc, args.quiet)
    sets = engine_settings(args, names)
    axes = [parse_grid(g) for g in args.grid]
    scheduler = _scheduler(args.scheduler)
    if args.workers is not None and args.scheduler is not None:
        raise CLIError("--workers: the workers of --scheduler are that cluster's; give one or the other")
    try:
        res = run_sweep(sc, axes, names, args.out, settings=sets, close_later=True, duration=args.duration, sample=args.sample,
                        force=args.force, max_wall_s=args.max_wall, max_steps=args.max_steps, parents=args.parents,
                        warn=lambda m: print(f"gyrowheel: warning: {m}", file=sys.stderr),
                        probe_rad=args.probe, scheduler=scheduler, workers=args.workers,
                        batch=args.batch, batched=not args.one_by_one, quiet=args.quiet, command=["gyrowheel"] + sys.argv[1:])
    except KeyboardInterrupt as e:
        from .common import Terminated

        term = isinstance(e, Terminated)
        print(f"gyrowheel sweep: {'terminated (SIGTERM)' if term else 'interrupted'}; finished rows are kept in "
              f"{Path(args.out) / 'sweep.csv'}, run the same command again to do the rest", file=sys.stderr)
        return 143 if term else 130
    except TaskError as e:
        print(f"gyrowheel sweep: {e}", file=sys.stderr)
        return 1
    except OSError as e:  # the scheduler cannot be reached (a refused connection, a time-out)
        if scheduler is None:
            raise
        print(f"gyrowheel sweep: --scheduler {scheduler}: {type(e).__name__}: {e}".splitlines()[0], file=sys.stderr)
        return 1
    rows = res["rows"]
    ok = sum(1 for r in rows if r.get("status") == "ok")
    print(f"sweep: {len(rows)} rows ({ok} ok, {len(rows) - ok} missing or failed) over {len(res['columns'])} grid "
          f"column(s) {', '.join(res['columns'])}; {res['wall_s']:.1f} s; results: {args.out}/sweep.csv, sweep.json")
    if not args.no_plots:
        from ..harness.sweep_plots import heatmaps

        pngs = heatmaps(Path(args.out) / "sweep.csv", Path(args.out) / "plots")
        if pngs:
            print(f"heatmaps: {len(pngs)} in {args.out}/plots/")
    from ..harness.cluster import wait_closed

    wait_closed()  # the local cluster, closing while the heatmaps were drawn
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("sweep", help="a grid of scenario keys x engines, on Dask, into a tidy CSV",
                       description="Run every engine at every point of a grid over scenario keys (and engine "
                       "settings) against the Kane reference, with the reference's own conditioning beside "
                       "each error; rows are appended to OUT/sweep.csv as they finish (a rerun does only what "
                       "is missing). Runs on an embedded local Dask cluster (one worker per core) or on "
                       "--scheduler. One OUT holds one horizon: a rerun with another --duration into the same "
                       "OUT is refused (unless duration is a grid axis of both). docs/atlas.md, docs/cli.md.")
    add_engine_options(p)
    p.add_argument("--grid", action="append", required=True, metavar="KEY=START:STOP:N|KEY=V1,V2,...",
                   help="a grid axis (repeatable): a dotted scenario key (initial.u3, initial.q2_deg, params.Rw, "
                   "events.fall_angle_deg, inputs.T2, duration) or ENGINE.SETTING")
    add_engines(p)
    p.add_argument("--sample", type=positive("--sample"), default=1e-3, help="sample interval, s (default 0.001)")
    p.add_argument("--probe", type=positive("--probe"), default=1e-7,
                   help="initial lean perturbation of the conditioning run, rad (default 1e-7; docs/atlas.md)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=_workers, help="local cluster size (default: one per core; 0: in this process)")
    p.add_argument("--batch", type=count("--batch"), help="tasks per Dask task (default: automatic; with an "
                   "engine that steps many scenarios at once, its batch_worlds grid points a call)")
    p.add_argument("--one-by-one", action="store_true",
                   help="run every grid point on its own, also for engines that step many at once (the same rows; "
                   "docs/cli.md 'Batched engines')")
    p.add_argument("--out", required=True, help="output directory (sweep.csv is appended to)")
    p.add_argument("--no-plots", action="store_true", help="do not draw the heatmaps")
    add_budget_options(p)  # --max-wall (each run), --force (outside the validated ranges), --parents
    add_quiet(p)
    p.set_defaults(func=cmd_sweep)
