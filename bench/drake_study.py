"""Drake settings study: every number in docs/engines/drake.md comes from this script.

    .venv/bin/python bench/drake_study.py              # all groups (several minutes on 2 cores)
    .venv/bin/python bench/drake_study.py timestep     # only some groups (names below)

Each group is a table of variants (gyrowheel.harness.study.Variant: the engine's defaults plus
the row's changes), run by run_study against the Kane reference (DOP853, rtol = atol = 1e-12)
on the same 1 ms samples over 3 s (shorter where a group says so); the rows have the harness's
metrics (err_q2_max rad, err_q1_max rad, err_path_max m, ...) and this study's columns:
    lean     max |q2 - q2_ref| (deg)           heading  max |q1 - q1_ref| (deg)
    path     max |P - P_ref| (mm), contact point (q4, q5)
    slip     mean speed of the wheel's material contact point (mm/s), from the state
    pen      mean penetration Rw cos q2 - z(C*) (um; negative: the rim is off the ground)
    q8dot    max |q8dot - Omega| (rad/s): how well the rotor is held
    wall     run time per simulated second (s; the harness's timing), engine = inside AdvanceTo
Timings: the median of several runs where a group says so (the machine is shared: expect +-30 %
between sessions); compare timings within one table only. Results: bench/results/drake_<group>.csv.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines
from gyrowheel.harness import study as harness_study
from gyrowheel.harness.study import Variant, run_study, write_rows
from gyrowheel.models.gyrover.kinematics import unwrap_like

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
DURATION = 3.0
SAMPLE = 1e-3
ENGINE = engines.spec("drake")

# what a user gets who keeps Drake's own defaults (MultibodyPlantConfig(): time step 1 ms, the
# lagged approximation, hydroelastic_with_fallback, no contact material but a friction
# coefficient of 1; our geometry, inertias and motors kept)
DRAKE_DEFAULTS = {"approximation": "lagged", "contact_model": "hydroelastic_with_fallback", "stiffness": "default",
                  "dissipation": "default", "relaxation_time": "default", "friction": 1.0,
                  "stiction_tolerance": 1e-4, "penetration_allowance": 1e-3, "near_rigid_threshold": 1.0}
# Drake's Simulator with a continuous plant: its default integrator (runge_kutta3) at its default
# accuracy and largest step (read off a fresh Simulator: see facts())
CONTINUOUS = {"plant": "continuous"}  # radau3 at accuracy 1e-3 (the continuous defaults)
SAP = {"approximation": "sap"}  # the default
TAMSI = {"approximation": "tamsi"}
CONTINUOUS_DRAKE = {**DRAKE_DEFAULTS, "plant": "continuous", "integrator": "runge_kutta3", "accuracy": 1e-4,
                    "max_step": 0.1}


def measure(tr, ref) -> dict:
    """This study's columns (module docstring) of one run against its reference."""
    q1_0 = tr.meta["scenario"]["initial"].get("q1", 0.0)
    n = min(len(tr.t), len(ref.t))
    lean = np.degrees(np.max(np.abs(tr["q2"][:n] - ref["q2"][:n])))
    head = np.degrees(np.max(np.abs(unwrap_like(tr["q1"][:n], q1_0) - unwrap_like(ref["q1"][:n], q1_0))))
    path = 1e3 * np.max(np.hypot(tr["q4"][:n] - ref["q4"][:n], tr["q5"][:n] - ref["q5"][:n]))
    st = tr.meta["stats"]
    sim = tr.meta["timing"]["simulated_s"] or float("nan")
    Omega = tr.meta["scenario"]["initial"].get("Omega", 1500.0)
    q8 = tr.extra.get("q8dot")
    return {
        "lean_deg": lean, "heading_deg": head, "path_mm": path,
        "slip_mm_s": 1e3 * float(np.mean(tr["slip"])),
        "pen_um": 1e6 * float(np.mean(tr["penetration"])),
        "q8dot_err": float(np.max(np.abs(q8 - Omega))) if q8 is not None else math.nan,
        "q7_max": float(np.max(np.abs(tr["q7"]))),
        "steps": st.get("steps", 0),
        "engine_s_per_s": st["engine_s"] / sim,
        "stop_at": tr.stop.reason if tr.stop.reason == "end" else f"{tr.stop.reason}@{tr.stop.t:.3g}s",
        "jacobi_drift_J": float(tr["jacobi"][n - 1] - tr["jacobi"][0]),
        "heading_change_deg": float(np.degrees(ref["q1"][n - 1] - ref["q1"][0])),
    }


