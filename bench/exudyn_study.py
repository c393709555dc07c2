"""The Exudyn engine's study: convergence, solvers, model variants, inputs, timing.

    .venv/bin/python bench/exudyn_study.py                 # every section (~3-4 min on 2 cores)
    .venv/bin/python bench/exudyn_study.py convergence     # one or more sections by name

Sections (each writes bench/results/exudyn_<section>.csv and prints a markdown table):

convergence   the four built-in scenarios over 3 s, h = 1e-3 ... 1e-4, default settings; errors
              against the Kane reference (DOP853, rtol = atol = 1e-12) and the fitted order
kane_trap     the same trapezoidal rule applied to the Kane ODE itself: the part of the error
              that belongs to the integrator, not to the Exudyn model
solvers       paper_robot and paper_disk at h = 1e-3: trapezoidal_index2, generalized_alpha
              (spectral radius), newmark_index2 (beta); tree root centre vs contact
newton        Newton tolerance and modified vs full Newton, h = 1e-3 and 1e-4
variants      the rotor as a tree coordinate vs separate rigid bodies (free rotor, 1 s)
inputs        time-varying tilt, T2, friction models: errors at h = 1e-3 and 5e-4 (2 s)
goals         the issue's accuracy goals at h = 1e-3 and the largest h that meets them
timing        wall time per simulated second at h = 1e-3, repeated, side by side

Errors are maxima over the samples (every 1 ms): lean |dq2|, heading |dq1|, path |d(q4, q5)|.
Wall times are for Simulation.run only (set-up excluded), on whatever machine runs this; on
the shared 2-core development machine they vary by +-50 %.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios

OUT = Path(__file__).resolve().parent / "results"
BUILTIN = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
_REF = {}


def reference(sc, T):
    key = (repr(sc.to_dict()), T)
    if key not in _REF:
        _REF[key] = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12}, duration=T)
    return _REF[key]


def errors(t, q, u, ref, upto=None):
    n = len(t)
    r = ref
    m = slice(0, n) if upto is None else slice(0, int(np.searchsorted(t, upto + 1e-9)))
    return {
        "lean": float(np.max(np.abs(q[m, 1] - r["q2"][:n][m]))),
        "heading": float(np.max(np.abs(q[m, 0] - r["q1"][:n][m]))),
        "path": float(np.max(np.hypot(q[m, 3] - r["q4"][:n][m], q[m, 4] - r["q5"][:n][m]))),
        "wheel": float(np.max(np.abs(q[m, 2] - r["q3"][:n][m]))),
        "speeds": float(np.max(np.abs(u[m] - np.column_stack([r["u1"], r["u2"], r["u3"]])[:n][m]))),
    }


def run_exudyn(sc, T, **settings):
    mod = engines.get("exudyn")
    t_s = engines.sample_times(T, 1e-3)
    sim = mod.build(sc.with_duration(T), **settings)
    t0 = time.perf_counter()
    res = sim.run(t_s)
    wall = time.perf_counter() - t0
    return res, wall


def order(hs, es):
    hs, es = np.log(np.asarray(hs)), np.log(np.asarray(es))
    return float(np.polyfit(hs, es, 1)[0])


def write(name, rows):
    OUT.mkdir(exist_ok=True)
    path = OUT / f"exudyn_{name}.csv"
    keys = list(rows[0])
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    print(f"-> {path.relative_to(Path.cwd()) if path.is_relative_to(Path.cwd()) else path}")


def table(rows, cols):
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")


# ------------------------------------------------------------------------------------------------
def convergence():
    hs = (1e-3, 5e-4, 2e-4, 1e-4)
    rows = []
    for name in BUILTIN:
        sc = scenarios.load(name)
        ref = reference(sc, 3.0)
        per = []
        for h in hs:
            res, wall = run_exudyn(sc, 3.0, dt=h)
            e3 = errors(res.t, res.q, res.u, ref)
            e1 = errors(res.t, res.q, res.u, ref, upto=1.0)
            row = {"scenario": name, "h": h, **e3, "lean_1s": e1["lean"], "heading_1s": e1["heading"],
                   "path_1s": e1["path"], "speeds_1s": e1["speeds"],
                   "residual": float(np.max(res.extra["constraint_residual"])),
                   "penetration": float(np.max(np.abs(res.extra["penetration"]))),
                   "wall_per_sim_s": wall / 3.0, "newton_per_step": res.stats["newton_per_step"]}
            rows.append(row)
            per.append(row)
            print(f"{name} h={h:g}: lean {e3['lean']:.3e} heading {e3['heading']:.3e} path {e3['path']:.3e} "
                  f"wall/s {wall / 3:.3f}", flush=True)
        for k in ("lean", "heading", "path"):
            es = [r[k] for r in per]
            if min(es) > 1e-13:
                print(f"  fitted order ({k}): {order(hs, es):.2f}")
    write("convergence", rows)
    table(rows, ["scenario", "h", "lean", "heading", "path", "speeds", "lean_1s", "heading_1s", "path_1s",
                 "wall_per_sim_s", "newton_per_step"])
    print("\nfitted orders (least squares over h = 1e-3 ... 1e-4):")
    for name in BUILTIN:
        per = [r for r in rows if r["scenario"] == name]
        print(f"  {name}: " + ", ".join(f"{k} {order(hs, [r[k] for r in per]):.2f}"
                                         for k in ("lean", "heading", "path") if min(r[k] for r in per) > 1e-13))


def kane_trap():
    """Trapezoidal rule (Newton to 1e-14) on the Kane ODE x' = f(t, x), h = 1e-3, 3 s."""
    from gyrowheel.kane.rhs import pack, rhs_py

    rows = []
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        p = pack(sc)
        ref = reference(sc, 3.0)
        for h in (1e-3, 5e-4):
            ini = sc.initial
            x = np.array([*ini.q, ini.u1, ini.u2, ini.u3])
            X = [x.copy()]
            n = int(round(3.0 / h))
            for k in range(n):
                t = k * h
                f0 = rhs_py(t, x, p)
                J = np.empty((8, 8))
                for j in range(8):
                    d = np.zeros(8)
                    d[j] = 1e-7
                    J[:, j] = (rhs_py(t + h, x + d, p) - rhs_py(t + h, x - d, p)) / 2e-7
                A = np.eye(8) - 0.5 * h * J
                y = x + h * f0
                for _ in range(30):
                    r = y - x - 0.5 * h * (f0 + rhs_py(t + h, y, p))
                    dy = np.linalg.solve(A, r)
                    y -= dy
                    if np.max(np.abs(dy)) < 1e-14:
                        break
                x = y
                X.append(x.copy())
            X = np.array(X)
            stride = int(round(1e-3 / h))
            X = X[::stride]
            t = np.arange(len(X)) * 1e-3
            q = np.column_stack([X[:, :5], np.zeros(len(X))])
            e = errors(t, q, X[:, 5:8], ref)
            exu, _ = run_exudyn(sc, 3.0, dt=h)
            ee = errors(exu.t, exu.q, exu.u, ref)
            rows.append({"scenario": name, "h": h, "kane_trap_lean": e["lean"], "exudyn_lean": ee["lean"],
                         "kane_trap_heading": e["heading"], "exudyn_heading": ee["heading"],
                         "kane_trap_path": e["path"], "exudyn_path": ee["path"]})
            print(rows[-1], flush=True)
    write("kane_trap", rows)
    table(rows, list(rows[0]))


