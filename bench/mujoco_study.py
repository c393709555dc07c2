"""MuJoCo settings study: every number in docs/engines/mujoco.md comes from this script.

    .venv/bin/python bench/mujoco_study.py            # all sections, ~2-4 min on 2 cores
    .venv/bin/python bench/mujoco_study.py accuracy   # only some sections (names below)

Each row runs the engine with the defaults plus the row's changes and compares it with the
Kane reference (DOP853, rtol = atol = 1e-12) on the same 1 ms samples over 3 s (1 s in the
"short" section). Metrics, all maxima over the run:
    lean     max |q2 - q2_ref| (deg)           heading  max |q1 - q1_ref| (deg), unwrapped
    path     max |P - P_ref| (mm), contact point (q4, q5)
    lost     % of steps at which MuJoCo found no rim contact (the wheel was off the floor)
    slip     mean speed of the wheel's material contact point (mm/s), from the state
    wall     run time per simulated second (ms; the harness's timing), engine = inside rollout
Timings are the best of 3 runs (the machine is shared: expect +-50 % between sessions);
compare timings within one table only. Results go to bench/results/mujoco_<section>.csv.
"""

from __future__ import annotations

import csv
import functools
import math
import sys
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.kinematics import unwrap_like

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
DURATION = 3.0

# what a user gets who keeps MuJoCo's own defaults (our geometry and inertias kept)
MUJOCO_DEFAULTS = {"integrator": "Euler", "dt": 0.002, "cone": "pyramidal", "impratio": 1.0,
                   "solref": "0.02,1", "solimp": "0.9,0.95,0.001,0.5,2", "refsafe": True,
                   "friction": 1.0, "condim": 3}


@functools.lru_cache(maxsize=None)
def reference(name: str, duration: float):
    return engines.simulate("kane", scenarios.load(name), {"rtol": 1e-12, "atol": 1e-12},
                            duration=duration, sample=1e-3)


def measure(name: str, settings: dict, duration: float = DURATION, repeats: int = 1) -> dict:
    sc = scenarios.load(name)
    ref = reference(name, duration)
    best = None
    for _ in range(repeats):
        tr = engines.simulate("mujoco", sc, settings, duration=duration, sample=1e-3)
        if best is None or tr.meta["timing"]["run_s"] < best.meta["timing"]["run_s"]:
            best = tr
    tr = best
    n = min(len(tr.t), len(ref.t))
    lean = np.degrees(np.max(np.abs(tr["q2"][:n] - ref["q2"][:n])))
    head = np.degrees(np.max(np.abs(unwrap_like(tr["q1"][:n], sc.initial.q1)
                                    - unwrap_like(ref["q1"][:n], sc.initial.q1))))
    path = 1e3 * np.max(np.hypot(tr["q4"][:n] - ref["q4"][:n], tr["q5"][:n] - ref["q5"][:n]))
    tm = tr.meta["timing"]
    st = tr.meta["stats"]
    sim = tm["simulated_s"] or float("nan")
    return {
        "scenario": name, "lean_deg": lean, "heading_deg": head, "path_mm": path,
        "lost_pct": 100.0 * st.get("contact_lost_steps", 0) / max(st.get("steps", 1), 1),
        "slip_mm_s": 1e3 * float(np.mean(tr["slip"])),
        "wall_ms_per_s": 1e3 * tm["run_s"] / sim, "engine_ms_per_s": 1e3 * st["engine_s"] / sim,
        "stop": tr.stop.reason if tr.stop.reason == "end" else f"{tr.stop.reason}@{tr.stop.t:.3g}s",
        "jacobi_drift_J": float(tr["jacobi"][n - 1] - tr["jacobi"][0]),
        "energy_drift_J": float(tr["energy"][n - 1] - tr["energy"][0]),
        "heading_change_deg": float(np.degrees(ref["q1"][n - 1] - ref["q1"][0])),
    }


def fmt(v):
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        a = abs(v)
        return f"{v:.3g}" if a >= 100 or a == 0 else f"{v:.3f}" if a >= 0.01 else f"{v:.2e}"
    return str(v)


def table(section: str, rows: list[dict], cols: tuple) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"mujoco_{section}.csv"
    keys = list(rows[0])
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: fmt(v) for k, v in r.items()})
    print(f"\n### {section}  ({path.relative_to(ROOT)})\n")
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    sys.stdout.flush()


COLS = ("variant", "lean_deg", "heading_deg", "path_mm", "lost_pct", "slip_mm_s", "wall_ms_per_s",
        "engine_ms_per_s", "stop")


