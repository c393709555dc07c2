"""The Exudyn engine's study: convergence, solvers, model variants, inputs, timing.

    .venv/bin/python bench/exudyn_study.py                 # every group (~4 min on 2 cores)
    .venv/bin/python bench/exudyn_study.py convergence     # one or more groups by name

Groups (each writes bench/results/exudyn_<group>.csv through gyrowheel.harness.study and prints
its rows):

convergence   the four built-in scenarios over 3 s, h = 1e-3 ... 1e-4, default settings; errors
              against the Kane reference (DOP853, rtol = atol = 1e-12) and the fitted order
kane_trap     the same trapezoidal rule applied to the Kane ODE itself: the part of the error
              that belongs to the integrator, not to the Exudyn model
solvers       paper_robot and paper_disk at h = 1e-3: trapezoidal_index2, generalized_alpha
              (spectral radius), newmark_index2 (beta); tree root centre vs contact
newton        Newton tolerance and modified vs full Newton, h = 1e-3 and 1e-4
variants      the rotor as a tree coordinate vs separate rigid bodies (free rotor, 1 s; study
              code in bench/exudyn_rigid.py), against the tree at h = 2e-5
inputs        time-varying tilt, T2, friction models: errors at h = 1e-3 and 5e-4 (2 s)
goals         the issue's accuracy goals at h = 1e-3 and the largest h that meets them
timing        wall time per simulated second at h = 1e-3, repeated, side by side

Errors are maxima over the samples (every 1 ms): err_q2_max (lean), err_q1_max (heading),
err_path_max. Wall times are the run loop's (set-up excluded), on whatever machine runs this.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from gyrowheel import engines, scenarios  # noqa: E402
from gyrowheel.harness.study import Variant, reference, run_study, write_rows  # noqa: E402

OUT = Path(__file__).resolve().parent / "results"
BUILTIN = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
ENGINE = "exudyn"


def _errors(t, q, u, r, upto=None) -> dict:
    """Lean, heading, path, wheel and speed errors of (t, q, u) against trajectory-like r."""
    n = len(t)
    m = slice(0, n) if upto is None else slice(0, int(np.searchsorted(t, upto + 1e-9)))
    ru = np.column_stack([r["u1"], r["u2"], r["u3"]])[:n]
    return {
        "lean": float(np.max(np.abs(q[m, 1] - r["q2"][:n][m]))),
        "heading": float(np.max(np.abs(q[m, 0] - r["q1"][:n][m]))),
        "path": float(np.max(np.hypot(q[m, 3] - r["q4"][:n][m], q[m, 4] - r["q5"][:n][m]))),
        "wheel": float(np.max(np.abs(q[m, 2] - r["q3"][:n][m]))),
        "speeds": float(np.max(np.abs(u[m] - ru[m]))),
    }


def _measure(tr, ref) -> dict:
    """The study's own columns: the first second's errors, Newton work, the effective step."""
    e1 = _errors(tr.t, tr.q, tr.u, ref, upto=1.0)
    st = tr.meta["stats"]
    out = {"lean_1s": e1["lean"], "heading_1s": e1["heading"], "path_1s": e1["path"],
           "speeds_1s": e1["speeds"], "newton_per_step": st["newton_per_step"], "h_effective": st["h"]}
    if "tilt_residual" in tr.columns:
        out["tilt_residual"] = float(np.max(np.abs(tr["tilt_residual"])))
    return out


def _order(rows, key="err_q2_max", knob="dt") -> float:
    hs = [json_settings(r)[knob] for r in rows]
    es = [r[key] for r in rows]
    if min(es) <= 1e-13:
        return math.nan
    return float(np.polyfit(np.log(hs), np.log(es), 1)[0])


def json_settings(row) -> dict:
    import json

    return json.loads(row["settings"])


def _study(group, variants, **kw):
    return run_study(ENGINE, variants, study=group, out=OUT, measure=_measure, **kw)


# ------------------------------------------------------------------------------------------------
def convergence(duration=3.0, names=BUILTIN, hs=(1e-3, 5e-4, 2e-4, 1e-4)):
    rows = _study("convergence", [Variant(f"h={h:g}", name, {"dt": h}) for name in names for h in hs],
                  duration=duration)
    for name in names:
        per = [r for r in rows if r["scenario"] == name]
        print(f"  {name}: fitted order " + ", ".join(
            f"{k} {_order(per, k):.2f}" for k in ("err_q2_max", "err_q1_max", "err_path_max")))
    return rows


def _trapezoidal_kane(sc, h, T):
    """The trapezoidal rule (Newton to 1e-14) on the Kane ODE x' = f(t, x): states every 1 ms."""
    from gyrowheel.models.gyrover.dynamics import rhs_py
    from gyrowheel.models.gyrover.packed import pack

    p = pack(sc)
    ini = sc.initial
    x = np.array([*ini.q, ini.u1, ini.u2, ini.u3])
    X = [x.copy()]
    for k in range(int(round(T / h))):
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
            dy = np.linalg.solve(A, y - x - 0.5 * h * (f0 + rhs_py(t + h, y, p)))
            y -= dy
            if np.max(np.abs(dy)) < 1e-14:
                break
        x = y
        X.append(x.copy())
    X = np.array(X)[:: int(round(1e-3 / h))]
    return np.arange(len(X)) * 1e-3, np.column_stack([X[:, :5], np.zeros(len(X))]), X[:, 5:8]


