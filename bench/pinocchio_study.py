"""Study of the Pinocchio engine: convergence against the Kane reference, RHS cost, wall time,
and a measured demonstration of why pin.constraintDynamics is not used for rolling.

    python bench/pinocchio_study.py [--only convergence,horizon,rhs,wall,cd] [--repeats 5] [--quick]

Writes bench/results/pinocchio_<part>.csv and prints the Markdown tables used in
docs/engines/pinocchio.md.

* convergence: max |error| per coordinate over 10 s of paper_robot, paper_disk (and the two
  steady turns) for rtol 1e-6 .. 1e-12 (atol 1e-12), both paths, against two references: the
  Kane reference at rtol 1e-14 / atol 1e-15 (``ref14``: well below every engine error, its own
  distance to rtol 1e-12 is listed as the ``kane@1e-12`` row), and the project's usual one at
  rtol 1e-12 / atol 1e-12 (``ref12``, what tests/test_engine_pinocchio.py compares with).
* horizon: the comparisons of the tests (3-s horizons), measured, so that each test tolerance
  can cite its headroom (also run by ``convergence``).
* rhs: microseconds per right-hand-side call (min and median of repeats), per path, and its
  parts (the numba kernels, crba, rnea).
* wall: wall time per simulated second through gyrowheel.engines.simulate (the harness'
  timing), with and without the per-sample diagnostics.
* cd: pin.constraintDynamics with a CONTACT_3D constraint at the wheel's material contact
  point (free-flying bare disk), against the minimal-coordinate result at the paper_disk state.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from gyrowheel import engines, scenarios

OUT = Path(__file__).resolve().parent / "results"
COORDS = ("q1", "q2", "q3", "q4", "q5", "u1", "u2", "u3")
RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)


def _err(a, b):
    return np.abs(np.column_stack([a.q[:, :5], a.u]) - np.column_stack([b.q[:, :5], b.u])).max(0)


def _write(name, rows):
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"pinocchio_{name}.csv"
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")


def convergence(quick=False):
    names = ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")
    rtols = (1e-6, 1e-9, 1e-12) if quick else RTOLS
    rows = []
    for name in names:
        sc = scenarios.load(name)
        ref14 = engines.simulate("kane", sc, {"rtol": 1e-14, "atol": 1e-15}, duration=10.0)
        ref12 = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12}, duration=10.0)
        e = _err(ref12, ref14)
        rows.append({"scenario": name, "engine": "kane@1e-12", "path": "-", "rtol": 1e-12, "atol": 1e-12,
                     **{f"err_{c}": f"{x:.2e}" for c, x in zip(COORDS, e)}, "max_vs_ref12": "0",
                     "steps": ref12.meta["stats"]["steps"], "nfev": ref12.meta["stats"]["nfev"],
                     "wall_per_sim_s": f"{ref12.meta['timing']['wall_per_sim_s']:.4f}"})
        paths = ("kinematic", "jacobian") if name.startswith("paper") else ("kinematic",)
        runs = [(path, rt, {}) for path in paths for rt in rtols]
        if name.startswith("steady"):  # steps short enough to resolve the nutation (see the docs)
            runs += [("kinematic", rt, {"max_step": 2e-3}) for rt in (1e-9, 1e-12)]
        for path, rt, more in runs:
            tr = engines.simulate("pinocchio", sc, {"rtol": rt, "atol": 1e-12, "path": path,
                                                    "diagnostics": False, **more}, duration=10.0)
            assert tr.meta["stop"]["reason"] == "end", tr.meta["stop"]
            e = _err(tr, ref14)
            label = path + (" max_step=2ms" if more else "")
            rows.append({"scenario": name, "engine": "pinocchio", "path": label, "rtol": rt, "atol": 1e-12,
                         **{f"err_{c}": f"{x:.2e}" for c, x in zip(COORDS, e)},
                         "max_vs_ref12": f"{_err(tr, ref12).max():.2e}",
                         "steps": tr.meta["stats"]["steps"], "nfev": tr.meta["stats"]["nfev"],
                         "wall_per_sim_s": f"{tr.meta['timing']['wall_per_sim_s']:.4f}"})
            r = rows[-1]
            print(f"{name:18s} {label:9s} rtol {rt:.0e}: max err {e.max():.2e} (vs ref12 "
                  f"{r['max_vs_ref12']}), {r['steps']} steps, {r['wall_per_sim_s']} s/sim s", flush=True)
    _write("convergence", rows)
    print("\n| scenario | path | rtol | " + " | ".join(COORDS) + " | max vs ref12 | steps |")
    print("|---|---|---|" + "---|" * len(COORDS) + "---|---|")
    for r in rows:
        label = r["engine"] if r["engine"] != "pinocchio" else r["path"]
        print(f"| {r['scenario']} | {label} | {r['rtol']:.0e} | "
              + " | ".join(r[f"err_{c}"] for c in COORDS) + f" | {r['max_vs_ref12']} | {r['steps']} |")
    return rows


# the robot with a sine tilt input, a drive torque and yaw/pitch friction (tests: the same table)
INPUTS_FRICTION = {"name": "inputs_friction", "duration": 3.0,
                   "inputs": {"T1eq": {"type": "sine", "amplitude": 0.2, "frequency": 0.5}, "T2": 0.3},
                   "friction": {"model": "yaw_pitch", "mu_yaw": 0.1, "mu_pitch": 0.01}}


def test_horizon():
    """The comparisons of tests/test_engine_pinocchio.py, measured: 3 s at rtol 1e-12 (2 s for
    the second path and SciPy's class) against the Kane reference at rtol 1e-12 / atol 1e-12."""
    rows = []
    cases = [(n, 3.0, {}) for n in ("paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk")]
    cases += [("paper_robot", 2.0, {"path": "jacobian"}), ("paper_robot", 2.0, {"method": "scipy-dop853"})]
    cases += [(INPUTS_FRICTION, 3.0, {}), (INPUTS_FRICTION, 3.0, {"path": "jacobian"})]
    for name, dur, extra in cases:
        sc = scenarios.from_dict(name) if isinstance(name, dict) else scenarios.load(name)
        name = sc.name
        ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12}, duration=dur)
        tr = engines.simulate("pinocchio", sc, {"rtol": 1e-12, "atol": 1e-12, "diagnostics": False, **extra},
                              duration=dur)
        e = _err(tr, ref)
        rows.append({"scenario": name, "duration": dur, "settings": str(extra or "default"),
                     **{f"err_{c}": f"{x:.2e}" for c, x in zip(COORDS, e)}, "max": f"{e.max():.2e}",
                     "worst": COORDS[int(np.argmax(e))]})
    _write("test_horizon", rows)
    print("\n| scenario | s | settings | max error (vs ref12) | worst coordinate |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['duration']:g} | {r['settings']} | {r['max']} | {r['worst']} |")
    return rows


