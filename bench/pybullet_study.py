"""The PyBullet engine's settings study: every knob of docs/engines/pybullet.md, measured against
the Kane reference (DOP853, rtol = atol = 1e-12) on the built-in scenarios.

    .venv/bin/python bench/pybullet_study.py                 # all groups, writes bench/results/
    .venv/bin/python bench/pybullet_study.py dt contact      # some groups
    .venv/bin/python bench/pybullet_study.py --list
    .venv/bin/python bench/pybullet_study.py --markdown      # the stored results as tables

Each row is one run: the scenario, the settings changed from the engine's defaults, and the
errors against the reference over the horizon (max over the samples): lean |dq2| (deg), heading
|dq1| (deg), contact path |dP| (m, P = (q4, q5)), the slip speed (mean and max after t = 0, m/s),
the engine's contact depth, the drift of the Jacobi integral (harness formula) and of the
engine's own T + V, and wall time per simulated second (whole run and engine alone). Timings are
noisy (shared 2-core machine, +-50 %); compare them within one table.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from gyrowheel import engines, scenarios  # noqa: E402

OUT = ROOT / "bench" / "results"
DURATION = 3.0
_REF = {}


def reference(name: str, t: np.ndarray, duration: float):
    """The Kane reference of scenario ``name`` at the times t."""
    key = (name, duration, len(t), float(t[-1]))
    if key not in _REF:
        sc = scenarios.load(name).with_duration(duration)
        sim = engines.get("kane").build(sc, rtol=1e-12, atol=1e-12)
        _REF[key] = sim.run(np.asarray(t, dtype=float))
    return _REF[key]


def run(name: str, settings: dict, duration: float = DURATION, sample: float = 1e-3) -> dict:
    sc = scenarios.load(name)
    row = {"scenario": name, "settings": " ".join(f"{k}={v}" for k, v in settings.items()) or "(defaults)"}
    try:
        tr = engines.simulate("pybullet", sc, settings, duration=duration, sample=sample)
    except engines.EngineError as e:
        row["note"] = str(e)
        return row
    ref = reference(name, tr.t, duration)
    n = min(len(tr.t), len(ref.t))
    dq = tr.q[:n] - ref.q[:n]
    st = tr.meta["stats"]
    T = float(tr.t[n - 1])
    row.update({
        "t_end": T,
        "stop": tr.meta["stop"]["reason"],
        "lean_deg": float(np.degrees(np.max(np.abs(dq[:, 1])))),
        "heading_deg": float(np.degrees(np.max(np.abs(dq[:, 0])))),
        "path_m": float(np.max(np.hypot(dq[:, 3], dq[:, 4]))),
        "heading_change_deg": float(np.degrees(abs(ref.q[n - 1, 0] - ref.q[0, 0]))),
        "slip_mean": float(np.mean(tr["slip"][1:n])),
        "slip_median": float(np.median(tr["slip"][1:n])),
        "hops": int(np.sum(tr["slip"][1:n] > 1e-3)),
        "slip_max": float(np.max(tr["slip"][1:n])),
        "depth_max": float(np.max(tr["contact_depth"][:n])) if "contact_depth" in tr.extra else float("nan"),
        "jacobi_drift": float(np.max(np.abs(tr["jacobi"][:n] - tr["jacobi"][0]))),
        "engine_energy_drift": float(np.max(np.abs(tr["engine_energy"][:n] - tr["engine_energy"][0]))),
        "rotor_rate_err": float(np.max(np.abs(tr["rotor_rate"][:n] - sc.initial.Omega)))
        if "rotor_rate" in tr.extra else float("nan"),
        "wall_per_sim_s": tr.meta["timing"]["run_s"] / T if T > 0 else float("nan"),
        "engine_per_sim_s": st["engine_s"] / T if T > 0 else float("nan"),
        "steps": st["steps"],
        "step_calls": st["step_calls"],
    })
    return row


def _grid(name, base, key, values, **kw):
    return [(name, {**base, key: v}) for v in values]


GROUPS = {
    # first order in dt, the main knob
    "dt": lambda: (_grid("paper_robot", {}, "dt", [1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1e-5])
                   + _grid("paper_disk", {}, "dt", [1e-3, 2.5e-4, 1e-4, 5e-5])),
    # the rim: PyBullet rounds every convex shape by a fixed 1 mm margin
    "contact": lambda: ([("paper_robot", {"half_height": h}) for h in (5e-4, 1e-3, 2e-3, 5e-3)]
                        + [("paper_robot", {"rim_offset": 1e-3}), ("paper_robot", {"rim_offset": -1e-3}),
                           ("paper_robot", {"implicit_cylinder": False}),
                           ("paper_robot", {"contact": "mesh", "mesh_vertices": 256}),
                           ("paper_robot", {"contact": "mesh", "mesh_vertices": 1024}),
                           ("paper_robot", {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 256}),
                           ("paper_robot", {"contact": "capsules", "half_height": 5e-4, "mesh_vertices": 256}),
                           ("paper_robot", {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 1024})]),
    "solver": lambda: (_grid("paper_robot", {}, "solver_iterations", [1, 5, 20, 50, 200])
                       + [("paper_robot", {"residual_threshold": 1e-7}),
                          ("paper_robot", {"solver": "pgs"}), ("paper_robot", {"solver": "dantzig"})]),
    "erp": lambda: (_grid("paper_robot", {}, "contact_erp", [0.0, 0.08, 0.2, 0.8])
                    + _grid("paper_robot", {}, "contact_slop", [0.0, 1e-6, 1e-5])
                    + [("paper_robot", {"friction_anchor": True}),
                       ("paper_robot", {"friction_anchor": True, "friction_erp": 0.0}),
                       ("paper_robot", {"cone_friction": False}), ("paper_robot", {"split_impulse": False}),
                       ("paper_robot", {"erp": 0.0})]),
    "friction": lambda: (_grid("paper_robot", {}, "friction", [0.25, 0.5, 1.0, 2.0, 10.0])
                         + [("paper_robot", {"rolling_friction": 0.01}), ("paper_robot", {"spinning_friction": 0.01}),
                            ("paper_robot", {"restitution": 0.5})]),
    "threshold": lambda: _grid("paper_robot", {}, "contact_breaking_threshold", [0.02, 1e-3, 1e-4]),
    "rotor": lambda: ([(n, {"rotor": r}) for n in ("paper_robot", "steady_turn_robot")
                       for r in ("motor", "reset", "free")]
                      + _grid("paper_robot", {}, "motor_force", [1.0, 10.0, 1e5])),
    # each PyBullet default that distorts, alone
    "pitfalls": lambda: [("paper_robot", {"damping": 0.04}), ("paper_robot", {"damping": 0.04, "dt": 1.0 / 240}), ("paper_robot", {"motors_off": False}),
                         ("paper_robot", {"max_joint_velocity": 100.0}),
                         ("paper_robot", {"inertia_from_file": False}),
                         ("paper_robot", {"implicit_cylinder": False})],
    "substeps": lambda: _grid("paper_robot", {}, "substeps", [0, 1, 2]),
    "model": lambda: [("paper_robot", {"model": "floating", "carrier_inertia": 1e-4}),
                      ("paper_robot", {"model": "floating", "carrier_inertia": 1e-2}),
                      ("paper_robot", {"carrier_inertia": 1e-4}),
                      ("paper_robot", {"model": "floating"})],
    # the accuracy tables: defaults, PyBullet's defaults, PyBullet's numerics with the model pitfalls fixed
    "accuracy": lambda: [(n, s) for n in SCENARIOS for s in ({}, {"preset": "pybullet"}, NUMERIC_DEFAULTS)],
    # the tests' short horizon (tests/test_engine_pybullet.py cites these)
    "short": lambda: [(n, {}, 1.0) for n in SCENARIOS],
}
SCENARIOS = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
NUMERIC_DEFAULTS = {"preset": "pybullet", "motors_off": True, "damping": 0.0, "max_joint_velocity": 1e4,
                    "inertia_from_file": True, "implicit_cylinder": True}

def pitfall_facts() -> list[dict]:
    """Each PyBullet pitfall of docs/engines/pybullet.md, measured in isolation (group 'facts')."""
    import pybullet as pb

    from gyrowheel.engines import pybullet_engine as E
    from gyrowheel.engines.pybullet_engine import urdf as U

    sc = scenarios.load("paper_robot")
    out = []

    def fact(item, value, note):
        out.append({"item": item, "value": value, "note": note})
        print(f"[facts] {item}: {value}  ({note})", flush=True)

    def spin_decay(**settings):
        """Rotor and wheel rates after 1 s in the air, gravity off, rotor free: % lost."""
        sim = E.build(sc, rotor="free", **settings)
        c = sim.cid
        pb.setGravity(0, 0, 0, physicsClientId=c)
        jp, jv = sim.jpos0.copy(), sim.jvel0.copy()
        jp[2] += 1.0  # lift off the ground
        jv[:] = 0.0
        jv[5], jv[7] = 15.0, 1500.0
        sim.set_state(jp, jv)
        dt = sim.settings["dt"]
        for _ in range(int(round(1.0 / dt))):
            pb.stepSimulation(physicsClientId=c)
        _, v, _ = sim.joint_state()
        sim.close()
        return 100 * (1 - v[7] / 1500.0), 100 * (1 - v[5] / 15.0)

    r, w = spin_decay()
    fact("spin lost per second, defaults (damping 0, motors off)", f"rotor {r:.3g} %, wheel {w:.3g} %", "reference: 0")
    r, w = spin_decay(damping=0.04)
    fact("spin lost per second, damping 0.04 (PyBullet's)", f"rotor {r:.3g} %, wheel {w:.3g} %",
         "btMultiBody linear/angular damping, linear + quadratic in speed")
    r, w = spin_decay(joint_damping=1e-6)
    fact("spin lost per second, joint damping 1e-6", f"rotor {r:.3g} %, wheel {w:.3g} %",
         "an explicit torque -d qdot on every joint, the massless slides included")
    r, w = spin_decay(motors_off=False)
    fact("spin lost per second, default velocity motors left on", f"rotor {r:.3g} %, wheel {w:.3g} %",
         "PyBullet's motors target 0 rad/s")
    sim = E.build(sc, max_joint_velocity=100.0, rotor="free")
    pb.stepSimulation(physicsClientId=sim.cid)
    fact("rotor rate after one step, maxJointVelocity 100 (PyBullet's)", f"{sim.joint_state()[1][7]:.6g} rad/s",
         "set 1500 rad/s")
    sim.close()
    p = sc.params
    for flag in (True, False):
        sim = E.build(sc, inertia_from_file=flag)
        Iw = pb.getDynamicsInfo(sim.body, U.WHEEL, physicsClientId=sim.cid)[2]
        Ig = pb.getDynamicsInfo(sim.body, U.ROTOR, physicsClientId=sim.cid)[2]
        fact(f"inertia read back, inertia_from_file={flag}",
             f"wheel {Iw[0]:.4g}, {Iw[2]:.4g}; rotor {Ig[0]:.4g}, {Ig[2]:.4g} kg m^2",
             f"Params: wheel {p.I_C:.4g}, {2 * p.I_C:.4g}; rotor {p.I_G:.4g}, {2 * p.I_G:.4g}")
        sim.close()
    # the rim: contact distance of a wheel placed to touch, over 1/32 turn
    for implicit in (True, False):
        sim = E.build(sc, implicit_cylinder=implicit)
        d = sim.rim_depth_profile()
        fact(f"contact depth over 1/32 turn, implicit_cylinder={implicit}",
             f"{min(d) * 1e6:.3g} to {max(d) * 1e6:.3g} um", "wheel placed to touch (rounded-rim model)")
        sim.close()
    c = pb.connect(pb.DIRECT)
    path = OUT / "_tmp_thin.urdf"
    path.write_text(U.urdf(p, half_height=5e-4))
    b = pb.loadURDF(str(path), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_IMPLICIT_CYLINDER,
                    physicsClientId=c)
    path.unlink()
    g = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
    from gyrowheel.engines.pybullet_engine import mapping as Mp
    jp, _ = Mp.to_engine((0, math.radians(20), 0, 0, 0, 0), (0, 0, 15), p.Rw, rim=Mp.Rim.cylinder(p.Rw, 5e-4, 5e-4))
    for k, v in enumerate(jp):
        pb.resetJointState(b, k, v, 0, physicsClientId=c)
    pb.performCollisionDetection(physicsClientId=c)
    dist = [cp[8] for cp in pb.getContactPoints(g, b, physicsClientId=c)]
    fact("cylinder half-height 0.5 mm (< the 1 mm margin), placed as a 0.5 mm rounded rim",
         f"contact distance {dist[0] * 1e6:.3g} um" if dist else "no contact", "inside out: should be 0")
    pb.disconnect(c)
    n = 20
    c = pb.connect(pb.DIRECT)
    sh = pb.createCollisionShapeArray([pb.GEOM_SPHERE] * n, radii=[0.01] * n,
                                      collisionFramePositions=[[0.05 * i, 0, 0] for i in range(n)], physicsClientId=c)
    b = pb.createMultiBody(1.0, sh, physicsClientId=c)
    fact("createCollisionShapeArray with 20 spheres", f"{len(pb.getCollisionShapeData(b, -1, physicsClientId=c))} kept",
         "silently")
    pb.disconnect(c)

    def gap_contact(thr=None):
        c = pb.connect(pb.DIRECT)
        if thr is not None:
            pb.setPhysicsEngineParameter(contactBreakingThreshold=thr, physicsClientId=c)
        g = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
        s_ = pb.createMultiBody(1.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.1, physicsClientId=c),
                                basePosition=[0, 0, 0.101], physicsClientId=c)
        pb.performCollisionDetection(physicsClientId=c)
        k = len(pb.getContactPoints(g, s_, physicsClientId=c))
        pb.disconnect(c)
        return k

    seq = [gap_contact(0.02), gap_contact(1e-3), gap_contact(), gap_contact(0.02)]
    fact("contacts of a sphere 1 mm above a plane: threshold 0.02, 1e-3, (new client, not set), 0.02",
         " ".join(map(str, seq)), "contactBreakingThreshold is process-global, survives disconnect")
    sim = E.build(sc)
    pb.changeDynamics(sim.body, U.WHEEL, localInertiaDiagonal=[0.01, 0.01, 0.02], physicsClientId=sim.cid)
    fact("wheel mass after changeDynamics(localInertiaDiagonal=...) without mass=",
         f"{pb.getDynamicsInfo(sim.body, U.WHEEL, physicsClientId=sim.cid)[0]:.4g} kg",
         "pybullet 3.2.7: kept (earlier prototypes saw it zeroed); build() never calls it")
    sim.close()
    return out


def nutation_growth() -> list[dict]:
    """The lean's nutation amplitude over time (half peak-to-peak in 0.2 s windows), engine vs Kane,
    and its growth rate against omega_n^2 dt / 2 (explicit Euler on a gyroscopic mode)."""
    sc = scenarios.load("paper_robot").with_duration(DURATION)
    ref = reference("paper_robot", np.arange(0, 3001) * 1e-3, DURATION)
    x = ref.q[:, 1] - np.convolve(ref.q[:, 1], np.ones(301) / 301, mode="same")
    x = x[500:-500]
    z = np.where(np.diff(np.sign(x)) != 0)[0]
    f_n = (len(z) - 1) / 2 / ((z[-1] - z[0]) * 1e-3)
    w_n = 2 * np.pi * f_n

    def env(q2):
        return np.array([(q2[i:i + 200].max() - q2[i:i + 200].min()) / 2 for i in range(0, 2800, 200)])

    rows = [{"item": "reference nutation", "value": f"{f_n:.4g} Hz", "note": "amplitude (deg) per 0.2 s: "
             + " ".join(f"{a:.3f}" for a in np.degrees(env(ref.q[:, 1])))}]
    for dt in (1e-4, 2.5e-5, 1e-5):
        tr = engines.simulate("pybullet", sc, {"dt": dt})
        a = env(tr.q[:, 1])
        rate = np.log(a[3] / a[0]) / 0.6 if dt >= 1e-4 else np.log(a[-1] / a[0]) / 2.6
        rows.append({"item": f"dt = {dt:g} s", "value": f"growth {rate:.3g} /s, predicted {w_n**2 * dt / 2:.3g} /s",
                     "note": "amplitude (deg) per 0.2 s: " + " ".join(f"{v:.3f}" for v in np.degrees(a))})
    for r in rows:
        print("[nutation]", r["item"], r["value"], r["note"], flush=True)
    return rows


def scaled_rim() -> list[dict]:
    """The rim's share of the error: the robot scaled by k (lengths x k, times and dt x sqrt k,
    rates / sqrt k: dynamically similar) keeps PyBullet's 1 mm margin, so rho / Rw = 1 mm / (k Rw)."""
    rows = []
    for base, Rg in (("paper_robot", 0.05), ("paper_disk", 0.0)):
        for k in (0.5, 1.0, 4.0, 10.0):
            r = math.sqrt(k)
            sc = scenarios.from_dict({"name": f"{base}_x{k:g}", "description": "scaled", "duration": DURATION * r,
                                      "params": {"Rw": 0.17 * k, "Rg": Rg * k},
                                      "initial": {"q2_deg": 20.0, "u3": 15.0 / r, "Omega": 1500.0 / r}})
            tr = engines.simulate("pybullet", sc, {"dt": 1e-4 * r}, sample=1e-3 * r)
            ref = engines.get("kane").build(sc, rtol=1e-12, atol=1e-12).run(tr.t)
            dq = tr.q - ref.q
            row = {"item": f"{base} x {k:g}", "value": f"rho/Rw {1e-3 / (0.17 * k):.4f}: lean "
                   f"{np.degrees(np.abs(dq[:, 1]).max()):.3f} deg, heading {np.degrees(np.abs(dq[:, 0]).max()):.3f} deg, "
                   f"path/Rw {np.hypot(dq[:, 3], dq[:, 4]).max() / (0.17 * k):.4f}",
                   "note": f"Rw {0.17 * k:g} m, horizon {DURATION * r:.3g} s, dt {1e-4 * r:.3g} s"}
            print("[scale]", row["item"], row["value"], flush=True)
            rows.append(row)
    return rows


