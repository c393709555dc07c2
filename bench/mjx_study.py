"""MuJoCo MJX against C MuJoCo and the reference (issue 21 item 1): docs/engines/mjx.md.

    .venv/bin/python bench/mjx_study.py [--duration 3] [--out bench/results/mjx_study.json]

1. **Step by step against C MuJoCo** on the same compiled model (paper_robot, the mjx engine's
   defaults: RK4, dt 1 ms, preload 0; C MuJoCo on the same MjModel): the largest qpos/qvel
   difference after 1, 10, 100 and 1000 steps, at float64 and float32, for RK4 and Euler; and
   against a textbook RK4 written with C MuJoCo's own forward pass (``mj_forward`` at each stage:
   MJX's scheme), which separates MJX's arithmetic from C MuJoCo's RK4.
2. **Against the reference** (Kane, rtol 1e-12) over ``--duration`` s of paper_robot, MJX at
   float64 and float32 beside C MuJoCo at preload 0 (the same model) and at its default preload.
3. **Cost**: wall per simulated second one by one; one vmapped chunk of nworld worlds (nworld = 1, 8,
   64, 512: world-steps per second) beside C MuJoCo's ``rollout`` of the same steps on the
   machine's threads; the first compilation's time of each (run with an empty persistent compilation cache,
   GYROWHEEL_JAX_CACHE, to measure compilations rather than loads).
4. **The bicycle** (whipple_benchmark, 0.2 s) against C MuJoCo's run, per precision.
Machine, versions and load average recorded. The JSON is written after each part.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NSTEP = (1, 10, 100, 1000)


def c_states(m, s0, ctrl, n, textbook=False):
    """n C MuJoCo steps (mj_step), or a textbook RK4 of mj_forward at each stage (MJX's scheme)."""
    import mujoco

    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, s0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    h, out = m.opt.timestep, []
    for k in range(n):
        d.ctrl[:] = ctrl[k]
        if not textbook:
            mujoco.mj_step(m, d)
        else:
            q0, v0, t0 = d.qpos.copy(), d.qvel.copy(), d.time
            mujoco.mj_forward(m, d)
            F, V = [d.qacc.copy()], [v0]
            for a in (0.5, 0.5, 1.0):
                q = q0.copy()
                mujoco.mj_integratePos(m, q, a * V[-1], h)
                d.qpos[:], d.qvel[:] = q, v0 + a * F[-1] * h
                mujoco.mj_forward(m, d)
                F.append(d.qacc.copy())
                V.append(d.qvel.copy())
            B = (1 / 6, 1 / 3, 1 / 3, 1 / 6)
            q = q0.copy()
            mujoco.mj_integratePos(m, q, sum(b * v for b, v in zip(B, V)), h)
            d.qpos[:], d.qvel[:], d.time = q, v0 + h * sum(b * f for b, f in zip(B, F)), t0 + h
        out.append(np.concatenate([[d.time], d.qpos, d.qvel]))
    return np.array(out)


def step_by_step(sc):
    from gyrowheel import engines
    from gyrowheel.engines.mujoco.mjx.rollout import MjxRollout

    rows = []
    for integ, precision in (("RK4", "float64"), ("Euler", "float64"), ("RK4", "float32")):
        st = engines.spec("mujoco").make(sc, {"preload": 0.0, "integrator": integ})
        m = st.model
        ctrl = st.controls(0, 1000)
        r = MjxRollout(m, precision, length=250)
        t0 = time.perf_counter()
        r(m, st.data, st.state0, ctrl[:1], np.zeros((1, m.nv)), 1)
        compile_s = time.perf_counter() - t0
        xs = r(m, st.data, st.state0, ctrl, np.zeros((1, m.nv)), 1000)[0]
        refs = {"C mj_step": c_states(m, st.state0, ctrl, 1000)}
        if integ == "RK4":
            refs["textbook RK4 of C mj_forward"] = c_states(m, st.state0, ctrl, 1000, textbook=True)
        for label, cs in refs.items():
            dq_all = np.abs(xs[:, 1:1 + m.nq] - cs[:, 1:1 + m.nq]).max(axis=1)
            first = int(np.argmax(dq_all > 1e-9)) + 1 if (dq_all > 1e-9).any() else None
            for n in NSTEP:
                dq = float(dq_all[n - 1])
                dv = float(np.abs(xs[n - 1, 1 + m.nq:] - cs[n - 1, 1 + m.nq:]).max())
                rows.append({"integrator": integ, "precision": precision, "against": label, "steps": n,
                             "qpos_max_diff": dq, "qvel_max_diff": dv, "first_step_qpos_over_1e-9": first,
                             "compile_s": compile_s})
                print(f"  {integ:5s} {precision} vs {label:28s} after {n:5d}: qpos {dq:.3g}, qvel {dv:.3g} "
                      f"(first step > 1e-9: {first}; compile {compile_s:.0f} s)", flush=True)
    return rows


def accuracy(sc, duration):
    from gyrowheel import engines, metrics
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=duration)
    rows = []
    for eng, settings in (("mujoco", {}), ("mujoco", {"preload": 0.0}), ("mjx", {}), ("mjx", {"precision": "float32"})):
        t0 = time.perf_counter()
        tr = engines.simulate(eng, sc, settings, duration=duration)
        wall = time.perf_counter() - t0
        m = metrics.all_metrics(tr, ref)
        row = {"engine": eng, "settings": settings, "duration": duration, "stop": tr.stop.reason, "wall_s": wall,
               "engine_s": tr.meta["stats"]["engine_s"], "wall_per_sim_s": wall / duration,
               **{k: float(m[k]) for k in ("err_lean_max", "err_heading_max", "err_path_max", "drift_max_rel")}}
        rows.append(row)
        print(f"  {eng:7s} {json.dumps(settings):26s} {duration:g} s: lean {np.degrees(row['err_lean_max']):.3g} deg, "
              f"heading {np.degrees(row['err_heading_max']):.3g} deg, path {100 * row['err_path_max']:.3g} cm, "
              f"drift {row['drift_max_rel']:.2g}, {wall:.1f} s wall", flush=True)
    return rows