def variants(section: str, rows: list[tuple[str, dict]], scenario: str = "paper_robot", repeats: int = 1):
    out = []
    for label, st in rows:
        r = measure(scenario, st, repeats=repeats)
        out.append({"variant": label, **r})
    table(section, out, COLS)
    return out


def dts(r):
    return {"solref": f"{r * 1e-3!r},1"}


SECTIONS = {
    # the contact geometry: where the rim touches
    "rim": lambda: variants("rim", [
        ("ellipsoid 1 mm (default)", {}),
        ("ellipsoid 0.1 mm", {"rim_halfwidth": 1e-4}),
        ("cylinder half-height 1 mm", {"rim": "cylinder", "rim_halfwidth": 1e-3}),
        ("cylinder half-height 5 mm", {"rim": "cylinder", "rim_halfwidth": 5e-3}),
    ]),
    "integrator": lambda: variants("integrator", [
        ("RK4 1 ms (default)", {}),
        ("implicit 1 ms", {"integrator": "implicit"}),
        ("implicit 0.5 ms", {"integrator": "implicit", "dt": 5e-4}),
        ("implicitfast 1 ms", {"integrator": "implicitfast"}),
        ("Euler 1 ms", {"integrator": "Euler"}),
        ("Euler 0.25 ms", {"integrator": "Euler", "dt": 2.5e-4}),
        ("discrete 1 ms", {"integrator": "discrete"}),
        ("implicit 1 ms, timeconst 1.5 dt", {"integrator": "implicit", "solref": "0.0015,1"}),
        ("implicit 1 ms, timeconst 1 dt", {"integrator": "implicit", "solref": "0.001,1"}),
    ], repeats=3),
    "timestep": lambda: variants("timestep", [
        (f"RK4 {dt * 1e3:g} ms", {"dt": dt}) for dt in (2e-3, 1.25e-3, 1.1e-3, 1e-3, 0.9e-3, 0.8e-3, 0.5e-3,
                                                        0.25e-3)
    ], repeats=3),
    "cone": lambda: variants("cone", [
        ("elliptic (default)", {}),
        ("pyramidal", {"cone": "pyramidal"}),
        ("pyramidal, MuJoCo's solimp", {"cone": "pyramidal", "solimp": "0.9,0.95"}),
        ("elliptic, MuJoCo's solimp", {"solimp": "0.9,0.95"}),
    ]),
    "impratio": lambda: variants("impratio", [
        ("1 (default)", {}),
        ("10", {"impratio": 10.0}),
        ("100", {"impratio": 100.0}),
        ("1, MuJoCo's solimp and solref 2 dt", {"solimp": "0.9,0.95", "solref": "0.002,1"}),
        ("100, MuJoCo's solimp and solref 2 dt", {"solimp": "0.9,0.95", "solref": "0.002,1", "impratio": 100.0}),
    ]),
    "noslip": lambda: variants("noslip", [
        ("0 (default)", {}),
        ("3", {"noslip_iterations": 3}),
        ("3, pyramidal", {"noslip_iterations": 3, "cone": "pyramidal"}),
    ]),
    "solref": lambda: variants("solref", [
        (f"timeconst {r:g} dt", dts(r)) for r in (0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 1.0, 1.25, 1.5, 2.0)
    ] + [
        ("refsafe on (timeconst -> 2 dt)", {"refsafe": True}),
        ("dampratio 0.7", {"solref": "0.0008,0.7"}),
        ("dampratio 1.5", {"solref": "0.0008,1.5"}),
        ("floor keeps MuJoCo's solref 0.02,1 (mixed)", {"floor_solref": "0.02,1"}),
        ("floor keeps MuJoCo's solimp (mixed)", {"floor_solimp": "0.9,0.95"}),
    ]),
    "solimp": lambda: variants("solimp", [
        (f"d = {d}", {"solimp": f"{d},{d}"}) for d in ("0.9999", "0.9995", "0.999", "0.99", "0.95", "0.9")
    ] + [("MuJoCo's 0.9,0.95,0.001", {"solimp": "0.9,0.95,0.001,0.5,2"})]),
    "condim": lambda: variants("condim", [
        ("3 (default)", {}), ("4", {"condim": 4}), ("6", {"condim": 6}),
    ]),
    "friction": lambda: variants("friction", [
        ("5 (default)", {}), ("1", {"friction": 1.0}), ("2", {"friction": 2.0}), ("20", {"friction": 20.0}),
    ]),
    "rotor": lambda: variants("rotor", [
        ("held: armature 1e3 + servo (default)", {}),
        ("held: armature 1e5", {"rotor_armature": 1e5}),
        ("held: armature only (rate 0)", {"rotor_rate": 0.0}),
        ("servo kv = 1 N m s, no armature", {"rotor": "servo", "rotor_kv": 1.0}),
        ("servo kv = 5 N m s, no armature", {"rotor": "servo", "rotor_kv": 5.0}),
        ("free rotor (no motor)", {"rotor": "free"}),
        ("tilt armature 1e6", {"tilt_armature": 1e6}),
        ("tilt servo 200 rad/s", {"tilt_omega": 200.0}),
    ]),
    "tiny": lambda: variants("tiny", [
        ("carrier inertia 1e-9 (default)", {}),
        ("carrier inertia 1e-12", {"carrier_inertia": 1e-12}),
        ("carrier inertia 1e-6", {"carrier_inertia": 1e-6}),
        ("height touch (rim geom just touching)", {"height": "touch"}),
    ]),
}


