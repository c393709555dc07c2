"""The PyBullet engine's settings study: every setting of docs/engines/pybullet.md, measured against
the Kane reference (DOP853, rtol = atol = 1e-12) on the built-in scenarios.

    .venv/bin/python bench/pybullet_study.py                 # all groups, writes bench/results/
    .venv/bin/python bench/pybullet_study.py dt contact      # some groups
    .venv/bin/python bench/pybullet_study.py --list
    .venv/bin/python bench/pybullet_study.py --markdown      # the stored results as tables

Each group is a table of variants (gyrowheel.harness.study): the scenario and the settings
changed from the engine's defaults. Each row is one run with the study's columns (errors
against the reference, max over the samples: lean err_q2_max, heading err_q1_max (rad), contact
path err_path_max (m), ...) and this study's own (``measure``): the same in degrees, the slip
speed (mean, median, max after t = 0, m/s) and the micro-hops (samples above 1 mm/s), the
engine's contact depth, the drift of the Jacobi integral and of the engine's own T + V, the
rotor rate error, wall and engine time per simulated second, steps and stepSimulation calls.
Timings are noisy (shared 2-core machine, +-50 %); compare them within one table. The groups
facts, nutation and scale are item/value/note tables of single measurements.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from gyrowheel import engines, scenarios  # noqa: E402
from gyrowheel.contract import EngineError  # noqa: E402
from gyrowheel.engines.pybullet.engine import PYBULLET_DEFAULTS  # noqa: E402
from gyrowheel.harness.study import Variant, reference, run_study, write_rows  # noqa: E402
from gyrowheel.kane.engine import REFERENCE_SETTINGS  # noqa: E402

OUT = ROOT / "bench" / "results"
ENGINE = "pybullet"
DURATION = 3.0
SCENARIOS = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
# PyBullet's numerics with the five model pitfalls fixed (the accuracy table's third row): given
# explicitly, not as the preset plus this engine's values (the preset cannot tell a setting given
# equal to the default from one not given: docs/engines/pybullet.md#settings)
PITFALLS = ("motors_off", "damping", "max_joint_velocity", "inertia_from_file", "implicit_cylinder")
NUMERIC_DEFAULTS = {k: v for k, v in PYBULLET_DEFAULTS.items() if k not in PITFALLS}


def _v(scenario: str, settings: dict | None = None, duration: float | None = None, label: str = "") -> Variant:
    settings = settings or {}
    label = label or " ".join(f"{k}={v}" for k, v in settings.items()) or "(defaults)"
    return Variant(label, scenario, settings, duration)


def _grid(scenario: str, key: str, values, base: dict | None = None) -> list[Variant]:
    return [_v(scenario, {**(base or {}), key: v}) for v in values]


R = "paper_robot"
GROUPS = {
    # first order in dt, the main knob
    "dt": _grid(R, "dt", [1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1e-5])
    + _grid("paper_disk", "dt", [1e-3, 2.5e-4, 1e-4, 5e-5]),
    # the rim: PyBullet rounds every convex shape by a fixed 1 mm margin
    "contact": _grid(R, "half_height", [5e-4, 1e-3, 2e-3, 5e-3])
    + [_v(R, {"rim_offset": 1e-3}), _v(R, {"rim_offset": -1e-3}), _v(R, {"implicit_cylinder": False}),
       _v(R, {"contact": "mesh", "mesh_vertices": 256}), _v(R, {"contact": "mesh", "mesh_vertices": 1024}),
       _v(R, {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 256}),
       _v(R, {"contact": "capsules", "half_height": 5e-4, "mesh_vertices": 256}),
       _v(R, {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 1024})],
    "solver": _grid(R, "solver_iterations", [1, 5, 20, 50, 200])
    + [_v(R, {"residual_threshold": 1e-7}), _v(R, {"solver": "pgs"}), _v(R, {"solver": "dantzig"})],
    "erp": _grid(R, "contact_erp", [0.0, 0.08, 0.2, 0.8]) + _grid(R, "contact_slop", [0.0, 1e-6, 1e-5])
    + [_v(R, {"friction_anchor": True}), _v(R, {"friction_anchor": True, "friction_erp": 0.0}),
       _v(R, {"cone_friction": False}), _v(R, {"split_impulse": False}), _v(R, {"erp": 0.0})],
    "friction": _grid(R, "friction", [0.25, 0.5, 1.0, 2.0, 10.0])
    + [_v(R, {"rolling_friction": 0.01}), _v(R, {"spinning_friction": 0.01}), _v(R, {"restitution": 0.5})],
    "threshold": _grid(R, "contact_breaking_threshold", [0.02, 1e-3, 1e-4]),
    "rotor": [_v(n, {"rotor": r}) for n in (R, "steady_turn_robot") for r in ("motor", "reset", "free")]
    + _grid(R, "motor_force", [1.0, 10.0, 1e5]),
    # each PyBullet default that distorts, alone
    "pitfalls": [_v(R, {"damping": 0.04}), _v(R, {"damping": 0.04, "dt": 1.0 / 240}), _v(R, {"motors_off": False}),
                 _v(R, {"max_joint_velocity": 100.0}), _v(R, {"inertia_from_file": False}),
                 _v(R, {"implicit_cylinder": False})],
    "substeps": _grid(R, "substeps", [0, 1, 2]),
    "model": [_v(R, {"model": "floating", "carrier_inertia": 1e-4}),
              _v(R, {"model": "floating", "carrier_inertia": 1e-2}),
              _v(R, {"carrier_inertia": 1e-4}), _v(R, {"model": "floating"})],
    # the accuracy tables: defaults, PyBullet's defaults, PyBullet's numerics with the model pitfalls fixed
    "accuracy": [v for n in SCENARIOS for v in (_v(n), _v(n, {"preset": "pybullet"}),
                                                 _v(n, NUMERIC_DEFAULTS, label="PyBullet's numerics, pitfalls fixed"))],
    # the tests' short horizon (tests/test_engine_pybullet.py cites these)
    "short": [_v(n, {}, 1.0) for n in SCENARIOS],
}


def measure(tr, ref) -> dict:
    """This study's columns beyond the harness's (see the module docstring)."""
    n = min(len(tr.t), len(ref.t))
    dq = tr.q[:n] - ref.q[:n]
    st = tr.meta["stats"]
    T = float(tr.t[n - 1])
    slip = tr["slip"][1:n]
    Om = tr.meta["scenario"]["initial"].get("Omega", 0.0)
    return {
        "t_end": T,
        "lean_deg": float(np.degrees(np.abs(dq[:, 1]).max())),
        "heading_deg": float(np.degrees(np.abs(dq[:, 0]).max())),
        "path_m": float(np.hypot(dq[:, 3], dq[:, 4]).max()),
        "heading_change_deg": float(np.degrees(abs(ref.q[n - 1, 0] - ref.q[0, 0]))),
        "slip_mean": float(np.mean(slip)),
        "slip_median": float(np.median(slip)),
        "hops": int(np.sum(slip > 1e-3)),
        "slip_max": float(np.max(slip)),
        "depth_max": float(np.nanmax(tr["contact_depth"][:n])),
        "jacobi_drift": float(np.abs(tr["jacobi"][:n] - tr["jacobi"][0]).max()),
        "engine_energy_drift": float(np.abs(tr["engine_energy"][:n] - tr["engine_energy"][0]).max()),
        "rotor_rate_err": float(np.abs(tr["q8dot"][:n] - Om).max()) if "q8dot" in tr.extra else math.nan,
        "engine_per_sim_s": st["engine_s"] / T if T > 0 else math.nan,
        "steps": st["steps"],
        "step_calls": st["step_calls"],
    }


def run_group(name: str, duration: float = DURATION, out: Path | None = OUT, quiet: bool = False) -> list[dict]:
    """Run one table of GROUPS; a variant the engine refuses becomes a row with its note."""
    rows = []
    for v in GROUPS[name]:
        try:
            rows += run_study(ENGINE, [v], study=name, duration=duration, measure=measure, out=None, quiet=quiet)
        except EngineError as e:
            rows.append({"study": name, "label": v.label, "engine": ENGINE, "scenario": v.scenario,
                         "settings": json.dumps(v.settings, sort_keys=True), "note": str(e)})
            if not quiet:
                print(f"{name}: {v.label} ({v.scenario}): {e}", flush=True)
    if out is not None:
        write_rows(Path(out) / f"{ENGINE}_{name}.csv", rows, ENGINE)
    return rows


# ------------------------------------------------------------------------------------------------
# single measurements (item, value, note)

def _fact_rows():
    out = []

    def fact(item, value, note):
        out.append({"item": item, "value": value, "note": note})
        print(f"[facts] {item}: {value}  ({note})", flush=True)

    return out, fact


def spin_decay(pb, **settings):
    """Rotor and wheel rates after 1 s in the air, gravity off, rotor free: % lost."""
    st = engines.spec(ENGINE).make(scenarios.load(R), {"rotor": "free", **settings})
    c = st.cid
    pb.setGravity(0, 0, 0, physicsClientId=c)
    jp, jv = st.jpos0.copy(), st.jvel0.copy()
    jp[2] += 1.0  # lift off the ground
    jv[:] = 0.0
    jv[5], jv[7] = 15.0, 1500.0
    st.set_state(jp, jv)
    for _ in range(int(round(1.0 / st.dt))):
        pb.stepSimulation(physicsClientId=c)
    v = st.joint_state()[1]
    st.close()
    return 100 * (1 - v[7] / 1500.0), 100 * (1 - v[5] / 15.0)


def pitfall_facts() -> list[dict]:
    """Each PyBullet pitfall of docs/engines/pybullet.md, measured in isolation (group 'facts')."""
    import pybullet as pb

    from gyrowheel.engines.pybullet.gyrover import build as U

    spec = engines.spec(ENGINE)
    sc = scenarios.load(R)
    out, fact = _fact_rows()
    for settings, what, note in (({}, "defaults (damping 0, motors off)", "reference: 0"),
                                 ({"damping": 0.04}, "damping 0.04 (PyBullet's)",
                                  "btMultiBody linear/angular damping, linear + quadratic in speed"),
                                 ({"joint_damping": 1e-6}, "joint damping 1e-6",
                                  "an explicit torque -d qdot on every joint, the massless slides included"),
                                 ({"motors_off": False}, "default velocity motors left on",
                                  "PyBullet's motors target 0 rad/s")):
        r, w = spin_decay(pb, **settings)
        fact(f"spin lost per second, {what}", f"rotor {r:.3g} %, wheel {w:.3g} %", note)
    st = spec.make(sc, {"max_joint_velocity": 100.0, "rotor": "free"})
    pb.stepSimulation(physicsClientId=st.cid)
    fact("rotor rate after one step, maxJointVelocity 100 (PyBullet's)", f"{st.joint_state()[1][7]:.6g} rad/s",
         "set 1500 rad/s")
    st.close()
    p = sc.params
    for flag in (True, False):
        st = spec.make(sc, {"inertia_from_file": flag})
        Iw = pb.getDynamicsInfo(st.body, U.WHEEL, physicsClientId=st.cid)[2]
        Ig = pb.getDynamicsInfo(st.body, U.ROTOR, physicsClientId=st.cid)[2]
        fact(f"inertia read back, inertia_from_file={flag}",
             f"wheel {Iw[0]:.4g}, {Iw[2]:.4g}; rotor {Ig[0]:.4g}, {Ig[2]:.4g} kg m^2",
             f"Params: wheel {p.I_C:.4g}, {2 * p.I_C:.4g}; rotor {p.I_G:.4g}, {2 * p.I_G:.4g}")
        st.close()
    for implicit in (True, False):  # the rim: contact distance of a wheel placed to touch, over 1/32 turn
        st = spec.make(sc, {"implicit_cylinder": implicit})
        d = st.rim_depth_profile()
        fact(f"contact depth over 1/32 turn, implicit_cylinder={implicit}",
             f"{min(d) * 1e6:.3g} to {max(d) * 1e6:.3g} um", "wheel placed to touch (rounded-rim model)")
        st.close()
    out += bullet_facts(pb, p)
    return out


def bullet_facts(pb, p) -> list[dict]:
    """The pitfalls seen on bare PyBullet clients (no stepper): thin cylinder, shape arrays,
    the process-global threshold, changeDynamics(localInertiaDiagonal)."""
    from gyrowheel.engines.pybullet.gyrover import mapping as Mp
    from gyrowheel.engines.pybullet.gyrover import build as U

    out, fact = _fact_rows()
    c = pb.connect(pb.DIRECT)
    path = OUT / "_tmp_thin.urdf"
    path.write_text(U.urdf(p, half_height=5e-4))
    b = pb.loadURDF(str(path), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_IMPLICIT_CYLINDER,
                    physicsClientId=c)
    path.unlink()
    g = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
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
    st = engines.spec(ENGINE).make(scenarios.load(R), {})
    pb.changeDynamics(st.body, U.WHEEL, localInertiaDiagonal=[0.01, 0.01, 0.02], physicsClientId=st.cid)
    fact("wheel mass after changeDynamics(localInertiaDiagonal=...) without mass=",
         f"{pb.getDynamicsInfo(st.body, U.WHEEL, physicsClientId=st.cid)[0]:.4g} kg",
         "pybullet 3.2.7: kept (earlier prototypes saw it zeroed); the engine never calls it")
    st.close()
    return out


def nutation_growth() -> list[dict]:
    """The lean's nutation amplitude over time (half peak-to-peak in 0.2 s windows), engine vs Kane,
    and its growth rate against omega_n^2 dt / 2 (explicit Euler on a gyroscopic mode)."""
    sc = scenarios.load(R).with_duration(DURATION)
    ref = reference(R, DURATION, 1e-3)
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
        tr = engines.simulate(ENGINE, sc, {"dt": dt})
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
    for base, Rg in ((R, 0.05), ("paper_disk", 0.0)):
        for k in (0.5, 1.0, 4.0, 10.0):
            r = math.sqrt(k)
            sc = scenarios.from_dict({"name": f"{base}_x{k:g}", "description": "scaled", "duration": DURATION * r,
                                      "params": {"Rw": 0.17 * k, "Rg": Rg * k},
                                      "initial": {"q2_deg": 20.0, "u3": 15.0 / r, "Omega": 1500.0 / r}})
            tr = engines.simulate(ENGINE, sc, {"dt": 1e-4 * r}, sample=1e-3 * r)
            ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, sample=1e-3 * r)
            dq = tr.q - ref.q
            lean, heading = np.degrees(np.abs(dq[:, 1]).max()), np.degrees(np.abs(dq[:, 0]).max())
            row = {"item": f"{base} x {k:g}", "value": f"rho/Rw {1e-3 / (0.17 * k):.4f}: lean {lean:.3f} deg, "
                   f"heading {heading:.3f} deg, path/Rw {np.hypot(dq[:, 3], dq[:, 4]).max() / (0.17 * k):.4f}",
                   "note": f"Rw {0.17 * k:g} m, horizon {DURATION * r:.3g} s, dt {1e-4 * r:.3g} s"}
            print("[scale]", row["item"], row["value"], flush=True)
            rows.append(row)
    return rows


SINGLE = {"facts": pitfall_facts, "nutation": nutation_growth, "scale": scaled_rim}

MD_COLUMNS = [("scenario", "scenario"), ("label", "settings"), ("lean_deg", "lean deg"),
              ("heading_deg", "heading deg"), ("path_m", "path m"), ("slip_median", "slip median m/s"),
              ("slip_max", "slip max m/s"), ("hops", "hops"), ("jacobi_drift", "Jacobi drift J"),
              ("wall_per_sim_s_median", "wall s/s"), ("engine_per_sim_s", "engine s/s")]


def markdown(groups) -> str:
    """The stored results as markdown tables (docs/engines/pybullet.md)."""
    out = []
    for g in groups:
        path = OUT / f"{ENGINE}_{g}.csv"
        if not path.exists():
            continue
        rows = list(csv.DictReader(open(path)))
        if g in SINGLE:
            out.append("| item | measured | note |\n|---|---|---|")
            out += [f"| {r['item']} | {r['value']} | {r['note']} |" for r in rows]
            out.append("")
            continue
        out += [f"**{g}**\n", "| " + " | ".join(h for _, h in MD_COLUMNS) + " |", "|" + "---|" * len(MD_COLUMNS)]
        for r in rows:
            if r.get("note"):
                out.append(f"| {r['scenario']} | {r['label']} | {r['note']} |" + " |" * (len(MD_COLUMNS) - 3))
                continue
            cells = []
            for k, _ in MD_COLUMNS:
                v = r.get(k, "")
                try:
                    v = f"{float(v):.3g}" if k not in ("scenario", "label", "hops") else v
                except ValueError:
                    pass
                cells.append(v)
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def main(argv):
    every = [*SINGLE, *GROUPS]
    groups = [a for a in argv if not a.startswith("-")] or every
    unknown = [g for g in groups if g not in every]
    if unknown:
        print(f"unknown group(s) {', '.join(unknown)}; known: {' '.join(every)}", file=sys.stderr)
        return 2
    if "--markdown" in argv:
        print(markdown(groups))
        return 0
    if "--list" in argv:
        print(" ".join(every))
        return 0
    OUT.mkdir(parents=True, exist_ok=True)
    for g in groups:
        if g in SINGLE:
            path = write_rows(OUT / f"{ENGINE}_{g}.csv", SINGLE[g](), ENGINE)
        else:
            run_group(g)
            path = OUT / f"{ENGINE}_{g}.csv"
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
