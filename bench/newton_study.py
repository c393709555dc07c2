"""Newton settings study: every number in docs/engines/newton.md comes from this script.

    .venv/bin/python bench/newton_study.py              # all groups (about half an hour on 2 cores)
    .venv/bin/python bench/newton_study.py solvers      # only some groups (names below)

Each group is a table of variants (gyrowheel.harness.study.Variant: the engine's defaults plus
the row's changes), run by run_study against the Kane reference (DOP853, rtol = atol = 1e-12)
on the same 1 ms samples over 3 s (the robot, paper_robot, and the bare disk, paper_disk); the
rows have the harness's metrics and this study's columns:
    lean     max |q2 - q2_ref| (deg)           heading  max |q1 - q1_ref| (deg)
    path     max |P - P_ref| (mm), contact point (q4, q5)
    slip     max and median speed of the wheel's material point at the rim's lowest point (mm/s)
    sink     max and median of Rw cos q2 - z(C*) (um: the rim inside the plane; the default
             ellipsoid rim's own offset from the knife edge is below 0.4 um at 20 deg)
    wall     run time per simulated second (s; the harness's timing), engine = inside the solver's steps
Group ``compile`` runs a short run in a fresh process twice: with an empty Warp kernel cache
(the first compile) and again with the cache it filled (warm). Timings: one run each on a shared
2-core machine (expect +-30 % between sessions); compare them within one table only. Results:
bench/results/newton_<group>.json (rows, versions, machine).
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gyrowheel.harness import study as harness_study
from gyrowheel.harness.study import Variant, run_study
from gyrowheel.models.gyrover.kinematics import unwrap_like

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
DURATION = 3.0
SAMPLE = 1e-3
CPU = {"device": "cpu"}


def measure(tr, ref) -> dict:
    """This study's columns (module docstring) of one run against its reference."""
    q1_0 = tr.meta["scenario"]["initial"].get("q1", 0.0)
    n = min(len(tr.t), len(ref.t))
    pen = np.asarray(tr["penetration"][:n], dtype=float)
    st = tr.meta["stats"]
    sim = tr.meta["timing"]["simulated_s"] or math.nan
    return {
        "lean_deg": float(np.degrees(np.max(np.abs(tr["q2"][:n] - ref["q2"][:n])))),
        "heading_deg": float(np.degrees(np.max(np.abs(unwrap_like(tr["q1"][:n], q1_0)
                                                      - unwrap_like(ref["q1"][:n], q1_0))))),
        "path_mm": 1e3 * float(np.max(np.hypot(tr["q4"][:n] - ref["q4"][:n], tr["q5"][:n] - ref["q5"][:n]))),
        "slip_max_mm_s": 1e3 * float(np.max(tr["slip"][:n])),
        "slip_median_mm_s": 1e3 * float(np.median(tr["slip"][:n])),
        "sink_max_um": 1e6 * float(np.max(pen)),
        "sink_median_um": 1e6 * float(np.median(pen)),
        "steps": st.get("steps", 0),
        "engine_s_per_s": st["engine_s"] / sim,
        "stop_at": tr.stop.reason if tr.stop.reason == "end" else f"{tr.stop.reason}@{tr.stop.t:.3g}s",
        "simulated_s": sim,
    }


COLS = ("label", "scenario", "lean_deg", "heading_deg", "path_mm", "slip_max_mm_s", "slip_median_mm_s",
        "sink_max_um", "sink_median_um", "wall_per_sim_s_median", "stop_at")


def machine() -> dict:
    import warp as wp

    from gyrowheel.provenance import package_version

    return {"python": platform.python_version(), "platform": platform.platform(), "cpu": platform.processor(),
            "cpu_count": os.cpu_count(), "warp_device": str(wp.get_device()),
            "cuda": bool(wp.is_cuda_available()),
            "versions": {d: package_version(d) for d in ("newton", "warp-lang", "mujoco", "mujoco-warp", "numpy")}}


def save(name: str, rows: list[dict], note: str = "") -> Path:
    from gyrowheel.provenance import provenance

    path = RESULTS / f"newton_{name}.json"
    clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()} for r in rows]
    path.write_text(json.dumps({"study": name, "note": note, "machine": machine(),
                                "provenance": provenance(("newton", "warp-lang")), "rows": clean},
                               indent=1, sort_keys=True, default=str) + "\n")
    return path


def group(name: str, table: list[tuple[str, dict]], names=("paper_robot",), duration: float = DURATION,
          note: str = ""):
    vs = [Variant(label, sc, {**CPU, **st}) for label, st in table for sc in names]
    rows = run_study("newton", vs, study=name, duration=duration, sample=SAMPLE, out=None, measure=measure,
                     quiet=True)
    harness_study.show("newton", name, rows, COLS)
    save(name, rows, note)
    return rows


# each solver at the settings it holds the rolling contact with (the ``timestep`` and ``contact``
# groups show the neighbours): MuJoCo at 1 ms (its implicit drives); the explicit solvers at 0.1 ms
# with a tilt damping the explicit step keeps stable (tilt_kd dt / I_G < 1); XPBD with a stiff tilt
# drive (at 1e4 N m the tilt wanders 0.07 rad in 0.1 s), the semi-implicit solver with stiffer joint
# springs (1e4 N/m: the joints stretch by mm) and a carrier inertia its angular springs stay stable on
FS = {"solver": "featherstone", "dt": 1e-4, "tilt_kd": 5.0}
XPBD = {"solver": "xpbd", "dt": 1e-4, "iterations": 10, "tilt_ke": 1e6, "tilt_kd": 100.0}
SI = {"solver": "semi_implicit", "dt": 1e-4, "tilt_kd": 5.0, "joint_ke": 1e5, "joint_kd": 10.0,
      "placeholder_inertia": 1e-3}
