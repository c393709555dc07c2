"""The harness's cost beside the engine's own: `gyrowheel.simulate` against raw stepping (issue 22).

    .venv/bin/python bench/overhead.py [--scenario paper_robot] [--duration 3] [--repeats 5]
                                       [--engines kane,mujoco,...] [--out bench/results/overhead.json]
    .venv/bin/python bench/overhead.py --scenario whipple_benchmark   # the bicycle: overhead_whipple.json

For every engine at its defaults, in one process and interleaved (harness, raw, harness, raw,
...), the wall time of

* **harness**: the whole ``gyrowheel.engines.simulate`` call (set-up excluded: the stepper is
  built before the clock starts in both columns; the run loop, sampling, mapping, diagnostics,
  the invariant columns and provenance included: ``meta["timing"]`` ``run_s + columns_s``; the
  run loop alone, ``run_s``, is reported too);
* **raw**: the same engine stepping the same built model from the same initial state over the
  same horizon with the engine's own loop and nothing read back: the reference's compiled
  DOP853 in one call on the sample grid; MuJoCo's ``rollout`` of every step in one call with
  the same controls; PyBullet's ``stepSimulation`` loop; Pinocchio's DOP853 stepped to the end
  without dense output or diagnostics; Exudyn's ``SolveSteps`` to the end; Drake's
  ``AdvanceTo`` the end. The same for the bicycle (``--scenario whipple_benchmark``: each
  engine's ``whipple`` stepper).
* **raw, sampled** (Pinocchio only, a second reference): its DOP853 stepped to the end with the
  7th-order dense output evaluated at the sample times, as the reference's raw loop samples
  (the three extra stages a step that the harness's 1 ms rows need; nothing else).

The final states are compared (the raw run's last state mapped to the model's coordinates,
against the harness's last row) so that both columns did the same work. Reported: min and
median of each, their ratio (harness / raw: the goal is <= 1.10), the machine and versions.
No timing assertion anywhere; tests/test_bench_smoke.py runs this on a short horizon.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _grid(sc, sample=1e-3):
    from gyrowheel.runloop import sample_times

    return sample_times(sc.duration, sample, 10_000_000)


def _clock() -> tuple:
    """(wall, process CPU) now: each column is timed by both clocks (the CPU time of this process,
    all its threads, is what the other jobs on a shared machine change least)."""
    return time.perf_counter(), time.process_time()


def _since(t0: tuple) -> tuple:
    return time.perf_counter() - t0[0], time.process_time() - t0[1]


def _bicycle(sc) -> bool:
    return sc.spec.name == "whipple"


def raw_kane(st, sc):
    t_out = _grid(sc)
    x = st.x.copy()
    if _bicycle(sc):  # models/whipple/reference.py: the state is the row
        t0 = _clock()
        r, Y = st._solve(t_out, float(sc.duration), x, 0.0)
        wall = _since(t0)
        return wall, Y[-1].copy()
    t0 = _clock()
    r, Y = st._solve(t_out, float(sc.duration), x, 0.0, st.m)
    wall = _since(t0)
    return wall, st.row(float(t_out[-1]), Y[-1])


def raw_mujoco(st, sc):
    from mujoco import rollout

    n = int(round(sc.duration / st.dt))
    ctrl = st.controls(0, n)
    t0 = _clock()
    with rollout.Rollout(nthread=0) as ro:
        states, _ = ro.rollout(st.model, st.data, st.state0[None], ctrl[None], initial_warmstart=st.warm, nstep=n)
    wall = _since(t0)
    last = states[0, -1][None]
    sens = st.sensors(last[0], ctrl[-1])[None]
    x, _ = st.rows(last, sens) if _bicycle(sc) else st.rows(np.array([sc.duration]), last, sens)
    return wall, x[0]


def raw_pybullet(st, sc):
    n = int(round(sc.duration / st.dt))
    t0 = _clock()
    st._step_to(n)
    wall = _since(t0)
    if _bicycle(sc):
        jp, jv, f = st._sample()
        x, _ = st.rows(jp[None], jv[None], [f])
        return wall, x[0]
    _, row, _ = st._read(n, n * st.dt)
    return wall, row


def raw_pinocchio(st, sc):
    s = st._new_solver(0.0, st.y0, float(sc.duration))
    t0 = _clock()
    while s.status == "running":
        s.step()
    wall = _since(t0)
    return wall, st.rows(np.array([s.t]), np.asarray(s.y)[None])[0]


def raw_pinocchio_sampled(st, sc):
    """raw_pinocchio plus the dense output at the sample times inside each step (no diagnostics,
    no rows, no run loop): what stepping on the 1 ms grid costs the engine's own integrator."""
    ts = _grid(sc)
    s = st._new_solver(0.0, st.y0, float(sc.duration))
    k, out = 1, np.empty((st.N_Y, ts.shape[0]))
    t0 = _clock()
    while s.status == "running":
        s.step()
        j = int(np.searchsorted(ts, s.t, side="right"))
        if j > k:
            out[:, k:j] = s.dense_output()(ts[k:j])
            k = j
    wall = _since(t0)
    return wall, st.rows(np.array([s.t]), np.asarray(s.y)[None])[0]


