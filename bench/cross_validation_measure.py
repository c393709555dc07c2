"""Measure every case of src/gyrowheel/models/gyrover/cases/cross_validation*.toml and print the numbers (to update `measured`).

    python bench/cross_validation_measure.py [--engine NAME]
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

from gyrowheel import engines, metrics, scenarios
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.provenance import provenance

TESTS = Path(__file__).resolve().parents[1] / "src" / "gyrowheel" / "models" / "gyrover" / "cases"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", help="only this engine")
    a = ap.parse_args(argv)
    cases = [c for f in sorted(TESTS.glob("cross_validation*.toml")) for c in tomllib.loads(f.read_text())["case"]]
    refs = {}
    print(provenance(tuple(d for n in engines.names() for d, _ in engines.spec(n).packages))["versions"])
    for c in cases:
        if a.engine and c["engine"] != a.engine:
            continue
        key = (c["scenario"], c["horizon"])
        if key not in refs:
            refs[key] = engines.simulate("kane", scenarios.load(c["scenario"]), REFERENCE_SETTINGS, duration=c["horizon"])
        tr = engines.simulate(c["engine"], scenarios.load(c["scenario"]), dict(c.get("settings", {})), duration=c["horizon"])
        m = metrics.all_metrics(tr, refs[key])
        keys = sorted(set(c["measured"]) | set(c["tolerance"]))
        meas = ", ".join(f"{k} = {m[k]:.2g}" for k in keys)
        flag = "" if all(m[k] <= c["tolerance"][k] for k in c["tolerance"]) else "   <-- OUTSIDE TOLERANCE"
        print(f"{c['engine']:10s} {c['scenario']:18s} {c['horizon']:g} s: measured = {{ {meas} }}{flag}")


if __name__ == "__main__":
    main()
