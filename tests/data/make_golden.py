"""Regenerate tests/data/golden_kane.json (state derivatives at asymmetric states).

Run only on purpose (after a reviewed change of the equations): the golden values are the
regression guard of the compiled right-hand side. python tests/data/make_golden.py
"""

import json
from pathlib import Path

import numpy as np

from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.packed import pack
from gyrowheel.scenarios import from_dict

CASES = [
    # (params, initial, inputs, friction, t)
    ({}, dict(q1=0.3, q2=0.41, q3=-1.2, q4=0.5, q5=-0.7, q7=0.2, u1=0.37, u2=-1.3, u3=14.2, Omega=1500.0),
     {}, {"model": "none"}, 0.0),
    (dict(Rg=0.0), dict(q1=-2.1, q2=-0.6, q3=2.5, q4=1.0, q5=2.0, q7=0.0, u1=-0.8, u2=2.2, u3=-9.0, Omega=0.0),
     {}, {"model": "none"}, 0.0),
    (dict(Mw=2.0, Mp=3.1, Mg=1.7, Rw=0.23, Rg=0.08, g=9.5),
     dict(q1=1.1, q2=0.9, q3=0.1, q4=-3.0, q5=0.2, q7=-0.5, u1=1.9, u2=0.4, u3=5.5, Omega=-800.0),
     {"T1eq": {"type": "sine", "amplitude": 0.3, "frequency": 1.5, "phase": 0.2, "offset": 0.05},
      "T2": {"type": "ramp", "t0": 0.1, "t1": 2.0, "start": 0.0, "end": 0.8}}, {"model": "none"}, 0.7),
    ({}, dict(q1=0.0, q2=0.2, q3=0.0, q4=0.0, q5=0.0, q7=0.1, u1=-0.2, u2=0.6, u3=15.0, Omega=1500.0),
     {"T1eq": {"type": "step", "t0": 0.5, "before": 0.0, "after": 0.4, "rise": 0.2}, "T2": 0.25},
     {"model": "bearing", "mu": 0.1}, 0.61),
    ({}, dict(q1=0.4, q2=-0.3, q3=0.0, q4=0.0, q5=0.0, q7=0.0, u1=0.1, u2=-0.2, u3=12.0, Omega=1500.0),
     {}, {"model": "yaw_pitch", "mu_yaw": 0.05, "mu_pitch": 0.01}, 0.0),
    (dict(Rg=0.0), dict(q1=0.4, q2=0.35, q3=0.0, q4=0.0, q5=0.0, q7=0.0, u1=0.1, u2=-0.2, u3=12.0, Omega=0.0),
     {}, {"model": "rolling", "mu": 0.1}, 0.0),
]


def main():
    out = []
    for params, ini, inputs, fric, t in CASES:
        sc = from_dict({"name": "golden", "duration": 1.0, "params": params, "initial": ini,
                        "inputs": inputs, "friction": fric})
        x = np.array([ini[k] for k in ("q1", "q2", "q3", "q4", "q5", "u1", "u2", "u3")])
        xd = rhs_py(t, x, pack(sc))
        out.append({"params": params, "initial": ini, "inputs": inputs, "friction": fric, "t": t,
                    "x": x.tolist(), "xdot": [float(v) for v in xd]})
    p = Path(__file__).with_name("golden_kane.json")
    p.write_text(json.dumps(out, indent=1) + "\n")
    print(p)


if __name__ == "__main__":
    main()