def raw_exudyn(st, sc):
    st.start()  # the initial state read (outside the clock)
    t0 = _clock()
    st._initialize()
    st._solve_to(st.nsteps)
    wall = _since(t0)
    t, C, CD, links = st._read()
    seg = st._segment(t[-1:], C[-1:], CD[-1:], {k: v[-1:] for k, v in links.items()})
    return wall, seg.x[-1]


def raw_drake(st, sc):
    t0 = _clock()
    st.sim.AdvanceTo(float(sc.duration))
    wall = _since(t0)
    X = np.asarray(st.plant.GetPositionsAndVelocities(st.pctx))
    x, _ = st.rows(X[None]) if _bicycle(sc) else st.rows(np.array([float(sc.duration)]), X[None])
    return wall, x[0]


RAW = {"kane": raw_kane, "mujoco": raw_mujoco, "pybullet": raw_pybullet, "pinocchio": raw_pinocchio,
       "exudyn": raw_exudyn, "drake": raw_drake}
# a second raw reference where the engine's own loop has a cost the harness's samples need
RAW_SAMPLED = {"pinocchio": raw_pinocchio_sampled}


def harness(name, sc):
    """(the whole call but the set-up: run loop, columns and metadata; the run loop alone; last row)."""
    from gyrowheel import engines

    w0 = time.perf_counter()
    tr = engines.simulate(name, sc)
    whole = time.perf_counter() - w0
    t = tr.meta["timing"]
    cpu = float(t["run_cpu_s"]) + float(t["columns_cpu_s"]) if "run_cpu_s" in t else math.nan
    return ((float(t["run_s"]) + _after_run(tr, whole), cpu), float(t["run_s"]),
            np.concatenate([tr.q[-1], tr.u[-1]]))


def _after_run(tr, whole: float) -> float:
    """simulate's time after the run (``columns_s``); a checkout older than it (the before column
    of docs/bench.md) gets the whole call less its set-up and run instead (an upper bound)."""
    t = tr.meta.get("timing", {})
    if "columns_s" in t:
        return float(t["columns_s"])
    return max(0.0, whole - float(t["setup_s"]) - float(t["run_s"]))


