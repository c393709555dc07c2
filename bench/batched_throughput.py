"""Batched runs' throughput (issue 21 item 5): grid points per second, one by one against batched,
for the engines that step many scenarios at once, side by side in one process on the same grid.

The grid: paper_robot with initial.u3 spread over [8, 14] rad/s (N points), HORIZON simulated
seconds each at the engines' defaults (RK4, dt 1 ms). A point's cost is the whole
``engines.simulate`` (model build, run loop, mapping, diagnostics, invariants), one by one, or its
share of ``engines.batched.simulate_batch`` of all N at once. Both paths give the same rows
(tests/test_batched.py); the accuracy column is the largest lean error against the Kane
reference over the grid (the same for both paths). Each rate is the better of REPEATS
interleaved repeats after a warm-up (compilation, imports) that is not timed; the one-by-one rate
of MuJoCo Warp and MJX is measured on the first ONE_BY_ONE points (a point costs seconds there).

    .venv/bin/python bench/batched_throughput.py [--points 8,64] [--engines mujoco,mujoco_warp,mjx]

Results: bench/results/batched_throughput.json (machine, versions, settings); docs/bench.md
"Batched runs".
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from gyrowheel import engines as eng  # noqa: E402
from gyrowheel import metrics as mx  # noqa: E402
from gyrowheel import scenarios  # noqa: E402
from gyrowheel.engines.batched import simulate_batch  # noqa: E402
from gyrowheel.kane.engine import REFERENCE_SETTINGS  # noqa: E402
from gyrowheel.provenance import provenance  # noqa: E402

HORIZON = 0.05  # s: 50 steps at 1 ms (a MuJoCo Warp step on Warp's CPU device costs ~70 ms)
REPEATS = 2
ONE_BY_ONE = 4
SETTINGS = {"mujoco": {}, "mujoco_warp": {"device": "cpu"}, "mjx": {}}


def grid(n: int) -> list:
    base = scenarios.load("paper_robot").with_duration(HORIZON).to_dict()
    return [scenarios.from_dict({**base, "initial": {**base["initial"], "u3": float(u3)}}, source="bench")
            for u3 in np.linspace(8.0, 14.0, n)]


def lean_error(trs, refs) -> float:
    return max(float(mx.all_metrics(tr, ref)["err_q2_max"]) for tr, ref in zip(trs, refs))


def measure(name: str, n: int, refs_of: dict, options: dict | None = None) -> dict:
    sc = grid(n)
    st = SETTINGS[name]
    refs = refs_of.setdefault(n, [eng.simulate("kane", s, REFERENCE_SETTINGS) for s in sc])
    eng.simulate(name, sc[0], st)  # warm-up: compilation, imports
    simulate_batch(name, sc[:2], st, batcher_options=options)
    k = n if name == "mujoco" else min(n, ONE_BY_ONE)
    one, many = [], []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        trs1 = [eng.simulate(name, s, st) for s in sc[:k]]
        one.append((time.perf_counter() - t0) / k)
        t0 = time.perf_counter()
        trs = simulate_batch(name, sc, st, batcher_options=options)
        many.append((time.perf_counter() - t0) / n)
    bad = [t for t in trs if isinstance(t, BaseException)]
    if bad:
        raise bad[0]
    same = all(np.array_equal(a.q, b.q) and np.array_equal(a.u, b.u) for a, b in zip(trs1, trs[:k]))
    row = {"engine": name, "options": options or {}, "points": n, "horizon_s": HORIZON,
           "one_by_one_points_per_s": 1.0 / min(one), "batched_points_per_s": 1.0 / min(many),
           "speedup": min(one) / min(many), "one_by_one_points_measured": k,
           "rows_identical_to_one_by_one": bool(same), "lean_error_max_rad": lean_error(trs, refs),
           "engine_calls": trs[0].meta["batch"]["engine_calls"],
           "worlds_per_call": trs[0].meta["batch"]["worlds_per_call"]}
    print(f"{name:12s} {json.dumps(options or {}):16s} N={n:4d}: one by one {row['one_by_one_points_per_s']:8.2f} "
          f"points/s, batched {row['batched_points_per_s']:8.2f} points/s ({row['speedup']:.1f}x), lean error "
          f"{row['lean_error_max_rad']:.2e} rad, identical rows {same}", flush=True)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", default="8,64")
    ap.add_argument("--engines", default="mujoco,mujoco_warp")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "batched_throughput.json"))
    a = ap.parse_args(argv)
    names = [e for e in a.engines.split(",") if e]
    points = [int(p) for p in a.points.split(",")]
    rows, refs = [], {}
    for n in points:
        for name in names:
            rows.append(measure(name, n, refs))
            if name == "mujoco":  # C MuJoCo's rollout of the batch on the machine's threads
                rows.append(measure(name, n, refs, {"threads": 2}))
    doc = {"kind": "gyrowheel-batched-throughput", "grid": "paper_robot, initial.u3 in [8, 14] rad/s",
           "horizon_s": HORIZON, "settings": {e: SETTINGS[e] for e in names}, "repeats": REPEATS,
           "rows": rows, "provenance": provenance(("mujoco", "mujoco-warp", "warp-lang", "mujoco-mjx", "jax"))}
    Path(a.out).write_text(json.dumps(doc, indent=1, default=str) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