def kane_trap(T=3.0):
    rows = []
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        ref = reference(name, T, 1e-3)
        for h in (1e-3, 5e-4):
            e = _errors(*_trapezoidal_kane(sc, h, T), ref)
            ex = _study("kane_trap_exudyn", [Variant(f"h={h:g}", name, {"dt": h})], duration=T)[0]
            rows.append({"study": "kane_trap", "label": f"h={h:g}", "engine": ENGINE, "scenario": name,
                         "duration": T, "kane_trap_lean": e["lean"], "exudyn_lean": ex["err_q2_max"],
                         "kane_trap_heading": e["heading"], "exudyn_heading": ex["err_q1_max"],
                         "kane_trap_path": e["path"], "exudyn_path": ex["err_path_max"]})
            print(rows[-1], flush=True)
    write_rows(OUT / "exudyn_kane_trap.csv", rows, ENGINE)
    (OUT / "exudyn_kane_trap_exudyn.csv").unlink(missing_ok=True)
    (OUT / "exudyn_kane_trap_exudyn.json").unlink(missing_ok=True)
    return rows


SOLVERS = (  # label, settings at h = 1e-3
    ("trapezoidal_index2", {}),
    ("generalized_alpha rho=1", {"integrator": "generalized_alpha", "spectral_radius": 1.0}),
    ("generalized_alpha rho=0.9", {"integrator": "generalized_alpha", "spectral_radius": 0.9}),
    ("generalized_alpha rho=0.7", {"integrator": "generalized_alpha", "spectral_radius": 0.7}),
    ("generalized_alpha rho=0.5", {"integrator": "generalized_alpha", "spectral_radius": 0.5}),
    ("newmark_index2 beta=1/6", {"integrator": "newmark_index2", "newmark_beta": 1 / 6}),
    ("newmark_index2 beta=1/12", {"integrator": "newmark_index2", "newmark_beta": 1 / 12}),
    ("newmark_index2 beta=0.3025 gamma=0.6", {"integrator": "newmark_index2", "newmark_beta": 0.3025,
                                              "newmark_gamma": 0.6}),
    ("trapezoidal_index2 root=contact", {"root": "contact"}),
)


def solvers():
    return _study("solvers", [Variant(label, name, {"dt": 1e-3, **st})
                              for name in ("paper_robot", "paper_disk") for label, st in SOLVERS], duration=3.0)


def newton():
    vs = [Variant(f"h={h:g} tol={tol:g} modified={m}", "paper_robot",
                  {"dt": h, "newton_rtol": tol, "newton_atol": tol, "modified_newton": m, "diagnostics": False})
          for h in (1e-3, 1e-4) for tol in (1e-6, 1e-8, 1e-10, 1e-12) for m in (True, False)
          if m or h >= 1e-3]
    return _study("newton", vs, duration=3.0)


def variants(T=1.0, hs=(1e-3, 5e-4, 2e-4, 1e-4)):
    """Free rotor: kinematic tree vs rigid bodies, against the tree at h = 2e-5."""
    from exudyn_rigid import simulate_rigid

    sc = scenarios.load("paper_robot").with_duration(T)
    t0 = time.perf_counter()
    ref = engines.simulate(ENGINE, sc, {"dt": 2e-5, "rotor": "free", "diagnostics": False})
    print(f"reference (tree, free rotor, h = 2e-5): {time.perf_counter() - t0:.1f} s", flush=True)
    rows = []
    for h in hs:
        tr = engines.simulate(ENGINE, sc, {"dt": h, "rotor": "free", "diagnostics": False})
        rows.append({"study": "variants", "label": "kinematic tree", "engine": ENGINE, "scenario": sc.name,
                     "duration": T, "h": h, "ok": tr.stop.reason == "end", **_errors(tr.t, tr.q, tr.u, ref),
                     "newton_per_step": tr.meta["stats"]["newton_per_step"],
                     "wall_per_sim_s": tr.meta["timing"]["wall_per_sim_s"]})
        print(rows[-1], flush=True)
        for node in ("euler_parameters", "rotation_vector"):
            d = simulate_rigid(sc, dt=h, node=node)
            n = len(d["t"])
            e = _errors(d["t"], d["q"], d["u"], ref) if n > 1 else {k: math.nan for k in rows[-1] if k in
                                                                     ("lean", "heading", "path", "wheel", "speeds")}
            rows.append({"study": "variants", "label": f"rigid bodies ({node})", "engine": ENGINE,
                         "scenario": sc.name, "duration": T, "h": h, "ok": d["ok"] and n == len(tr.t), **e,
                         "newton_per_step": d["newton_per_step"], "wall_per_sim_s": d["wall_s"] / T})
            print(rows[-1], flush=True)
    write_rows(OUT / "exudyn_variants.csv", rows, ENGINE)
    return rows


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


