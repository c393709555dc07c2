"""The operating-space atlas: sweep throughput on Dask, the conditioning probe, the two atlases.

    .venv/bin/python bench/atlas_bench.py probe        # gain vs probe size -> atlas_probe.csv/json
    .venv/bin/python bench/atlas_bench.py throughput [--sizes 100,1000,10000] [--repeats 1]
        # the whole `gyrowheel sweep` command, 2 / 1 / 0 workers -> atlas_throughput.csv/json
    .venv/bin/python bench/atlas_bench.py atlas [--n 6]  # robot (u3 x Omega), disk (u3 x lean), every engine
    .venv/bin/python bench/atlas_bench.py all

Results under bench/results/ (atlas_*.csv|json|png), each with provenance and the machine's load
average before and after (the machine may be shared: the throughput ratios are only as good as
the quiet they were measured in; rerun on a quiet machine to confirm). The atlases are resumable
(a rerun does only the missing points).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import resource
import sys
import time
from pathlib import Path

from gyrowheel import engines, scenarios
from gyrowheel.harness import cluster, sweep
from gyrowheel.harness import conditioning as cond
from gyrowheel.harness.sweep_plots import heatmaps
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.provenance import provenance
from gyrowheel.trajectory import _jsonable, write_atomic

RESULTS = Path(__file__).resolve().parent / "results"
ALL_ENGINES = ("kane", "mujoco", "pybullet", "pinocchio", "exudyn", "drake")


def _load() -> dict:
    la = os.getloadavg()
    return {"loadavg_1m": la[0], "loadavg_5m": la[1], "loadavg_15m": la[2], "cpus": cluster.default_workers()}


def _write(name: str, rows: list[dict], doc: dict) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    if rows:
        cols = list(dict.fromkeys(k for r in rows for k in r))
        with open(RESULTS / f"{name}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)
    doc = dict(doc, provenance=provenance(("dask", "distributed")), command=sys.argv)
    write_atomic(RESULTS / f"{name}.json", json.dumps(_jsonable(doc), indent=1, sort_keys=True, default=str) + "\n")
    print(f"wrote {RESULTS / name}.csv/.json", file=sys.stderr)


# ---------------------------------------------------------------- the probe size

def bench_probe() -> None:
    """The conditioning gain against the probe's size, at a stable and an unstable point."""
    sc = scenarios.load("paper_robot")
    points = {"stable (u3 15, Omega 1500)": {"initial.u3": 15.0, "initial.Omega": 1500.0},
              "unstable (upright, u3 0, Omega 120)": {"initial.u3": 0.0, "initial.Omega": 120.0, "initial.q2_deg": 0.0},
              "disk below critical speed (upright 1 deg, u3 5)": None}
    rows = []
    for label, pt in points.items():
        sp = (sweep.scenario_at(scenarios.load("paper_disk"), {"initial.u3": 5.0, "initial.q2_deg": 1.0}) if pt is None
              else sweep.scenario_at(sc, pt))
        for T in (1.0, 3.0):
            s = sp.with_duration(T)
            ref = engines.simulate("kane", s, REFERENCE_SETTINGS)
            for eps in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
                g = cond.gains(cond.probe(s, ref, eps))
                rows.append({"point": label, "horizon_s": T, "ref_stop": ref.stop.reason, "probe_rad": eps, **g})
    # the relative change of the gain from one probe size to the next
    for r in rows:
        nxt = [x for x in rows if x["point"] == r["point"] and x["horizon_s"] == r["horizon_s"]
               and math.isclose(x["probe_rad"], r["probe_rad"] / 10)]
        r["gain_q2_rel_change_to_next"] = abs(nxt[0]["gain_q2"] / r["gain_q2"] - 1) if nxt else math.nan
    _write("atlas_probe", rows, {"what": "conditioning gain vs probe size", "load": _load()})
    for r in rows:
        print(f"{r['point']:48s} T={r['horizon_s']:g} eps={r['probe_rad']:.0e} gain_q2={r['gain_q2']:.8g} "
              f"ftle={r['ftle_per_s']:.4g} change={r['gain_q2_rel_change_to_next']:.1e}")


# ---------------------------------------------------------------- throughput

def _grid(points: int) -> list[str]:
    """u3 x Omega of about ``points`` points (n x m, n = round(sqrt(points)))."""
    n = max(1, round(math.sqrt(points)))
    m = max(1, math.ceil(points / n))
    return [f"initial.u3=5:20:{n}", f"initial.Omega=500:1500:{m}"]


def _kane_tasks(points: int, duration: float) -> list[dict]:
    axes = [sweep.parse_grid(g) for g in _grid(points)]
    tasks, _ = sweep.sweep_tasks(scenarios.load("paper_robot"), axes, ["kane"], duration=duration)
    return tasks[:points]


