"""Study of the Pinocchio engine: convergence against the Kane reference, RHS cost, wall time,
and a measured demonstration of why pin.constraintDynamics is not used for rolling.

    python bench/pinocchio_study.py [--only convergence,horizon,rhs,wall,cd] [--repeats 5] [--quick]

Built on gyrowheel.harness.study (Variant, run_study, write_rows): each group is a table of
variants; results go to bench/results/pinocchio_<group>.csv (+ .json provenance) and the
Markdown tables used in docs/engines/pinocchio.md are printed.

* convergence: max |error| per coordinate over 10 s of paper_robot, paper_disk (and the two
  steady turns) for rtol 1e-6 .. 1e-12 (atol 1e-12), both paths, against two references: the
  Kane reference at rtol 1e-14 / atol 1e-15 (``ref14``: well below every engine error, its own
  distance to rtol 1e-12 is the ``kane@1e-12`` row), and the project's usual one at rtol 1e-12 /
  atol 1e-12 (``ref12``, what tests/test_engine_pinocchio.py compares with).
* test_horizon (``--only horizon``): the comparisons of the tests (3-s horizons), measured, so
  that each test tolerance can cite its headroom (also run by ``convergence``).
* rhs: microseconds per right-hand-side call (min and median of repeats), per path, and its
  parts (Dynamics.parts: the numba kernels, crba, rnea, ...).
* wall: wall time per simulated second through gyrowheel.engines.simulate (the harness'
  timing), with and without the per-row diagnostics.
* constraintdynamics (``--only cd``): pin.constraintDynamics with a CONTACT_3D constraint at the
  wheel's material contact point (free-flying bare disk), against the minimal-coordinate result
  at the paper_disk state.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.harness.study import Variant, run_study, write_rows

OUT = Path(__file__).resolve().parent / "results"
ENGINE = "pinocchio"
COORDS = ("q1", "q2", "q3", "q4", "q5", "u1", "u2", "u3")
RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
TIGHT = {"rtol": 1e-12, "atol": 1e-12}
REF14 = {"rtol": 1e-14, "atol": 1e-15}

# the robot with a sine tilt input, a drive torque and yaw/pitch friction (tests: the same table)
INPUTS_FRICTION_TOML = """name = "inputs_friction"
duration = 3.0
[inputs]
T1eq = {type = "sine", amplitude = 0.2, frequency = 0.5}
T2 = 0.3
[friction]
model = "yaw_pitch"
mu_yaw = 0.1
mu_pitch = 0.01
"""


def _err(a, b):
    n = min(len(a.t), len(b.t))
    return np.abs(np.column_stack([a.q[:n, :5], a.u[:n]]) - np.column_stack([b.q[:n, :5], b.u[:n]])).max(0)


def _coord_cols(e, prefix="err_"):
    return {f"{prefix}{c}": float(x) for c, x in zip(COORDS, e)}


def _inputs_friction(tmp: Path) -> str:
    path = tmp / "inputs_friction.toml"
    path.write_text(INPUTS_FRICTION_TOML)
    return str(path)


_REF14: dict = {}


def _ref14(scenario: str, duration: float):
    key = (scenario, duration)
    if key not in _REF14:
        _REF14[key] = engines.simulate("kane", scenarios.load(scenario), REF14, duration=duration)
    return _REF14[key]


# -- convergence ------------------------------------------------------------------------

def convergence_variants(quick=False) -> list:
    rtols = (1e-6, 1e-9, 1e-12) if quick else RTOLS
    out = []
    for name in ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk"):
        paths = ("kinematic", "jacobian") if name.startswith("paper") else ("kinematic",)
        out += [Variant(f"{path} rtol={rt:.0e}", name, {"rtol": rt, "atol": 1e-12, "path": path,
                                                          "diagnostics": False}) for path in paths for rt in rtols]
        if name.startswith("steady"):  # steps short enough to resolve the nutation (see the docs)
            out += [Variant(f"kinematic max_step=2ms rtol={rt:.0e}", name,
                            {"rtol": rt, "atol": 1e-12, "max_step": 2e-3, "diagnostics": False})
                    for rt in (1e-9, 1e-12)]
    return out


def convergence(quick=False, duration=10.0, out=OUT, quiet=False):
    variants = convergence_variants(quick)

    def measure(tr, ref):
        e = _err(tr, _ref14(tr.meta["scenario"]["name"], duration))  # built-ins: the name loads it
        st = tr.meta["stats"]
        return {**_coord_cols(e), "max_vs_ref14": float(e.max()), "max_vs_ref12": float(_err(tr, ref).max()),
                "steps": st["steps"], "nfev": st["nfev"]}

    rows = []
    for name in dict.fromkeys(v.scenario for v in variants):  # the reference's own error first
        rows += run_study("kane", [Variant("kane@1e-12", name, TIGHT)], study="convergence", duration=duration,
                          out=None, quiet=True, measure=measure)
        rows += run_study(ENGINE, [v for v in variants if v.scenario == name], study="convergence",
                          duration=duration, out=None, quiet=quiet, measure=measure)
    write_rows(Path(out) / f"{ENGINE}_convergence.csv", rows, ENGINE)
    print("\n| scenario | variant | " + " | ".join(COORDS) + " | max vs ref12 | steps |")
    print("|---|---|" + "---|" * len(COORDS) + "---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['label']} | " + " | ".join(f"{r[f'err_{c}']:.1e}" for c in COORDS)
              + f" | {r['max_vs_ref12']:.1e} | {r['steps']} |")
    return rows


# -- the tests' horizon -----------------------------------------------------------------

def horizon_variants(inputs_friction: str, duration=3.0) -> list:
    """The comparisons of tests/test_engine_pinocchio.py: 3 s at rtol 1e-12 (2 s for the second
    path and SciPy's class) against the Kane reference at rtol 1e-12 / atol 1e-12."""
    d2 = min(2.0, duration)
    tight = {**TIGHT, "diagnostics": False}
    out = [Variant("default", n, tight, duration) for n in
           ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")]
    out += [Variant("path=jacobian", "paper_robot", {**tight, "path": "jacobian"}, d2),
            Variant("method=scipy-dop853", "paper_robot", {**tight, "method": "scipy-dop853"}, d2),
            Variant("default", inputs_friction, tight, duration),
            Variant("path=jacobian", inputs_friction, {**tight, "path": "jacobian"}, duration)]
    return out


def horizon(duration=3.0, out=OUT, quiet=False, labels=None):
    with tempfile.TemporaryDirectory() as tmp:
        variants = horizon_variants(_inputs_friction(Path(tmp)), duration)
        if labels is not None:
            variants = [v for v in variants if (Path(v.scenario).stem, v.label) in labels]

        def measure(tr, ref):
            e = _err(tr, ref)
            return {**_coord_cols(e), "max": float(e.max()), "worst": COORDS[int(np.argmax(e))]}

        rows = run_study(ENGINE, variants, study="test_horizon", duration=duration, out=None, quiet=quiet,
                         measure=measure)
    for r in rows:
        r["scenario"] = Path(r["scenario"]).stem  # the temporary .toml by its scenario's name
    if out is not None:
        write_rows(Path(out) / f"{ENGINE}_test_horizon.csv", rows, ENGINE)
    print("\n| scenario | s | variant | max error (vs ref12) | worst coordinate |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['duration']:g} | {r['label']} | {r['max']:.2e} | {r['worst']} |")
    return rows


# -- right-hand-side cost -----------------------------------------------------------------

def _time(f, n, repeats):
    f()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        out.append((time.perf_counter() - t0) / n * 1e6)
    return min(out), statistics.median(out)


def rhs_cost(repeats=5, n=20_000, out=OUT):
    from gyrowheel.models.gyrover.dynamics import rhs_py
    from gyrowheel.models.gyrover.packed import pack

    sc = scenarios.load("paper_robot")
    spec = engines.spec(ENGINE)
    rows = []
    t = 0.37
    for path in ("kinematic", "jacobian"):
        d = spec.make(sc, {"path": path}).dyn
        y = spec.make(sc).y0.copy()
        y[5], y[6] = 0.1, -0.3
        mn, md = _time(lambda: d.rhs(t, y), n, repeats)
        rows.append({"what": f"rhs, path={path}", "us_min": mn, "us_median": md})
        for label, f in d.parts(t, y):
            mn, md = _time(f, n, repeats)
            rows.append({"what": f"  part: {label}", "us_min": mn, "us_median": md})
    p = pack(sc)
    x = np.array([0.0, 0.35, 0.0, 0.0, 0.0, 0.1, -0.3, 15.0])
    mn, md = _time(lambda: rhs_py(0.37, x, p), n, repeats)
    rows.append({"what": "kane rhs_py (compiled, called from Python; for scale)", "us_min": mn, "us_median": md})
    write_rows(Path(out) / f"{ENGINE}_rhs.csv", rows, ENGINE)
    print("\n| what | us per call (min) | median |\n|---|---|---|")
    for r in rows:
        print(f"| {r['what']} | {r['us_min']:.2f} | {r['us_median']:.2f} |")
    return rows


# -- wall time ----------------------------------------------------------------------------

def wall_variants() -> list:
    out = []
    for name in ("paper_robot", "paper_disk"):
        for rt in (1e-10, 1e-12):
            cases = [(path, diag, "dop853") for path in ("kinematic", "jacobian") for diag in (False, True)]
            cases.append(("kinematic", False, "scipy-dop853"))
            for path, diag, method in cases:
                label = (path if method == "dop853" else f"{path}, method={method}") + f" rtol={rt:.0e}" + \
                    (" diagnostics" if diag else "")
                out.append(Variant(label, name, {"rtol": rt, "path": path, "diagnostics": diag, "method": method}))
    return out


def wall(repeats=3, duration=10.0, out=OUT, quiet=False):
    def measure(tr, ref):
        st = tr.meta["stats"]
        w = tr.meta["timing"]["run_s"]
        return {"steps": st["steps"], "nfev": st["nfev"], "us_per_nfev": w / st["nfev"] * 1e6}

    rows = []
    for name in ("paper_robot", "paper_disk"):
        rows += run_study(ENGINE, [v for v in wall_variants() if v.scenario == name], study="wall",
                          duration=duration, repeats=repeats, out=None, quiet=quiet, measure=measure)
        rows += run_study("kane", [Variant(f"kane (compiled DOP853) rtol={rt:.0e}", name, {"rtol": rt, "atol": 1e-12})
                                   for rt in (1e-10, 1e-12)], study="wall", duration=duration, repeats=repeats,
                          out=None, quiet=True, measure=measure)
    write_rows(Path(out) / f"{ENGINE}_wall.csv", rows, ENGINE)
    print("\n| scenario | variant | wall s per sim s (median) | steps | nfev |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['label']} | {r['wall_per_sim_s_median']:.4f} | {r['steps']} | {r['nfev']} |")
    return rows


# -- why not pin.constraintDynamics ---------------------------------------------------------

def _free_disk(par):
    """A free-flying bare disk (wheel inertia, all masses at C*) and its constrained acceleration."""
    import pinocchio as pin

    ff = pin.Model()
    ff.gravity = pin.Motion(np.array([0.0, 0.0, -par.g]), np.zeros(3))
    j = ff.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "disk")
    ff.appendBodyToJoint(j, pin.Inertia(par.M, np.zeros(3), np.diag([par.I_C, par.I_C, 2 * par.I_C])),
                         pin.SE3.Identity())
    fd = ff.createData()

    def accel(qf, vf):
        R = pin.Quaternion(qf[3:7]).toRotationMatrix()
        x = qf[:3]
        b3 = R[:, 2]
        b1 = np.cross([0.0, 0.0, 1.0], b3)
        b1 /= np.linalg.norm(b1)
        b2 = np.cross(b3, b1)
        P = x - par.Rw * b2  # lowest rim point, moved with the disk at every call
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, ff, j, pin.SE3(np.eye(3), R.T @ (P - x)),
                                      0, pin.SE3(np.eye(3), P), pin.ReferenceFrame.LOCAL)
        cms = pin.StdVec_RigidConstraintModel()
        cms.append(cm)
        cds = pin.StdVec_RigidConstraintData()
        cds.append(cm.createData())
        pin.initConstraintDynamics(ff, fd, cms, cds)
        return pin.constraintDynamics(ff, fd, qf, vf, np.zeros(6), cms, cds)

    return ff, accel


