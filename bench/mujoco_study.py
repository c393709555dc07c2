"""MuJoCo settings study: every number in docs/engines/mujoco.md comes from this script.

    .venv/bin/python bench/mujoco_study.py            # all groups, ~35 s on 2 cores
    .venv/bin/python bench/mujoco_study.py accuracy   # only some groups (names below)

Each group is a table of variants (gyrowheel.harness.study.Variant: the defaults plus the row's
changes), run by run_study against the Kane reference (DOP853, rtol = atol = 1e-12) on the same
1 ms samples over 3 s (1 s in "short"); the rows have the harness's metrics (err_q2_max rad,
err_q1_max rad, err_path_max m, drift_max_rel, ...) and this study's columns:
    lean     max |q2 - q2_ref| (deg)           heading  max |q1 - q1_ref| (deg), unwrapped
    path     max |P - P_ref| (mm), contact point (q4, q5)
    lost     % of steps at which MuJoCo found no rim contact (the wheel was off the floor)
    slip     mean speed of the wheel's material contact point (mm/s), from the state
    wall     run time per simulated second (ms; the harness's timing), engine = inside rollout
Timings: the median of several runs (the machine is shared: expect +-30 % between sessions);
compare timings within one table only. Results: bench/results/mujoco_<group>.csv.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.harness import study as harness_study
from gyrowheel.harness.study import Variant, reference as study_reference, run_study, write_rows
from gyrowheel.models.gyrover.kinematics import unwrap_like

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
DURATION = 3.0
SAMPLE = 1e-3
ENGINE = engines.spec("mujoco")

# what a user gets who keeps MuJoCo's own defaults (our geometry and inertias kept)
MUJOCO_DEFAULTS = {"integrator": "Euler", "dt": 0.002, "cone": "pyramidal", "impratio": 1.0,
                   "solref": "0.02,1", "solimp": "0.9,0.95,0.001,0.5,2", "refsafe": True,
                   "friction": 1.0, "condim": 3, "preload": 0.0, "warmstart": True, "island": True}
# the earlier model: the hinge chain at the settings it shipped with
HINGE = {"chain": "hinge", "solref": "0.0008,1", "preload": 0.0}


def reference(name: str, duration: float):
    return study_reference(name, duration, SAMPLE)


def measure(tr, ref) -> dict:
    """This study's columns (module docstring) of one run against its reference."""
    sc0 = tr.meta["scenario"]["initial"]
    q1_0 = sc0.get("q1", 0.0)
    n = min(len(tr.t), len(ref.t))
    lean = np.degrees(np.max(np.abs(tr["q2"][:n] - ref["q2"][:n])))
    head = np.degrees(np.max(np.abs(unwrap_like(tr["q1"][:n], q1_0) - unwrap_like(ref["q1"][:n], q1_0))))
    path = 1e3 * np.max(np.hypot(tr["q4"][:n] - ref["q4"][:n], tr["q5"][:n] - ref["q5"][:n]))
    st = tr.meta["stats"]
    sim = tr.meta["timing"]["simulated_s"] or float("nan")
    return {
        "lean_deg": lean, "heading_deg": head, "path_mm": path,
        "lost_pct": 100.0 * st.get("contact_lost_steps", 0) / max(st.get("steps", 1), 1),
        "slip_mm_s": 1e3 * float(np.mean(tr["slip"])),
        "engine_ms_per_s": 1e3 * st["engine_s"] / sim,
        "stop_at": tr.stop.reason if tr.stop.reason == "end" else f"{tr.stop.reason}@{tr.stop.t:.3g}s",
        "jacobi_drift_J": float(tr["jacobi"][n - 1] - tr["jacobi"][0]),
        "energy_drift_J": float(tr["energy"][n - 1] - tr["energy"][0]),
        "heading_change_deg": float(np.degrees(ref["q1"][n - 1] - ref["q1"][0])),
    }


def show(group: str, rows: list[dict], cols: tuple) -> None:
    harness_study.show("mujoco", group, rows, cols)


def save(group: str, rows: list[dict], cols: tuple) -> list[dict]:
    """Rows that are not run_study's (the special groups): written and shown the same way."""
    write_rows(RESULTS / f"mujoco_{group}.csv", rows, "mujoco")
    show(group, rows, cols)
    return rows


COLS = ("label", "lean_deg", "heading_deg", "path_mm", "lost_pct", "slip_mm_s", "wall_per_sim_s_median", "stop_at")
COLS4 = ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "lost_pct", "slip_mm_s", "stop_at")