def solvers():
    cases = [("trapezoidal_index2", {}),
             ("generalized_alpha rho=1", {"integrator": "generalized_alpha", "spectral_radius": 1.0}),
             ("generalized_alpha rho=0.9", {"integrator": "generalized_alpha", "spectral_radius": 0.9}),
             ("generalized_alpha rho=0.7", {"integrator": "generalized_alpha", "spectral_radius": 0.7}),
             ("generalized_alpha rho=0.5", {"integrator": "generalized_alpha", "spectral_radius": 0.5}),
             ("newmark_index2 beta=1/6", {"integrator": "newmark_index2", "newmark_beta": 1 / 6}),
             ("newmark_index2 beta=1/12", {"integrator": "newmark_index2", "newmark_beta": 1 / 12}),
             ("newmark_index2 beta=0.3025 gamma=0.6", {"integrator": "newmark_index2", "newmark_beta": 0.3025,
                                                       "newmark_gamma": 0.6}),
             ("trapezoidal_index2 root=contact", {"root": "contact"})]
    rows = []
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        ref = reference(sc, 3.0)
        for label, st in cases:
            res, wall = run_exudyn(sc, 3.0, dt=1e-3, **st)
            e = errors(res.t, res.q, res.u, ref)
            rows.append({"scenario": name, "solver": label, "stop": res.stop.reason, **e,
                         "newton_per_step": res.stats["newton_per_step"], "wall_per_sim_s": wall / 3.0})
            print(f"{name} {label}: lean {e['lean']:.3e} heading {e['heading']:.3e} path {e['path']:.3e}", flush=True)
    write("solvers", rows)
    table(rows, ["scenario", "solver", "lean", "heading", "path", "newton_per_step", "wall_per_sim_s"])