def _projection_accelerations(sim, Rw):
    """The projection's a(C*) and the material contact point's acceleration at the initial state."""
    import pinocchio as pin

    from gyrowheel.models.gyrover import kinematics as kin

    yd = sim.dyn.rhs(0.0, sim.y0)
    q, v = sim.dyn.state(0.0, sim.y0)
    S, a0 = sim.dyn.S_a0(0.0, sim.y0)
    m, d = sim.model, sim.model.createData()
    pin.forwardKinematics(m, d, q, v, S @ yd[5:] + a0)
    wid = sim.layout.jid[4]
    M = d.oMi[wid]
    vel = pin.getVelocity(m, d, wid, pin.LOCAL_WORLD_ALIGNED)
    acc = pin.getClassicalAcceleration(m, d, wid, pin.LOCAL_WORLD_ALIGNED)
    r = kin.contact_slip(M.rotation, M.translation, vel.linear, vel.angular, Rw)["P"] - M.translation
    aP = acc.linear + np.cross(acc.angular, r) + np.cross(vel.angular, np.cross(vel.angular, r))
    return M, vel, acc.linear, aP


def constraint_dynamics(duration=0.1, dt=1e-4, out=OUT):
    """constraintDynamics (a material-point contact) against the projection, bare disk."""
    import pinocchio as pin

    sc = scenarios.load("paper_disk")
    par = sc.params
    sim = engines.spec(ENGINE).make(sc)
    M, vel, aC_pr, aP = _projection_accelerations(sim, par.Rw)
    ini = sc.initial
    ff, accel = _free_disk(par)
    R = M.rotation
    qf = np.concatenate([M.translation, pin.Quaternion(R).coeffs()])
    vf = np.concatenate([R.T @ vel.linear, R.T @ vel.angular])
    af = accel(qf, vf)
    aC_cd = R @ (af[:3] + np.cross(vf[3:], vf[:3]))  # classical acceleration of C* in A
    # short run with constraintDynamics (semi-implicit Euler on the free-flyer's Lie group)
    n = int(round(duration / dt))
    for i in range(n):
        vf = vf + dt * accel(qf, vf)
        qf = pin.integrate(ff, qf, dt * vf)
    lean = np.arcsin(pin.Quaternion(qf[3:7]).toRotationMatrix()[2, 2])
    height = qf[2] - par.Rw * np.cos(lean)
    tr = engines.simulate(ENGINE, sc, TIGHT, duration=duration, sample=dt)  # the projection, same time
    rows = [("|a_P| material contact point, projection (m/s^2)", np.linalg.norm(aP)),
            ("Rw u3^2 (m/s^2)", par.Rw * ini.u3 ** 2),
            ("|a(C*) constraintDynamics - a(C*) projection| at t=0 (m/s^2)", np.linalg.norm(aC_cd - aC_pr)),
            ("vertical a(C*) projection (m/s^2)", aC_pr[2]),
            ("vertical a(C*) constraintDynamics (m/s^2)", aC_cd[2]),
            (f"constraintDynamics: z(C*) - Rw cos(lean) after {duration:g} s (m)", height),
            (f"constraintDynamics: lean after {duration:g} s (deg)", np.degrees(lean)),
            (f"projection: lean after {duration:g} s (deg)", np.degrees(tr["q2"][-1])),
            (f"projection: max |penetration| over {duration:g} s (m)", np.abs(tr["penetration"]).max())]
    rows = [{"quantity": k, "value": float(v)} for k, v in rows]
    write_rows(Path(out) / f"{ENGINE}_constraintdynamics.csv", rows, ENGINE)
    print("\n| quantity | value |\n|---|---|")
    for r in rows:
        print(f"| {r['quantity']} | {r['value']:.6g} |")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="convergence,rhs,wall,cd")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="fewer tolerances in the convergence study")
    a = ap.parse_args(argv)
    parts = a.only.split(",")
    try:
        engines.spec(ENGINE).versions()
    except engines.EngineUnavailable as e:
        sys.exit(str(e))
    if "rhs" in parts:
        rhs_cost(a.repeats)
    if "cd" in parts:
        constraint_dynamics()
    if "wall" in parts:
        wall(max(1, a.repeats // 2))
    if "convergence" in parts or "horizon" in parts:
        horizon()
    if "convergence" in parts:
        convergence(a.quick)


if __name__ == "__main__":
    main()