def study(group: str, variants: list[Variant], cols: tuple, repeats: int = 1, duration: float = DURATION):
    rows = run_study("mujoco", variants, study=group, duration=duration, sample=SAMPLE, repeats=repeats,
                     out=RESULTS, measure=measure, quiet=True)
    show(group, rows, cols)
    return rows


def group(name: str, table: list[tuple[str, dict]], scenario: str = "paper_robot", repeats: int = 1,
          names=None):
    """A group of (label, settings) rows, on one scenario or on each of ``names``."""
    vs = [Variant(label, sc, st) for label, st in table for sc in (names or (scenario,))]
    return study(name, vs, COLS4 if names else COLS, repeats=repeats)


def dts(r):
    return {"solref": f"{r * 1e-3!r},1"}


SECTIONS = {
    # the contact geometry: where the rim touches
    "rim": lambda: group("rim", [
        ("ellipsoid 1 mm (default)", {}),
        ("ellipsoid 0.1 mm", {"rim_halfwidth": 1e-4}),
        ("cylinder half-height 1 mm", {"rim": "cylinder", "rim_halfwidth": 1e-3}),
        ("cylinder half-height 5 mm", {"rim": "cylinder", "rim_halfwidth": 5e-3}),
    ]),
    "integrator": lambda: group("integrator", [
        ("RK4 1 ms (default)", {}),
        ("implicit 1 ms", {"integrator": "implicit"}),
        ("implicit 0.5 ms", {"integrator": "implicit", "dt": 5e-4}),
        ("implicitfast 1 ms", {"integrator": "implicitfast"}),
        ("Euler 1 ms", {"integrator": "Euler"}),
        ("Euler 0.25 ms", {"integrator": "Euler", "dt": 2.5e-4}),
        ("discrete 1 ms", {"integrator": "discrete"}),
    ], repeats=3),
    "timestep": lambda: group("timestep", [
        (f"RK4 {dt * 1e3:g} ms", {"dt": dt}) for dt in (2e-3, 1.5e-3, 1.25e-3, 1e-3, 0.8e-3, 0.5e-3, 0.25e-3)
    ], repeats=3),
    "cone": lambda: group("cone", [
        ("elliptic (default)", {}),
        ("pyramidal", {"cone": "pyramidal"}),
        ("pyramidal, MuJoCo's solimp", {"cone": "pyramidal", "solimp": "0.9,0.95"}),
        ("elliptic, MuJoCo's solimp", {"solimp": "0.9,0.95"}),
    ]),
    "impratio": lambda: group("impratio", [
        ("1 (default)", {}),
        ("1e-2", {"impratio": 1e-2}),
        ("1e-3", {"impratio": 1e-3}),
        ("5e-4", {"impratio": 5e-4}),
        ("100", {"impratio": 100.0}),
    ], names=SCENARIOS),
    "noslip": lambda: group("noslip", [
        ("0 (default)", {}),
        ("3", {"noslip_iterations": 3}),
    ]),
    "solref": lambda: group("solref", [
        (f"timeconst {r:g} dt", dts(r)) for r in (0.7, 0.75, 0.8, 0.9, 1.0, 1.2, 1.5, 2.0)
    ] + [
        ("refsafe on (timeconst -> 2 dt)", {"refsafe": True}),
        ("normal 0.5 dt, friction and pitch 1 dt", {"solref": "0.0005,1", "solreffriction": "0.001,1",
                                                    "pitch_solref": "0.001,1"}),
        ("normal 2 dt, friction and pitch 1 dt", {"solref": "0.002,1", "solreffriction": "0.001,1",
                                                  "pitch_solref": "0.001,1"}),
        ("friction 0.8 dt", {"solreffriction": "0.0008,1"}),
        ("friction 1.2 dt", {"solreffriction": "0.0012,1"}),
        ("pitch 0.5 dt", {"pitch_solref": "0.0005,1"}),
        ("pitch 5 dt", {"pitch_solref": "0.005,1"}),
        ("dampratio 0.7", {"solref": "0.001,0.7"}),
        ("dampratio 1.5", {"solref": "0.001,1.5"}),
    ]),
    "preload": lambda: group("preload", [
        (f"{F:g} N" + (" (default)" if F == 3e4 else ""), {"preload": F}) for F in (0.0, 1e3, 1e4, 3e4, 1e5)
    ], names=("paper_robot", "paper_disk")),
    "solimp": lambda: group("solimp", [
        (f"d = {d}", {"solimp": f"{d},{d}"}) for d in ("0.9999", "0.999", "0.99", "0.9")
    ] + [("MuJoCo's 0.9,0.95,0.001", {"solimp": "0.9,0.95,0.001,0.5,2"})]),
    "condim": lambda: group("condim", [
        ("3 (default)", {}), ("4", {"condim": 4}), ("6", {"condim": 6}),
    ]),
    "friction": lambda: group("friction", [
        ("5 (default)", {}), ("1", {"friction": 1.0}), ("2", {"friction": 2.0}), ("0.5", {"friction": 0.5}),
    ]),
    "rotor": lambda: group("rotor", [
        ("held: armature 1e3 + servo (default)", {}),
        ("held: armature 1e5", {"rotor_armature": 1e5}),
        ("held: armature only (rate 0)", {"rotor_rate": 0.0}),
        ("hinge chain: servo kv = 1 N m s, no armature", {**HINGE, "rotor": "servo", "rotor_kv": 1.0}),
        ("hinge chain: servo kv = 5 N m s, no armature", {**HINGE, "rotor": "servo", "rotor_kv": 5.0}),
        ("free rotor (no motor)", {"rotor": "free"}),
        ("tilt armature 1e6", {"tilt_armature": 1e6}),
        ("tilt servo 200 rad/s", {"tilt_omega": 200.0}),
    ]),
    "tiny": lambda: group("tiny", [
        ("carrier inertia 1e-9 (default)", {}),
        ("carrier inertia 1e-12", {"carrier_inertia": 1e-12}),
        ("carrier inertia 1e-6", {"carrier_inertia": 1e-6}),
        ("height touch (rim geom just touching)", {"height": "touch"}),
    ]),
}


