"""Benchmark the Kane reference: right-hand-side cost, 10-s run time, convergence, Jacobi drift.

    python bench/bench_kane.py [--repeats 7] [--out bench/results/kane_bench.json]

Goals (issue "Foundation"): one RHS evaluation <= 2 us; 10 s of paper_robot at rtol 1e-10 in
<= 50 ms wall after warm-up on one core; Jacobi drift over 10 s at rtol 1e-12 < 1e-10 relative.
The convergence reference is the 8th-order method at a fixed step of 2.5e-4 s (no error control,
so independent of the tolerance logic), itself checked against the step 5e-4 s.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.models.gyrover.dynamics import rhs
from gyrowheel.models.gyrover.packed import pack
from gyrowheel.kane.sim import initial_state, integrate
from gyrowheel.provenance import provenance


@numba.njit(cache=True)
def _loop(n, x, p, out):
    acc = 0.0
    for i in range(n):
        x[7] = 15.0 + 1e-9 * i  # defeat loop-invariant hoisting
        rhs(0.0, x, p, out)
        acc += out[5]
    return acc


def rhs_cost(sc, repeats):
    p = pack(sc)
    x = initial_state(sc)
    x[5], x[6] = 0.1, -0.3
    out = np.empty(8)
    rhs(0.0, x, p, out)
    n = 200_000
    _loop(10, x, p, out)
    inner = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _loop(n, x, p, out)
        inner.append((time.perf_counter() - t0) / n)
    outer = []
    m = 20_000
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(m):
            rhs(0.0, x, p, out)
        outer.append((time.perf_counter() - t0) / m)
    return min(inner), statistics.median(inner), min(outer), statistics.median(outer)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "kane_bench.json"))
    a = ap.parse_args(argv)
    res = {"provenance": provenance()}
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        ts = engines.sample_times(10.0, 1e-3)
        r = {}
        i_min, i_med, o_min, o_med = rhs_cost(sc, a.repeats)
        r["rhs_us_compiled_loop"] = {"min": i_min * 1e6, "median": i_med * 1e6}
        r["rhs_us_from_python"] = {"min": o_min * 1e6, "median": o_med * 1e6}
        integrate(sc, ts, rtol=1e-10, atol=1e-12)  # warm-up (compilation / cache load)
        times = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            integrate(sc, ts, rtol=1e-10, atol=1e-12)
            times.append(time.perf_counter() - t0)
        r["run_10s_rtol1e-10_ms"] = {"min": min(times) * 1e3, "median": statistics.median(times) * 1e3}
        _, Xf, _, _ = integrate(sc, ts, method="dop853-fixed", h=2.5e-4)
        _, Xf2, _, _ = integrate(sc, ts, method="dop853-fixed", h=5e-4)
        r["fixed_reference_self_check"] = float(np.max(np.abs(Xf - Xf2)))
        conv = []
        for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
            atol = rtol * 1e-2
            t0 = time.perf_counter()
            _, X, _, st = integrate(sc, ts, rtol=rtol, atol=atol)
            el = time.perf_counter() - t0
            tr = engines.simulate("kane", sc, {"rtol": rtol, "atol": atol}, duration=10.0)
            J = tr["jacobi"]
            err = np.max(np.abs(X - Xf), axis=0)
            conv.append({
                "rtol": rtol, "atol": atol, "steps": st["steps"], "nfev": st["nfev"], "wall_ms": el * 1e3,
                "err_q1": err[0], "err_q2": err[1], "err_q3": err[2], "err_path": float(np.max(np.hypot(X[:, 3] - Xf[:, 3], X[:, 4] - Xf[:, 4]))),
                "err_u": float(err[5:].max()),
                "jacobi_drift_rel": float(np.max(np.abs(J - J[0])) / abs(J[0])),
            })
        r["convergence"] = conv
        res[name] = r
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1, default=float) + "\n")
    for name in ("paper_robot", "paper_disk"):
        r = res[name]
        print(f"## {name}")
        print(f"RHS: {r['rhs_us_compiled_loop']['min']:.3f} us in a compiled loop, "
              f"{r['rhs_us_from_python']['min']:.3f} us called from Python (min of {a.repeats})")
        print(f"10 s at rtol 1e-10: {r['run_10s_rtol1e-10_ms']['min']:.1f} ms min, {r['run_10s_rtol1e-10_ms']['median']:.1f} ms median")
        print(f"fixed-step reference self-check (h vs 2h): {r['fixed_reference_self_check']:.1e}")
        print("| rtol | steps | wall ms | q1 err rad | q2 err rad | path err m | u err rad/s | Jacobi drift (rel) |")
        print("|---|---|---|---|---|---|---|---|")
        for c in r["convergence"]:
            print(f"| {c['rtol']:.0e} | {c['steps']} | {c['wall_ms']:.1f} | {c['err_q1']:.1e} | {c['err_q2']:.1e} | "
                  f"{c['err_path']:.1e} | {c['err_u']:.1e} | {c['jacobi_drift_rel']:.1e} |")
    print(f"results: {a.out}")


if __name__ == "__main__":
    main()