def accuracy():
    """The four scenarios at the defaults and at MuJoCo's own defaults, 3 s."""
    rows = []
    for label, st in (("defaults", {}), ("MuJoCo defaults", MUJOCO_DEFAULTS)):
        for name in SCENARIOS:
            r = measure(name, st, repeats=3)
            rows.append({"settings": label, **r})
    table("accuracy", rows, ("settings", "scenario", "lean_deg", "heading_deg", "path_mm", "lost_pct",
                             "wall_ms_per_s", "engine_ms_per_s", "jacobi_drift_J", "energy_drift_J",
                             "heading_change_deg", "stop"))


def robustness():
    """The defaults with dt and solref moved by +-10 %: how much of the accuracy is luck."""
    rows = []
    for dt in (0.9e-3, 1.0e-3, 1.1e-3):
        for r in (0.7, 0.8, 0.9, 1.0):
            st = {"dt": dt, "solref": f"{r * dt!r},1"}
            for name in SCENARIOS:
                m = measure(name, st)
                rows.append({"dt_ms": dt * 1e3, "timeconst_dt": r, **m})
    table("robustness", rows, ("dt_ms", "timeconst_dt", "scenario", "lean_deg", "heading_deg", "path_mm",
                               "lost_pct", "stop"))


def nutation():
    """The gyro robot's nutation (about 19.4 Hz): its half peak-to-peak amplitude of q2 in 0.5 s
    windows, reference vs engine. The reference keeps 0.073 deg; what the engine does to it is
    most of its lean error."""
    sc = scenarios.load("paper_robot")
    runs = [("reference (Kane)", reference("paper_robot", DURATION))]
    for label, st in (("defaults", {}), ("RK4 0.25 ms", {"dt": 2.5e-4}), ("implicit 1 ms", {"integrator": "implicit"}),
                      ("MuJoCo's solimp", {"solimp": "0.9,0.95"}), ("pyramidal, MuJoCo's solimp",
                                                                   {"cone": "pyramidal", "solimp": "0.9,0.95"})):
        runs.append((label, engines.simulate("mujoco", sc, st, duration=DURATION, sample=1e-3)))
    rows = []
    for label, tr in runs:
        q2 = np.degrees(tr["q2"])
        row = {"run": label}
        for a in np.arange(0.0, DURATION, 0.5):
            w = (tr.t >= a) & (tr.t < a + 0.5)
            row[f"{a:g}-{a + 0.5:g} s"] = (q2[w].max() - q2[w].min()) / 2 if w.any() else float("nan")
        rows.append(row)
    table("nutation", rows, tuple(rows[0]))


def contact():
    """The contact as MuJoCo saw it: normal force range (the reference's from its own
    M (g + d2/dt2 Rw cos q2)), steps without contact, mean slip, at 1 ms and 0.25 ms."""
    rows = []
    for name in SCENARIOS:
        sc = scenarios.load(name)
        p = sc.params
        ref = reference(name, DURATION)
        z = p.Rw * np.cos(ref["q2"])
        N = p.M * (p.g + np.gradient(np.gradient(z, ref.t), ref.t))[2:-2]
        rows.append({"scenario": name, "run": "reference", "N_min": float(N.min()), "N_max": float(N.max()),
                     "lost_pct": 0.0, "slip_mm_s": 0.0})
        for label, st in (("defaults", {}), ("RK4 0.25 ms", {"dt": 2.5e-4})):
            tr = engines.simulate("mujoco", sc, st, duration=DURATION, sample=1e-3)
            on = tr["contact_found"] > 0
            stt = tr.meta["stats"]
            rows.append({"scenario": name, "run": label, "N_min": float(tr["normal_force"][on].min()),
                         "N_max": float(tr["normal_force"].max()),
                         "lost_pct": 100.0 * stt["contact_lost_steps"] / stt["steps"],
                         "slip_mm_s": 1e3 * float(np.mean(tr["slip"]))})
    table("contact", rows, ("scenario", "run", "N_min", "N_max", "lost_pct", "slip_mm_s"))