def _command(points: int, duration: float, workers: int, out: Path, plots: bool) -> list[str]:
    exe = Path(sys.executable).parent / "gyrowheel"
    cmd = [str(exe), "sweep", "--scenario", "paper_robot", "--engines", "kane", "--duration", f"{duration:g}",
           "--workers", str(workers), "--out", str(out)]
    for g in _grid(points):
        cmd += ["--grid", g]
    return cmd + ([] if plots else ["--no-plots"])


def whole_command(points: int, duration: float, workers: int, plots: bool = True, before: str | None = None) -> dict:
    """One ``gyrowheel sweep`` of the kane atlas, as a user runs it (a fresh process: imports,
    task building, the cluster's start and warm-up, the runs, the rows, the heatmaps, the
    cluster's close), into a fresh folder: its whole wall, the sweep's own (sweep.json wall_s),
    the machine's load average before and after. ``before``: a copy of the source tree (its
    ``src``) to run instead, through PYTHONPATH (the code before a change, beside it)."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory(prefix="atlas_bench_") as td:
        out = Path(td) / "sw"
        cmd = _command(points, duration, workers, out, plots)
        load0 = _load()
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        env = dict(os.environ)
        if before:
            env["PYTHONPATH"] = str(Path(before) / "src")
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=td)
        wall = time.perf_counter() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        load1 = _load()
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}: {r.stderr[-2000:]}")
        doc = json.loads((out / "sweep.json").read_text())
        rows = cluster.read_rows(out / "sweep.csv")
        n = len(rows)
        inside = sum(x.get("task_wall_s") or 0.0 for x in rows)
    return {"variant": "before" if before else "after", "points": n, "workers": workers, "duration_s": duration,
            "plots": plots, "wall_s": wall,
            # CPU of the command and its worker processes (user + system): less sensitive to the
            # machine's other load than the wall; on an idle 2-core machine the wall is about
            # cpu_s / 2 for 2 workers where the start-up is short against the run
            "cpu_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
            "sweep_wall_s": doc.get("wall_s"), "outside_sweep_s": wall - (doc.get("wall_s") or 0.0),
            "ms_per_point": 1000 * wall / n, "task_s_sum": inside,
            "ok": sum(1 for x in rows if x.get("status") == "ok"),
            **{f"before_{k}": v for k, v in load0.items()}, **{f"after_{k}": v for k, v in load1.items()}}


def bench_throughput(sizes=(100, 1000, 10000), duration: float = 3.0, worker_counts=(2, 1, 0),
                     repeats: int = 1, name: str = "atlas_throughput", before: str | None = None,
                     before_sizes=()) -> None:
    """The whole ``gyrowheel sweep`` command (kane atlas, paper robot, 3 s a point, with the
    conditioning columns and the heatmaps) at each size on 2 workers, 1 worker and in this
    process (``--workers 0``), the worker counts interleaved within each repeat, each size's
    repeats interleaved with the others' where there are several; the machine's load average
    around every command (this 2-CPU VM is shared: a ratio is only as good as the quiet)."""
    rows = []
    for rep in range(repeats):
        for n in sizes:
            for w in worker_counts:
                for b in ([before, None] if before and n in before_sizes else [None]):
                    r = dict(whole_command(n, duration, w, before=b), repeat=rep)
                    rows.append(r)
                    print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()}),
                          flush=True)
                    _summarise_write(rows, name, sizes, duration)
    print(json.dumps(_summary(rows), indent=1), flush=True)


def _summary(rows: list[dict]) -> dict:
    out = {}
    for variant in ("after", "before"):
        out.update(_summary_of([r for r in rows if r.get("variant", "after") == variant],
                               "" if variant == "after" else "before_"))
    return out


def _summary_of(rows: list[dict], tag: str) -> dict:
    out = {}
    for n in sorted({r["points"] for r in rows}):
        best = {}
        for w in sorted({r["workers"] for r in rows}):
            ws = [r["wall_s"] for r in rows if r["points"] == n and r["workers"] == w]
            if ws:
                best[w] = min(ws)
        s = {f"min_wall_s_workers_{w}": v for w, v in best.items()}
        if 1 in best and 2 in best:
            s["speedup_1_to_2"] = best[1] / best[2]
        if 0 in best and 1 in best:
            s["one_worker_over_in_process"] = best[1] / best[0]
        if 0 in best and 2 in best:
            s["speedup_in_process_to_2"] = best[0] / best[2]
        out[f"{tag}{n}"] = s
    return out


def _summarise_write(rows, name, sizes, duration) -> None:
    _write(name, rows, {"what": "the whole `gyrowheel sweep` command of a kane atlas (paper robot, u3 x Omega, "
                                f"{duration:g} s a point, conditioning columns, heatmaps): 2 workers, 1 worker, "
                                "in process (--workers 0)", "sizes": list(sizes), "summary": _summary(rows),
                        "load_end": _load(), "goals": {"10000_points_wall_s": "< 60", "speedup_1_to_2": ">= 1.8",
                                                       "one_worker_over_in_process": "<= 1"},
                        "command_example": _command(sizes[-1], duration, 2, Path("OUT"), True)})


def simulate_breakdown(repeats: int = 10) -> dict:
    """Where the time of one 3 s reference simulate goes: the integration (meta timing run_s),
    the rest of engines.simulate, and one provenance() call (simulate writes one per run)."""
    sc = scenarios.load("paper_robot").with_duration(3.0)
    engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tot, run, prov = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        tr = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        tot.append(time.perf_counter() - t0)
        run.append(tr.meta["timing"]["run_s"])
        t0 = time.perf_counter()
        provenance(())
        prov.append(time.perf_counter() - t0)
    med = lambda x: sorted(x)[len(x) // 2]  # noqa: E731
    return {"simulate_s": med(tot), "integration_s": med(run), "provenance_call_s": med(prov), "load": _load()}


def _warm():
    from gyrowheel import engines as e
    from gyrowheel import scenarios as s

    e.simulate("kane", s.load("paper_robot"), duration=0.01)
    return os.getpid()


# ---------------------------------------------------------------- the atlases

ATLASES = {  # name: (scenario, grid axes)
    "robot": ("paper_robot", ("initial.u3=0:20:{n}", "initial.Omega=0:1500:{n}")),
    "disk": ("paper_disk", ("initial.u3=2:20:{n}", "initial.q2_deg=1:31:{n}")),
    # the robot near upright (1 deg), slow and with a slow rotor: where the gyroscopic stability
    # limit lies (a stationary robot with the rotor at 120 rad/s falls)
    "robot_upright": ("paper_robot", ("initial.u3=0:10:{n}", "initial.Omega=0:500:{n}", "initial.q2_deg=1")),
}


def bench_atlas(n: int, duration: float, names, which=("robot", "disk"), workers=None) -> None:
    for name in which:
        scen, grids = ATLASES[name]
        axes = [sweep.parse_grid(g.format(n=n)) for g in grids]
        avail = [e for e in names if engines.is_available(e)[0]]
        load0 = _load()
        res = sweep.run_sweep(scenarios.load(scen), axes, avail, RESULTS, duration=duration, workers=workers,
                              name=f"atlas_{name}", command=sys.argv,
                              extra={"load_before": load0, "engines_missing": [e for e in names if e not in avail]})
        doc = json.loads((RESULTS / f"atlas_{name}.json").read_text())
        doc["load_after"] = _load()
        write_atomic(RESULTS / f"atlas_{name}.json", json.dumps(doc, indent=1, sort_keys=True) + "\n")
        pngs = heatmaps(RESULTS / f"atlas_{name}.csv", RESULTS, prefix=f"atlas_{name}")
        print(f"atlas {name}: {len(res['rows'])} rows in {res['wall_s']:.0f} s; {len(pngs)} maps", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("probe", "throughput", "atlas", "all"))
    ap.add_argument("--sizes", default="100,1000,10000", help="throughput: kane grid points (default 100,1000,10000)")
    ap.add_argument("--workers", default="2,1,0", help="throughput: worker counts, interleaved (default 2,1,0)")
    ap.add_argument("--repeats", type=int, default=1, help="throughput: rounds (default 1)")
    ap.add_argument("--name", default="atlas_throughput", help="throughput: results name (default atlas_throughput)")
    ap.add_argument("--before", help="throughput: a copy of the tree before a change (DIR/src), run beside this one")
    ap.add_argument("--before-sizes", default="100,1000", help="throughput: the sizes --before runs at")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated s per point (default 3)")
    ap.add_argument("--n", type=int, default=6, help="atlas: values per axis (default 6)")
    ap.add_argument("--engines", default=",".join(ALL_ENGINES), help="atlas engines")
    ap.add_argument("--which", default="robot,disk,robot_upright", help="atlas: robot,disk,robot_upright")
    a = ap.parse_args(argv)
    if a.what in ("probe", "all"):
        bench_probe()
    if a.what in ("throughput", "all"):
        bench_throughput(tuple(int(x) for x in a.sizes.split(",")), a.duration,
                         tuple(int(x) for x in a.workers.split(",")), a.repeats, a.name, a.before,
                         tuple(int(x) for x in a.before_sizes.split(",")) if a.before else ())
    if a.what in ("atlas", "all"):
        bench_atlas(a.n, a.duration, a.engines.split(","), tuple(a.which.split(",")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
