"""The measured goals of `gyrowheel modes` (docs/modes.md): reference eigenvalues and
boundaries against the closed forms, and every installed engine's nutation frequency, growth
rate and stability boundary against the reference.

    .venv/bin/python bench/modes_bench.py [--workers N] [--cases disk,robot,turn]

Writes bench/results/modes_<case>.csv|json|png (the `gyrowheel modes` files of each case),
modes_closed_forms.csv and modes_summary.csv. Engine runs are resumable (modes_<case>_runs.csv).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.harness.modes import reference_boundaries, run_modes, scenario_at, write_modes
from gyrowheel.models.gyrover.linear import linearise, operating_point, pair_square

OUT = Path(__file__).resolve().parent / "results"

# case: scenario, about, key, reference grid, engine grid, fixed keys
CASES = {
    # the paper's bare disk rolling upright: Greenhill's critical speed (point masses at the centre)
    "disk": ("paper_disk", "upright", "initial.u3", np.linspace(0, 20, 201), np.linspace(0, 20, 11), {}),
    # the paper's robot rolling slowly upright (u3 = 2 rad/s) as the rotor speed grows: the gyrostat
    "robot": ("paper_robot", "upright", "initial.Omega", np.linspace(0, 400, 201), np.linspace(0, 400, 11),
              {"initial.u3": 2.0}),
    # the paper's robot on its steady turn (lean 20 deg, u3 = 15) over the rotor speed: nutation only
    "turn": ("steady_turn_robot", "steady", "initial.Omega", np.linspace(100, 1500, 141), np.linspace(100, 1500, 8),
             {}),
}


def _lambda2_greenhill(p, W, Om):
    """docs/modes.md, tests/test_modes.py: the upright gyrostat's lambda^2 (Greenhill 1911)."""
    A = p.I_C + p.I_G
    C = 2 * p.I_C
    K = 2 * p.I_G * Om
    Ma2 = p.M * p.Rw ** 2
    return (p.M * p.g * p.Rw - ((C + Ma2) * W + K) * (C * W + K) / A) / (A + Ma2)


