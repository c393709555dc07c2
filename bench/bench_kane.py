"""Benchmark the Kane reference: right-hand-side cost, 10-s run time, convergence, Jacobi drift;
and its speed against sympy's equations lambdified into SciPy's DOP853, per-RHS costs, the
first-run compile (an empty numba cache) and the start-up of the command line.

    python bench/bench_kane.py [--repeats 7] [--out bench/results/kane_bench.json]
                               [--only all|convergence|speed] [--speed-out bench/results/kane_speed.json]
                               [--src DIR]   # the compile and start-up rows for another source tree

Goals (issue "Foundation"): one RHS evaluation <= 2 us; 10 s of paper_robot at rtol 1e-10 in
<= 50 ms wall after warm-up on one core; Jacobi drift over 10 s at rtol 1e-12 < 1e-10 relative.
The convergence reference is the 8th-order method at a fixed step of 2.5e-4 s (no error control,
so independent of the tolerance logic), itself checked against the step 5e-4 s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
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


@numba.njit(cache=True)
def _loop_states(n, X, p, out):
    """n RHS evaluations cycling over the states X (rows of a real run: the trigonometric calls
    cannot be hoisted out of the loop as with one fixed state)."""
    acc = 0.0
    m = X.shape[0]
    for i in range(n):
        rhs(0.001 * (i % m), X[i % m], p, out)
        acc += out[5]
    return acc


def _lambdified(sc):
    """xdot = f(t, x) of paper_robot from sympy's equations (the derivation, not the generated
    code) through ``sympy.lambdify(..., "math")``; the prescribed inputs q7(t), T2(t) and the
    friction come from the compiled accessors (called from Python: ~1 us of the ~50 us)."""
    import sympy as sm

    from gyrowheel.models.gyrover import codegen
    from gyrowheel.models.gyrover.derive import derive
    from gyrowheel.models.gyrover.packed import friction_at, inputs_at

    m = derive()
    sy = m.sym
    rep = codegen.plain_symbols()
    P = lambda e: sm.sympify(e).subs(rep)  # noqa: E731
    q1, q2 = P(sy.q[0]), P(sy.q[1])
    u = [P(x) for x in sy.u]
    xdot = [P(x) for x in m.S * sm.Matrix(sy.u)] + [P(m.forcing[i] / m.Mtilde[i, i]) for i in range(3)]
    args = [q1, q2, sy.q7s] + u + [sy.q7d, sy.q7dd, sy.T2s, sy.tau_rs, sy.tau_ys,
                                   sy.g, sy.M, sy.Rw, sy.I_C, sy.I_G, sy.Omega]
    lam = sm.lambdify(args, xdot, "math")
    p = pack(sc)
    par = sc.params
    consts = (par.g, par.M, par.Rw, par.I_C, par.I_G, sc.initial.Omega)

    def f(t, x):
        q7, q7d, q7dd, T2 = inputs_at(t, p)
        tb, tr, ty = friction_at(p, x[1], x[5], x[6], x[7])
        return np.array(lam(x[0], x[1], q7, x[5], x[6], x[7], q7d, q7dd, T2 + tb, tr, ty, *consts))

    return f


def speed(repeats: int, lam_repeats: int = 3) -> dict:
    """The reference against lambdify + SciPy DOP853 (interleaved, same tolerance, same samples),
    and the reference's costs per RHS evaluation, paper_robot and whipple_benchmark over 10 s."""
    from scipy.integrate import solve_ivp

    from gyrowheel.models.gyrover import integrator as integ
    from gyrowheel.models.gyrover.packed import fall_angle

    out = {}
    sc = scenarios.load("paper_robot")
    ts = engines.sample_times(10.0, 1e-3)
    rtol, atol = 1e-10, 1e-12
    f = _lambdified(sc)
    x0 = initial_state(sc)
    t_ref, t_lam, t_sim, t_solve = [], [], [], []
    integrate(sc, ts, rtol=rtol, atol=atol)  # warm-up (cache load)
    engines.simulate("kane", sc, {}, duration=10.0)
    p = pack(sc)

    def solve_alone():
        Y = np.empty((ts.shape[0] - 1, 8))
        r = integ.solve(p, 0.0, x0.copy(), 0.0, 10.0, ts[1:].copy(), Y, 0, 0, rtol, atol, math.inf, fall_angle(p),
                        np.empty((7, 8)), np.empty((5, 8)), *integ.COEFFS)
        return r

    solve_alone()
    sol = None
    for i in range(max(repeats, lam_repeats)):
        for _ in range(2):
            t0 = time.perf_counter()
            _, X, _, st = integrate(sc, ts, rtol=rtol, atol=atol)
            t_ref.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            engines.simulate("kane", sc, {"rtol": rtol, "atol": atol}, duration=10.0)
            t_sim.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            r = solve_alone()
            t_solve.append(time.perf_counter() - t0)
        if i < lam_repeats:
            t0 = time.perf_counter()
            sol = solve_ivp(f, (0.0, 10.0), x0, method="DOP853", rtol=rtol, atol=atol, t_eval=ts)
            t_lam.append(time.perf_counter() - t0)
    nfev = int(st["nfev"])
    Xl = sol.y.T
    ref_ms = min(t_ref) * 1e3
    out["paper_robot_vs_lambdify"] = {
        "duration_s": 10.0, "rtol": rtol, "atol": atol, "samples": int(ts.shape[0]),
        "reference_ms": {"min": ref_ms, "median": statistics.median(t_ref) * 1e3, "runs": len(t_ref)},
        "lambdify_dop853_ms": {"min": min(t_lam) * 1e3, "median": statistics.median(t_lam) * 1e3, "runs": len(t_lam)},
        "speedup_min_over_min": min(t_lam) / min(t_ref),
        "reference_nfev": nfev, "lambdify_nfev": int(sol.nfev),
        "reference_steps": int(st["steps"]),
        "max_abs_state_difference": float(np.max(np.abs(Xl - X))),
        "lambdify_us_per_rhs": min(t_lam) / sol.nfev * 1e6,
        "what": "reference: gyrowheel.kane.sim.integrate (the compiled DOP853 through the run loop, 10 compiled "
                "calls of 1 s); lambdify: scipy.integrate.solve_ivp(method='DOP853', t_eval=samples) on sympy's "
                "xdot lambdified with the 'math' module; interleaved in one process, min over the runs",
    }
    # per RHS evaluation
    i_min, i_med, o_min, o_med = rhs_cost(sc, repeats)
    xo = np.empty(8)
    Xs = np.ascontiguousarray(X)
    _loop_states(10, Xs, p, xo)
    n = 200_000
    vs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _loop_states(n, Xs, p, xo)
        vs.append((time.perf_counter() - t0) / n)
    out["paper_robot_per_rhs_us"] = {
        "rhs_compiled_loop_one_state": i_min * 1e6,
        "rhs_compiled_loop_trajectory_states": min(vs) * 1e6,
        "rhs_from_python": o_min * 1e6,
        "whole_run_solve_alone": min(t_solve) / int(r[5]) * 1e6,
        "whole_run_kane_sim_integrate": min(t_ref) / nfev * 1e6,
        "whole_run_engines_simulate": min(t_sim) / nfev * 1e6,
        "solve_alone_ms": min(t_solve) * 1e3, "solve_alone_nfev": int(r[5]),
        "engines_simulate_ms": min(t_sim) * 1e3,
        "what": "min over repeats; 'one state' repeats one state (its trigonometric calls hoisted by the compiler: "
                "an underestimate), 'trajectory states' cycles over the run's 10001 rows; 'solve alone' is one "
                "compiled call over 10 s writing all samples; the other two include the run loop (and "
                "engines.simulate its set-up, energy and Jacobi columns)",
    }
    # the bicycle
    wb = scenarios.load("whipple_benchmark")
    engines.simulate("kane", wb, {}, duration=10.0)
    tw = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        trw = engines.simulate("kane", wb, {}, duration=10.0)
        tw.append(time.perf_counter() - t0)
    stw = {k: int(v) for k, v in trw.meta.get("stats", {}).items() if isinstance(v, (int, float))}
    out["whipple_benchmark"] = {"engines_simulate_ms": {"min": min(tw) * 1e3, "median": statistics.median(tw) * 1e3},
                                "stats": stw,
                                "whole_run_us_per_rhs": min(tw) / stw["nfev"] * 1e6 if stw.get("nfev") else None}
    return out