def accuracy():
    """The four scenarios at the defaults, at the earlier hinge chain and at MuJoCo's own
    defaults, 3 s; timings the median of 5 runs."""
    vs = [Variant(label, name, st) for name in SCENARIOS
          for label, st in (("defaults", {}), ("hinge chain (earlier)", HINGE), ("MuJoCo defaults", MUJOCO_DEFAULTS))]
    study("accuracy", vs, ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "lost_pct",
                           "wall_per_sim_s_median", "engine_ms_per_s", "jacobi_drift_J", "energy_drift_J",
                           "heading_change_deg", "stop_at"), repeats=5)


def chain():
    """Ball vs hinge chain, and the hinge chain with its contact closed (preload) and with the
    friction softened to balance its nutation growth (impratio 1e-4: R_friction = 1 / M)."""
    group("chain", [
        ("ball (default)", {}),
        ("hinge, earlier settings", HINGE),
        ("hinge, defaults (1 dt, preload)", {"chain": "hinge"}),
        ("hinge, 0.8 dt, preload", {"chain": "hinge", "solref": "0.0008,1"}),
        ("hinge, 0.8 dt, preload, impratio 1e-4", {"chain": "hinge", "solref": "0.0008,1", "impratio": 1e-4}),
        ("hinge, 0.25 ms, preload, impratio 1e-4", {"chain": "hinge", "dt": 2.5e-4, "impratio": 1e-4}),
    ], names=SCENARIOS)


def robustness():
    """The defaults with dt and the contact time constant (normal, friction and pitch together,
    as a multiple of dt) moved by up to 20 %, and 0.7 dt (below the friction rows' RK4 limit)."""
    grid = [(dt, r) for dt in (0.8e-3, 0.9e-3, 1.0e-3, 1.1e-3, 1.2e-3) for r in (0.7, 0.8, 0.9, 1.0, 1.1, 1.2)]
    vs = [Variant(f"dt {dt * 1e3:g} ms, timeconst {r:g} dt", name, {"dt": dt, "solref": f"{r * dt!r},1"})
          for dt, r in grid for name in SCENARIOS]
    rows = study("robustness", vs, ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "lost_pct", "stop_at"))
    for row, (dt, r) in zip(rows, [g for g in grid for _ in SCENARIOS]):
        row["dt_ms"], row["timeconst_dt"] = dt * 1e3, r
    summary = []
    for name in SCENARIOS:
        for box, lo, hi in (("+-10 %", 0.899, 1.101), ("+-20 %", 0.799, 1.201)):
            sel = [r for r in rows if r["scenario"] == name and lo <= r["dt_ms"] <= hi and lo <= r["timeconst_dt"] <= hi]
            summary.append({"scenario": name, "box": box, "runs": len(sel),
                            **{f"{k}_{f}": g([r[k] for r in sel]) for k in ("lean_deg", "heading_deg", "path_mm")
                               for f, g in (("worst", max), ("mean", statistics.mean))}})
    save("robustness_summary", summary, ("scenario", "box", "runs", "lean_deg_worst", "lean_deg_mean",
                                         "heading_deg_worst", "heading_deg_mean", "path_mm_worst", "path_mm_mean"))


