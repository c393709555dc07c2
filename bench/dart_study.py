"""DART settings study: every number in docs/engines/dart.md comes from this script.

    .venv/bin/python bench/dart_study.py              # all groups (a few minutes on 2 cores)
    .venv/bin/python bench/dart_study.py detectors    # only some groups (names below)

Each group is a table of variants (gyrowheel.harness.study.Variant: the engine's defaults plus
the row's changes), run by run_study against the Kane reference (DOP853, rtol = atol = 1e-12)
on the same 1 ms samples over 3 s; the rows have the harness's metrics and this study's columns:
    lean     max |q2 - q2_ref| (deg)           heading  max |q1 - q1_ref| (deg)
    path     max |P - P_ref| (mm), contact point (q4, q5)
    slip     max and median speed of the wheel's material point at the rim's contact (mm/s)
    sink     max and mean of DART's own contact depth (um; the rim inside the plane)
    air      the fraction of samples without a contact
    wall     run time per simulated second (s; the harness's timing), engine = inside World.step
Timings: one run each on a shared 2-core machine (expect +-30 % between sessions); compare them
within one table only. Results: bench/results/dart_<group>.csv.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from gyrowheel.harness import study as harness_study
from gyrowheel.harness.study import Variant, run_study
from gyrowheel.models.gyrover.kinematics import unwrap_like

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
DURATION = 3.0
SAMPLE = 1e-3
DETECTORS = ("fcl", "dart", "bullet", "ode")


def measure(tr, ref) -> dict:
    """This study's columns (module docstring) of one run against its reference."""
    q1_0 = tr.meta["scenario"]["initial"].get("q1", 0.0)
    n = min(len(tr.t), len(ref.t))
    depth = np.asarray(tr["contact_depth"][:n], dtype=float)
    st = tr.meta["stats"]
    sim = tr.meta["timing"]["simulated_s"] or math.nan
    return {
        "lean_deg": float(np.degrees(np.max(np.abs(tr["q2"][:n] - ref["q2"][:n])))),
        "heading_deg": float(np.degrees(np.max(np.abs(unwrap_like(tr["q1"][:n], q1_0)
                                                      - unwrap_like(ref["q1"][:n], q1_0))))),
        "path_mm": 1e3 * float(np.max(np.hypot(tr["q4"][:n] - ref["q4"][:n], tr["q5"][:n] - ref["q5"][:n]))),
        "slip_max_mm_s": 1e3 * float(np.max(tr["slip"][:n])),
        "slip_median_mm_s": 1e3 * float(np.median(tr["slip"][:n])),
        "sink_max_um": 1e6 * float(np.nanmax(depth)) if np.isfinite(depth).any() else math.nan,
        "sink_mean_um": 1e6 * float(np.nanmean(depth)) if np.isfinite(depth).any() else math.nan,
        "air": float(np.mean(~np.isfinite(depth[1:]))),
        "steps": st.get("steps", 0),
        "engine_s_per_s": st["engine_s"] / sim,
        "stop_at": tr.stop.reason if tr.stop.reason == "end" else f"{tr.stop.reason}@{tr.stop.t:.3g}s",
        "heading_change_deg": float(np.degrees(ref["q1"][n - 1] - ref["q1"][0])),
        "turned_deg": float(np.degrees(tr["q1"][n - 1] - tr["q1"][0])),
        "stop_t_err": abs(tr.stop.t - ref.stop.t) if tr.stop.reason == ref.stop.reason == "fall" else math.nan,
    }


COLS = ("label", "lean_deg", "heading_deg", "path_mm", "slip_max_mm_s", "slip_median_mm_s", "sink_max_um",
        "sink_mean_um", "air", "wall_per_sim_s_median", "stop_at")
COLS4 = ("label", "scenario") + COLS[1:]


def group(name: str, table: list[tuple[str, dict]], names=("paper_robot",), duration: float = DURATION):
    vs = [Variant(label, sc, st) for label, st in table for sc in names]
    rows = run_study("dart", vs, study=name, duration=duration, sample=SAMPLE, out=RESULTS, measure=measure,
                     quiet=True)
    harness_study.show("dart", name, rows, COLS4 if len(names) > 1 else COLS)
    return rows


def detectors():
    """Every collision detector with each LCP solver at dt = 1e-4 s: which hold the rolling contact."""
    return group("detectors", [(f"{det} {lcp}", {"collision": det, "lcp": lcp}) for det in DETECTORS
                               for lcp in ("dantzig", "pgs")])


def timestep():
    """The time step at the default detector and solver, and for PGS and ODE."""
    table = [(f"fcl dantzig {dt:g}", {"dt": dt}) for dt in (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)]
    table += [(f"fcl pgs {dt:g}", {"lcp": "pgs", "dt": dt}) for dt in (1e-3, 2.5e-4)]
    table += [(f"ode dantzig {dt:g}", {"collision": "ode", "dt": dt}) for dt in (1e-3, 2.5e-4)]
    return group("timestep", table)


def rim():
    """The contact cylinder's half-height, split impulse, PGS iterations."""
    table = [(f"half_height {h:g}", {"half_height": h}) for h in (2.5e-5, 5e-5, 1e-4, 2.5e-4, 1e-3, 5e-3)]
    table += [("split_impulse on", {"split_impulse": True}), ("pgs 5 iterations", {"lcp": "pgs", "pgs_iterations": 5}),
              ("pgs 100 iterations", {"lcp": "pgs", "pgs_iterations": 100})]
    return group("rim", table)


def friction():
    """The friction coefficient: the model rolls without slip (unbounded friction); DART's
    friction pyramid at mu = 1 lets the falling disk slide."""
    return group("friction", [(f"friction {mu:g}", {"friction": mu}) for mu in (0.5, 1.0, 2.0, 5.0, 10.0, 100.0)],
                 names=("paper_robot", "paper_disk"))


def accuracy():
    """The defaults on the four open-loop scenarios, 3 s."""
    rows = run_study("dart", [Variant("defaults", sc, {}) for sc in SCENARIOS]
                     + [Variant("defaults", "falling_disk", {}, duration=2.0)], study="accuracy", duration=DURATION,
                     sample=SAMPLE, out=RESULTS, measure=measure, quiet=True)
    harness_study.show("dart", "accuracy", rows, COLS4 + ("err_q2_max", "err_q1_max", "err_path_max", "drift_max_rel",
                                                          "slip_max", "penetration_max", "stop_t_err"))
    return rows


MAIN = {"friction": friction, "rim": rim, "detectors": detectors, "timestep": timestep, "accuracy": accuracy}


def main(argv):
    harness_study.run_groups(MAIN, argv)


if __name__ == "__main__":
    main(sys.argv[1:])