def newton():
    rows = []
    sc = scenarios.load("paper_robot")
    ref = reference(sc, 3.0)
    for h in (1e-3, 1e-4):
        for tol in (1e-6, 1e-8, 1e-10, 1e-12):
            for mod_newton in (True, False):
                if h < 1e-3 and not mod_newton:
                    continue
                res, wall = run_exudyn(sc, 3.0, dt=h, newton_rtol=tol, newton_atol=tol, modified_newton=mod_newton,
                                       diagnostics=False)
                e = errors(res.t, res.q, res.u, ref)
                rows.append({"h": h, "tol": tol, "modified_newton": mod_newton, **e,
                             "newton_per_step": res.stats["newton_per_step"], "jacobians": res.stats["jacobians"],
                             "wall_per_sim_s": wall / 3.0})
                print(rows[-1], flush=True)
    write("newton", rows)
    table(rows, ["h", "tol", "modified_newton", "lean", "heading", "path", "newton_per_step", "jacobians",
                 "wall_per_sim_s"])


def variants():
    """Free rotor: kinematic tree vs rigid bodies, against the tree at h = 2e-5 (1 s)."""
    from gyrowheel.engines.exudyn_engine.rigid import simulate_rigid

    T = 1.0
    sc = scenarios.load("paper_robot").with_duration(T)
    t0 = time.perf_counter()
    ref, _ = run_exudyn(sc, T, dt=2e-5, rotor="free", diagnostics=False)
    print(f"reference (tree, free rotor, h = 2e-5): {time.perf_counter() - t0:.1f} s", flush=True)
    r = {"q1": ref.q[:, 0], "q2": ref.q[:, 1], "q3": ref.q[:, 2], "q4": ref.q[:, 3], "q5": ref.q[:, 4],
         "u1": ref.u[:, 0], "u2": ref.u[:, 1], "u3": ref.u[:, 2]}
    rows = []
    for h in (1e-3, 5e-4, 2e-4, 1e-4):
        res, wall = run_exudyn(sc, T, dt=h, rotor="free", diagnostics=False)
        e = errors(res.t, res.q, res.u, r)
        rows.append({"model": "kinematic tree", "h": h, "ok": res.stop.reason == "end", **e,
                     "newton_per_step": res.stats["newton_per_step"], "wall_per_sim_s": wall / T})
        print(rows[-1], flush=True)
        for node in ("euler_parameters", "rotation_vector"):
            d = simulate_rigid(sc, dt=h, node=node)
            n = len(d["t"])
            ok = d["ok"] and n == len(res.t)
            e = errors(d["t"], d["q"], d["u"], r) if n > 1 else {k: math.nan for k in e}
            rows.append({"model": f"rigid bodies ({node})", "h": h, "ok": ok, **e,
                         "newton_per_step": d["newton_per_step"], "wall_per_sim_s": d["wall_s"] / T})
            print(rows[-1], flush=True)
    write("variants", rows)
    table(rows, ["model", "h", "ok", "lean", "heading", "path", "newton_per_step", "wall_per_sim_s"])


INPUT_CASES = {
    "tilt step (0 -> 0.3 rad/s, rise 0.3 s at 0.2 s)":
        {"inputs": {"T1eq": {"type": "step", "t0": 0.2, "before": 0.0, "after": 0.3, "rise": 0.3}}},
    "tilt sine (0.3 rad/s, 1 Hz, phase 0)":
        {"inputs": {"T1eq": {"type": "sine", "amplitude": 0.3, "frequency": 1.0, "phase": 0.0}}},
    "constant tilt q7 = 0.3": {"initial": {"q2_deg": 20.0, "u3": 15.0, "q7": 0.3}},
    "T2 sine (0.3 N m, 2 Hz)": {"inputs": {"T2": {"type": "sine", "amplitude": 0.3, "frequency": 2.0}}},
    "friction bearing mu = 0.1": {"friction": {"model": "bearing", "mu": 0.1}},
    "friction rolling mu = 0.1": {"friction": {"model": "rolling", "mu": 0.1}},
    "friction yaw_pitch 0.1, 0.01": {"friction": {"model": "yaw_pitch", "mu_yaw": 0.1, "mu_pitch": 0.01}},
}