def _time(f, n, repeats):
    f()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        out.append((time.perf_counter() - t0) / n * 1e6)
    return min(out), statistics.median(out)


def rhs_cost(repeats=5):
    import pinocchio as pin

    from gyrowheel.engines.pinocchio_engine import dynamics as D
    from gyrowheel.kane.rhs import pack, rhs_py

    sc = scenarios.load("paper_robot")
    mod = engines.get("pinocchio")
    rows = []
    n = 20_000
    y = None
    for path in ("kinematic", "jacobian"):
        sim = mod.build(sc, path=path)
        d = sim.dyn
        y = sim.y0.copy()
        y[5], y[6] = 0.1, -0.3
        t = 0.37
        mn, md = _time(lambda: d.rhs(t, y), n, repeats)
        rows.append({"what": f"rhs, path={path}", "us_min": f"{mn:.2f}", "us_median": f"{md:.2f}"})
        if path == "kinematic":
            out = np.empty(8)
            b = pin.rnea(d.model, d.data, d.q, d.v, d.a0)
            parts = [
                ("numba: q, S, v, a0, tau (pre)", lambda: D._pre_kinematic(t, y, d.p, d.iq, d.ws, d.S)),
                ("pin.crba (in place)", lambda: pin.crba(d.model, d.data, d.q)),
                ("pin.rnea(q, v, a0)", lambda: pin.rnea(d.model, d.data, d.q, d.v, d.a0)),
                ("numba: 3x3 projection (post)", lambda: D._post(d.M, b, d.S, y, d.iq, d.ws, out)),
            ]
            for label, f in parts:
                mn, md = _time(f, n, repeats)
                rows.append({"what": f"  part: {label}", "us_min": f"{mn:.2f}", "us_median": f"{md:.2f}"})
        if path == "jacobian":
            out = np.empty(8)
            W = pin.Convention.WORLD
            wid = d.wheel_id
            Cs = d.data.oMi[wid].translation
            h = pin.nonLinearEffects(d.model, d.data, d.q, d.v)
            parts = [
                ("numba: q (set_q)", lambda: D._set_q(t, y, d.p, d.iq, d.ws)),
                ("pin.crba, WORLD convention (M and J)", lambda: pin.crba(d.model, d.data, d.q, W)),
                ("data.oMi[wheel].translation", lambda: d.data.oMi[wid].translation),
                ("numba: S, v from J (7x7 LU)", lambda: D._jac_S(y, d.J, Cs, d.p, d.iq, d.ws, d.S)),
                ("pin.computeJointJacobiansTimeVariation", lambda: pin.computeJointJacobiansTimeVariation(
                    d.model, d.data, d.q, d.v)),
                ("pin.nonLinearEffects", lambda: pin.nonLinearEffects(d.model, d.data, d.q, d.v)),
                ("numba: a0 from dJ, M a0 + h, projection", lambda: D._jac_drift_post(
                    y, d.J, d.dJ, Cs, d.M, h, d.p, d.iq, d.ws, d.S, out)),
            ]
            for label, f in parts:
                mn, md = _time(f, n, repeats)
                rows.append({"what": f"  part: {label}", "us_min": f"{mn:.2f}", "us_median": f"{md:.2f}"})
    p = pack(sc)
    x = np.array([0.0, 0.35, 0.0, 0.0, 0.0, 0.1, -0.3, 15.0])
    mn, md = _time(lambda: rhs_py(0.37, x, p), n, repeats)
    rows.append({"what": "kane rhs_py (compiled, called from Python; for scale)", "us_min": f"{mn:.2f}",
                 "us_median": f"{md:.2f}"})
    _write("rhs", rows)
    print("\n| what | us per call (min) | median |\n|---|---|---|")
    for r in rows:
        print(f"| {r['what']} | {r['us_min']} | {r['us_median']} |")
    return rows


