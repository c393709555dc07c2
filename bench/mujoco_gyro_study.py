"""The gyroscopic findings as cases (issue 21 item 6): docs/engines/mujoco.md "Gyroscopic rotor on
a hinge: the integrators" and "Cylinder against ellipsoid rim" (and the sections of the same names
in docs/engines/mujoco_warp.md and docs/engines/mjx.md).

    .venv/bin/python bench/mujoco_gyro_study.py mujoco                      # ~1 min: 3 s runs
    .venv/bin/python bench/mujoco_gyro_study.py mujoco_warp --duration 0.5  # Warp CPU: ~30-70 ms a step
    .venv/bin/python bench/mujoco_gyro_study.py mjx --duration 3 [--only K] # a cold JAX compile per model

Each flavour writes bench/results/mujoco_gyro_<flavour>.json (after every row, so an interrupted
run keeps what it measured): versions, machine, load average, the horizon, and one row per
integrator x rim x rotor x dt on paper_robot against the Kane reference (DOP853, rtol = atol =
1e-12, 1 ms samples):

    lean_deg      max |q2 - q2_ref| (deg)            heading_deg  max |q1 - q1_ref| (deg)
    drift_max_rel max |I(t) - I(0)| / |I(0)|, I the run's invariant (gyrowheel.metrics): the
                  Jacobi integral with the rotor held, T + V with the rotor free
    drift_end_rel (I(T) - I(0)) / |I(0)|, signed: > 0 is energy growth
    drift_per_s_rel  the least-squares slope of (I(t) - I(0)) / |I(0)| (1/s), signed
    energy_end_J  T + V at the end less at the start (J): the invariant itself with the rotor free
    contacts_*    MuJoCo's contact count at the rim per step (the rim_contact sensor's `found`):
                  mean, min, max, and the share of steps where it changed (a cylinder rocking on
                  one alternating contact shows as changes)
    wall_per_sim_s  wall seconds per simulated second (engines.simulate's run, set-up apart; MJX
                  compiles inside the run, so its rows include the compile)
    engine_per_sim_s  the same inside the engine's steps only (the stepper's engine_s): at dt 2 ms
                  the 1 ms samples fall between steps and the harness's resampling costs more
                  than the steps

The rotor: `free` (no motor: T + V is the invariant, so the energy drift is the integrator's own;
the Kane reference holds Omega, so the lean and heading errors include the free rotor's different
motion, docs/engines/mujoco.md "Energy balance") and `held` (the issue's default: the Jacobi
integral is the invariant). The cylinder rim is the `rim = cylinder` setting at the default
half-width (1 mm); paper_robot leans 20 deg, where a cylinder touches at one edge, so an
`upright` probe (paper_robot at q2 = 0: the cylinder lies on its side, line contact) is added for
the cylinder-rocking finding (mujoco_warp #1555).

`--minimal-probe SECONDS` (every flavour): mujoco #3553 in its own terms (minimal_probe): a free
body alone, with a fixed child, and with a child rotor on a hinge, contact-free; T's change under
each integrator. `--controls` (mujoco): RK4 at the single-step integrators' contact time constant
and the single-step integrators at dt 0.5 and 0.25 ms. What was run for the docs:

    bench/mujoco_gyro_study.py mujoco                                   # -> mujoco_gyro_mujoco.json
    bench/mujoco_gyro_study.py mujoco --duration 0.5 --no-free-flight --out bench/results/mujoco_gyro_mujoco_0.5s.json
    bench/mujoco_gyro_study.py mujoco --duration 0.5 --rotors free --set carrier_inertia=1e-6 --no-upright \
        --no-free-flight --out bench/results/mujoco_gyro_mujoco_0.5s_free_ci1e-6.json
    bench/mujoco_gyro_study.py mujoco --set preload=0 --no-free-flight --out bench/results/mujoco_gyro_mujoco_preload0.json
    bench/mujoco_gyro_study.py mujoco --controls --no-free-flight --out bench/results/mujoco_gyro_mujoco_controls.json
    bench/mujoco_gyro_study.py mujoco --minimal-probe 3 --no-grid --no-free-flight --out bench/results/mujoco_gyro_mujoco_probe.json
    bench/mujoco_gyro_study.py mujoco --minimal-probe 1 --no-grid --no-free-flight --out bench/results/mujoco_gyro_mujoco_probe_1s.json
    bench/mujoco_gyro_study.py mujoco_warp --duration 0.5                # -> mujoco_gyro_mujoco_warp.json
    bench/mujoco_gyro_study.py mujoco_warp --duration 0.5 --rotors free --set carrier_inertia=1e-6 --no-upright \
        --no-free-flight --out bench/results/mujoco_gyro_mujoco_warp_free_ci1e-6.json
    bench/mujoco_gyro_study.py mujoco_warp --minimal-probe 1 --no-grid --no-free-flight --out bench/results/mujoco_gyro_mujoco_warp_probe.json
    bench/mujoco_gyro_study.py mjx --only core --duration 3               # -> mujoco_gyro_mjx.json
    bench/mujoco_gyro_study.py mjx --duration 3 --precisions float32 --rotors free --rims ellipsoid --dts 0.001 \
        --set carrier_inertia=1e-6 --no-upright --out bench/results/mujoco_gyro_mjx_f32_free_ci1e-6.json
    bench/mujoco_gyro_study.py mjx --precisions float64 --minimal-probe 1 --no-grid --out bench/results/mujoco_gyro_mjx_probe.json

`mujoco` and `mujoco_warp`: a `free-flight` probe of the gyroscopic integration alone: the hinge chain's
model with contact, gravity and actuation disabled (a wheel with a spinning rotor on a hinge,
tumbling in space; no constraint, so T is exactly conserved by the dynamics), stepped with
mj_step under each integrator; the relative change of MuJoCo's kinetic energy (mj_energyVel).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SAMPLE = 1e-3
INTEGRATORS = {"mujoco": ("RK4", "implicit", "implicitfast", "Euler", "discrete"),
               "mujoco_warp": ("RK4", "implicit", "implicitfast", "Euler"),
               "mjx": ("RK4", "implicitfast", "Euler")}
_CONTACTS: list[np.ndarray] = []


def _instrument():
    """Record the rim_contact sensor's `found` (the contact count) of every row the stepper makes:
    a wrapper around MujocoStepper.rows (the three flavours share it), study-time only."""
    from gyrowheel.engines.mujoco.gyrover.sim import MujocoStepper

    if getattr(MujocoStepper.rows, "_gyro_study", False):
        return
    orig = MujocoStepper.rows

    def rows(self, t, states, sens):
        _CONTACTS.append(np.asarray(sens[:, 2], dtype=float).copy())
        return orig(self, t, states, sens)

    rows._gyro_study = True
    MujocoStepper.rows = rows


def _scenario(probe: str):
    from gyrowheel import scenarios
    from gyrowheel.harness import sweep

    sc = scenarios.load("paper_robot")
    return sc if probe == "paper_robot" else sweep.scenario_at(sc, {"initial.q2_deg": 0.0})


_REFS: dict = {}


def _reference(probe: str, duration: float):
    from gyrowheel import engines
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    key = (probe, duration)
    if key not in _REFS:
        _REFS[key] = engines.simulate("kane", _scenario(probe), REFERENCE_SETTINGS, duration=duration, sample=SAMPLE)
    return _REFS[key]


def one(flavour: str, probe: str, duration: float, settings: dict) -> dict:
    from gyrowheel import engines, metrics
    from gyrowheel.models.gyrover.kinematics import unwrap_like

    ref = _reference(probe, duration)
    _CONTACTS.clear()
    t0 = time.perf_counter()
    err = None
    try:
        tr = engines.simulate(flavour, _scenario(probe), dict(settings), duration=duration, sample=SAMPLE)
    except Exception as e:  # noqa: BLE001 - a diverging integrator is a row too
        err = f"{type(e).__name__}: {e}"
    wall = time.perf_counter() - t0
    row = {"flavour": flavour, "probe": probe, "duration": duration, **settings}
    if err:
        return {**row, "stop": "error", "error": err[:300], "wall_s": wall}
    m = metrics.all_metrics(tr, ref)
    n = min(len(tr.t), len(ref.t))
    inv = tr.meta.get("invariant") or m.get("invariant")
    I = np.asarray(tr[inv][:n], dtype=float)
    ok = np.isfinite(I)
    I0 = abs(I[0]) or 1.0
    cnt = np.concatenate(_CONTACTS) if _CONTACTS else np.array([np.nan])
    q1_0 = 0.0
    head = np.degrees(np.nanmax(np.abs(unwrap_like(tr["q1"][:n], q1_0) - unwrap_like(ref["q1"][:n], q1_0))))
    timing = tr.meta.get("timing", {})
    sim_s = float(timing.get("simulated_s") or tr.t[-1] or float("nan"))
    row.update({
        "stop": tr.stop.reason, "stop_t": float(tr.stop.t), "stop_message": str(getattr(tr.stop, "message", ""))[:300],
        "lean_deg": float(np.degrees(np.nanmax(np.abs(tr["q2"][:n] - ref["q2"][:n])))),
        "heading_deg": float(head),
        "err_q2_max": float(m["err_q2_max"]), "err_q1_max": float(m["err_q1_max"]),
        "err_path_max": float(m["err_path_max"]),
        "invariant": inv, "drift_max_rel": float(m["drift_max_rel"]),
        "drift_end_rel": float((I[ok][-1] - I[0]) / I0), "drift_per_s_rel": float(m.get("drift_per_s_rel", math.nan)),
        "invariant_end_J": float(I[ok][-1] - I[0]),
        "energy_end_J": float(tr["energy"][n - 1] - tr["energy"][0]),
        "slip_max": float(m.get("slip_max", math.nan)), "penetration_max": float(m.get("penetration_max", math.nan)),
        "nutation_hz": float(m.get("nutation_hz", math.nan)), "nutation_hz_ref": float(m.get("nutation_hz_ref", math.nan)),
        "contacts_mean": float(np.nanmean(cnt)), "contacts_min": float(np.nanmin(cnt)), "contacts_max": float(np.nanmax(cnt)),
        "contacts_changed_pct": float(100.0 * np.mean(np.diff(cnt) != 0)) if len(cnt) > 1 else math.nan,
        "contact_lost_pct": float(100.0 * tr.meta["stats"].get("contact_lost_steps", 0) / max(tr.meta["stats"].get("steps", 1), 1)),
        "wall_s": wall, "run_s": float(timing.get("run_s", math.nan)), "setup_s": float(timing.get("setup_s", math.nan)),
        "wall_per_sim_s": float(timing.get("run_s", wall)) / sim_s,
        "engine_per_sim_s": float(tr.meta["stats"].get("engine_s", math.nan)) / sim_s,
    })
    return row


def show(r: dict) -> None:
    s = {k: r.get(k) for k in ("integrator", "rim", "rotor", "dt", "precision")}
    if "error" in r:
        print(f"  {r['probe']:11s} {s}: ERROR {r['error']}", flush=True)
        return
    print(f"  {r['probe']:11s} {s}: lean {r['lean_deg']:.3g} deg, heading {r['heading_deg']:.3g} deg, "
          f"drift max {r['drift_max_rel']:.2g} end {r['drift_end_rel']:+.2g} ({r['invariant']}), "
          f"contacts {r['contacts_mean']:.2f} [{r['contacts_min']:g}-{r['contacts_max']:g}] changed "
          f"{r['contacts_changed_pct']:.1f} %, {r['stop']}@{r['stop_t']:.3g}s, "
          f"{r['wall_per_sim_s']:.3g} s/s", flush=True)


def free_flight(duration: float = 3.0) -> list[dict]:
    """The hinge chain, contact, gravity and actuation off: T exactly conserved by the dynamics."""
    import mujoco

    from gyrowheel import engines

    sc = _scenario("paper_robot")
    rows = []
    for integ in INTEGRATORS["mujoco"]:
        for dt in (1e-3, 2e-3):
            st = engines.spec("mujoco").make(sc, {"chain": "hinge", "rotor": "free", "integrator": integ,
                                                  "dt": dt, "preload": 0.0})
            m = st.model
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_GRAVITY
                                      | mujoco.mjtDisableBit.mjDSBL_ACTUATION)
            m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
            d = mujoco.MjData(m)
            mujoco.mj_setState(m, d, st.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            mujoco.mj_forward(m, d)
            T0 = float(d.energy[1])
            n = int(round(duration / dt))
            T, worst, t_bad, marks = T0, 0.0, None, {}
            t0 = time.perf_counter()
            for k in range(n):
                mujoco.mj_step(m, d)
                mujoco.mj_energyVel(m, d)
                T = float(d.energy[1])
                if not math.isfinite(T) or abs(T - T0) / T0 > 1.0:
                    t_bad = (k + 1) * dt
                    break
                worst = max(worst, abs(T - T0) / T0)
                if (k + 1) % int(round(0.05 / dt)) == 0:
                    marks[f"{(k + 1) * dt:.2f}"] = (T - T0) / T0
            rows.append({"integrator": integ, "dt": dt, "duration": duration, "T0_J": T0,
                         "T_end_rel": (T - T0) / T0, "T_max_rel": worst, "diverged_at": t_bad, "T_rel_every_50ms": marks,
                         "wall_s": time.perf_counter() - t0})
            r = rows[-1]
            print(f"  free flight {integ:13s} dt {dt * 1e3:g} ms: T end {r['T_end_rel']:+.3g}, max {r['T_max_rel']:.3g}"
                  + (f", |dT|/T > 1 at {t_bad:.3g} s" if t_bad else ""), flush=True)
    return rows


def free_flight_warp(duration: float = 0.5) -> list[dict]:
    """The free-flight probe in MuJoCo Warp (CPU device, float32): the same C-compiled model put on
    Warp, stepped with mujoco_warp.step; T from C MuJoCo's mj_energyVel of Warp's qpos, qvel every
    10 steps (Warp's own energy is not used)."""
    import mujoco
    import mujoco_warp as mjw
    import warp as wp

    from gyrowheel import engines

    sc = _scenario("paper_robot")
    rows = []
    for integ in INTEGRATORS["mujoco_warp"]:
        dt = 1e-3
        st = engines.spec("mujoco").make(sc, {"chain": "hinge", "rotor": "free", "integrator": integ,
                                              "dt": dt, "preload": 0.0})
        m = st.model
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_GRAVITY
                                  | mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, st.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        dc = mujoco.MjData(m)

        def T_of(qpos, qvel):
            dc.qpos[:], dc.qvel[:] = qpos, qvel
            mujoco.mj_fwdPosition(m, dc)
            mujoco.mj_energyVel(m, dc)
            return float(dc.energy[1])

        T0 = T_of(d.qpos, d.qvel)
        n = int(round(duration / dt))
        t0 = time.perf_counter()
        with wp.ScopedDevice("cpu"):
            mw = mjw.put_model(m)
            dw = mjw.put_data(m, d)
            T, worst, t_bad, k, marks = T0, 0.0, None, 0, {}
            while k < n:
                for _ in range(10):
                    mjw.step(mw, dw)
                k += 10
                wp.synchronize()
                T = T_of(dw.qpos.numpy()[0].astype(float), dw.qvel.numpy()[0].astype(float))
                if not math.isfinite(T) or abs(T - T0) / T0 > 1.0:
                    t_bad = k * dt
                    break
                worst = max(worst, abs(T - T0) / T0)
                if k % 50 == 0:
                    marks[f"{k * dt:.2f}"] = (T - T0) / T0
        rows.append({"integrator": integ, "dt": dt, "duration": duration, "T0_J": T0, "T_end_rel": (T - T0) / T0,
                     "T_max_rel": worst, "diverged_at": t_bad, "T_rel_every_50ms": marks, "wall_s": time.perf_counter() - t0})
        r = rows[-1]
        print(f"  warp free flight {integ:13s} dt 1 ms: T end {r['T_end_rel']:+.3g}, max {r['T_max_rel']:.3g}"
              + (f", |dT|/T > 1 at {t_bad:.3g} s" if t_bad else ""), flush=True)
    return rows


PROBE_BODIES = {
    # the documented eligible case: one free body, its inertia its own
    "free body": "",
    # mujoco #3553: the same free body with a massive fixed (rigid) descendant (fixed by PR #3554 in
    # C MuJoCo; mujoco_warp PR #1669 ports it)
    "free body + fixed child": '<body name="c"><inertial pos="0 0 0" mass="0.1" diaginertia="0.0005 0.0005 0.001"/></body>',
    # PR #3554 leaves trees with articulated descendants out: a rotor on a hinge (the gyrover's case)
    "free body + rotor on a hinge": '<body name="c"><joint name="spin" type="hinge" axis="0 0 1"/>'
                                    '<inertial pos="0 0 0" mass="0.1" diaginertia="0.0005 0.0005 0.001"/></body>',
}


def _probe_xml(child: str, integ: str, dt: float) -> str:
    return (f'<mujoco><option gravity="0 0 0" integrator="{integ}" timestep="{dt!r}"><flag contact="disable"/>'
            '</option><worldbody><body name="base"><freejoint/>'
            f'<inertial pos="0 0 0" mass="1" diaginertia="0.01 0.02 0.03"/>{child}</body></worldbody></mujoco>')


def minimal_probe(flavour: str, duration: float, dt: float = 1e-3, precision: str = "float64") -> list[dict]:
    """mujoco #3553 in its own terms, contact-free: a free body tumbling at (0.5, 3, 20) rad/s, alone,
    with a fixed child, and with a child rotor spinning at 1500 rad/s on a hinge; the relative change
    of T (C MuJoCo's mj_energyVel of the flavour's qpos, qvel every 10 steps) under each integrator."""
    import mujoco

    rows = []
    for label, child in PROBE_BODIES.items():
        for integ in INTEGRATORS[flavour]:
            if integ == "discrete":
                continue
            m = mujoco.MjModel.from_xml_string(_probe_xml(child, integ, dt))
            d = mujoco.MjData(m)
            d.qvel[3:6] = (0.5, 3.0, 20.0)
            if m.nv > 6:
                d.qvel[6] = 1500.0
            dc = mujoco.MjData(m)

            def T_of(qpos, qvel):
                dc.qpos[:], dc.qvel[:] = qpos, qvel
                mujoco.mj_fwdPosition(m, dc)
                mujoco.mj_energyVel(m, dc)
                return float(dc.energy[1])

            T0 = T_of(d.qpos, d.qvel)
            n = int(round(duration / dt))
            worst, t_bad, r = 0.0, None, 0.0
            t0 = time.perf_counter()
            ctx = None
            if flavour == "mujoco":
                step = lambda: mujoco.mj_step(m, d)  # noqa: E731
                state = lambda: (d.qpos.copy(), d.qvel.copy())  # noqa: E731
            elif flavour == "mjx":
                import jax
                from mujoco import mjx

                ctx = jax.enable_x64(precision == "float64")
                ctx.__enter__()
                mx = mjx.put_model(m)
                box = [mjx.put_data(m, d)]
                ten = jax.jit(lambda dd: jax.lax.fori_loop(0, 10, lambda i, x: mjx.step(mx, x), dd))
                box[0] = ten(box[0])  # compiled (and 10 steps taken: counted below)
                first = [True]

                def step():
                    if first[0]:
                        first[0] = False
                    else:
                        box[0] = ten(box[0])

                state = lambda: (np.asarray(box[0].qpos, float), np.asarray(box[0].qvel, float))  # noqa: E731
            else:
                import mujoco_warp as mjw
                import warp as wp

                ctx = wp.ScopedDevice("cpu")
                ctx.__enter__()
                mw, dw = mjw.put_model(m), mjw.put_data(m, d)
                step = lambda: mjw.step(mw, dw)  # noqa: E731
                state = lambda: (dw.qpos.numpy()[0].astype(float), dw.qvel.numpy()[0].astype(float))  # noqa: E731
            try:
                for k in range(0, n, 10):
                    for _ in range(1 if flavour == "mjx" else 10):
                        step()
                    r = (T_of(*state()) - T0) / T0
                    if not math.isfinite(r) or abs(r) > 1.0:
                        t_bad = (k + 10) * dt
                        break
                    worst = max(worst, abs(r))
            finally:
                if ctx is not None:
                    ctx.__exit__(None, None, None)
            rows.append({"body": label, "integrator": integ, "dt": dt, "precision": precision if flavour == "mjx" else None, "duration": duration, "T0_J": T0,
                         "T_end_rel": r, "T_max_rel": worst, "diverged_at": t_bad, "wall_s": time.perf_counter() - t0})
            print(f"  probe {label:28s} {integ:13s}: T max {worst:.3g}, end {r:+.3g}"
                  + (f", |dT|/T > 1 at {t_bad:.3g} s" if t_bad else ""), flush=True)
    return rows


def grid(flavour: str, precisions, dts, rims=("ellipsoid", "cylinder"), rotors=("free", "held")):
    """The (probe, settings) rows in the order they are run: the cheap and the important first."""
    out = []
    for prec in precisions:
        for dt in dts:
            for rotor in rotors:
                for rim in rims:
                    for integ in INTEGRATORS[flavour]:
                        st = {"integrator": integ, "rim": rim, "rotor": rotor, "dt": dt}
                        if prec:
                            st["precision"] = prec
                        if flavour == "mujoco_warp":
                            st["device"] = "cpu"
                        out.append(("paper_robot", st))
    return out


def upright(flavour: str, precisions):
    extra = {"device": "cpu"} if flavour == "mujoco_warp" else {}
    out = []
    for prec in precisions:
        for rim in ("cylinder", "ellipsoid"):
            st = {"integrator": "RK4", "rim": rim, "rotor": "held", "dt": 1e-3, **extra}
            if prec:
                st["precision"] = prec
            out.append(("upright", st))
    return out


def controls():
    """mujoco only: what separates the integrator from the contact's time constant (the `solref`
    auto rule: 1 dt with RK4, 2 dt otherwise): RK4 at the single-step integrators' 2 dt, and the
    single-step integrators at dt 0.5 and 0.25 ms (held rotor, ellipsoid)."""
    out = [("paper_robot", {"integrator": "RK4", "rim": "ellipsoid", "rotor": "held", "dt": 1e-3,
                            "solref": "0.002,1"})]
    for dt in (5e-4, 2.5e-4):
        out += [("paper_robot", {"integrator": i, "rim": "ellipsoid", "rotor": "held", "dt": dt})
                for i in ("implicit", "implicitfast", "Euler")]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("flavour", choices=("mujoco", "mujoco_warp", "mjx"))
    ap.add_argument("--duration", type=float, default=None, help="paper_robot horizon (s); default 3 (mujoco, mjx), 0.5 (warp)")
    ap.add_argument("--upright-duration", type=float, default=None, help="the upright probe's horizon (s)")
    ap.add_argument("--dts", default=None, help="comma-separated dt list (s); default 0.001,0.002")
    ap.add_argument("--precisions", default="float64,float32", help="mjx only")
    ap.add_argument("--only", default=None, help="mjx: 'core' = the priority subset built in main() (one compile per row)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--no-free-flight", action="store_true")
    ap.add_argument("--no-grid", action="store_true", help="no grid rows: only the probes")
    ap.add_argument("--rotors", default="free,held", help="the rotor modes of the grid")
    ap.add_argument("--rims", default="ellipsoid,cylinder", help="the rims of the grid")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an extra engine setting on every row (e.g. carrier_inertia=1e-6)")
    ap.add_argument("--no-upright", action="store_true")
    ap.add_argument("--minimal-probe", type=float, default=0.0, metavar="SECONDS",
                    help="also run the contact-free #3553 probe (minimal_probe) for this long")
    ap.add_argument("--controls", action="store_true", help="mujoco: only the control rows (controls())")
    a = ap.parse_args(argv)
    import mujoco

    from gyrowheel.provenance import provenance

    mujoco.set_mju_user_warning(lambda msg: print(f"MuJoCo warning: {str(msg).strip()}", flush=True))
    _instrument()
    fl = a.flavour
    duration = a.duration or (0.5 if fl == "mujoco_warp" else 3.0)
    up_dur = a.upright_duration or (0.5 if fl == "mujoco_warp" else duration)
    dts = [float(x) for x in (a.dts or "0.001,0.002").split(",")]
    precisions = a.precisions.split(",") if fl == "mjx" else [None]
    pkgs = {"mujoco": ("mujoco",), "mujoco_warp": ("mujoco", "mujoco-warp", "warp-lang"),
            "mjx": ("mujoco", "mujoco-mjx", "jax", "jaxlib")}[fl]
    out = Path(a.out or RESULTS / f"mujoco_gyro_{fl}.json")
    res = {"flavour": fl, "provenance": provenance(pkgs), "machine": {"platform": platform.platform(),
           "processor": platform.processor(), "cpus": os.cpu_count(), "python": sys.version.split()[0]},
           "scenario": "paper_robot", "horizon_s": duration, "upright_horizon_s": up_dur, "dts": dts,
           "sample_s": SAMPLE, "reference": "kane DOP853 rtol = atol = 1e-12",
           "load_before": os.getloadavg(), "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "rows": []}
    if fl == "mujoco_warp":
        from gyrowheel import engines
        engines.simulate("mujoco_warp", _scenario("paper_robot"), {"device": "cpu"}, duration=0.002)  # kernels
    if fl == "mjx" and a.only == "core":
        # a compile per model x integrator x precision x dt: the rows that answer the findings first
        plan = []
        for prec in precisions:
            for rotor in ("free", "held"):
                for integ in ("implicitfast", "RK4", "Euler"):
                    plan.append(("paper_robot", {"integrator": integ, "rim": "ellipsoid", "rotor": rotor,
                                                 "dt": 1e-3, "precision": prec}))
            plan += [("paper_robot", {"integrator": i, "rim": "cylinder", "rotor": "held", "dt": 1e-3,
                                      "precision": prec}) for i in ("RK4", "implicitfast")]
            plan += [("paper_robot", {"integrator": "implicitfast", "rim": "ellipsoid", "rotor": r, "dt": 2e-3,
                                      "precision": prec}) for r in ("free", "held")]
        plan += upright(fl, precisions[:1])
    else:
        plan = grid(fl, precisions, dts, rims=tuple(a.rims.split(",")), rotors=tuple(a.rotors.split(","))) + (
            [] if a.no_upright else upright(fl, precisions))
    if a.minimal_probe:
        print("minimal probe (mujoco #3553: free body, + fixed child, + rotor on a hinge)", flush=True)
        res["minimal_probe"] = [r for p in (precisions if fl == "mjx" else [None])
                                for r in minimal_probe(fl, a.minimal_probe, precision=p or "float64")]
        out.write_text(json.dumps(res, indent=1))
    if a.no_grid:
        plan = []
    if a.controls:
        plan = controls()
    extra = {k: float(v) if v.replace(".", "").replace("e-", "").replace("e", "").isdigit() else v
             for k, v in (x.split("=", 1) for x in a.set)}
    plan = [(p, {**st, **extra}) for p, st in plan]
    res["extra_settings"] = extra
    print(f"{fl}: {len(plan)} rows, paper_robot {duration:g} s, upright {up_dur:g} s", flush=True)
    if fl == "mujoco":
        if not a.no_free_flight:
            print("free-flight probe (hinge chain, no contact, no gravity, no actuation)", flush=True)
            res["free_flight"] = free_flight()
            out.write_text(json.dumps(res, indent=1))
    if fl == "mujoco_warp" and not a.no_free_flight:
        print("free-flight probe on Warp (hinge chain, no contact, no gravity, no actuation)", flush=True)
        res["free_flight"] = free_flight_warp()
        out.write_text(json.dumps(res, indent=1))
    for probe, st in plan:
        r = one(fl, probe, duration if probe == "paper_robot" else up_dur, st)
        res["rows"].append(r)
        show(r)
        res["load_after"] = os.getloadavg()
        res["finished_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        out.write_text(json.dumps(res, indent=1, default=float))
    print(out)


if __name__ == "__main__":
    main()