SOLVER_TABLE = [
    ("mujoco (C MuJoCo) 1ms", {"solver": "mujoco", "mujoco_backend": "cpu"}),
    ("mujoco (MuJoCo Warp) 1ms", {"solver": "mujoco", "mujoco_backend": "warp"}),
    ("featherstone 0.1ms", FS),
    ("semi_implicit 0.1ms", SI),
    ("xpbd 0.1ms", XPBD),
]


def solvers():
    """Every solver on the robot and the bare disk, 3 s: which hold a rolling contact at all."""
    return group("solvers", SOLVER_TABLE, names=("paper_robot", "paper_disk"),
                 note="each solver at the settings given; device cpu")


def timestep():
    """The time step of the chosen solver (the defaults), and of Featherstone."""
    table = [(f"default dt {dt:g}", {"dt": dt}) for dt in (1e-3, 5e-4, 2.5e-4)]
    table += [(f"featherstone dt {dt:g}", {**FS, "dt": dt}) for dt in (2e-4, 5e-5)]
    return group("timestep", table)


def featherstone():
    """Featherstone's friction gain kf (its friction is viscous, kf |v_slip|, up to the Coulomb bound:
    the slip at the default 1e3 N s/m is the path error's source)."""
    return group("featherstone", [(f"featherstone kf {kf:g}", {**FS, "kf": kf}) for kf in (1e4, 5e4)])


def disk():
    """The bare disk's larger error: the contact's damping ratio and the time step, robot and disk."""
    table = [("defaults", {}), ("ke 4e6 kd 1e3 (timeconst 2 ms, dampratio 0.25)", {"ke": 4e6, "kd": 1e3}),
             ("dt 2.5e-4", {"dt": 2.5e-4}), ("pyramidal cone", {"mujoco_cone": "pyramidal"})]
    return group("disk", table, names=("paper_robot", "paper_disk"))


def contact():
    """The contact law and rim of the default solver: rim shape, half-width, stiffness."""
    # MuJoCo's contact from Newton's ke, kd: timeconst 2 / kd, dampratio kd / (2 sqrt(ke)) (the
    # solver's convert_solref); the defaults ke 1e6, kd 1e3: 2 ms, 0.5
    table = [("ellipsoid 1mm (defaults)", {}), ("cylinder 1mm", {"rim": "cylinder"}),
             ("ellipsoid 0.1mm", {"half_width": 1e-4}), ("ke 2.5e5 kd 1e3 (timeconst 2 ms, dampratio 1)",
                                                          {"ke": 2.5e5, "kd": 1e3}),
             ("ke 4e6 kd 2e3 (timeconst 1 ms, dampratio 0.5)", {"ke": 4e6, "kd": 2e3}),
             ("ke 1e6 kd 2e3 (timeconst 1 ms, dampratio 1)", {"ke": 1e6, "kd": 2e3}),
             ("pyramidal cone", {"mujoco_cone": "pyramidal"}), ("newton contacts", {"mujoco_contacts": "newton"})]
    return group("contact", table)


_COMPILE = """
import time, json, sys
t0 = time.perf_counter()
from gyrowheel import engines, scenarios
tr = engines.simulate("newton", scenarios.load("paper_robot"), json.loads(sys.argv[1]), duration=0.01)
print(json.dumps({"total_s": time.perf_counter() - t0, "setup_s": tr.meta["timing"]["setup_s"],
                  "run_s": tr.meta["timing"]["run_s"], "stop": tr.stop.reason}))
"""


def compile_time():
    """First compile (an empty Warp kernel cache) and warm start of a 10 ms run, per solver, each in
    a fresh process."""
    rows = []
    for label, st in [("mujoco", {"solver": "mujoco"}), ("featherstone", FS), ("xpbd", XPBD), ("semi_implicit", SI)]:
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "WARP_CACHE_PATH": cache}
            out = {}
            for phase in ("cold", "warm"):
                t0 = time.perf_counter()
                r = subprocess.run([sys.executable, "-c", _COMPILE, json.dumps({**CPU, **st})], env=env,
                                   capture_output=True, text=True, cwd=ROOT)
                wall = time.perf_counter() - t0
                res = json.loads(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 else {"error": r.stderr[-500:]}
                out[phase] = {"process_s": wall, **res}
            rows.append({"label": label, "settings": st, **{f"{ph}_{k}": v for ph, d in out.items()
                                                            for k, v in d.items()}})
            print(label, json.dumps(rows[-1]), flush=True)
    save("compile", rows, "a fresh process per phase; cold: WARP_CACHE_PATH an empty folder; warm: the same "
                          "folder after the cold run; a 10 ms paper_robot run on the CPU device")
    return rows


def accuracy():
    """The defaults on the four open-loop scenarios, 3 s."""
    return group("accuracy", [("defaults", {})],
                 names=("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk"))


MAIN = {"solvers": solvers, "timestep": timestep, "contact": contact, "featherstone": featherstone, "disk": disk,
        "accuracy": accuracy, "compile": compile_time}


def main(argv):
    harness_study.run_groups(MAIN, argv)


if __name__ == "__main__":
    main(sys.argv[1:])