def show(group: str, rows: list[dict], cols: tuple) -> None:
    harness_study.show("drake", group, rows, cols)


COLS = ("label", "lean_deg", "heading_deg", "path_mm", "slip_mm_s", "pen_um", "wall_per_sim_s_median", "stop_at")
COLS4 = ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "slip_mm_s", "pen_um", "wall_per_sim_s_median",
         "stop_at")


def study(group: str, variants: list[Variant], cols: tuple, repeats: int = 1, duration: float = DURATION):
    rows = run_study("drake", variants, study=group, duration=duration, sample=SAMPLE, repeats=repeats,
                     out=RESULTS, measure=measure, quiet=True)
    show(group, rows, cols)
    return rows


def group(name: str, table: list[tuple[str, dict]], scenario: str = "paper_robot", repeats: int = 1,
          names=None, duration: float = DURATION):
    vs = [Variant(label, sc, st) for label, st in table for sc in (names or (scenario,))]
    return study(name, vs, COLS4 if names else COLS, repeats=repeats, duration=duration)


def order(rows: list[dict], knob: str, col: str = "lean_deg") -> float:
    """The slope of log(error) against log(knob) over the rows (the measured order of convergence)."""
    x = np.log([r[knob] for r in rows])
    y = np.log([r[col] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def timestep(duration: float = DURATION):
    """SAP and TAMSI against the time step; the order of convergence in dt."""
    out = []
    for appr in ("sap", "tamsi"):
        table = [(f"{appr} {dt * 1e3:g} ms", {"approximation": appr, "dt": dt})
                 for dt in (2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4)]
        rows = group(f"timestep_{appr}", table, repeats=1, duration=duration)
        for r, (_, st) in zip(rows, table):
            r["dt"] = st["dt"]
        ok = [r for r in rows if r["stop_at"] == "end"]
        if len(ok) >= 3:
            p = {c: order(ok, "dt", c) for c in ("lean_deg", "heading_deg", "path_mm")}
            print(f"{appr}: order in dt (log-log slope over {len(ok)} rows): lean {p['lean_deg']:.2f}, "
                  f"heading {p['heading_deg']:.2f}, path {p['path_mm']:.2f}")
            out.append({"approximation": appr, **{f"order_{k}": v for k, v in p.items()}})
    if out:
        write_rows(RESULTS / "drake_timestep_order.csv", out, "drake")
    return out


def continuous(duration: float = 1.0):
    """The continuous plant: the friction regularization (stiction_tolerance), the integrator and
    its accuracy; the order of convergence in stiction_tolerance. 1 s (radau3 at stiction 1e-5 or
    accuracy 1e-4 costs 50-200 s per simulated second: left out, see the docs)."""
    table = [(f"radau3 1e-3, stiction {vs:g}" + (" (default)" if vs == 1e-4 else ""),
              {**CONTINUOUS, "stiction_tolerance": vs}) for vs in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4)]
    table += [(f"radau3 {acc:g}, stiction 1e-4", {**CONTINUOUS, "accuracy": acc}) for acc in (1e-2, 3e-4)]
    table += [
        ("runge_kutta3 1e-3, stiction 1e-3", {**CONTINUOUS, "integrator": "runge_kutta3", "stiction_tolerance": 1e-3}),
        ("implicit_euler 1e-3, stiction 1e-3", {**CONTINUOUS, "integrator": "implicit_euler",
                                                "stiction_tolerance": 1e-3}),
        ("implicit_euler 1e-3, stiction 1e-4", {**CONTINUOUS, "integrator": "implicit_euler"}),
        ("radau3 1e-3, max_step 10 ms", {**CONTINUOUS, "max_step": 0.01}),
        ("radau3 1e-3, stiffness 1e6", {**CONTINUOUS, "stiffness": 1e6}),
        ("radau3 1e-3, dissipation 100", {**CONTINUOUS, "dissipation": 100.0}),
        ("radau3 1e-3, friction 5", {**CONTINUOUS, "friction": 5.0}),
    ]
    rows = group("continuous", table, duration=duration)
    for r, (_, st) in zip(rows, table):
        r["stiction"] = st.get("stiction_tolerance", 1e-4)
    sweep = [r for r in rows[:5] if r["stop_at"] == "end"]
    if len(sweep) >= 3:
        p = {c: order(sweep, "stiction", c) for c in ("lean_deg", "heading_deg", "path_mm", "slip_mm_s")}
        print("radau3: order in stiction_tolerance: " + ", ".join(f"{k} {v:.2f}" for k, v in p.items()))
        write_rows(RESULTS / "drake_continuous_order.csv", [{f"order_{k}": v for k, v in p.items()}], "drake")
    return rows


SECTIONS = {
    "approximation": lambda: group("approximation", [
        (f"{a} {dt * 1e3:g} ms", {"approximation": a, "dt": dt}) for dt in (1e-3, 2.5e-4)
        for a in ("sap", "tamsi", "similar", "lagged")
    ], names=SCENARIOS),
    "stiffness": lambda: group("stiffness", [
        ("tamsi, stiffness 1e8, dissipation 10 s/m", TAMSI),
        ("tamsi, dissipation 1 s/m", {**TAMSI, "dissipation": 1.0}),
        ("tamsi, dissipation 100 s/m", {**TAMSI, "dissipation": 100.0}),
        ("tamsi, stiffness 1e6", {**TAMSI, "stiffness": 1e6}),
        ("tamsi, stiffness 1e7", {**TAMSI, "stiffness": 1e7}),
        ("tamsi, stiffness 1e9", {**TAMSI, "stiffness": 1e9}),
        ("tamsi, stiction tolerance 1e-3", {**TAMSI, "stiction_tolerance": 1e-3}),
        ("tamsi, stiction tolerance 1e-5", {**TAMSI, "stiction_tolerance": 1e-5}),
        ("tamsi, friction 5", {**TAMSI, "friction": 5.0}),
        ("tamsi, height rest", {**TAMSI, "height": "rest"}),
        ("tamsi, Drake's default stiffness and dissipation", {**TAMSI, "stiffness": "default",
                                                              "dissipation": "default"}),
        ("sap, relaxation 0.1 s (Drake's; default)", SAP),
        ("sap, relaxation 0 (no dissipation)", {**SAP, "relaxation_time": 0.0}),
        ("sap, relaxation 1 ms", {**SAP, "relaxation_time": 1e-3}),
        ("sap, relaxation 0.01 s", {**SAP, "relaxation_time": 0.01}),
        ("sap, relaxation 1 s", {**SAP, "relaxation_time": 1.0}),
        ("sap, stiffness 1e6", {**SAP, "stiffness": 1e6}),
        ("sap, stiffness 1e10", {**SAP, "stiffness": 1e10}),
        ("sap, near-rigid threshold 0 (off)", {**SAP, "near_rigid_threshold": 0.0}),
    ]),
    "geometry": lambda: group("geometry", [
        ("tamsi, ellipsoid 1 mm", TAMSI),
        ("tamsi, ellipsoid 0.1 mm", {**TAMSI, "rim_halfwidth": 1e-4}),
        ("tamsi, cylinder half-width 1 mm", {**TAMSI, "rim": "cylinder"}),
        ("tamsi, sphere of radius Rw", {**TAMSI, "rim": "sphere"}),
        ("sap, ellipsoid 1 mm (default)", SAP),
        ("sap, cylinder 1 mm", {**SAP, "rim": "cylinder"}),
        ("sap, hydroelastic ellipsoid 1 mm, 1e8 Pa", {**SAP, "contact_model": "hydroelastic",
                                                      "hydroelastic_modulus": 1e8}),
        ("sap, hydroelastic ellipsoid 1 mm, 1e10 Pa", {**SAP, "contact_model": "hydroelastic",
                                                       "hydroelastic_modulus": 1e10}),
        ("continuous, ellipsoid 1 mm", CONTINUOUS),
        ("continuous, cylinder 1 mm", {**CONTINUOUS, "rim": "cylinder"}),
    ], duration=1.0),
}


def motors(duration: float = 1.0):
    """How the rotor and the tilt are held: TAMSI's armature servo and SAP's PD-controlled actuators."""
    return group("motors", [
        ("sap, pd (default)", SAP),
        ("sap, pd kp 1e4", {**SAP, "pd_kp": 1e4}),
        ("tamsi, armature 1e3", TAMSI),
        ("tamsi, armature 1e5", {**TAMSI, "rotor_armature": 1e5, "tilt_armature": 1e5}),
        ("tamsi, tilt servo 200 rad/s", {**TAMSI, "tilt_omega": 200.0}),
    ], duration=duration)


def robustness():
    """SAP (the default) and TAMSI with dt, the relaxation time / dissipation and the stiffness moved
    around the defaults, the four scenarios, 3 s (robustness_tamsi: the TAMSI rows)."""
    table = [(f"dt {dt * 1e3:g} ms", {**SAP, "dt": dt}) for dt in (0.8e-3, 0.9e-3, 1.1e-3, 1.2e-3, 1.5e-3)]
    table += [(f"relaxation {r:g} s", {**SAP, "relaxation_time": r}) for r in (0.05, 0.2)]
    table += [(f"stiffness {k:g} N/m", {**SAP, "stiffness": k}) for k in (5e7, 2e8)]
    group("robustness", table, names=SCENARIOS)
    table = [(f"dt {dt * 1e3:g} ms", {**TAMSI, "dt": dt}) for dt in (0.8e-3, 0.9e-3, 1.1e-3, 1.2e-3, 1.5e-3)]
    table += [(f"dissipation {d:g} s/m", {**TAMSI, "dissipation": d}) for d in (5.0, 20.0)]
    table += [(f"stiffness {k:g} N/m", {**TAMSI, "stiffness": k}) for k in (5e7, 2e8)]
    return group("robustness_tamsi", table, names=SCENARIOS)


def floor(duration: float = 1.0):
    """The discrete plant at small steps: the nutation's explicit growth w^2 dt / 2 (1 s)."""
    return group("floor", [(f"tamsi {dt * 1e6:g} us", {**TAMSI, "dt": dt}) for dt in (1e-4, 5e-5, 2.5e-5, 1e-5)]
                 + [(f"sap {dt * 1e6:g} us", {**SAP, "dt": dt}) for dt in (2.5e-5,)], duration=duration)


def defaults():
    """What a user gets with Drake's own defaults, discrete and continuous, 3 s (continuous: 1 s)."""
    group("defaults", [("Drake's defaults (discrete, lagged)", DRAKE_DEFAULTS),
                       ("Drake's defaults, sap", {**DRAKE_DEFAULTS, "approximation": "sap"}),
                       ("Drake's defaults, tamsi", {**DRAKE_DEFAULTS, "approximation": "tamsi"})],
          names=("paper_robot", "paper_disk"))
    group("defaults_continuous", [("Drake's defaults, continuous (rk3, accuracy 1e-4, max step 0.1 s)",
                                    CONTINUOUS_DRAKE)], names=("paper_robot", "paper_disk"), duration=0.2)


def accuracy():
    """The four scenarios at the defaults and at other candidates, 3 s; timings the median of 3."""
    vs = [Variant(label, name, st) for name in SCENARIOS for label, st in (
        ("defaults (sap 1 ms)", SAP),
        ("tamsi 1 ms", TAMSI),
        ("tamsi 0.1 ms", {**TAMSI, "dt": 1e-4}),
        ("continuous radau3 1e-3", CONTINUOUS))]
    study("accuracy", vs, ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "slip_mm_s",
                           "wall_per_sim_s_median", "engine_s_per_s", "jacobi_drift_J", "heading_change_deg",
                           "stop_at"), repeats=3)