def measure(names, sc, repeats: int) -> list[dict]:
    from gyrowheel import engines

    out = []
    for name in names:
        ok, why = engines.is_available(name)
        if not ok:
            out.append({"engine": name, "status": "missing", "message": why})
            continue
        spec = engines.spec(name)
        h, r, rs, rc, rsc, last, last_s = [], [], [], [], [], None, None
        sampled = RAW_SAMPLED.get(name)
        harness(name, sc)  # warm: compile, caches
        for _ in range(repeats):
            w0 = time.perf_counter()
            wall_h, wall_loop, row_h = harness(name, sc)
            whole = time.perf_counter() - w0
            st = spec.make(sc)  # built outside the clock, as the harness's set-up is
            wall_r, row_r = RAW[name](st, sc)
            getattr(st, "close", lambda: None)()
            if sampled is not None:
                st = spec.make(sc)
                wall_s, row_s = sampled(st, sc)
                getattr(st, "close", lambda: None)()
                rs.append(wall_s[0])
                rsc.append(wall_s[1])
                last_s = row_s
            h.append((wall_h[0], whole, wall_loop, wall_h[1]))
            r.append(wall_r[0])
            rc.append(wall_r[1])
            last = (row_h, row_r)
        sim = float(sc.duration)
        med = statistics.median
        rec = {"engine": name, "status": "ok",
               "harness_run_s_min": min(x[0] for x in h), "harness_run_s_median": med(x[0] for x in h),
               "harness_loop_s_min": min(x[2] for x in h), "harness_loop_s_median": med(x[2] for x in h),
               "harness_whole_s_median": med(x[1] for x in h),
               "raw_s_min": min(r), "raw_s_median": med(r),
               "per_sim_s_harness_ms": 1e3 * med(x[0] for x in h) / sim,
               "per_sim_s_raw_ms": 1e3 * med(r) / sim}
        rec["ratio_min"] = rec["harness_run_s_min"] / rec["raw_s_min"]
        rec["ratio_median"] = rec["harness_run_s_median"] / rec["raw_s_median"]
        rec["ratio_loop_min"] = rec["harness_loop_s_min"] / rec["raw_s_min"]
        rec["ratio_loop_median"] = rec["harness_loop_s_median"] / rec["raw_s_median"]
        # the same in CPU time
        rec.update(harness_cpu_s_min=min(x[3] for x in h), harness_cpu_s_median=med(x[3] for x in h),
                   raw_cpu_s_min=min(rc), raw_cpu_s_median=med(rc))
        rec["ratio_cpu_min"] = rec["harness_cpu_s_min"] / rec["raw_cpu_s_min"]
        rec["ratio_cpu_median"] = rec["harness_cpu_s_median"] / rec["raw_cpu_s_median"]
        if rs:
            rec.update(raw_sampled_s_min=min(rs), raw_sampled_s_median=med(rs),
                       raw_sampled_cpu_s_min=min(rsc), raw_sampled_cpu_s_median=med(rsc),
                       ratio_sampled_min=rec["harness_run_s_min"] / min(rs),
                       ratio_sampled_median=rec["harness_run_s_median"] / med(rs),
                       ratio_sampled_cpu_min=rec["harness_cpu_s_min"] / min(rsc),
                       ratio_sampled_cpu_median=rec["harness_cpu_s_median"] / med(rsc),
                       final_state_sampled_max_diff=float(np.max(np.abs(np.asarray(last[0]) - np.asarray(last_s)))))
        if last[1] is not None:
            rec["final_state_max_diff"] = float(np.max(np.abs(np.asarray(last[0]) - np.asarray(last[1]))))
        out.append(rec)
        print(f"{name:10s} harness {rec['per_sim_s_harness_ms']:8.2f} ms/s   raw {rec['per_sim_s_raw_ms']:8.2f} ms/s   "
              f"ratio {rec['ratio_median']:.2f} (min {rec['ratio_min']:.2f}; run loop alone {rec['ratio_loop_median']:.2f}; "
              f"CPU {rec['ratio_cpu_median']:.2f}, min {rec['ratio_cpu_min']:.2f})"
              + (f"   against raw sampled {rec['ratio_sampled_median']:.2f} (min {rec['ratio_sampled_min']:.2f}; "
                 f"CPU {rec['ratio_sampled_cpu_median']:.2f})" if rs else "")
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
    ap.add_argument("--out", default=None, help="default: bench/results/overhead.json (paper_robot), "
                    "overhead_<model>.json for another model's scenario")
    a = ap.parse_args(argv)
    sc = scenarios.load(a.scenario).with_duration(a.duration)
    if a.out is None:
        model = sc.spec.name
        a.out = str(ROOT / "bench" / "results" / ("overhead.json" if model == "gyrover" else f"overhead_{model}.json"))
    names = [n for n in a.engines.split(",") if n]
    unknown = [n for n in names if n not in RAW]
    if unknown:
        ap.error(f"--engines: no raw loop for {unknown[0]!r}; known: {', '.join(RAW)}")
    rows = measure(names, sc, a.repeats)
    dists = tuple(d for n in names if n in engines.ENGINES for d, _ in engines.spec(n).packages)
    doc = {"scenario": sc.name, "model": sc.spec.name, "duration": a.duration, "repeats": a.repeats,
           "sample_s": 1e-3, "rows": rows,
           "provenance": provenance(dists), "command": ["bench/overhead.py"] + (argv or sys.argv[1:])}
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
