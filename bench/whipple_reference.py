"""Benchmark the bicycle's reference: 10 s of whipple_benchmark at rtol = atol = 1e-12.

    python bench/whipple_reference.py [--repeats 9] [--out bench/results/whipple_reference.json]

Goal (issue 18): under 50 ms of wall on this machine. Measured side by side in one process, on
one core, after the compilation (cached): the compiled DOP853 alone (integrator.solve, 1001
samples) and the whole of ``gyrowheel.simulate`` (the run loop, the sample grid, the energy and
the dependent rates per sample, the provenance); minimum and median of interleaved repeats; the
machine and versions with the numbers. No test asserts a time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.models.whipple import integrator as integ
from gyrowheel.models.whipple.packed import pack
from gyrowheel.models.whipple.reference import initial_state
from gyrowheel.provenance import provenance

TIGHT = {"rtol": 1e-12, "atol": 1e-12}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "whipple_reference.json"))
    args = ap.parse_args()
    sc = scenarios.load("whipple_benchmark")
    p = pack(sc.params)
    x0 = initial_state(sc)
    t_out = np.linspace(0.0, 10.0, 10001)
    engines.simulate("kane", sc, TIGHT)  # compile / load the cache
    raw, harness, steps = [], [], None
    for _ in range(args.repeats):
        Y = np.full((t_out.size, x0.size), np.nan)
        t0 = time.perf_counter()
        st = integ.solve(p, 0.0, x0.copy(), 10.0, t_out, Y, 1e-12, 1e-12, np.inf, True, *integ.COEFFS)
        raw.append(time.perf_counter() - t0)
        steps = int(st[4])
        t0 = time.perf_counter()
        tr = engines.simulate("kane", sc, TIGHT)
        harness.append(time.perf_counter() - t0)
    E = tr["energy"]
    res = {
        "what": "10 s of whipple_benchmark at rtol = atol = 1e-12, 1 ms samples (10001)",
        "raw_solve_s": {"min": min(raw), "median": statistics.median(raw)},
        "simulate_s": {"min": min(harness), "median": statistics.median(harness)},
        "simulate_run_s": tr.meta["timing"]["run_s"],
        "ratio_median": statistics.median(harness) / statistics.median(raw),
        "steps": steps,
        "energy_drift_rel": float(np.max(np.abs(E - E[0])) / abs(E[0])),
        "goal_s": 0.05,
        "provenance": provenance(("numba", "numpy")),
    }
    Path(args.out).write_text(json.dumps(res, indent=1, default=str) + "\n")
    print(json.dumps({k: v for k, v in res.items() if k != "provenance"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
