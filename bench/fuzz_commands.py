"""The long fuzz profile of every command, the API and signals, counted (issue 17).

    .venv/bin/python bench/fuzz_commands.py [--cases 60] [--api 150] [--signals 12] [--seed 20261219]
                                            [--commands simulate,compare] [--no-defects] [--hang 45]

The generators are tests/test_fuzz_commands.py's (valid, mutated, odd-path and junk argument
lists; damaged real results for report, plot, animate and check; API calls with numpy scalars,
wrong types, NaN, huge values; SIGINT/SIGTERM at a random moment), here with the inputs of the
known defects kept in (``--no-defects`` leaves them out, as the CI profile does). Every CLI case
runs in a forked child of this process (``gyrowheel.cli.main`` in-process, killed past ``--hang``
seconds) and is classified: ``exit0``, ``exit1``, ``exit2`` (the promised ends) or a failure:
``traceback``, ``hang``, ``outside-write``, ``deletion``, ``interrupted-recorded``, ``partial``
(a half-written or temporary file, or a refusal that wrote), ``not-one-line`` (an error of more
than one line), ``other``. A signal case starts the real ``gyrowheel`` process, signals it
0-``T`` s after its start (the start-up window included), reruns it to completion and compares
the rows with an uninterrupted run's: ``exit130`` / ``exit143`` / ``exit0`` (it had finished)
or a failure, ``signal-lost`` (exit 0 although the signal came well before the end).

Writes bench/results/fuzz_commands_<date>.json: counts per command, family and outcome, every
failure with its arguments and the known defect it matches, and the provenance.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from hypothesis import HealthCheck, Phase, given, seed, settings, strategies as st  # noqa: E402

import test_fuzz_commands as fc  # noqa: E402
from gyrowheel import engines  # noqa: E402
from gyrowheel.provenance import provenance  # noqa: E402
from gyrowheel.trajectory import write_atomic  # noqa: E402

# the defects of docs/reliability.md section 6, by the signature of a failure
DEFECTS = [
    ("D1 name too long", lambda c, o, m, a: "File name too long" in m or "ENAMETOOLONG" in m),
    ("D2 --out below a file", lambda c, o, m, a: "NotADirectoryError" in m),
    ("D3 check --table FIFO hangs", lambda c, o, m, a: c == "check" and o == "hang"),
    ("D4 check --table report of another shape", lambda c, o, m, a: c == "check" and o == "traceback"
     and "cli/check.py" in m),
    ("D5 sweep --out dangling symlink", lambda c, o, m, a: c == "sweep" and "FileNotFoundError" in m
     and "output.py" in m),
    ("D6 animate extreme values", lambda c, o, m, a: c == "animate" and o in ("traceback", "not-one-line")),
    ("D7 modes unchecked values", lambda c, o, m, a: c == "modes" and o == "traceback"
     and ("OverflowError" in m or "TaskError" in m)),
    ("D11 sweep huge grid", lambda c, o, m, a: c == "sweep" and o in ("hang", "traceback")
     and any(isinstance(x, str) and "1000000000" in x for x in a)),
    ("D8 MemoryError on a huge sample grid", lambda c, o, m, a: "MemoryError" in m),
    ("D9 report refusal leaves its --out", lambda c, o, m, a: c == "report" and o == "partial"
     and ".gyrowheel-manifest.json" in m),
    ("D10 kane tiny step never returns", lambda c, o, m, a: o == "hang"
     and any(isinstance(x, str) and re.match(r"kane\.(h|max_step|rtol|atol)=1e-(20|300)", x) for x in a)),
    ("D14 API: OverflowError for a huge int", lambda c, o, m, a: c == "api" and "OverflowError" in m),
    ("D16 API: no hard ranges", lambda c, o, m, a: c == "api" and (o == "hang" or "ZeroDivisionError" in m)),
]


HEAVY = ("compare", "bench", "report", "plot")


def defect_of(cmd, outcome, message, argv) -> str:
    for name, match in DEFECTS:
        try:
            if match(cmd, outcome, message, argv):
                return name
        except Exception:  # noqa: BLE001 - a signature that does not apply
            continue
    return "new"


def _count(d: dict, *keys):
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = d.get(keys[-1], 0) + 1


def run_command(cmd, n, seed_value, seeds, tmp, hang_s, include_defects) -> dict:
    counts, fams, failures, defects = {}, {}, [], {}
    case_dir = Path(tmp) / "case"

    @seed(seed_value)
    @settings(max_examples=n, deadline=None, database=None, derandomize=False, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(case=fc.STRATEGIES[cmd](include_defects))
    def one(case):
        family, spec = case
        res = fc.run_case(cmd, spec, case_dir, seeds, hang_s=hang_s)
        fc.cleanup(case_dir)
        out = res["outcome"]
        _count(counts, out)
        _count(fams, family, out)
        if out not in fc.GOOD:
            d = defect_of(cmd, out, res["message"], res["argv"])
            _count(defects, d)
            failures.append({"command": cmd, "family": family, "outcome": out, "defect": d,
                             "message": res["message"][:1500], "argv": res["argv"], "wall_s": round(res["wall_s"], 2)})

    t0 = time.perf_counter()
    one()
    r = {"cases": sum(counts.values()), "by_outcome": counts, "by_family": fams, "defects": defects,
         "wall_s": round(time.perf_counter() - t0, 1)}
    print(f"{cmd:10s} {r['cases']:4d} cases {r['wall_s']:7.1f} s  {counts}", flush=True)
    return r, failures


def _outside_hard_ranges(scen) -> bool:
    """A scenario dict the CLI refuses even with --force (the class of D16)."""
    return isinstance(scen, dict) and not fc._within_hard_ranges(scen)


def run_api(n, seed_value, tmp, hang_s, include_defects) -> tuple:
    counts, failures, defects = {}, [], {}

    @seed(seed_value)
    @settings(max_examples=n, deadline=None, database=None, derandomize=False, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(call=fc.api_calls(include_defects))
    def one(call):
        fn, args, kw = call
        text = fc.api_repr(fn, args, kw)
        res = fc.run_api(fn, args, kw, Path(tmp) / "api", hang_s=hang_s)
        out = res["outcome"]
        _count(counts, fn, out)
        if out not in ("ok", "refused"):
            d = defect_of("api", out, res["message"], [])
            if d.startswith("D16") and not _outside_hard_ranges(args[0] if args else None):
                d = "new"
            _count(defects, d)
            failures.append({"command": "api", "call": text, "outcome": out, "defect": d, "message": res["message"][:1500]})

    t0 = time.perf_counter()
    one()
    total = {}
    for per in counts.values():
        for k, v in per.items():
            total[k] = total.get(k, 0) + v
    r = {"cases": sum(total.values()), "by_outcome": total, "by_function": counts, "defects": defects,
         "wall_s": round(time.perf_counter() - t0, 1)}
    print(f"{'api':10s} {r['cases']:4d} cases {r['wall_s']:7.1f} s  {total}", flush=True)
    return r, failures


def full_wall(cmd, tmp) -> float:
    """Wall time of one uninterrupted real run (from the process start)."""
    out = Path(tmp) / f"full_{cmd}"
    fc.cleanup(out)
    t0 = time.perf_counter()
    subprocess.run([str(fc.EXE), *fc.SIGNAL_COMMANDS[cmd], "--out", str(out), "--quiet"], capture_output=True,
                   timeout=600)
    return time.perf_counter() - t0


def run_signals(n, seed_value, tmp) -> tuple:
    res, failures = {}, []
    for cmd in fc.SIGNAL_COMMANDS:
        full = full_wall(cmd, tmp)
        counts, by_sig = {}, {}

        @seed(seed_value)
        @settings(max_examples=n, deadline=None, database=None, derandomize=False, phases=[Phase.generate],
                  suppress_health_check=list(HealthCheck))
        @given(sig=st.sampled_from([signal.SIGINT, signal.SIGTERM]), frac=st.floats(0.0, 1.1))
        def one(sig, frac):
            delay = frac * full
            out, msg = fc.signal_outcome(cmd, sig, delay, Path(tmp), from_start=True)
            if out == "exit0" and delay < 0.6 * full:
                out, msg = "signal-lost", f"exit 0 although the signal came at {delay:.2f} s of a {full:.2f} s run"
            name = signal.Signals(sig).name
            _count(counts, out)
            _count(by_sig, name, out)
            if out not in ("exit0", "exit130", "exit143"):
                d = ("D12 sweep SIGTERM exits 130" if cmd == "sweep" and "want 143" in msg and "exit 130" in msg
                     else "D13 a signal during an import" if out in ("traceback", "signal-lost")
                     or (out == "other" and delay < 0.6 * full) else "new")
                failures.append({"command": f"signal {cmd}", "signal": name, "delay_s": round(delay, 3),
                                 "outcome": out, "defect": d, "message": msg[:1500]})

        t0 = time.perf_counter()
        one()
        res[cmd] = {"cases": sum(counts.values()), "by_outcome": counts, "by_signal": by_sig,
                    "uninterrupted_wall_s": round(full, 2), "wall_s": round(time.perf_counter() - t0, 1)}
        print(f"signal {cmd:7s} {res[cmd]['cases']:3d} cases {res[cmd]['wall_s']:7.1f} s  {counts}", flush=True)
    return res, failures


COLUMNS = ("exit0", "exit1", "exit2", "traceback", "hang", "outside-write", "deletion", "interrupted-recorded",
           "partial", "not-one-line", "other")


def markdown(res: dict) -> str:
    """The tables of docs/reliability.md section 6 from a results file."""
    head = "| command | cases | " + " | ".join(COLUMNS) + " | wall [s] |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 3)]
    for cmd, r in res["commands"].items():
        lines.append(f"| {cmd} | {r['cases']} | " + " | ".join(str(r["by_outcome"].get(k, 0)) for k in COLUMNS)
                     + f" | {r['wall_s']:.0f} |")
    if res.get("api"):
        r = res["api"]
        o = r["by_outcome"]
        lines += ["", "| API | calls | ok | refused (TypeError/ValueError/EngineError, one line) | traceback | hang | "
                  "other | wall [s] |", "|---|---|---|---|---|---|---|---|"]
        for fn, per in sorted(r["by_function"].items()):
            bad = sum(v for k, v in per.items() if k not in ("ok", "refused", "traceback", "hang"))
            lines.append(f"| {fn} | {sum(per.values())} | {per.get('ok', 0)} | {per.get('refused', 0)} | "
                         f"{per.get('traceback', 0)} | {per.get('hang', 0)} | {bad} | |")
        lines.append(f"| all | {r['cases']} | {o.get('ok', 0)} | {o.get('refused', 0)} | {o.get('traceback', 0)} | "
                     f"{o.get('hang', 0)} | {sum(v for k, v in o.items() if k not in ('ok', 'refused', 'traceback', 'hang'))}"
                     f" | {r['wall_s']:.0f} |")
    if res.get("signals"):
        cols = ("exit130", "exit143", "exit0", "traceback", "signal-lost", "interrupted-recorded", "other")
        lines += ["", "| signal | cases | SIGINT / SIGTERM | " + " | ".join(cols) + " | uninterrupted run [s] |",
                  "|" + "---|" * (len(cols) + 4)]
        for cmd, r in res["signals"].items():
            bs = r["by_signal"]
            lines.append(f"| {cmd} | {r['cases']} | {sum(bs.get('SIGINT', {}).values())} / "
                         f"{sum(bs.get('SIGTERM', {}).values())} | "
                         + " | ".join(str(r["by_outcome"].get(k, 0)) for k in cols) + f" | {r['uninterrupted_wall_s']:.1f} |")
    lines += ["", "| defect | failures |", "|---|---|"]
    lines += [f"| {d} | {n} |" for d, n in sorted(res.get("failures_by_defect", {}).items())]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=40, help="generated cases per command")
    ap.add_argument("--heavy", type=int, default=None, help="cases for the slow commands (compare, bench, report, "
                    "plot: each draws figures); default --cases")
    ap.add_argument("--api", type=int, default=150, help="generated API calls")
    ap.add_argument("--signals", type=int, default=12, help="signal cases per command (compare, bench, sweep)")
    ap.add_argument("--seed", type=int, default=20261219)
    ap.add_argument("--commands", default=",".join(fc.COMMANDS))
    ap.add_argument("--hang", type=float, default=30.0, help="a case past this many seconds is a hang (killed); "
                    "twice that for the slow commands")
    ap.add_argument("--no-defects", action="store_true", help="leave out the known defects' inputs (as CI does)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / f"fuzz_commands_{dt.date.today().isoformat()}.json"))
    ap.add_argument("--table", metavar="JSON", help="print the Markdown tables of a results file and run nothing")
    a = ap.parse_args(argv)
    if a.table:
        print(markdown(json.loads(Path(a.table).read_text())))
        return 0
    include = not a.no_defects
    cmds = [c for c in a.commands.split(",") if c]
    t0 = time.perf_counter()
    res = {"profile": {"cases_per_command": a.cases, "cases_per_slow_command": a.heavy or a.cases,
                       "slow_commands": sorted(HEAVY), "api_cases": a.api, "signal_cases_per_command": a.signals,
                       "seed": a.seed, "hang_s": a.hang, "include_known_defects": include,
                       "second_engine": fc.SECOND_ENGINE if engines.is_available(fc.SECOND_ENGINE)[0] else None,
                       "command": ["python", "bench/fuzz_commands.py", *(argv if argv is not None else sys.argv[1:])]},
           "commands": {}, "api": None, "signals": {}, "failures": []}
    with tempfile.TemporaryDirectory(prefix="gwzbench") as tmp:
        seeds = fc.make_seeds(Path(tmp) / "seeds")
        for cmd in cmds:
            heavy = cmd in HEAVY
            n = a.heavy if heavy and a.heavy is not None else a.cases
            r, f = run_command(cmd, n, a.seed, seeds, tmp, a.hang * (2 if heavy else 1), include)
            res["commands"][cmd] = r
            res["failures"] += f
        if a.api:
            r, f = run_api(a.api, a.seed, tmp, min(a.hang, 10.0), include)  # an API call: a 2-s budget and set-up
            res["api"] = r
            res["failures"] += f
        if a.signals:
            r, f = run_signals(a.signals, a.seed, tmp)
            res["signals"] = r
            res["failures"] += f
    totals: dict = {}
    for fl in res["failures"]:
        _count(totals, fl["outcome"])
    by_defect: dict = {}
    for fl in res["failures"]:
        _count(by_defect, fl["defect"])
    res["failures_total"] = totals
    res["failures_by_defect"] = by_defect
    res["wall_s"] = round(time.perf_counter() - t0, 1)
    names = ["kane"] + ([fc.SECOND_ENGINE] if res["profile"]["second_engine"] else [])
    res["provenance"] = provenance(tuple(d for e in names for d, _ in engines.spec(e).packages) + ("hypothesis",))
    write_atomic(a.out, json.dumps(res, indent=1, sort_keys=True, default=str) + "\n", parents=True)
    print(f"failures: {totals}; by defect: {by_defect}; {res['wall_s']:.0f} s; results: {a.out}")
    return 1 if by_defect.get("new") else 0


if __name__ == "__main__":
    sys.exit(main())