def _nutation_amplitudes(q2, dt, window=0.5, duration=DURATION):
    """Half peak-to-peak of q2 minus its moving average over one nutation period (51.7 ms), deg,
    in windows."""
    P = int(round(0.0517 / dt))
    hp = q2 - np.convolve(q2, np.ones(P) / P, mode="same")
    out = []
    for a in np.arange(0.0, duration, window):
        i0, i1 = int(round(max(a, 2 * P * dt) / dt)), int(round(min(a + window, duration - 2 * P * dt) / dt))
        out.append(math.degrees((hp[i0:i1].max() - hp[i0:i1].min()) / 2))
    return out


def _run(name: str, settings: dict, duration: float = DURATION):
    return engines.simulate("mujoco", scenarios.load(name), settings, duration=duration, sample=SAMPLE)


def nutation():
    """The gyro robot's nutation (about 19.4 Hz): its amplitude (half peak-to-peak of q2 less its
    moving average over one period) in 0.5 s windows, reference vs engine."""
    runs = [("reference (Kane)", reference("paper_robot", DURATION))]
    for label, st in (("defaults", {}), ("no preload", {"preload": 0.0}),
                      ("impratio 1e-3", {"impratio": 1e-3}),
                      ("hinge, earlier settings", HINGE), ("hinge, 0.8 dt, preload", {"chain": "hinge", "solref": "0.0008,1"}),
                      ("hinge, 0.8 dt, preload, impratio 1e-4", {"chain": "hinge", "solref": "0.0008,1", "impratio": 1e-4}),
                      ("implicit 1 ms", {"integrator": "implicit"})):
        runs.append((label, _run("paper_robot", st)))
    rows = []
    for label, tr in runs:
        row = {"run": label}
        for a, v in zip(np.arange(0.0, DURATION, 0.5), _nutation_amplitudes(np.asarray(tr["q2"]), SAMPLE)):
            row[f"{a:g}-{a + 0.5:g} s"] = v
        rows.append(row)
    save("nutation", rows, tuple(rows[0]))


def growth():
    """Growth rate (1/s) of the nutation amplitude over 1.5 s with the contact closed (preload),
    against the friction rows' time constant: the creep's lag pumps the nutation in proportion
    to it; the ball chain's missing term is ~8x smaller. Fit: ln(amplitude) over 0.25 s windows."""
    rows = []
    for ch, imps in (("hinge", (1.0, 1e-4)), ("ball", (1.0, 1e-3))):
        for imp in imps:
            for dt, tcf in ((1e-3, 0.8e-3), (1e-3, 1.6e-3), (5e-4, 4e-4), (2.5e-4, 2e-4)):
                st = {"chain": ch, "impratio": imp, "dt": dt, "solref": f"{0.8 * dt!r},1",
                      "solreffriction": f"{tcf!r},1"}
                tr = _run("paper_robot", st, 1.5)
                amps = _nutation_amplitudes(np.asarray(tr["q2"]), SAMPLE, window=0.25, duration=1.5)
                t = 0.125 + 0.25 * np.arange(len(amps))
                rows.append({"chain": ch, "impratio": imp, "dt_ms": dt * 1e3, "friction_timeconst_ms": tcf * 1e3,
                             "amp_first_deg": amps[0], "amp_last_deg": amps[-1],
                             "rate_per_s": float(np.polyfit(t, np.log(amps), 1)[0]),
                             "lost_steps": tr.meta["stats"]["contact_lost_steps"]})
    save("growth", rows, ("chain", "impratio", "dt_ms", "friction_timeconst_ms", "amp_first_deg", "amp_last_deg",
                          "rate_per_s", "lost_steps"))


def _states(stepper, n: int) -> np.ndarray:
    """n steps of a stepper's model from its initial state under its own inputs (rollout with the
    stepper's public ctrl rows): the FULLPHYSICS states after each step (n, nstate)."""
    from mujoco import rollout

    st, _ = rollout.rollout(stepper.model, stepper.data, stepper.state0[None], stepper.controls(0, n)[None],
                            nstep=n)
    return st[0]