_FIRST_RUN = r"""
import json, sys, time
c0, t0 = time.process_time(), time.perf_counter()
from gyrowheel import engines, scenarios
t1 = time.perf_counter()
sc = scenarios.load(sys.argv[1])
c2, t2 = time.process_time(), time.perf_counter()
engines.simulate("kane", sc, {}, duration=1.0)
c3, t3 = time.process_time(), time.perf_counter()
engines.simulate("kane", sc, {}, duration=1.0)
t4 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "load_s": t2 - t1, "first_simulate_s": t3 - t2, "second_simulate_s": t4 - t3,
                  "first_simulate_cpu_s": c3 - c2, "script_s": t4 - t0, "script_cpu_s": time.process_time() - c0}))
"""


def _env(src: str | None, cache: str | None) -> dict:
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    if cache:
        env["NUMBA_CACHE_DIR"] = cache
    return env


def first_run(src: str | None = None) -> dict:
    """The first run of each model's reference with an empty numba cache (NUMBA_CACHE_DIR a fresh
    temporary folder: compiles everything) and the second process on that cache (loads it)."""
    res = {}
    for name in ("paper_robot", "whipple_benchmark"):
        with tempfile.TemporaryDirectory(prefix="gyrowheel-numba-") as d:
            r = {}
            for label in ("cold", "warm"):
                w0 = time.perf_counter()
                cp = subprocess.run([sys.executable, "-c", _FIRST_RUN, name], env=_env(src, d), capture_output=True,
                                    text=True, check=True)
                r[label] = json.loads(cp.stdout.strip().splitlines()[-1])
                r[label]["wall_s"] = time.perf_counter() - w0
            r["cache_files"] = sum(1 for _ in Path(d).rglob("*.nb*"))
            res[name] = r
    return res