def wall(repeats=3):
    rows = []
    for name in ("paper_robot", "paper_disk"):
        sc = scenarios.load(name)
        for rt in (1e-10, 1e-12):
            cases = [(path, diag, "dop853") for path in ("kinematic", "jacobian") for diag in (False, True)]
            cases.append(("kinematic", False, "scipy-dop853"))
            for path, diag, method in cases:
                ts = []
                for _ in range(repeats):
                    tr = engines.simulate("pinocchio", sc, {"rtol": rt, "path": path, "diagnostics": diag,
                                                            "method": method}, duration=10.0)
                    ts.append(tr.meta["timing"]["wall_per_sim_s"])
                st = tr.meta["stats"]
                label = path if method == "dop853" else f"{path}, method={method}"
                rows.append({"scenario": name, "rtol": rt, "path": label, "diagnostics": diag,
                             "wall_per_sim_s_min": f"{min(ts):.4f}", "steps": st["steps"], "nfev": st["nfev"],
                             "us_per_nfev": f"{min(ts) * 10.0 / st['nfev'] * 1e6:.1f}"})
                print(rows[-1], flush=True)
            k = engines.simulate("kane", sc, {"rtol": rt, "atol": 1e-12}, duration=10.0)
            rows.append({"scenario": name, "rtol": rt, "path": "kane (compiled DOP853)", "diagnostics": False,
                         "wall_per_sim_s_min": f"{k.meta['timing']['wall_per_sim_s']:.4f}",
                         "steps": k.meta["stats"]["steps"], "nfev": k.meta["stats"]["nfev"], "us_per_nfev": "-"})
    _write("wall", rows)
    print("\n| scenario | rtol | path | diagnostics | wall s per sim s | steps | nfev | us per nfev (all in) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['rtol']:.0e} | {r['path']} | {r['diagnostics']} | {r['wall_per_sim_s_min']} | "
              f"{r['steps']} | {r['nfev']} | {r['us_per_nfev']} |")
    return rows