def short():
    """1 s runs at the defaults: what tests/test_engine_drake.py asserts (with headroom)."""
    study("short", [Variant("defaults", name) for name in SCENARIOS] +
          [Variant("continuous radau3 1e-3", name, CONTINUOUS) for name in ("paper_robot", "paper_disk")],
          ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "q8dot_err", "jacobi_drift_J",
           "heading_change_deg", "stop_at"), duration=1.0)


def facts():
    """Drake's own defaults, read off the installed version (MultibodyPlantConfig, Simulator)."""
    from pydrake.multibody.plant import MultibodyPlantConfig
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import ConstantVectorSource

    cfg = MultibodyPlantConfig()
    sim = Simulator(ConstantVectorSource([0.0]))
    integ = sim.get_integrator()
    rows = [{"quantity": k, "value": str(getattr(cfg, k))} for k in (
        "time_step", "contact_model", "discrete_contact_approximation", "penetration_allowance",
        "stiction_tolerance", "sap_near_rigid_threshold")]
    rows += [{"quantity": "simulator integrator", "value": type(integ).__name__},
             {"quantity": "simulator target accuracy", "value": str(integ.get_target_accuracy())},
             {"quantity": "simulator maximum step", "value": str(integ.get_maximum_step_size())}]
    write_rows(RESULTS / "drake_facts.csv", rows, "drake")
    show("facts", rows, ("quantity", "value"))
    return rows