COLUMNS = ["group", "scenario", "settings", "t_end", "stop", "lean_deg", "heading_deg", "path_m",
           "heading_change_deg", "slip_mean", "slip_median", "slip_max", "hops", "depth_max", "jacobi_drift", "engine_energy_drift",
           "rotor_rate_err", "wall_per_sim_s", "engine_per_sim_s", "steps", "step_calls", "note"]


def fmt(v):
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        return f"{v:.3g}"
    return str(v)


MD_COLUMNS = [("scenario", "scenario"), ("settings", "settings"), ("lean_deg", "lean deg"),
              ("heading_deg", "heading deg"), ("path_m", "path m"), ("slip_median", "slip median m/s"),
              ("slip_max", "slip max m/s"), ("hops", "hops"), ("jacobi_drift", "Jacobi drift J"),
              ("wall_per_sim_s", "wall s/s"), ("engine_per_sim_s", "engine s/s")]


def markdown(groups) -> str:
    """The stored results as markdown tables (docs/engines/pybullet.md)."""
    out = []
    for g in groups:
        path = OUT / f"pybullet_{g}.csv"
        if not path.exists():
            continue
        rows = list(csv.DictReader(open(path)))
        if g in ("facts", "nutation", "scale"):
            out.append("| item | measured | note |\n|---|---|---|")
            out += [f"| {r['item']} | {r['value']} | {r['note']} |" for r in rows]
        else:
            out.append(f"**{g}**\n")
            out.append("| " + " | ".join(h for _, h in MD_COLUMNS) + " |")
            out.append("|" + "---|" * len(MD_COLUMNS))
            for r in rows:
                if r.get("note"):
                    out.append(f"| {r['scenario']} | {r['settings']} | " + r["note"] + " |" + " |" * (len(MD_COLUMNS) - 3))
                    continue
                cells = []
                for k, _ in MD_COLUMNS:
                    v = r.get(k, "")
                    try:
                        v = f"{float(v):.3g}" if k not in ("scenario", "settings", "hops") else v
                    except ValueError:
                        pass
                    cells.append(v)
                out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def main(argv):
    if "--markdown" in argv:
        print(markdown([a for a in argv if not a.startswith("-")] or ["facts", "nutation", "scale", *GROUPS]))
        return 0
    if "--list" in argv:
        print("facts nutation scale", " ".join(GROUPS))
        return 0
    groups = [a for a in argv if not a.startswith("-")] or ["facts", "nutation", "scale", *GROUPS]
    OUT.mkdir(parents=True, exist_ok=True)
    for g, fn in (("facts", pitfall_facts), ("nutation", nutation_growth), ("scale", scaled_rim)):
        if g in groups:
            rows = fn()
            with open(OUT / f"pybullet_{g}.csv", "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=["item", "value", "note"])
                w.writeheader()
                w.writerows(rows)
    groups = [g for g in groups if g not in ("facts", "nutation", "scale")]
    for g in groups:
        rows = []
        for name, settings, *dur in GROUPS[g]():
            t0 = time.perf_counter()
            row = run(name, settings, *dur)
            row["group"] = g
            rows.append(row)
            print(f"[{g}] {name:18s} {row['settings']:48s} " + " ".join(
                f"{k}={fmt(row.get(k, float('nan')))}" for k in ("lean_deg", "heading_deg", "path_m", "slip_mean",
                                                                 "wall_per_sim_s", "note") if k in row)
                  + f"  ({time.perf_counter() - t0:.1f} s)", flush=True)
        path = OUT / f"pybullet_{g}.csv"
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