def creep():
    """The steady turn's sideways creep: MuJoCo's friction rows drive J_t qacc to -b v_t and leave
    out Jdot qdot; its lateral part (hinge chain: Rw q1dot q3dot cos^2 q2, from the wheel hinge's
    axis turning with the heading; ball chain: Rw q1dot sin q2 (u3 sin q2 - u2 cos q2), from the
    contact point moving round the rim), over the damping b = 2 / timeconst, predicts the slip.
    Measured: the mean lateral slip of the wheel's material point at the ideal contact, 0.1-1 s,
    from the engine's states (steady_turn_robot, the reference's mean rates)."""
    from gyrowheel.engines.mujoco.gyrover import mapping
    from gyrowheel.models.gyrover import kinematics as kin

    sc = scenarios.load("steady_turn_robot")
    ref = reference("steady_turn_robot", 1.0)
    q1d = float(np.mean(np.gradient(np.unwrap(ref["q1"]), ref.t)))
    q2 = float(np.mean(ref["q2"]))
    u3 = float(np.mean(ref["u3"]))
    u2 = q1d * math.cos(q2)
    q3d = u3 - u2 * math.tan(q2)
    Rw = sc.params.Rw
    rows = []
    for ch in ("hinge", "ball"):
        for tc in (1e-3, 0.8e-3):
            sim = ENGINE.make(sc, {"chain": ch, "solref": f"{tc!r},1"})
            st = _states(sim, 1000)[100:]
            qpos = st[:, sim.i_qpos:sim.i_qpos + sim.model.nq]
            qvel = st[:, sim.i_qvel:sim.i_qvel + sim.model.nv]
            R_AC, x_C, v_C, w_C = mapping.wheel_motion(qpos, qvel, sim.lay)
            slip = kin.contact_slip(R_AC, x_C, v_C, w_C, Rw)["slip"]
            q1, q2s, _ = kin.angles_from_wheel(R_AC)
            lat = np.cross(np.array([0.0, 0.0, 1.0]), kin.R_AB(q1, q2s)[:, :, 0])
            v_lat = float(np.mean(np.sum(slip * lat, axis=1)))
            if ch == "hinge":
                a = Rw * q1d * q3d * math.cos(q2) ** 2
            else:
                a = Rw * q1d * math.sin(q2) * (u3 * math.sin(q2) - u2 * math.cos(q2))
            rows.append({"chain": ch, "timeconst_ms": tc * 1e3, "missing_lateral_acc_m_s2": abs(a),
                         "predicted_creep_mm_s": 1e3 * abs(a) * tc / 2, "lateral_slip_mm_s": 1e3 * abs(v_lat),
                         "slip_speed_mm_s": 1e3 * float(np.mean(np.linalg.norm(slip, axis=1)))})
    save("creep", rows, ("chain", "timeconst_ms", "missing_lateral_acc_m_s2", "predicted_creep_mm_s",
                         "lateral_slip_mm_s", "slip_speed_mm_s"))


def contact():
    """The contact as MuJoCo saw it: normal force range (the net load: the sensor's force less
    the preload; the reference's from its own M (g + d2/dt2 Rw cos q2)), steps without contact,
    mean slip."""
    rows = []
    for name in SCENARIOS:
        p = scenarios.load(name).params
        ref = reference(name, DURATION)
        z = p.Rw * np.cos(ref["q2"])
        N = p.M * (p.g + np.gradient(np.gradient(z, ref.t), ref.t))[2:-2]
        rows.append({"scenario": name, "run": "reference", "N_min": float(N.min()), "N_max": float(N.max()),
                     "lost_pct": 0.0, "slip_mm_s": 0.0})
        for label, st in (("defaults", {}), ("no preload", {"preload": 0.0}), ("hinge, earlier settings", HINGE)):
            tr = _run(name, st)
            on = tr["contact_found"] > 0
            stt = tr.meta["stats"]
            rows.append({"scenario": name, "run": label, "N_min": float(tr["normal_force"][on].min()),
                         "N_max": float(tr["normal_force"].max()),
                         "lost_pct": 100.0 * stt["contact_lost_steps"] / stt["steps"],
                         "slip_mm_s": 1e3 * float(np.mean(tr["slip"]))})
    save("contact", rows, ("scenario", "run", "N_min", "N_max", "lost_pct", "slip_mm_s"))


