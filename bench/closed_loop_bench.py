"""Closed-loop goals in every engine: balance, heading change and circle, each nominal, under a
+-10 % mass mismatch of the design model, and with measurement noise and one tick of delay.

    .venv/bin/python bench/closed_loop_bench.py [--engines kane,pinocchio,...] [--cases a,b]
    .venv/bin/python bench/closed_loop_bench.py --suite   # measures src/gyrowheel/models/gyrover/cases/cross_validation_closed_loop.toml

For each case the same controller (built from the scenario's [controller] table, designed at
load time on the reference's linearisation) runs in each engine at its defaults; the metrics are
harness/closed_loop.py's, the differences are to the reference engine (kane at rtol = atol = --ref-rtol, default 1e-12) over
the first 10 s. Results: bench/results/closed_loop_metrics.csv (+ .json provenance, with the
goals and which were met), and with --trajectories every run under closed_loop_trajectories/
(stored trajectories, for harness.closed_loop.plot_closed_loop and metrics).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
import tomllib
from importlib import resources
from pathlib import Path

from gyrowheel import engines, scenarios
from gyrowheel.harness.closed_loop import metrics, versus
from gyrowheel.harness.study import write_rows
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.provenance import provenance
from gyrowheel.trajectory import write_atomic

OUT = Path(__file__).parent / "results"
ENGINES = ("kane", "pinocchio", "exudyn", "mujoco", "pybullet", "drake")
BASES = {"balance": "ctrl_balance", "heading": "ctrl_heading90", "circle": "ctrl_circle3m"}
NOISE = {"seed": 1, "q1_deg": 0.05, "q2_deg": 0.05, "q7_deg": 0.02, "q4": 0.001, "q5": 0.001,
         "u1": 0.01, "u2": 0.01, "u3": 0.01}  # the noise of ctrl_circle3m_noise_delay
VARIANTS = {
    "nominal": {},
    "mass_plus10": {"design_mass_scale": 1.1},
    "mass_minus10": {"design_mass_scale": 0.9},
    "noise_delay": {"delay_ticks": 1, "noise": NOISE},
}
# the goals, per task (engine-independent)
GOALS = {
    "balance": ("max_lean_after_2s_deg", 0.5),  # |q2| under 0.5 deg from 2 s on
    "heading": ("settle_heading_s", 3.0),  # within 2 % in under 3 s
    "circle": ("xtrack_rms_m", 0.02),  # cross-track RMS under 2 cm over 20 s
}
# agreement goals with the reference (over 10 s): lean (deg) and path (m)
AGREE = {"exudyn": (0.05, 0.01), "mujoco": (0.05, 0.01), "drake": (0.05, 0.01)}


def case_data(task: str, variant: str) -> dict:
    name = BASES[task]
    data = tomllib.loads(resources.files("gyrowheel.scenarios").joinpath("builtin", name + ".toml").read_text())
    data = copy.deepcopy(data)
    data["controller"].update(copy.deepcopy(VARIANTS[variant]))
    data["name"] = f"{name}_{variant}"
    return data


# the closed-loop cases of src/gyrowheel/models/gyrover/cases/cross_validation_closed_loop.toml (short horizons for CI)
SUITE = [("pinocchio", "ctrl_heading90", 1.0), ("pinocchio", "ctrl_circle3m_noise_delay", 1.2),
         ("exudyn", "ctrl_heading90", 1.0), ("exudyn", "ctrl_circle3m_mass_plus", 1.2),
         ("mujoco", "ctrl_heading90", 1.0), ("mujoco", "ctrl_circle3m_noise_delay", 1.2),
         ("pybullet", "ctrl_heading90", 1.0)]


def suite() -> int:
    """Measure the tolerance suite's closed-loop cases (metrics.all_metrics against the reference
    at REFERENCE_SETTINGS, as tests/test_cross_validation.py computes them) and their wall time."""
    from gyrowheel import metrics as M
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    refs = {}
    for e, name, h in SUITE:
        sc = scenarios.load(name)
        if (name, h) not in refs:
            refs[(name, h)] = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=h)
        t0 = time.perf_counter()
        tr = engines.simulate(e, sc, duration=h)
        wall = time.perf_counter() - t0
        m = M.all_metrics(tr, refs[(name, h)])
        ref = refs[(name, h)]
        print(json.dumps({"engine": e, "scenario": name, "horizon": h, "wall_s": round(wall, 2), "stop": tr.stop.reason,
                          "turned": float(abs(tr["q1"][-1] - tr["q1"][0])),
                          "ref_turned": float(abs(ref["q1"][-1] - ref["q1"][0])),
                          **{k: float(f"{m[k]:.3g}") for k in ("err_q2_max", "err_q1_max", "err_path_max")}}),
              flush=True)
    return 0


def main(argv=None) -> int:
    if argv is None and sys.argv[1:2] == ["--suite"]:
        return suite()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", default=",".join(ENGINES))
    ap.add_argument("--cases", default="", help="task_variant,... (default: all)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--trajectories", action="store_true",
                    help="also write every run under OUT/closed_loop_trajectories/ (~5 MB per 20 s run)")
    ap.add_argument("--ref-rtol", type=float, default=REFERENCE_SETTINGS["rtol"],
                    help="rtol = atol of the reference engine kane (default: REFERENCE_SETTINGS, 1e-12)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    names = [e for e in a.engines.split(",") if e]
    avail = [e for e in names if engines.is_available(e)[0]]
    for e in names:
        if e not in avail:
            print(f"{e}: not available ({engines.is_available(e)[1]})", file=sys.stderr)
    cases = [(t, v) for t in BASES for v in VARIANTS]
    if a.cases:
        want = set(a.cases.split(","))
        cases = [c for c in cases if f"{c[0]}_{c[1]}" in want]
    rows = []
    for task, variant in cases:
        sc = scenarios.from_dict(case_data(task, variant), source="bench")
        trajs = {}
        for e in avail:
            settings = {"rtol": a.ref_rtol, "atol": a.ref_rtol} if e == "kane" else None
            t0 = time.perf_counter()
            tr = engines.simulate(e, sc, settings)
            wall = time.perf_counter() - t0
            trajs[e] = tr
            m = metrics(tr)
            row = {"case": f"{task}_{variant}", "task": task, "variant": variant, "engine": e, "wall_s": wall,
                   "settings": json.dumps(tr.meta["settings"], sort_keys=True), **m}
            if e != "kane" and "kane" in trajs:
                row.update(versus(tr, trajs["kane"], 10.0))
            key, bound = GOALS[task]
            v = row.get(key)
            row["goal"] = f"{key} < {bound:g}"
            row["goal_met"] = bool(v is not None and v == v and v < bound and tr.stop.reason == "end")
            if e in AGREE and "d_lean_max_deg" in row:
                bl, bp = AGREE[e]
                row["agree_met"] = bool(row["d_lean_max_deg"] < bl and row["d_path_max_m"] < bp)
            rows.append(row)
            print(json.dumps({k: (round(v, 6) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
            if a.trajectories:
                d = out / "closed_loop_trajectories" / row["case"]
                d.mkdir(parents=True, exist_ok=True)
                tr.write_csv(d / f"{e}.csv")
        write(out / ("closed_loop_metrics.csv" if not a.cases else "closed_loop_metrics_partial.csv"), rows, avail)
    return 0


def write(path: Path, rows: list, engine_names) -> Path:
    """The rows so far (after every case, so that a stopped run keeps what it measured), with the
    provenance, the goals and the agreement bounds beside them (.json)."""
    dists = {"pinocchio": "pin"}
    pk = tuple(dists.get(e, e) for e in engine_names if e not in ("kane",))
    write_rows(path, rows)
    write_atomic(path.with_suffix(".json"), json.dumps({"provenance": provenance(pk), "goals": GOALS,
                                                        "agreement": AGREE, "rows": rows}, indent=1, default=str) + "\n")
    print(f"wrote {path}", flush=True)
    return path


if __name__ == "__main__":
    sys.exit(main())