def batched_cost(sc, nsteps=20):
    import mujoco
    from mujoco import rollout as mj_rollout

    from gyrowheel import engines
    from gyrowheel.engines.mujoco.mjx.rollout import MjxRollout

    st = engines.spec("mujoco").make(sc, {"preload": 0.0})
    m = st.model
    r = MjxRollout(m, "float64", length=nsteps)
    ctrl1 = st.controls(0, nsteps)
    rows = []
    for nworld in (1, 8, 64, 512):
        states = np.tile(st.state0, (nworld, 1))
        ctrl = np.tile(ctrl1[None], (nworld, 1, 1))
        t0 = time.perf_counter()
        r.batch(states, ctrl)
        compile_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        xs = r.batch(states, ctrl)[0]
        mjx_s = (time.perf_counter() - t0) / nsteps
        nthread = os.cpu_count()
        with mj_rollout.Rollout(nthread=nthread) as ro:
            t0 = time.perf_counter()
            cs, _ = ro.rollout(m, [mujoco.MjData(m) for _ in range(nthread)], states, ctrl, nstep=nsteps)
            c_s = (time.perf_counter() - t0) / nsteps
        rows.append({"nworld": nworld, "nsteps": nsteps, "mjx_step_s": mjx_s, "mjx_world_steps_per_s": nworld / mjx_s,
                     "mjx_compile_s": compile_s, "c_rollout_step_s": c_s, "c_world_steps_per_s": nworld / c_s,
                     "c_threads": nthread, "max_state_diff_from_c": float(np.abs(xs - cs).max())})
        print(f"  nworld {nworld:4d}: MJX {1e3 * mjx_s:.2f} ms a step ({nworld / mjx_s:.3g} world-steps/s, compile "
              f"{compile_s:.0f} s); C rollout on {nthread} threads {1e3 * c_s:.3f} ms ({nworld / c_s:.3g} "
              f"world-steps/s)", flush=True)
    return rows


def bicycle(duration=0.2):
    """whipple_benchmark at the defaults: MJX's roll and steer against C MuJoCo's run of the same model."""
    from gyrowheel import engines, scenarios

    sc = scenarios.load("whipple_benchmark")
    out = {}
    for precision in ("float64", "float32"):
        tr = engines.simulate("mjx", sc, {"precision": precision}, duration=duration)
        c = engines.simulate("mujoco", sc, duration=duration)
        out[precision] = {"duration": duration, "stop": tr.stop.reason,
                          **{k: float(np.abs(tr[k] - c[k]).max()) for k in ("roll", "steer")}}
        print(f"  bicycle {precision} {duration:g} s: roll {out[precision]['roll']:.3g}, steer "
              f"{out[precision]['steer']:.3g} rad from C MuJoCo", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "mjx_study.json"))
    ap.add_argument("--parts", default="1,2,3,4")
    a = ap.parse_args(argv)
    from gyrowheel import scenarios
    from gyrowheel.provenance import provenance

    sc = scenarios.load("paper_robot")
    res = {"provenance": provenance(("mujoco", "mujoco-mjx", "jax", "jaxlib")), "load_before": os.getloadavg()}
    out = Path(a.out)
    parts = a.parts.split(",")
    if "1" in parts:
        print("1. step by step against C MuJoCo (paper_robot, dt 1 ms, preload 0)", flush=True)
        res["step_by_step"] = step_by_step(sc)
        out.write_text(json.dumps(res, indent=1))
    if "2" in parts:
        print(f"2. against the reference over {a.duration:g} s", flush=True)
        res["accuracy"] = accuracy(sc, a.duration)
        out.write_text(json.dumps(res, indent=1))
    if "3" in parts:
        print("3. cost of one vmapped chunk of nworld worlds", flush=True)
        res["batched"] = batched_cost(sc)
        out.write_text(json.dumps(res, indent=1))
    if "4" in parts:
        print("4. the bicycle against C MuJoCo", flush=True)
        res["bicycle"] = bicycle()
    res["load_after"] = os.getloadavg()
    out.write_text(json.dumps(res, indent=1))
    print(a.out)


if __name__ == "__main__":
    main()
