"""DART bicycle settings study: every number in docs/engines/dart.md "The bicycle" comes from this script.

    .venv/bin/python bench/dart_whipple_study.py              # all groups (about 15 minutes on 2 cores)
    .venv/bin/python bench/dart_whipple_study.py timestep     # only some groups (names below)

Each group is a table of variants (the engine's defaults plus the row's changes) run on
whipple_benchmark over 5 s (1 ms samples) against the Kane reference (DOP853, rtol = atol = 1e-12);
columns (gyrowheel.metrics):
    roll, steer, yaw   max error (deg)          path   max rear contact error (mm)
    sigma              the weave's fitted decay rate against the reference's (%; tests/whipple_helpers.fit_weave)
    slip               max knife-edge slip (mm/s)  sink   max knife-edge penetration (um)
    lost               samples with a rim out of contact (rear + front)
    drift              max |E - E0| of the rows' model energy (J)
    wall, engine       s per simulated second (the whole run; inside World.step)
Results: bench/results/dart_whipple_<group>.json (rows, versions, machine, os.getloadavg() before
and after: the machine is a shared 2-CPU VM, timings +-30 % or worse between sessions).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from whipple_helpers import fit_weave  # noqa: E402

from gyrowheel import engines, metrics, scenarios  # noqa: E402
from gyrowheel.kane.engine import REFERENCE_SETTINGS  # noqa: E402
from gyrowheel.provenance import provenance  # noqa: E402

RESULTS = ROOT / "bench" / "results"
DURATION = 5.0
H_ROBOT = 2.5e-5  # m: the robot's rim half-height (the first groups ran there, before the bicycle's own default)
_REF = {}


def _ref(name="whipple_benchmark", duration=DURATION):
    if (name, duration) not in _REF:
        _REF[name, duration] = engines.simulate("kane", scenarios.load(name), REFERENCE_SETTINGS, duration=duration)
    return _REF[name, duration]


def measure(label, settings, name="whipple_benchmark", duration=DURATION, fit=True):
    ref = _ref(name, duration)
    t0 = time.perf_counter()
    tr = engines.simulate("dart", scenarios.load(name), settings, duration=duration)
    wall = time.perf_counter() - t0
    m = metrics.all_metrics(tr, ref)
    st = tr.meta["stats"]
    row = {"label": label, "settings": settings, "scenario": name, "duration": duration,
           "stop": tr.stop.reason if tr.stop.reason == "end" else f"{tr.stop.reason}@{tr.stop.t:.3g}s",
           "roll_deg": math.degrees(m["err_roll_max"]), "steer_deg": math.degrees(m["err_steer_max"]),
           "yaw_deg": math.degrees(m["err_yaw_max"]), "path_mm": 1e3 * m["err_path_max"],
           "slip_mm_s": 1e3 * float(np.nanmax(tr["slip"])), "sink_um": 1e6 * float(np.nanmax(tr["penetration"])),
           "lost": st["rear_contact_lost_samples"] + st["front_contact_lost_samples"],
           "drift_J": float(np.max(np.abs(tr["energy"] - tr["energy"][0]))),
           "engine_vs_model_J": float(np.nanmax(np.abs(tr["engine_energy"] - tr["energy"]))),
           "wall_s_per_s": wall / tr.t[-1], "engine_s_per_s": st["engine_s"] / tr.t[-1], "steps": st["steps"]}
    for k in ("err_roll_max", "err_steer_max", "err_yaw_max", "err_path_max", "drift_max_rel", "slip_max",
              "penetration_max"):
        row[k] = float(m[k])
    if fit and tr.stop.reason == "end":
        s_e, w_e = fit_weave(tr.t, tr["roll"], every=10)
        s_r, w_r = fit_weave(ref.t, ref["roll"], every=10)
        row["sigma_pct"] = 100 * (s_e / s_r - 1)
        row["omega_pct"] = 100 * (w_e / w_r - 1)
    return row


COLS = ("label", "roll_deg", "steer_deg", "yaw_deg", "path_mm", "sigma_pct", "slip_mm_s", "sink_um", "lost",
        "drift_J", "wall_s_per_s", "engine_s_per_s", "stop")


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def group(name: str, table: list, **kw):
    load0 = os.getloadavg()
    print(f"\n## {name}\n| " + " | ".join(COLS) + " |\n|" + "---|" * len(COLS), flush=True)
    rows = []
    for label, settings in table:
        r = measure(label, settings, **kw)
        rows.append(r)
        print("| " + " | ".join(_fmt(r.get(c, "")) for c in COLS) + " |", flush=True)
    out = {"study": name, "engine": "dart", "provenance": provenance(("dartpy",)),
           "loadavg_before": load0, "loadavg_after": os.getloadavg(), "rows": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"dart_whipple_{name}.json").write_text(json.dumps(out, indent=1, default=str) + "\n")
    return rows


def timestep():
    """The time step at the robot's rim (half_height 2.5e-5; the default detector and solver)."""
    return group("timestep", [(f"dt {dt:g}", {"dt": dt, "half_height": H_ROBOT}) for dt in (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5)])