def _toml(d: dict, prefix: str = "") -> str:
    """A scenario dict as TOML (scalars first, then one table per nested dict)."""
    head = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in d.items() if not isinstance(v, dict))
    if prefix and head:
        head = f"[{prefix}]\n" + head
    return head + "".join(_toml(v, f"{prefix}.{k}" if prefix else k) for k, v in d.items() if isinstance(v, dict))


def _case_file(folder: Path, i: int, extra: dict, T: float) -> str:
    spec = {"name": f"case{i}", "duration": T, "initial": {"q2_deg": 20.0, "u3": 15.0}}
    spec.update(extra)
    path = folder / f"case{i}.toml"
    path.write_text(_toml(spec))
    return str(path)


def inputs(T=2.0, hs=(1e-3, 5e-4)):
    with tempfile.TemporaryDirectory() as tmp:
        files = {label: _case_file(Path(tmp), i, d, T) for i, (label, d) in enumerate(INPUT_CASES.items())}
        rows = _study("inputs", [Variant(label, f, {"dt": h}) for label, f in files.items() for h in hs], duration=T)
    for r in rows:  # the scenario column: the case, not the temporary file
        r["scenario"] = r["label"]
    for a, b in zip(rows[::2], rows[1::2]):
        a["order_lean"] = b["order_lean"] = math.log(a["err_q2_max"] / b["err_q2_max"]) / math.log(hs[0] / hs[1])
    write_rows(OUT / "exudyn_inputs.csv", rows, ENGINE)
    return rows


def goals():
    """The issue's goals on paper_robot (3 s): lean <= 5e-4 rad, heading <= 2e-3 rad, path <= 1e-4 m;
    paper_disk: lean and path <= 1e-4; at most 0.2 s of wall time per simulated second."""
    vs = [Variant(f"h={h:g}", "paper_robot", {"dt": h}) for h in (1e-3, 9e-4, 8.5e-4, 8e-4)]
    vs.append(Variant("h=0.001", "paper_disk", {"dt": 1e-3}))
    rows = _study("goals", vs, duration=3.0, repeats=3)
    for r in rows:
        if r["scenario"] == "paper_robot":
            met = r["err_q2_max"] <= 5e-4 and r["err_q1_max"] <= 2e-3 and r["err_path_max"] <= 1e-4
        else:
            met = r["err_q2_max"] <= 1e-4 and r["err_path_max"] <= 1e-4
        r["goals_met"] = bool(met and r["wall_per_sim_s_median"] <= 0.2)
    write_rows(OUT / "exudyn_goals.csv", rows, ENGINE)
    return rows


TIMING = (("default (centre, diagnostics)", "paper_robot", {}),
          ("no diagnostics", "paper_robot", {"diagnostics": False}),
          ("root contact", "paper_robot", {"root": "contact"}),
          ("full Newton", "paper_robot", {"modified_newton": False}),
          ("Newton tol 1e-12", "paper_robot", {"newton_rtol": 1e-12, "newton_atol": 1e-12}),
          ("h = 5e-4", "paper_robot", {"dt": 5e-4}),
          ("default", "paper_disk", {}), ("default", "steady_turn_robot", {}), ("default", "steady_turn_disk", {}))


def timing(repeats=5):
    return _study("timing", [Variant(label, name, st) for label, name, st in TIMING], duration=3.0, repeats=repeats)


GROUPS = {"convergence": convergence, "kane_trap": kane_trap, "solvers": solvers, "newton": newton,
          "variants": variants, "inputs": inputs, "goals": goals, "timing": timing}

if __name__ == "__main__":
    names = sys.argv[1:] or list(GROUPS)
    for n in names:
        if n not in GROUPS:
            sys.exit(f"unknown group {n!r}; known: {', '.join(GROUPS)}")
    for n in names:
        print(f"\n## {n}\n", flush=True)
        GROUPS[n]()