def motors():
    """How well the held rotor and the tilt motor hold: max |q8dot - Omega| and max |q7 - q7(t)|
    over 3 s of paper_robot (the engine's own states, every step)."""
    from mujoco import rollout

    from gyrowheel.engines import mujoco_engine as me

    sc = scenarios.load("paper_robot")
    rows = []
    for label, st in (("held (default)", {}), ("held, no servo (rate 0)", {"rotor_rate": 0.0}),
                      ("servo kv = 1", {"rotor": "servo", "rotor_kv": 1.0}),
                      ("servo kv = 5", {"rotor": "servo", "rotor_kv": 5.0}), ("free", {"rotor": "free"})):
        sim = me.build(sc, **st)
        m, d = sim.model, sim.data
        n = int(round(DURATION / sim.dt))
        states, _ = rollout.rollout(m, d, sim.state0[None], sim._controls(n)[None], nstep=n)
        lay = sim.lay
        q8d = states[0, :, sim.i_qvel + lay.spin]
        q7 = states[0, :, sim.i_qpos + lay.tilt]
        rows.append({"rotor": label, "max_q8dot_error": float(np.abs(q8d - sc.initial.Omega).max()),
                     "max_q7_error": float(np.abs(q7 - sc.initial.q7).max())})
    table("motors", rows, ("rotor", "max_q8dot_error", "max_q7_error"))


def cost():
    """Where the time goes: one RK4 step and MuJoCo's own timers of one mj_forward."""
    import mujoco

    from gyrowheel.engines import mujoco_engine as me

    sim = me.build(scenarios.load("paper_robot"))
    m, d = sim.model, sim.data
    mujoco.mj_setState(m, d, sim.state0, sim.spec)
    d.ctrl[:] = sim._controls(1)[0]
    st = sim.state0.copy()
    n = 2000
    best_step = best_fwd = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_setState(m, d, st, sim.spec)
            mujoco.mj_step(m, d)
        best_step = min(best_step, (time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_forward(m, d)
        best_fwd = min(best_fwd, (time.perf_counter() - t0) / n)
    mujoco.mj_resetData(m, d)
    mujoco.mj_setState(m, d, st, sim.spec)
    for _ in range(n):
        mujoco.mj_forward(m, d)
    rows = [{"item": "RK4 step (from Python)", "us": 1e6 * best_step},
            {"item": "mj_forward (from Python)", "us": 1e6 * best_fwd}]
    for name in ("mjTIMER_POSITION", "mjTIMER_VELOCITY", "mjTIMER_ACTUATION", "mjTIMER_CONSTRAINT"):
        tm = d.timer[int(getattr(mujoco.mjtTimer, name))]
        rows.append({"item": f"{name} (inside mj_forward)", "us": 1e6 * tm.duration / max(tm.number, 1)})
    table("cost", rows, ("item", "us"))


def short():
    """1 s runs at the defaults: what tests/test_engine_mujoco.py asserts (with headroom)."""
    rows = [measure(name, {}, duration=1.0) for name in SCENARIOS]
    table("short", rows, ("scenario", "lean_deg", "heading_deg", "path_mm", "lost_pct", "jacobi_drift_J",
                          "heading_change_deg", "stop"))


def main(argv):
    wanted = argv or (["accuracy", "short", "nutation", "contact", "motors", "cost", "robustness"]
                      + list(SECTIONS))
    t0 = time.perf_counter()
    for w in wanted:
        if w == "accuracy":
            accuracy()
        elif w == "robustness":
            robustness()
        elif w == "short":
            short()
        elif w == "nutation":
            nutation()
        elif w == "contact":
            contact()
        elif w == "motors":
            motors()
        elif w == "cost":
            cost()
        elif w in SECTIONS:
            SECTIONS[w]()
        else:
            raise SystemExit(f"unknown section {w!r}; known: accuracy, short, nutation, contact, motors, cost, robustness, {', '.join(SECTIONS)}")
    print(f"\n(study took {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