def constraint_dynamics(duration=0.1, dt=1e-4):
    """constraintDynamics (a material-point contact) against the projection, bare disk."""
    import pinocchio as pin

    from gyrowheel import kinematics as kin

    sc = scenarios.load("paper_disk")
    par = sc.params
    Rw = par.Rw
    mod = engines.get("pinocchio")
    sim = mod.build(sc)
    # the projection (minimal coordinates): udot, and the material contact point's acceleration
    yd = sim.dyn.rhs(0.0, sim.y0)
    q, v = sim.dyn.state(0.0, sim.y0)
    S, a0 = sim.dyn.S_a0(0.0, sim.y0)
    vdot = S @ yd[5:] + a0
    m, d = sim.model, sim.model.createData()
    pin.forwardKinematics(m, d, q, v, vdot)
    wid = sim.layout.jid[4]
    Mw = d.oMi[wid]
    vel = pin.getVelocity(m, d, wid, pin.LOCAL_WORLD_ALIGNED)
    acc = pin.getClassicalAcceleration(m, d, wid, pin.LOCAL_WORLD_ALIGNED)
    P = kin.contact_slip(Mw.rotation, Mw.translation, vel.linear, vel.angular, Rw)["P"]
    r = P - Mw.translation
    alpha = acc.angular  # angular acceleration in A
    aP = acc.linear + np.cross(alpha, r) + np.cross(vel.angular, np.cross(vel.angular, r))
    ini = sc.initial
    print(f"projection: material contact point acceleration |a_P| = {np.linalg.norm(aP):.4f} m/s^2 "
          f"(Rw u3^2 = {Rw * ini.u3 ** 2:.4f}); a_P = {aP}")

    # free-flying bare disk: one body (wheel inertia, all masses at C*: the carrier and the
    # rotor are point masses there when I_G = 0)
    ff = pin.Model()
    ff.gravity = pin.Motion(np.array([0.0, 0.0, -par.g]), np.zeros(3))
    j = ff.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "disk")
    ff.appendBodyToJoint(j, pin.Inertia(par.M, np.zeros(3), np.diag([par.I_C, par.I_C, 2 * par.I_C])),
                         pin.SE3.Identity())
    fd = ff.createData()

    def ff_state(R, x, vC, wC):
        qf = np.concatenate([x, pin.Quaternion(R).coeffs()])
        vf = np.concatenate([R.T @ vC, R.T @ wC])
        return qf, vf

    def cd_accel(qf, vf):
        R = pin.Quaternion(qf[3:7]).toRotationMatrix()
        x = qf[:3]
        b3 = R[:, 2]
        b1 = np.cross([0.0, 0.0, 1.0], b3)
        b1 /= np.linalg.norm(b1)
        b2 = np.cross(b3, b1)
        P = x - Rw * b2  # lowest rim point, moved with the disk at every call
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, ff, j, pin.SE3(np.eye(3), R.T @ (P - x)),
                                      0, pin.SE3(np.eye(3), P), pin.ReferenceFrame.LOCAL)
        cms = pin.StdVec_RigidConstraintModel()
        cms.append(cm)
        cds = pin.StdVec_RigidConstraintData()
        cds.append(cm.createData())
        pin.initConstraintDynamics(ff, fd, cms, cds)
        return pin.constraintDynamics(ff, fd, qf, vf, np.zeros(6), cms, cds)

    qf, vf = ff_state(Mw.rotation, Mw.translation, vel.linear, vel.angular)
    af = cd_accel(qf, vf)
    R = Mw.rotation
    aC_cd = R @ (af[:3] + np.cross(vf[3:], vf[:3]))  # classical acceleration of C* in A
    aC_pr = acc.linear
    print(f"C* acceleration: projection {aC_pr}, constraintDynamics {aC_cd}, difference "
          f"{np.linalg.norm(aC_cd - aC_pr):.4f} m/s^2")
    # short run with constraintDynamics (semi-implicit Euler on the free-flyer's Lie group)
    n = int(round(duration / dt))
    height = np.empty(n + 1)
    lean = np.empty(n + 1)
    for i in range(n + 1):
        Rq = pin.Quaternion(qf[3:7]).toRotationMatrix()
        lean[i] = np.arcsin(Rq[2, 2])
        height[i] = qf[2] - Rw * np.cos(lean[i])
        if i == n:
            break
        a = cd_accel(qf, vf)
        vf = vf + dt * a
        qf = pin.integrate(ff, qf, dt * vf)
    # the projection over the same time
    tr = engines.simulate("pinocchio", sc, {"rtol": 1e-12}, duration=duration, sample=dt)
    rows = [{"quantity": "|a_P| material contact point, projection (m/s^2)", "value": f"{np.linalg.norm(aP):.6f}"},
            {"quantity": "Rw u3^2 (m/s^2)", "value": f"{Rw * ini.u3 ** 2:.6f}"},
            {"quantity": "|a(C*) constraintDynamics - a(C*) projection| at t=0 (m/s^2)",
             "value": f"{np.linalg.norm(aC_cd - aC_pr):.6f}"},
            {"quantity": "vertical a(C*) projection (m/s^2)", "value": f"{aC_pr[2]:.6f}"},
            {"quantity": "vertical a(C*) constraintDynamics (m/s^2)", "value": f"{aC_cd[2]:.6f}"},
            {"quantity": f"constraintDynamics: z(C*) - Rw cos(lean) after {duration:g} s (m)",
             "value": f"{height[-1]:.6e}"},
            {"quantity": f"constraintDynamics: lean after {duration:g} s (deg)",
             "value": f"{np.degrees(lean[-1]):.6f}"},
            {"quantity": f"projection: lean after {duration:g} s (deg)", "value": f"{np.degrees(tr['q2'][-1]):.6f}"},
            {"quantity": f"projection: max |penetration| over {duration:g} s (m)",
             "value": f"{np.abs(tr['penetration']).max():.2e}"}]
    _write("constraintdynamics", rows)
    print("\n| quantity | value |\n|---|---|")
    for r in rows:
        print(f"| {r['quantity']} | {r['value']} |")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="convergence,rhs,wall,cd")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="fewer tolerances in the convergence study")
    a = ap.parse_args(argv)
    parts = a.only.split(",")
    try:
        engines.get("pinocchio").versions()
    except engines.EngineUnavailable as e:
        sys.exit(str(e))
    if "rhs" in parts:
        rhs_cost(a.repeats)
    if "cd" in parts:
        constraint_dynamics()
    if "wall" in parts:
        wall(max(1, a.repeats // 2))
    if "convergence" in parts or "horizon" in parts:
        test_horizon()
    if "convergence" in parts:
        convergence(a.quick)


if __name__ == "__main__":
    main()