def _nutation_amplitudes(q2, dt, window=0.5, duration=DURATION):
    """Half the peak-to-peak of q2 less its moving average over one nutation period (19.4 Hz),
    per window of ``window`` s (deg); the first and last period are left out (the average's edges)."""
    k = max(1, int(round(1.0 / 19.4 / dt)))
    osc = np.degrees(q2 - np.convolve(q2, np.ones(k) / k, mode="same"))
    n = int(round(window / dt))
    out = []
    for i in range(int(round(duration / window))):
        seg = osc[max(i * n, k):min((i + 1) * n, len(osc) - k)]
        out.append(0.5 * float(seg.max() - seg.min()) if len(seg) else math.nan)
    return out


def nutation():
    """The nutation's amplitude in 0.5 s windows (deg): the reference keeps it; the discrete plant's
    explicit gyroscopic terms and its contact change it."""
    from gyrowheel import scenarios
    from gyrowheel.harness.study import reference

    ref = reference("paper_robot", DURATION, SAMPLE)
    rows = [{"run": "reference", **{f"w{i}": a for i, a in enumerate(_nutation_amplitudes(ref["q2"], SAMPLE))}}]
    for label, st in (("sap 1 ms (default)", SAP), ("sap 0.1 ms", {**SAP, "dt": 1e-4}),
                      ("tamsi 1 ms", TAMSI), ("tamsi 0.1 ms", {**TAMSI, "dt": 1e-4}),
                      ("tamsi 25 us", {**TAMSI, "dt": 2.5e-5}),
                      ("continuous radau3 1e-3 (default)", CONTINUOUS)):
        tr = engines.simulate("drake", scenarios.load("paper_robot"), st, duration=DURATION, sample=SAMPLE)
        rows.append({"run": label, **{f"w{i}": a for i, a in enumerate(_nutation_amplitudes(tr["q2"], SAMPLE))}})
    write_rows(RESULTS / "drake_nutation.csv", rows, "drake")
    show("nutation", rows, ("run",) + tuple(f"w{i}" for i in range(6)))
    return rows