def rim():
    """The contact cylinders' half-height (dt 1e-4)."""
    return group("rim", [(f"half_height {h:g}", {"half_height": h}) for h in (1e-7, 1e-6, 2.5e-6, 5e-6, 2.5e-5, 1e-4, 1e-3, 5e-3)])


def small_rim_timestep():
    """The time step at the bicycle's default rim (half_height 1e-6) and DART's other detectors there."""
    table = [(f"dt {dt:g}", {"dt": dt}) for dt in (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)]
    table += [(f"{det} dantzig", {"collision": det}) for det in ("dart", "bullet", "ode")]
    table += [("fcl pgs", {"lcp": "pgs"}), ("split_impulse on", {"split_impulse": True}), ("friction 1", {"friction": 1.0})]
    return group("small_rim", table)


def detectors():
    """Every collision detector with each LCP solver (dt 1e-4) at the robot's rim (half_height 2.5e-5)."""
    return group("detectors", [(f"{det} {lcp}", {"collision": det, "lcp": lcp, "half_height": H_ROBOT})
                               for det in ("fcl", "dart", "bullet", "ode") for lcp in ("dantzig", "pgs")])


def friction():
    """The friction coefficient, split impulse, PGS iterations (dt 1e-4) at the robot's rim (half_height 2.5e-5)."""
    return group("friction", [(f"friction {mu:g}", {"friction": mu, "half_height": H_ROBOT}) for mu in (0.5, 1.0, 10.0)]
                 + [("split_impulse on", {"split_impulse": True, "half_height": H_ROBOT}),
                    ("pgs 100 iterations", {"lcp": "pgs", "pgs_iterations": 100, "half_height": H_ROBOT})])


def scenarios_():
    """The four bicycle cases at the defaults (the cases file's horizons)."""
    load0 = os.getloadavg()
    rows = []
    print("\n## scenarios\n| scenario | " + " | ".join(COLS[1:]) + " |")
    for name, T in (("whipple_benchmark", 5.0), ("whipple_weave", 10.0), ("whipple_capsize", 10.0),
                    ("whipple_large", 5.0)):
        r = measure("defaults", {}, name=name, duration=T, fit=name != "whipple_large")
        rows.append(r)
        print(f"| {name} | " + " | ".join(_fmt(r.get(c, "")) for c in COLS[1:]) + " |", flush=True)
    out = {"study": "scenarios", "engine": "dart", "provenance": provenance(("dartpy",)),
           "loadavg_before": load0, "loadavg_after": os.getloadavg(), "rows": rows}
    (RESULTS / "dart_whipple_scenarios.json").write_text(json.dumps(out, indent=1, default=str) + "\n")
    return rows


def events():
    """The fall (v = 0, roll rate 0.3 rad/s; 3 s) at the defaults: the stop time against the reference's."""
    from whipple_helpers import custom

    load0 = os.getloadavg()
    sc = custom(3.0, v=0.0, roll_rate=0.3)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    rows = []
    print("\n## events\n| settings | reason | stop t | reference | difference |\n|---|---|---|---|---|")
    for s in ({}, {"dt": 1e-3}):
        tr = engines.simulate("dart", sc, s)
        rows.append({"settings": s, "reason": tr.stop.reason, "stop_t": tr.stop.t, "ref_reason": ref.stop.reason,
                     "ref_stop_t": ref.stop.t, "difference": tr.stop.t - ref.stop.t})
        print(f"| {s} | {tr.stop.reason} | {tr.stop.t:.6f} | {ref.stop.t:.6f} | {tr.stop.t - ref.stop.t:+.2g} |")
    out = {"study": "events", "engine": "dart", "provenance": provenance(("dartpy",)),
           "loadavg_before": load0, "loadavg_after": os.getloadavg(), "rows": rows}
    (RESULTS / "dart_whipple_events.json").write_text(json.dumps(out, indent=1, default=str) + "\n")
    return rows