def inputs():
    T = 2.0
    rows = []
    for label, d in INPUT_CASES.items():
        spec = {"name": "case", "duration": T, "initial": {"q2_deg": 20.0, "u3": 15.0}}
        spec.update(d)
        sc = scenarios.from_dict(spec)
        ref = reference(sc, T)
        base = reference(scenarios.load("paper_robot"), T)
        effect = float(np.max(np.abs(ref["q2"] - base["q2"])) + np.max(np.abs(ref["q1"] - base["q1"])))
        es = []
        for h in (1e-3, 5e-4):
            res, wall = run_exudyn(sc, T, dt=h)
            e = errors(res.t, res.q, res.u, ref)
            es.append(e)
            rows.append({"case": label, "h": h, **e, "effect_on_q1_q2": effect,
                         "tilt_residual": float(np.max(np.abs(res.extra.get("tilt_residual", np.zeros(1))))),
                         "wall_per_sim_s": wall / T})
            print(rows[-1], flush=True)
        rows[-1]["order_lean"] = rows[-2]["order_lean"] = math.log(es[0]["lean"] / es[1]["lean"]) / math.log(2)
    write("inputs", rows)
    table(rows, ["case", "h", "lean", "heading", "path", "order_lean", "effect_on_q1_q2", "tilt_residual",
                 "wall_per_sim_s"])


def timing():
    T = 3.0
    cases = [("default (centre, diagnostics)", "paper_robot", {}),
             ("no diagnostics", "paper_robot", {"diagnostics": False}),
             ("root contact", "paper_robot", {"root": "contact"}),
             ("full Newton", "paper_robot", {"modified_newton": False}),
             ("Newton tol 1e-12", "paper_robot", {"newton_rtol": 1e-12, "newton_atol": 1e-12}),
             ("h = 5e-4", "paper_robot", {"dt": 5e-4}),
             ("default", "paper_disk", {}),
             ("default", "steady_turn_robot", {}),
             ("default", "steady_turn_disk", {})]
    walls = {i: [] for i in range(len(cases))}
    for rep in range(5):
        for i, (_, name, st) in enumerate(cases):
            _, wall = run_exudyn(scenarios.load(name), T, **st)
            walls[i].append(wall / T)
    rows = [{"case": label, "scenario": name, "min_wall_per_sim_s": min(walls[i]),
             "median_wall_per_sim_s": float(np.median(walls[i]))} for i, (label, name, _) in enumerate(cases)]
    write("timing", rows)
    table(rows, ["case", "scenario", "min_wall_per_sim_s", "median_wall_per_sim_s"])


def goals():
    """The issue's goals on paper_robot (3 s): lean <= 5e-4 rad, heading <= 2e-3 rad, path <= 1e-4 m;
    paper_disk: lean and path <= 1e-4; at most 0.2 s of wall time per simulated second."""
    rows = []
    for name, hs in (("paper_robot", (1e-3, 9e-4, 8.5e-4, 8e-4)), ("paper_disk", (1e-3,))):
        sc = scenarios.load(name)
        ref = reference(sc, 3.0)
        for h in hs:
            walls = []
            for _ in range(3):
                res, wall = run_exudyn(sc, 3.0, dt=h)
                walls.append(wall / 3.0)
            e = errors(res.t, res.q, res.u, ref)
            if name == "paper_robot":
                met = e["lean"] <= 5e-4 and e["heading"] <= 2e-3 and e["path"] <= 1e-4
            else:
                met = e["lean"] <= 1e-4 and e["path"] <= 1e-4
            rows.append({"scenario": name, "h": h, "h_effective": res.stats["h"], **e,
                         "goals_met": met and min(walls) <= 0.2, "min_wall_per_sim_s": min(walls)})
            print(rows[-1], flush=True)
    write("goals", rows)
    table(rows, ["scenario", "h", "h_effective", "lean", "heading", "path", "goals_met", "min_wall_per_sim_s"])


SECTIONS = {"convergence": convergence, "kane_trap": kane_trap, "solvers": solvers, "newton": newton,
            "variants": variants, "inputs": inputs, "goals": goals, "timing": timing}

if __name__ == "__main__":
    names = sys.argv[1:] or list(SECTIONS)
    for n in names:
        if n not in SECTIONS:
            sys.exit(f"unknown section {n!r}; known: {', '.join(SECTIONS)}")
    for n in names:
        print(f"\n## {n}\n", flush=True)
        SECTIONS[n]()
