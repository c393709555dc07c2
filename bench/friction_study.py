"""Which reading of the paper's "mu_S = 0.1 Nm" reproduces its claims? (docs/friction.md)

The paper: the robot runs a circle while its lean slowly grows and it falls "according to
friction"; the bare disk's lean grows fast and it falls. Each reading of scenarios.friction is
run on the paper's robot and disk for 30 s (Kane reference, rtol 1e-9), and the lean is
reported over time together with the fall time.

    python bench/friction_study.py [--duration 30] [--out bench/results/friction_study.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios

READINGS = [
    ("none", {"model": "none"}),
    ("bearing, mu = 0.1 N m", {"model": "bearing", "mu": 0.1}),
    ("rolling, mu = 0.1 N m", {"model": "rolling", "mu": 0.1}),
    ("yaw_pitch, 0.1 / 0.1 N m s", {"model": "yaw_pitch", "mu_yaw": 0.1, "mu_pitch": 0.1}),
    ("yaw_pitch, 0.1 / 0 N m s", {"model": "yaw_pitch", "mu_yaw": 0.1, "mu_pitch": 0.0}),
    ("yaw_pitch, 0 / 0.1 N m s", {"model": "yaw_pitch", "mu_yaw": 0.0, "mu_pitch": 0.1}),
    ("yaw_pitch, 0.01 / 0.01 N m s", {"model": "yaw_pitch", "mu_yaw": 0.01, "mu_pitch": 0.01}),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "friction_study.md"))
    a = ap.parse_args(argv)
    D = a.duration
    lines = ["| body | friction reading | stop | lean at 1 s [deg] | lean at 10 s [deg] | "
             f"lean at {D:g} s [deg] | u3 at end [rad/s] | heading turned [deg] |",
             "|---|---|---|---|---|---|---|---|"]
    for body, params in (("robot", {}), ("disk", {"Rg": 0.0})):
        for label, fr in READINGS:
            sc = scenarios.from_dict({"name": "friction_study", "duration": D, "params": params, "friction": fr})
            tr = engines.simulate("kane", sc, {"rtol": 1e-9}, sample=1e-2)
            q2, t = np.degrees(tr["q2"]), tr.t

            def mean_near(tc):  # mean over the second before tc (averages the nutation out)
                m = (t > tc - 1.0) & (t <= tc)
                return f"{q2[m].mean():.2f}" if m.any() and tr.stop.t >= tc else "-"

            stop = "runs" if tr.stop.reason == "end" else f"{tr.stop.reason} at {tr.stop.t:.2f} s"
            lines.append(f"| {body} | {label} | {stop} | {mean_near(1.0)} | {mean_near(10.0)} | {mean_near(D)} | "
                         f"{tr['u3'][-1]:.2f} | {np.degrees(tr['q1'][-1] - tr['q1'][0]):.0f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)


if __name__ == "__main__":
    main()
