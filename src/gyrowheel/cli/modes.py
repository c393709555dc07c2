"""``gyrowheel modes``: the reference's eigenvalues about a steady motion, swept over one
scenario key, and each engine's modes measured from small-perturbation runs (docs/modes.md)."""

from __future__ import annotations

import sys

from .common import (ENGINES_HELP, CLIError, add_force, add_parents, add_quiet, add_scenario, default_engines,
                     engine_list, engine_settings, load_scenario, out_dir, positive)

__all__ = ["add_commands"]


def cmd_modes(args) -> int:
    from .. import engines
    from ..harness.modes import parse_sweep, run_modes, write_modes

    if len(args.grid) > 1:
        raise CLIError(f"--grid: modes sweeps one scenario key; got {len(args.grid)} ({', '.join(args.grid)})")
    out_dir(args.out, args)  # its parent must exist (or --parents), before anything runs
    sc = load_scenario(args)  # the validated ranges (or --force), as every command that runs a scenario
    try:
        key, values = parse_sweep(args.grid[0])
    except ValueError as e:
        raise CLIError(str(e).replace("--sweep", "--grid")) from None
    if args.engines and args.engines.strip() == "all":
        # the default set of compare, sweep and bench (every engine that builds the model)
        names = default_engines(sc, args.quiet)
    else:
        names = engine_list(args.engines, []) if args.engines else []
    for n in names:
        ok, why = engines.is_available(n)
        if not ok:
            raise engines.EngineUnavailable(why)
    sets = engine_settings(args, names) if names else {}
    from pathlib import Path

    res = run_modes(sc, args.about, key, values, names, amplitude_deg=args.amplitude, settings=sets,
                    quiet=args.quiet, out_csv=Path(args.out) / "engine_runs.csv" if names else None,
                    scheduler=args.scheduler, workers=args.workers)
    out = write_modes(res, args.out, ["gyrowheel"] + sys.argv[1:], parents=args.parents)
    for b in res["boundaries"]:
        print(f"reference boundary: {key} = {b['value']:.12g} (unstable {b['unstable_side']})")
    if not res["boundaries"]:
        print(f"reference: no stability boundary in {key} = {values[0]:g} .. {values[-1]:g}")
    for e, s in res["engines"].items():
        if "eig_abs_error_max" in s:  # every mode measured (the bicycle): errors per mode, boundaries in m/s
            worst = ", ".join(f"{nm} {x:.2g}" for nm, x in sorted(s["eig_abs_error_max"].items()))
            bs = ", ".join((f"{x['name']} {x['refined']:.9g} ({x['refined_abs_error']:+.2g}, by root finding)"
                            if x.get("refined") == x.get("refined") and "refined" in x else
                            f"{x['name']} {x['engine']:.6g} ({x['abs_error']:+.2g}; the grid alone "
                            f"{x['interpolation_abs_error']:+.2g})") for x in s["boundaries"] if x["engine"] == x["engine"])
            print(f"{e:10s} |eigenvalue error| max (1/s): {worst}; halving the amplitude changes them by at most "
                  f"{s['amplitude_eig_change_max']:.2g} 1/s" + (f"; boundaries {bs}" if bs else ""))
            continue
        bs = ", ".join(f"{x['engine']:.6g} ({100 * x['rel_error']:+.3g} %)" for x in s["boundaries"]
                       if x["engine"] == x["engine"])
        print(f"{e:10s} nutation frequency error max {100 * s['freq_rel_error_max']:.3g} % over "
              f"{s['n_oscillatory_compared']} points; |growth rate| max {s['growth_rate_max_abs']:.3g} 1/s; "
              f"halving the amplitude changes the frequency by at most {100 * s['amplitude_freq_change_max']:.2g} %"
              + (f"; boundaries {bs}" if bs else ""))
    print(f"results: {out}/modes.csv, modes.json, modes.png")
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("modes", help="eigenvalues of the reference about a steady motion, swept; engine spectra",
                       description="Linearise the reference exactly about a steady motion (upright: straight "
                       "rolling at the scenario's u3; steady: the steady turn at its lean), sweep one numeric "
                       "scenario key, locate the stability boundaries, and (with --engines) fit each engine's "
                       "modes from small-perturbation runs. Writes OUT/modes.csv, modes.json, modes.png.")
    add_scenario(p)
    p.add_argument("--about", choices=("upright", "steady"), default="steady",
                   help="the motion linearised about (default steady)")
    p.add_argument("--grid", "--sweep", dest="grid", action="append", required=True, metavar="KEY=START:STOP:NUM",
                   help="the swept scenario key and its values, e.g. initial.u3=0:20:41 or params.Rw=0.1,0.2 "
                   "(one axis; the grammar of sweep's --grid); --sweep is the same option (its earlier spelling)")
    p.add_argument("--engines", metavar="NAMES", help="comma-separated engines to measure, or all (every engine "
                   f"that builds the model): {ENGINES_HELP}; default: none, the reference's eigenvalues only (the "
                   "measured modes take two runs per engine and swept value; the bicycle's sixteen, its monodromy)")
    p.add_argument("--amplitude", type=positive("--amplitude", 10.0, "a small perturbation: the modes are linear"),
                   default=None,
                   help="amplitude of the perturbation, deg (a second run uses half; default: the robot's lean "
                        "0.2, the bicycle's 0.01 on each of roll, steer and their rates; docs/modes.md)")
    p.add_argument("--set", action="append", metavar="[ENGINE.]KEY=VALUE", help="an engine setting (repeatable)")
    p.add_argument("--workers", type=int, default=None,
                   help="engine runs in parallel: Dask worker processes (default one per core; 0: in this process)")
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--out", required=True, help="output directory (made if missing; its parent must exist, or "
                   "--parents; OUT/engine_runs.csv keeps finished runs: a rerun resumes)")
    add_parents(p, "--out's")
    add_force(p)
    add_quiet(p)
    p.set_defaults(func=cmd_modes)