def _dump(name, rows, load0):
    out = {"study": name, "engine": "dart", "provenance": provenance(("dartpy",)),
           "loadavg_before": load0, "loadavg_after": os.getloadavg(), "rows": rows}
    (RESULTS / f"dart_whipple_{name}.json").write_text(json.dumps(out, indent=1, default=str) + "\n")


def linear():
    """The engine's own linearisation (whipple_helpers.Linearised: the monodromy over T = 0.6 s):
    eigenvalues at 5 m/s, the weave and capsize speeds (brentq on its weave real part and capsize
    root) against the reference's, at the defaults and dt 2.5e-4 with the perturbation eps 1e-3
    (PyBullet's), at eps 1e-2 and at half_height 1e-7: the rims' band edge is a torque N hh
    sgn(roll), which a perturbation of amplitude eps reads as a stiffness ~ N hh / eps; the same
    procedure on the reference (its own error)."""
    from scipy.optimize import brentq
    from whipple_helpers import Linearised

    from gyrowheel.models.whipple import linear as lin

    load0 = os.getloadavg()
    vw0, vc0 = lin.weave_speed(), lin.capsize_speed()
    print(f"\n## linear\nreference: weave {vw0:.5f}, capsize {vc0:.5f} m/s; eigenvalues at 5 m/s "
          f"{np.round(np.sort_complex(lin.eigenvalues(5.0)), 5)}", flush=True)
    print("| engine | settings | eps | eigenvalues at 5 m/s | weave m/s | error | capsize m/s | error | wall s |\n"
          "|---|---|---|---|---|---|---|---|---|", flush=True)
    rows = []
    for eng, st, eps in (("dart", {}, 1e-3), ("dart", {"dt": 2.5e-4}, 1e-3), ("dart", {"half_height": 1e-7}, 1e-3),
                         ("dart", {}, 1e-2), ("kane", {"rtol": 1e-12, "atol": 1e-12}, 1e-3),
                         ("kane", {"rtol": 1e-12, "atol": 1e-12}, 1e-2)):
        L = Linearised(eng, T=0.6, eps=eps)
        t0 = time.perf_counter()
        lam = np.sort_complex(L.monodromy(5.0, st))
        vw = brentq(lambda v: L.weave_real_part(v, st), vw0 - 0.3, vw0 + 0.3, xtol=1e-4)
        vc = brentq(lambda v: L.capsize_root(v, st), vc0 - 0.5, vc0 + 0.5, xtol=1e-4)
        wall = time.perf_counter() - t0
        rows.append({"engine": eng, "settings": st, "eps": eps, "T": 0.6,
                     "eigenvalues_5": [[z.real, z.imag] for z in lam], "weave_speed": vw,
                     "weave_error": vw - vw0, "capsize_speed": vc, "capsize_error": vc - vc0, "wall_s": wall,
                     "reference_eigenvalues_5": [[z.real, z.imag] for z in np.sort_complex(lin.eigenvalues(5.0))]})
        print(f"| {eng} | {st} | {eps:g} | {np.round(lam, 4)} | {vw:.5f} | {vw - vw0:+.4f} | {vc:.5f} | "
              f"{vc - vc0:+.4f} | {wall:.0f} |", flush=True)
    _dump("linear", rows, load0)
    return rows


def inputs():
    """Each input torque over 2 s from the benchmark's kick at the defaults: the errors against
    the reference with the same torque, and how far the torque moves the reference."""
    from whipple_helpers import custom

    load0 = os.getloadavg()
    free = engines.simulate("kane", custom(2.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    print("\n## inputs\n| torque | roll rad | steer rad | moved |\n|---|---|---|---|")
    rows = []
    for name, value in (("T_phi", 2.0), ("T_delta", 0.5), ("T_theta", -3.0)):
        sc = custom(2.0, v=5.0, roll_rate=0.5, **{name: value})
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        m = metrics.all_metrics(engines.simulate("dart", sc), ref)
        moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
        rows.append({"torque": name, "value": value, "roll": m["err_roll_max"], "steer": m["err_steer_max"],
                     "moved": moved})
        print(f"| {name} = {value:g} | {m['err_roll_max']:.3g} | {m['err_steer_max']:.3g} | {moved:.3g} |", flush=True)
    _dump("inputs", rows, load0)
    return rows


MAIN = {"timestep": timestep, "rim": rim, "small_rim": small_rim_timestep, "detectors": detectors, "friction": friction, "scenarios": scenarios_, "events": events,
        "linear": linear, "inputs": inputs}

if __name__ == "__main__":
    for g in sys.argv[1:] or MAIN:
        MAIN[g]()