def closed_forms() -> list[dict]:
    rows = []
    # eigenvalues along the disk and robot sweeps
    for case, (name, about, key, ref_grid, _, fixed) in CASES.items():
        if about != "upright":
            continue
        sc = scenarios.load(name)
        for k, v in fixed.items():
            sc = scenario_at(sc, k, v)
        errs = []
        for v in ref_grid:
            s = scenario_at(sc, key, v)
            ini = s.initial
            A, _ = linearise(s.params, operating_point(s.params, "upright", 0, ini.q7, ini.u3, ini.Omega), ini.q7, ini.Omega)
            lam_ref = complex(_lambda2_greenhill(s.params, ini.u3, ini.Omega)) ** 0.5
            lam = complex(pair_square(A)) ** 0.5
            if abs(lam_ref) > 1e-6:
                errs.append(abs(lam - lam_ref) / abs(lam_ref))
        rows.append({"case": case, "check": f"eigenvalue pair vs Greenhill's closed form over {key}",
                     "max_rel_error": max(errs), "n": len(errs)})
    # boundaries
    d = scenarios.load("paper_disk").params
    Wc = math.sqrt(d.M * d.g * d.Rw / (2 * (2 * d.I_C + d.M * d.Rw ** 2)))
    b = reference_boundaries(scenarios.load("paper_disk"), "upright", "initial.u3", CASES["disk"][3])
    rows.append({"case": "disk", "check": "boundary vs W_c = sqrt(M g a / (2 (C + M a^2)))",
                 "max_rel_error": abs(b[0]["value"] / Wc - 1), "n": 1, "value": b[0]["value"], "closed_form": Wc})
    u = scenarios.from_dict({"name": "u", "duration": 1.0, "params": {"Mp": 0.0, "Mg": 0.0, "Rg": 0.0},
                             "initial": {"q2": 0.0}})
    b = reference_boundaries(u, "upright", "initial.u3", np.linspace(0, 20, 41))
    Wu = math.sqrt(9.81 / (3 * u.params.Rw))
    rows.append({"case": "uniform disk", "check": "boundary vs Greenhill (23) W^2 = g / (3 a)",
                 "max_rel_error": abs(b[0]["value"] / Wu - 1), "n": 1, "value": b[0]["value"], "closed_form": Wu})
    p = scenarios.load("paper_robot").params
    sc0 = scenario_at(scenario_at(scenarios.load("paper_robot"), "initial.u3", 0.0), "initial.q2", 0.0)
    b = reference_boundaries(sc0, "upright", "initial.Omega", np.linspace(0, 400, 41))
    Oc = math.sqrt((p.I_C + p.I_G) * p.M * p.g * p.Rw) / (2 * p.I_G)
    rows.append({"case": "robot, u3 = 0", "check": "boundary vs Greenhill (24) K^2 = A M g a",
                 "max_rel_error": abs(b[0]["value"] / Oc - 1), "n": 1, "value": b[0]["value"], "closed_form": Oc})
    # the robot case's boundary (u3 = 2): root of the quadratic in K
    W = 2.0
    C, Ma2, A_ = 2 * p.I_C, p.M * p.Rw ** 2, p.I_C + p.I_G
    # ((C + Ma2) W + K)(C W + K) = M g a A  ->  K^2 + K (2C + Ma2) W + (C + Ma2) C W^2 - M g a A = 0
    bq, cq = (2 * C + Ma2) * W, (C + Ma2) * C * W * W - p.M * p.g * p.Rw * A_
    K = (-bq + math.sqrt(bq * bq - 4 * cq)) / 2
    Oc2 = K / (2 * p.I_G)
    sc = scenario_at(scenarios.load("paper_robot"), "initial.u3", 2.0)
    b = reference_boundaries(sc, "upright", "initial.Omega", CASES["robot"][3])
    rows.append({"case": "robot", "check": "boundary vs the gyrostat condition at u3 = 2 (root in K)",
                 "max_rel_error": abs(b[0]["value"] / Oc2 - 1), "n": 1, "value": b[0]["value"], "closed_form": Oc2})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--engines", default=",".join(n for n in engines.names() if engines.is_available(n)[0]))
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    cf = closed_forms()
    with (OUT / "modes_closed_forms.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["case", "check", "max_rel_error", "n", "value", "closed_form"])
        w.writeheader()
        w.writerows(cf)
    for r in cf:
        print(f"closed form: {r['case']:14s} {r['check']:60s} {r['max_rel_error']:.2e}", flush=True)
    names = args.engines.split(",")
    summary = []
    for case in args.cases.split(","):
        name, about, key, ref_grid, eng_grid, fixed = CASES[case]
        sc = scenarios.load(name)
        for k, v in fixed.items():
            sc = scenario_at(sc, k, v)
        res = run_modes(sc, about, key, ref_grid, names, engine_values=eng_grid, out_csv=OUT / f"modes_{case}_runs.csv",
                        quiet=False, workers=args.workers)
        tmp = OUT / f"modes_{case}"
        write_modes(res, tmp, ["python", "bench/modes_bench.py"] + sys.argv[1:])
        for ext in ("csv", "json", "png"):
            shutil.move(str(tmp / f"modes.{ext}"), OUT / f"modes_{case}.{ext}")
        tmp.rmdir()
        for e, s in res["engines"].items():
            b = s["boundaries"][0] if s["boundaries"] else {}
            summary.append({
                "case": case, "engine": e, "key": key,
                "freq_rel_error_max": s["freq_rel_error_max"], "at": s["freq_rel_error_at_max"],
                "n_compared": s["n_oscillatory_compared"],
                "growth_rate_max_abs_per_s": s["growth_rate_max_abs"],
                "amplitude_freq_change_max": s["amplitude_freq_change_max"],
                "boundary_reference": b.get("reference", ""), "boundary_engine": b.get("engine", ""),
                "boundary_rel_error": b.get("rel_error", ""),
                "boundary_grid_interpolation_rel_error": b.get("interpolation_rel_error", ""),
                "freq_goal_0.5pct": (s["freq_rel_error_max"] <= 0.005) if s["n_oscillatory_compared"] else "",
                "boundary_goal_2pct": (abs(b["rel_error"]) <= 0.02) if b and b.get("rel_error") == b.get("rel_error") else "",
            })
            print(json.dumps(summary[-1]), flush=True)
    if summary:
        with (OUT / "modes_summary.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(summary[0]))
            w.writeheader()
            w.writerows(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
