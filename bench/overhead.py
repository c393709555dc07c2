"""The harness's cost beside the engine's own: `gyrowheel.simulate` against raw stepping (issue 22).

    .venv/bin/python bench/overhead.py [--scenario paper_robot] [--duration 3] [--repeats 5]
                                       [--engines kane,mujoco,...] [--out bench/results/overhead.json]

For every engine at its defaults, in one process and interleaved (harness, raw, harness, raw,
...), the wall time of

* **harness**: the whole ``gyrowheel.engines.simulate`` call (set-up excluded: the stepper is
  built before the clock starts in both columns; the run loop, sampling, mapping, diagnostics,
  the invariant columns and provenance included);
* **raw**: the same engine stepping the same built model from the same initial state over the
  same horizon with the engine's own loop and nothing read back: the reference's compiled
  DOP853 in one call on the sample grid; MuJoCo's ``rollout`` of every step in one call with
  the same controls; PyBullet's ``stepSimulation`` loop; Pinocchio's DOP853 stepped to the end
  without dense output or diagnostics; Exudyn's ``SolveSteps`` to the end; Drake's
  ``AdvanceTo`` the end.

The final states are compared (the raw run's last state mapped to the model's coordinates,
against the harness's last row) so that both columns did the same work. Reported: min and
median of each, their ratio (harness / raw: the goal is <= 1.10), the machine and versions.
No timing assertion anywhere; tests/test_bench_smoke.py runs this on a short horizon.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _grid(sc, sample=1e-3):
    from gyrowheel.runloop import sample_times

    return sample_times(sc.duration, sample, 10_000_000)


def raw_kane(st, sc):
    t_out = _grid(sc)
    x = st.x.copy()
    t0 = time.perf_counter()
    r, Y = st._solve(t_out, float(sc.duration), x, 0.0, st.m)
    wall = time.perf_counter() - t0
    return wall, st.row(float(t_out[-1]), Y[-1])


def raw_mujoco(st, sc):
    from mujoco import rollout

    n = int(round(sc.duration / st.dt))
    ctrl = st.controls(0, n)
    t0 = time.perf_counter()
    with rollout.Rollout(nthread=0) as ro:
        states, _ = ro.rollout(st.model, st.data, st.state0[None], ctrl[None], initial_warmstart=st.warm, nstep=n)
    wall = time.perf_counter() - t0
    last = states[0, -1][None]
    x, _ = st.rows(np.array([sc.duration]), last, st.sensors(last[0], ctrl[-1])[None])
    return wall, x[0]


def raw_pybullet(st, sc):
    n = int(round(sc.duration / st.dt))
    t0 = time.perf_counter()
    st._step_to(n)
    wall = time.perf_counter() - t0
    _, row, _ = st._read(n, n * st.dt)
    return wall, row


def raw_pinocchio(st, sc):
    s = st._new_solver(0.0, st.y0, float(sc.duration))
    t0 = time.perf_counter()
    while s.status == "running":
        s.step()
    wall = time.perf_counter() - t0
    return wall, st.rows(np.array([s.t]), np.asarray(s.y)[None])[0]


def raw_exudyn(st, sc):
    st.start()  # the initial state read (outside the clock)
    t0 = time.perf_counter()
    st._initialize()
    st._solve_to(st.nsteps)
    wall = time.perf_counter() - t0
    t, C, CD, links = st._read()
    seg = st._segment(t[-1:], C[-1:], CD[-1:], {k: v[-1:] for k, v in links.items()})
    return wall, seg.x[-1]


def raw_drake(st, sc):
    t0 = time.perf_counter()
    st.sim.AdvanceTo(float(sc.duration))
    wall = time.perf_counter() - t0
    X = np.asarray(st.plant.GetPositionsAndVelocities(st.pctx))
    x, _ = st.rows(np.array([float(sc.duration)]), X[None])
    return wall, x[0]


RAW = {"kane": raw_kane, "mujoco": raw_mujoco, "pybullet": raw_pybullet, "pinocchio": raw_pinocchio,
       "exudyn": raw_exudyn, "drake": raw_drake}


def harness(name, sc):
    from gyrowheel import engines

    tr = engines.simulate(name, sc)
    t = tr.meta["timing"]
    # the whole call but the set-up: simulate's run loop, columns and provenance
    return float(t["run_s"]) + _after_run(tr), np.concatenate([tr.q[-1], tr.u[-1]])


def _after_run(tr) -> float:
    return float(tr.meta.get("timing", {}).get("columns_s", 0.0))


def measure(names, sc, repeats: int) -> list[dict]:
    from gyrowheel import engines

    out = []
    for name in names:
        ok, why = engines.is_available(name)
        if not ok:
            out.append({"engine": name, "status": "missing", "message": why})
            continue
        spec = engines.spec(name)
        h, r, last = [], [], None
        harness(name, sc)  # warm: compile, caches
        for _ in range(repeats):
            w0 = time.perf_counter()
            wall_h, row_h = harness(name, sc)
            whole = time.perf_counter() - w0
            st = spec.make(sc)  # built outside the clock, as the harness's set-up is
            wall_r, row_r = RAW[name](st, sc)
            getattr(st, "close", lambda: None)()
            h.append((wall_h, whole))
            r.append(wall_r)
            last = (row_h, row_r)
        sim = float(sc.duration)
        rec = {"engine": name, "status": "ok",
               "harness_run_s_min": min(x[0] for x in h), "harness_run_s_median": statistics.median(x[0] for x in h),
               "harness_whole_s_median": statistics.median(x[1] for x in h),
               "raw_s_min": min(r), "raw_s_median": statistics.median(r),
               "per_sim_s_harness_ms": 1e3 * statistics.median(x[0] for x in h) / sim,
               "per_sim_s_raw_ms": 1e3 * statistics.median(r) / sim}
        rec["ratio_min"] = rec["harness_run_s_min"] / rec["raw_s_min"]
        rec["ratio_median"] = rec["harness_run_s_median"] / rec["raw_s_median"]
        if last[1] is not None:
            rec["final_state_max_diff"] = float(np.max(np.abs(np.asarray(last[0]) - np.asarray(last[1]))))
        out.append(rec)
        print(f"{name:10s} harness {rec['per_sim_s_harness_ms']:8.2f} ms/s   raw {rec['per_sim_s_raw_ms']:8.2f} ms/s   "
              f"ratio {rec['ratio_median']:.2f} (min {rec['ratio_min']:.2f})"
              + (f"   final states differ by {rec['final_state_max_diff']:.1e}" if "final_state_max_diff" in rec else ""),
              flush=True)
    return out


def main(argv=None) -> int:
    from gyrowheel import engines, scenarios
    from gyrowheel.provenance import provenance

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="paper_robot")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--engines", default=",".join(RAW))
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "overhead.json"))
    a = ap.parse_args(argv)
    sc = scenarios.load(a.scenario).with_duration(a.duration)
    names = [n for n in a.engines.split(",") if n]
    unknown = [n for n in names if n not in RAW]
    if unknown:
        ap.error(f"--engines: no raw loop for {unknown[0]!r}; known: {', '.join(RAW)}")
    rows = measure(names, sc, a.repeats)
    dists = tuple(d for n in names if n in engines.ENGINES for d, _ in engines.spec(n).packages)
    doc = {"scenario": sc.name, "duration": a.duration, "repeats": a.repeats, "rows": rows,
           "provenance": provenance(dists), "command": ["bench/overhead.py"] + (argv or sys.argv[1:])}
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