def cost():
    """CPU time (process time, the min of 2 runs) per simulated second and per step, paper_robot.
    On a shared machine the wall time is the CPU time stretched by the load (load 13 on 2 cores
    when this study ran: 5-8x); the process time is what a free core takes."""
    from gyrowheel import scenarios
    from gyrowheel.runloop import run, sample_times

    table = [("sap 1 ms (default)", SAP, 1.0), ("tamsi 1 ms", TAMSI, 1.0), ("sap 0.1 ms", {**SAP, "dt": 1e-4}, 1.0),
             ("tamsi 0.1 ms", {**TAMSI, "dt": 1e-4}, 1.0), ("tamsi 25 us", {**TAMSI, "dt": 2.5e-5}, 1.0),
             ("continuous radau3 1e-3 (default)", CONTINUOUS, 1.0),
             ("continuous radau3 1e-3, friction 5", {**CONTINUOUS, "friction": 5.0}, 0.3),
             ("continuous runge_kutta3 1e-3, stiction 1e-3", {**CONTINUOUS, "integrator": "runge_kutta3",
                                                               "stiction_tolerance": 1e-3}, 0.3)]
    sc = scenarios.load("paper_robot")
    rows = []
    for label, st, dur in table:
        best, stats = math.inf, {}
        for _ in range(2):
            stepper = ENGINE.make(sc.with_duration(dur), st)
            t0 = time.process_time()
            res = run(stepper, sc.with_duration(dur), sample_times(dur, SAMPLE))
            best = min(best, time.process_time() - t0)
            stats = res.stats
        rows.append({"label": label, "duration": dur, "cpu_s_per_s": best / dur, "steps": stats.get("steps", 0),
                     "us_per_step": 1e6 * best / max(stats.get("steps", 1), 1)})
    write_rows(RESULTS / "drake_cost.csv", rows, "drake")
    show("cost", rows, ("label", "duration", "cpu_s_per_s", "steps", "us_per_step"))
    return rows


MAIN = {"facts": facts, "cost": cost, "nutation": nutation, "motors": motors, "floor": floor,
        "robustness": robustness, "short": short, "timestep": timestep, "continuous": continuous,
        "defaults": defaults, "accuracy": accuracy}


def main(argv):
    harness_study.run_groups({**MAIN, **SECTIONS}, argv)


if __name__ == "__main__":
    main(sys.argv[1:])
