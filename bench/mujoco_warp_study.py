"""MuJoCo Warp against C MuJoCo and the reference (issue 21 item 2): docs/engines/mujoco_warp.md.

    .venv/bin/python bench/mujoco_warp_study.py [--duration 3] [--out bench/results/mujoco_warp_study.json]

1. **Step by step against C MuJoCo** on the same compiled model (paper_robot at the defaults:
   RK4, dt 1 ms): the largest qpos/qvel difference after 1, 10, 100 and 1000 steps, from the same
   state, C MuJoCo started (a) from the float64 state and (b) from the state rounded to float32
   as MuJoCo Warp holds it, which separates the state's rounding from the float32 arithmetic.
2. **Against the reference** (Kane, rtol 1e-12) over ``--duration`` s of paper_robot at the
   defaults, beside C MuJoCo's run: lean, heading and path errors; and each integrator over 1 s.
3. **Cost**: wall per simulated second one by one, and the wall of one step of nworld worlds at
   once (nworld = 1, 8, 64, 512: the batched path's throughput in world-steps per second) beside
   C MuJoCo's ``rollout`` of the same steps.
Machine, versions and load average recorded; Warp's kernels compiled before the clock starts.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def step_by_step(sc):
    import mujoco

    from gyrowheel import engines
    from gyrowheel.engines.mujoco.warp.rollout import WarpRollout, warp_device

    st = engines.spec("mujoco").make(sc, {})
    m = st.model
    wr = WarpRollout(m, warp_device("cpu"))
    ctrl = st.controls(0, 1000)
    s0 = st.state0.copy()
    out = []
    warp_states = wr(m, st.data, s0, ctrl, np.zeros((1, m.nv)), 1000)[0]
    for start, label in ((s0, "float64 start"), (s0.astype(np.float32).astype(float), "float32-rounded start")):
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, start, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        c_states = []
        for k in range(1000):
            d.ctrl[:] = ctrl[k]
            mujoco.mj_step(m, d)
            c_states.append(np.concatenate([[d.time], d.qpos, d.qvel]))
        c_states = np.array(c_states)
        for n in (1, 10, 100, 1000):
            dq = np.abs(warp_states[n - 1, 1:1 + m.nq] - c_states[n - 1, 1:1 + m.nq]).max()
            dv = np.abs(warp_states[n - 1, 1 + m.nq:] - c_states[n - 1, 1 + m.nq:]).max()
            out.append({"C start": label, "steps": n, "qpos_max_diff": float(dq), "qvel_max_diff": float(dv)})
            print(f"  {label:24s} after {n:5d} steps: qpos {dq:.3g}, qvel {dv:.3g}", flush=True)
    return out


def accuracy(sc, duration):
    from gyrowheel import engines, metrics
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=duration)
    rows = []
    for eng, settings in (("mujoco", {}), ("mujoco_warp", {"device": "cpu"})):
        t0 = time.perf_counter()
        tr = engines.simulate(eng, sc, settings, duration=duration)
        wall = time.perf_counter() - t0
        m = metrics.all_metrics(tr, ref)
        row = {"engine": eng, "duration": duration, "stop": tr.stop.reason, "wall_s": wall,
               "wall_per_sim_s": wall / duration, **{k: float(m[k]) for k in
                                                     ("err_lean_max", "err_heading_max", "err_path_max",
                                                      "drift_max_rel")}}
        rows.append(row)
        print(f"  {eng:12s} {duration:g} s: lean {np.degrees(row['err_lean_max']):.3g} deg, heading "
              f"{np.degrees(row['err_heading_max']):.3g} deg, path {100 * row['err_path_max']:.3g} cm, "
              f"drift {row['drift_max_rel']:.2g}, {wall:.1f} s wall", flush=True)
    return rows


def integrators(sc):
    from gyrowheel import engines, metrics
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=1.0)
    rows = []
    for integ in ("RK4", "implicitfast", "Euler"):
        for eng in ("mujoco", "mujoco_warp"):
            settings = {"integrator": integ, **({"device": "cpu"} if eng == "mujoco_warp" else {})}
            tr = engines.simulate(eng, sc, settings, duration=1.0)
            m = metrics.all_metrics(tr, ref)
            rows.append({"engine": eng, "integrator": integ, "stop": tr.stop.reason,
                         "err_lean_max": float(m["err_lean_max"]), "drift_max_rel": float(m["drift_max_rel"])})
            print(f"  {eng:12s} {integ:13s} 1 s: lean {np.degrees(m['err_lean_max']):.3g} deg, "
                  f"drift {m['drift_max_rel']:.2g} ({tr.stop.reason})", flush=True)
    return rows


def batched_cost(sc, nsteps=20):
    import mujoco
    import mujoco_warp as mjw
    import warp as wp
    from mujoco import rollout as mj_rollout

    from gyrowheel import engines
    from gyrowheel.engines.mujoco.warp.rollout import WarpRollout, warp_device

    st = engines.spec("mujoco").make(sc, {})
    m = st.model
    rows = []
    for nworld in (1, 8, 64, 512):
        wr = WarpRollout(m, warp_device("cpu"), nworld=nworld)
        wr.put(np.tile(st.state0, (nworld, 1)), np.tile(st.controls(0, 1)[0], (nworld, 1)))
        with wp.ScopedDevice("cpu"):
            mjw.step(wr.m, wr.d)  # compiled already; one warm step
            t0 = time.perf_counter()
            for _ in range(nsteps):
                mjw.step(wr.m, wr.d)
            wp.synchronize()
            warp_s = (time.perf_counter() - t0) / nsteps
        ctrl = np.tile(st.controls(0, nsteps)[None], (nworld, 1, 1))
        with mj_rollout.Rollout(nthread=os.cpu_count()) as ro:
            t0 = time.perf_counter()
            ro.rollout(m, [mujoco.MjData(m) for _ in range(os.cpu_count())], np.tile(st.state0, (nworld, 1)), ctrl,
                       nstep=nsteps)
            c_s = (time.perf_counter() - t0) / nsteps
        rows.append({"nworld": nworld, "warp_step_s": warp_s, "warp_world_steps_per_s": nworld / warp_s,
                     "c_rollout_step_s": c_s, "c_world_steps_per_s": nworld / c_s, "c_threads": os.cpu_count()})
        print(f"  nworld {nworld:4d}: Warp CPU {1e3 * warp_s:.1f} ms a step ({nworld / warp_s:.3g} world-steps/s); "
              f"C rollout on {os.cpu_count()} threads {1e3 * c_s:.3f} ms ({nworld / c_s:.3g} world-steps/s)", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "mujoco_warp_study.json"))
    a = ap.parse_args(argv)
    from gyrowheel import engines, scenarios
    from gyrowheel.provenance import provenance

    sc = scenarios.load("paper_robot")
    engines.simulate("mujoco_warp", sc, {"device": "cpu"}, duration=0.002)  # Warp's kernels compiled
    load0 = os.getloadavg()
    res = {"provenance": provenance(("mujoco", "mujoco-warp", "warp-lang")), "load_before": load0}
    print("1. step by step against C MuJoCo (paper_robot, RK4, dt 1 ms)", flush=True)
    res["step_by_step"] = step_by_step(sc)
    print("3. cost of one step of nworld worlds", flush=True)
    res["batched"] = batched_cost(sc)
    print(f"2. against the reference over {a.duration:g} s", flush=True)
    res["accuracy"] = accuracy(sc, a.duration)
    print("   integrators over 1 s", flush=True)
    res["integrators"] = integrators(sc)
    res["load_after"] = os.getloadavg()
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(a.out)


if __name__ == "__main__":
    main()