def startup(repeats: int, src: str | None = None) -> dict:
    """Wall of ``python -c pass``, ``gyrowheel --version`` and ``gyrowheel scenarios`` (interleaved
    subprocesses, min and median)."""
    cmds = {"python -c pass": [sys.executable, "-c", "pass"],
            "gyrowheel --version": [sys.executable, "-c", "import sys; from gyrowheel.cli import main; "
                                    "sys.argv = ['gyrowheel', '--version']; sys.exit(main())"],
            "gyrowheel scenarios": [sys.executable, "-c", "import sys; from gyrowheel.cli import main; "
                                    "sys.argv = ['gyrowheel', 'scenarios']; sys.exit(main())"]}
    t = {k: [] for k in cmds}
    for _ in range(repeats):
        for k, c in cmds.items():
            w0 = time.perf_counter()
            subprocess.run(c, env=_env(src, None), capture_output=True, check=True)
            t[k].append(time.perf_counter() - w0)
    out = {k: {"min_s": min(v), "median_s": statistics.median(v)} for k, v in t.items()}
    out["version_over_bare_python"] = out["gyrowheel --version"]["min_s"] / out["python -c pass"]["min_s"]
    return out


def main_speed(a) -> dict:
    res = {"provenance": provenance(("scipy",))}
    res.update(speed(a.repeats))
    res["first_run"] = {} if a.skip_first_run else first_run(a.src)
    res["startup"] = startup(max(a.repeats, 10), a.src)
    res["numba_cache"] = {"NUMBA_CACHE_DIR": os.environ.get("NUMBA_CACHE_DIR", ""),
                          "default": "the __pycache__ folder beside each compiled source (src/gyrowheel/**/__pycache__)"}
    Path(a.speed_out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.speed_out).write_text(json.dumps(res, indent=1, default=float) + "\n")
    v = res["paper_robot_vs_lambdify"]
    c = res["paper_robot_per_rhs_us"]
    print(f"paper_robot 10 s at rtol 1e-10: reference {v['reference_ms']['min']:.1f} ms, lambdify + DOP853 "
          f"{v['lambdify_dop853_ms']['min']:.0f} ms: {v['speedup_min_over_min']:.0f}x "
          f"(nfev {v['reference_nfev']} vs {v['lambdify_nfev']}; states differ by {v['max_abs_state_difference']:.1e})")
    print(f"per RHS: {c['rhs_compiled_loop_trajectory_states']:.3f} us alone (trajectory states), whole run "
          f"{c['whole_run_solve_alone']:.3f} us (one compiled call), {c['whole_run_kane_sim_integrate']:.3f} us "
          f"(kane.sim.integrate), {c['whole_run_engines_simulate']:.3f} us (engines.simulate)")
    for name, r in res["first_run"].items():
        print(f"{name}: first run on an empty cache {r['cold']['first_simulate_s']:.1f} s "
              f"({r['cold']['first_simulate_cpu_s']:.1f} s CPU) "
              f"(process {r['cold']['wall_s']:.1f} s), on the cache {r['warm']['first_simulate_s']:.2f} s "
              f"(process {r['warm']['wall_s']:.2f} s)")
    s = res["startup"]
    print("start-up: " + ", ".join(f"{k} {v['min_s'] * 1e3:.0f} ms" for k, v in s.items() if isinstance(v, dict)))
    print(f"results: {a.speed_out}")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "kane_bench.json"))
    ap.add_argument("--only", choices=("all", "convergence", "speed"), default="all")
    ap.add_argument("--speed-out", default=str(Path(__file__).parent / "results" / "kane_speed.json"))
    ap.add_argument("--src", default=None, help="another source tree (PYTHONPATH) for the first-run and start-up rows")
    ap.add_argument("--skip-first-run", action="store_true", help="leave out the first-run (compile) rows")
    a = ap.parse_args(argv)
    if a.only in ("all", "speed"):
        main_speed(a)
    if a.only == "speed":
        return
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