def motors(duration: float = DURATION):
    """How well the held rotor and the tilt motor hold: max |q8dot - Omega| and max |q7 - q7(t)|
    over 3 s of paper_robot (every step: the samples are the steps at 1 ms)."""
    sc = scenarios.load("paper_robot")
    rows = []
    for label, st in (("held (default)", {}), ("held, no servo (rate 0)", {"rotor_rate": 0.0}),
                      ("hinge chain: servo kv = 1", {**HINGE, "rotor": "servo", "rotor_kv": 1.0}),
                      ("hinge chain: servo kv = 5", {**HINGE, "rotor": "servo", "rotor_kv": 5.0}),
                      ("free", {"rotor": "free"})):
        tr = _run("paper_robot", st, duration)
        rows.append({"rotor": label, "max_q8dot_error": float(np.abs(tr["q8dot"] - sc.initial.Omega).max()),
                     "max_q7_error": float(np.abs(tr["q7"] - sc.initial.q7).max())})
    return save("motors", rows, ("rotor", "max_q8dot_error", "max_q7_error"))


def cost():
    """Where the time goes: us per RK4 step inside mujoco.rollout (3000 steps of paper_robot, the
    min of 5 runs, the candidates interleaved over 3 rounds, the median of the rounds' minima),
    and MuJoCo's own timers of one mj_forward at the defaults."""
    import mujoco

    sc = scenarios.load("paper_robot")
    cands = [
        ("defaults (ball, island and warmstart off, tolerance 1e-8)", {}),
        ("island on", {"island": True}),
        ("warmstart on", {"warmstart": True}),
        ("island and warmstart on (MuJoCo's)", {"island": True, "warmstart": True}),
        ("no preload", {"preload": 0.0}),
        ("PGS", {"solver": "PGS"}),
        ("CG", {"solver": "CG"}),
        ("Newton, 1 iteration", {"iterations": 1}),
        ("tolerance 1e-10", {"tolerance": 1e-10}),
        ("hinge chain, earlier settings", HINGE),
        ("hinge chain, island and warmstart on", {**HINGE, "island": True, "warmstart": True}),
    ]
    n = 3000
    best = {label: [] for label, _ in cands}
    for _ in range(3):
        for label, st in cands:
            sim = ENGINE.make(sc, st)
            t_min = float("inf")
            for _ in range(5):
                t0 = time.perf_counter()
                _states(sim, n)
                t_min = min(t_min, time.perf_counter() - t0)
            best[label].append(1e6 * t_min / n)
    rows = [{"item": label, "us_per_step": statistics.median(v), "us_min": min(v)} for label, v in best.items()]
    sim = ENGINE.make(sc)
    m, d = sim.model, sim.data
    mujoco.mj_setState(m, d, sim.state0, sim.spec)
    ctrl = sim.controls(0, n)
    for k in range(n):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
    for name in ("mjTIMER_FORWARD", "mjTIMER_POSITION", "mjTIMER_POS_KINEMATICS", "mjTIMER_POS_INERTIA",
                 "mjTIMER_POS_COLLISION", "mjTIMER_POS_MAKE", "mjTIMER_VELOCITY", "mjTIMER_ACTUATION",
                 "mjTIMER_CONSTRAINT"):
        tm = d.timer[int(getattr(mujoco.mjtTimer, name))]
        v = 1e6 * tm.duration / max(tm.number, 1)
        rows.append({"item": f"{name} (one mj_forward, 4 per RK4 step)", "us_per_step": v, "us_min": v})
    save("cost", rows, ("item", "us_per_step", "us_min"))


def short():
    """1 s runs at the defaults: what tests/test_engine_mujoco.py asserts (with headroom)."""
    study("short", [Variant("defaults", name) for name in SCENARIOS],
          ("scenario", "lean_deg", "heading_deg", "path_mm", "lost_pct", "jacobi_drift_J", "heading_change_deg",
           "stop_at"), duration=1.0)


MAIN = {"accuracy": accuracy, "short": short, "chain": chain, "growth": growth, "creep": creep,
        "nutation": nutation, "contact": contact, "motors": motors, "cost": cost, "robustness": robustness}


def main(argv):
    import mujoco

    # MuJoCo's warnings (an unstable row, e.g. 0.7 dt) to the console, not to MUJOCO_LOG.TXT
    mujoco.set_mju_user_warning(lambda msg: print(f"MuJoCo warning: {str(msg).strip()}"))
    harness_study.run_groups({**MAIN, **SECTIONS}, argv)


if __name__ == "__main__":
    main(sys.argv[1:])
