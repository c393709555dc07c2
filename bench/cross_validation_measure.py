"""Measure the cases of every model's cases/cross_validation*.toml and print the numbers (to update `measured`).

    python bench/cross_validation_measure.py [--engine NAME] [--model NAME]
                                             [--add ENGINE:SCENARIO:HORIZON ...]

``--add`` measures a candidate case that is not in a file yet (the engine's defaults), and prints
the reference's stop, heading turn and lean swing beside it: the quantities of
``harness.check.moved``, the rule that a case must test something.
"""

from __future__ import annotations

import argparse
import time
import tomllib

import numpy as np

from gyrowheel import engines, metrics, scenarios
from gyrowheel.harness import check
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.provenance import provenance

KEYS = ("err_roll_max", "err_steer_max", "err_yaw_max", "err_path_max", "err_lean_max", "err_heading_max",
        "drift_max_rel", "residual_max", "slip_max", "penetration_max")


def _motion(tr, spec):
    h, lean = spec.role("heading"), spec.role("lean")
    turn = abs(tr[h][-1] - tr[h][0]) if h else float("nan")
    return f"turn {turn:.3g} rad, {lean} swing {float(np.ptp(tr[lean])):.3g} rad" if lean else f"turn {turn:.3g} rad"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", help="only this engine")
    ap.add_argument("--model", help="only this model's cases")
    ap.add_argument("--add", action="append", default=[], metavar="ENGINE:SCENARIO:HORIZON",
                    help="also measure this candidate case at the engine's defaults")
    a = ap.parse_args(argv)
    cases = [c for f in check.case_files() for c in tomllib.loads(f.read_text())["case"]]
    for spec in a.add:
        e, s, h = spec.split(":")
        cases.append({"engine": e, "scenario": s, "horizon": float(h), "settings": {}, "measured": {},
                      "tolerance": {}, "candidate": True})
    refs = {}
    print(provenance(tuple(d for n in engines.names() for d, _ in engines.spec(n).packages))["versions"])
    for c in cases:
        sc = scenarios.load(c["scenario"])
        if (a.engine and c["engine"] != a.engine) or (a.model and sc.model != a.model):
            continue
        key = (c["scenario"], c["horizon"])
        if key not in refs:
            refs[key] = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=c["horizon"])
        t0 = time.perf_counter()
        tr = engines.simulate(c["engine"], sc, dict(c.get("settings", {})), duration=c["horizon"])
        wall = time.perf_counter() - t0
        m = metrics.all_metrics(tr, refs[key])
        keys = sorted(set(c["measured"]) | set(c["tolerance"])) or [
            k for k in KEYS if metrics.get_metric(m, k, sc.model, None) is not None]
        meas = ", ".join(f"{k} = {float(metrics.get_metric(m, k, sc.model)):.3g}" for k in keys)
        flag = "" if all(metrics.get_metric(m, k, sc.model) <= c["tolerance"][k] for k in c["tolerance"]) \
            else "   <-- OUTSIDE TOLERANCE"
        extra = ""
        if c.get("candidate"):
            ref = refs[key]
            extra = (f"\n    reference: stop {ref.stop.reason!r}, {_motion(ref, sc.spec)}; run: stop "
                     f"{tr.stop.reason!r}, {_motion(tr, sc.spec)}; moved: {check.moved(tr, ref, 'end', sc.spec)}")
        print(f"{c['engine']:10s} {c['scenario']:18s} {c['horizon']:g} s {dict(c.get('settings', {}))} "
              f"({wall:.1f} s wall): measured = {{ {meas} }}{flag}{extra}", flush=True)


if __name__ == "__main__":
    main()
