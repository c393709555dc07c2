"""The Exudyn bicycle (model ``whipple``): masses and mass matrix, the state mapping, Exudyn's frames
against the model's geometry and kinematics, agreement with the Kane reference and its order, the
weave and capsize boundaries, inputs, events, chunking, guards.

The shared contract test (tests/test_engine_contract.py) covers the declaration, the mapping round
trip of every built-in scenario and the body read-back at the benchmark's and uneven parameters.

Tolerances cite the study in docs/engines/exudyn.md, section "The bicycle" (its numbers come from
``python tests/test_engine_exudyn_whipple.py``, the ``study`` at the bottom): the errors are the
trapezoidal rule's own, deterministic and O(h^2), so each bound is the measurement at the same
step and horizon times the headroom stated beside it (1.5x on O(h^2) errors: a 50 % change in a
new Exudyn version is worth knowing; 10x or more on rounding-level numbers). Most runs use
dt = 1e-2, the step the study picks for the bicycle (the issue's 1e-4 rad goal, met twice over).
"""

import dataclasses
import math
import sys

import numpy as np
import pytest

from conftest import require_engine
from whipple_helpers import Linearised
from whipple_helpers import custom as _custom
from whipple_helpers import line as _line

from gyrowheel import engines, runloop, scenarios
from gyrowheel.contract import EngineError
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.models.whipple import linear
from gyrowheel.models.whipple.bodies import by_name
from gyrowheel.models.whipple.dynamics import energy, pitch
from gyrowheel.models.whipple.packed import pack

# every mass, inertia and length off its benchmark value (the steer axis tilt and trail too, so
# that the steer joint's frame and the front frame's turned inertia are tested off the benchmark)
UNEVEN = dict(w=1.1, c=0.1, lam=0.4, rR=0.32, rF=0.33, mR=2.5, IRxx=0.08, IRyy=0.15, xB=0.35, zB=-0.95, mB=70.0,
              IBxx=8.0, IByy=10.0, IBzz=2.5, IBxz=-2.0, xH=0.95, zH=-0.72, mH=5.0, IHxx=0.06, IHyy=0.07,
              IHzz=0.01, IHxz=-0.005, mF=3.5, IFxx=0.09, IFyy=0.17)
ROOTS = ("contact", "centre")

# the engine's monodromy over T = 0.5 s from +-1e-4 perturbations (whipple_helpers.monodromy; for a
# fixed-step engine its discrete dynamics' eigenvalues, the trapezoidal rule included)
_LIN = Linearised("exudyn", T=0.5, eps=1e-4)
monodromy, weave_real_part, capsize_root = _LIN.monodromy, _LIN.weave_real_part, _LIN.capsize_root


@pytest.fixture(scope="module")
def ex():
    return require_engine("exudyn")


def _scenario(name="whipple_benchmark", uneven=False):
    sc = scenarios.load(name)
    return dataclasses.replace(sc, params=sc.params.replace(**UNEVEN)) if uneven else sc



def _errors(tr, ref):
    n = len(tr.t)
    assert np.allclose(tr.t, ref.t[:n], rtol=0, atol=1e-12)
    out = {k: float(np.max(np.abs(tr[k] - ref[k][:n]))) for k in ("roll", "steer", "yaw")}
    out["path"] = float(np.max(np.hypot(tr["x"] - ref["x"][:n], tr["y"] - ref["y"][:n])))
    return out


def _states(sc):
    """The mapping's round-trip states (the initial one and two asymmetric ones) as rows."""
    q, u = sc.spec.schema.roundtrip_states(sc)
    return [np.concatenate([qi, ui]) for qi, ui in zip(q, u)]


# --- the model: masses, mass matrix, frames ---------------------------------------------------------
@pytest.mark.parametrize("uneven", [False, True])
def test_masses_and_centres_read_back(ex, uneven):
    """Each body link holds its body's mass exactly and its central inertia (turned back from the
    link's axes) and mass centre (placed at the reference configuration by Exudyn's own forward
    kinematics) to rounding; the four other links are massless."""
    from gyrowheel.engines.exudyn.whipple.bodies import read_bodies
    from gyrowheel.engines.exudyn.whipple.build import LINK_BODY
    from gyrowheel.engines.exudyn.whipple.mapping import coordinates_from_row

    sc = _scenario(uneven=uneven)
    table = by_name(sc.params)
    for root in ROOTS:
        st = ex.make(sc, {"root": root})
        masses, _, coms = st.model.held()
        assert masses.sum() == pytest.approx(sum(b.mass for b in table.values()), rel=1e-15)
        for part in read_bodies(st):
            if not part.carries:
                assert part.mass == 0.0 and not np.any(part.inertia)
                continue
            b = table[part.carries[0]]
            assert part.mass == b.mass
            np.testing.assert_allclose(part.inertia, b.inertia, rtol=0, atol=1e-16)  # rounding of Ry(lam) twice
        c, cd = coordinates_from_row(st.lay, np.zeros(11), sc.params)  # the reference configuration
        for link, body in LINK_BODY.items():
            R, o, _, _ = st.model.link_pose(c, cd, link)
            np.testing.assert_allclose(o + R @ coms[st.model.link(link)], table[body].centre, rtol=0, atol=1e-15)


def _mass_matrix_from_table(lay, c, params):
    """sum_b m_b Jv^T Jv + Jw^T R I R^T Jw from the body table and the tree's forward kinematics
    (mapping.tree_kinematics, which test_exudyn_frames_are_the_models checks against Exudyn):
    each column of the Jacobians is the kinematics at a unit rate of one tree coordinate."""
    from gyrowheel.engines.exudyn.whipple.mapping import tree_kinematics

    from gyrowheel.models.whipple.geometry import bodies as places

    table = by_name(params)
    ref = places(np.zeros(8), params)  # the reference configuration
    ref_c = {"R": ref["C_R"], "B": ref["C_R"], "H": ref["C_F"], "F": ref["C_F"]}  # each body's anchor point
    n = lay.n
    M = np.zeros((n, n))
    kin = [tree_kinematics(lay, c, np.eye(n)[k], params) for k in range(n)]
    keys = {"R": ("R_B", "v_CR", "w_R"), "B": ("R_B", "v_CR", "w_B"), "H": ("R_H", "v_CF", "w_H"),
            "F": ("R_H", "v_CF", "w_F")}  # (the body's axes, its anchor's velocity, its angular velocity)
    for name, (R_key, v_key, w_key) in keys.items():
        b = table[name]
        R = kin[0][R_key]
        arm = R @ (np.array(b.centre) - ref_c[name])  # anchor -> mass centre, turned with the body
        Jv = np.column_stack([k[v_key] + np.cross(k[w_key], arm) for k in kin])
        Jw = np.column_stack([k[w_key] for k in kin])
        M += b.mass * Jv.T @ Jv + Jw.T @ (R @ np.array(b.inertia) @ R.T) @ Jw
    return M


@pytest.mark.parametrize("root", ROOTS)
def test_mass_matrix(ex, root):
    """Exudyn's assembled mass matrix at asymmetric states equals the one built from the body table
    (measured 4.5e-16 of its largest entry; bound 1e-13), and 1/2 cdot^T M cdot at the model's own
    rates is the Kane derivation's kinetic energy (dynamics.energy; measured 1e-15 relative, bound
    1e-14)."""
    from gyrowheel.engines.exudyn.whipple.mapping import coordinates_from_row

    sc = _scenario(uneven=True)
    st = ex.make(sc, {"root": root})
    p = pack(sc.params)
    rng = np.random.default_rng(3)
    rows = _states(sc) + [np.r_[rng.uniform(-1, 1, 3) * (2.0, 2.0, 3.0), rng.uniform(-0.4, 0.4, 1), 0.0,
                                rng.uniform(-0.5, 0.5, 1), rng.uniform(-5, 5, 2), rng.uniform(-1, 1, 3) * (1, 15, 2)]
                          for _ in range(2)]
    for row in rows:
        row = row.copy()
        row[4] = pitch(row[3], row[5], 0.0, p)
        c, cd = coordinates_from_row(st.lay, row, sc.params, p)
        Mx = st.mass_matrix(c)
        M = _mass_matrix_from_table(st.lay, c, sc.params)
        np.testing.assert_allclose(Mx, M, rtol=0, atol=1e-13 * np.abs(M).max())
        T = energy(row, p)[0]
        assert 0.5 * cd @ Mx @ cd == pytest.approx(T, rel=1e-14)


@pytest.mark.parametrize("root", ROOTS)
def test_exudyn_frames_are_the_models(ex, root):
    """Exudyn's link rotations, origins, velocities and angular velocities at the round-trip states
    (yaw, roll, steer of both signs, the wheels turned) equal the model's geometry and kinematics
    (measured 3e-15), and so does the mapping's own forward kinematics of the tree; the row read
    back from Exudyn's poses is the row (unwrapped wheel angles); both wheels' contact material
    points are at rest and on the ground there (rounding)."""
    from gyrowheel.engines.exudyn.whipple import mapping as M

    for uneven in (False, True):
        sc = _scenario(uneven=uneven)
        par, p = sc.params, pack(sc.params)
        st = ex.make(sc, {"root": root})
        for row in _states(sc):
            c, cd = M.coordinates_from_row(st.lay, row, par, p)
            got = st.model.poses(c, cd)
            want = M.poses_from_row(row, par, p)
            kin = M.tree_kinematics(st.lay, c, cd, par)
            for k in want:
                np.testing.assert_allclose(got[k], want[k], rtol=0, atol=1e-13, err_msg=k)
                np.testing.assert_allclose(kin[k], got[k], rtol=0, atol=1e-13, err_msg=k)
            np.testing.assert_allclose(M.row_from_poses(got, par, near=(row[6] + 2.0, row[7] - 2.0)), row,
                                       rtol=0, atol=1e-13)
            for w, r in (("R", par.rR), ("F", par.rF)):
                ck = M.contact_points(got[f"R_{w}"], got[f"C_{w}"], got[f"v_C{w}"], got[f"w_{w}"], r)
                assert np.linalg.norm(ck["vP"]) < 1e-13 and abs(ck["penetration"]) < 1e-14


def test_mapping_round_trip(ex):
    """Every built-in scenario's state -> tree -> state (both roots, and through the bodies' poses)
    to rounding (measured 1.8e-15; the contract's bound 1e-12), and a run starts on the scenario's
    own initial row."""
    from gyrowheel.engines.exudyn.whipple.mapping import roundtrip_error

    for name in scenarios.builtin_names("whipple"):
        sc = scenarios.load(name)
        assert roundtrip_error(sc) < 1e-13, name
        for root in ROOTS:
            seg = ex.make(sc, {"root": root}).start()
            np.testing.assert_allclose(seg.x[0], sc.spec.initial_row(sc), rtol=0, atol=1e-15)
            assert seg.extra["constraint_residual"][0] < 1e-13


# --- agreement with the reference --------------------------------------------------------------
# docs/engines/exudyn.md#the-bicycle, table "Convergence" (whipple_benchmark, 5 s): (dt, measured
# roll, steer, path); bounds 1.5x. The goal is 1e-4 rad for roll and steer.
BENCHMARK = {1e-2: (3.87e-5, 5.06e-5, 6.23e-5), 1e-3: (3.86e-7, 5.06e-7, 6.23e-7)}


@pytest.mark.parametrize("dt", list(BENCHMARK))
def test_benchmark(ex, reference, dt):
    """whipple_benchmark (5 m/s, roll-rate kick 0.5 rad/s) over 5 s: roll, steer and the rear
    contact's path within 1.5x the study's errors (and the issue's 1e-4 rad); the weave really
    decays (its roll-rate swing in the last second under a tenth of the first second's: e^-0.8 per
    second, measured 0.05); the rolling constraints hold (measured 4e-9 m/s; bound 1e-7) and
    Exudyn's own T + V follows the model's energy of its rows (measured 1.2e-6 J at 1e-3, 1.4e-2 J
    at 1e-2 where the samples between steps are interpolated: bound 3x)."""
    roll, steer, path = BENCHMARK[dt]
    sc = scenarios.load("whipple_benchmark")
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate("exudyn", sc, {"dt": dt}, duration=5.0)
    assert tr.stop.reason == "end"
    e = _errors(tr, ref)
    assert e["roll"] < 1.5 * roll and e["steer"] < 1.5 * steer and e["path"] < 1.5 * path, e
    assert e["roll"] < 1e-4 and e["steer"] < 1e-4
    w = tr["roll_rate"]
    first, last = np.ptp(w[tr.t <= 1.0]), np.ptp(w[tr.t >= 4.0])
    assert last < 0.1 * first, (first, last)
    assert np.max(tr["constraint_residual"]) < 1e-7
    assert np.max(np.abs(tr["engine_energy"] - tr["energy"])) < 3 * (1.4e-2 if dt > 1e-3 else 1.2e-6)


def test_second_order(ex, reference):
    """Halving the step quarters the error: fitted order 2.00 for roll, steer and path between
    dt = 1e-2 and 5e-3 (the study: 2.00 from 2e-2 down to 5e-4); bound 2 +- 0.05."""
    ref = reference("whipple_benchmark", 5.0)
    sc = scenarios.load("whipple_benchmark")
    e1, e2 = (_errors(engines.simulate("exudyn", sc, {"dt": dt}, duration=5.0), ref) for dt in (1e-2, 5e-3))
    for k in ("roll", "steer", "path"):
        assert abs(math.log2(e1[k] / e2[k]) - 2.0) < 0.05, (k, e1[k], e2[k])


def test_weave_grows(ex, reference):
    """whipple_weave (4 m/s, below the weave speed): the roll oscillation grows as the reference's
    (linear growth rate 0.41 1/s: the last two seconds' roll swing is 9.1x the first two's in
    both; bound 5x) and the errors stay within 1.5x the study's (10 s at 1e-2: roll 3.9e-4, steer 4.6e-4)."""
    sc = scenarios.load("whipple_weave")
    ref = reference("whipple_weave", 10.0)
    tr = engines.simulate("exudyn", sc, {"dt": 1e-2})
    assert tr.stop.reason == "end"
    for run in (tr, ref):
        first, last = np.ptp(run["roll"][run.t <= 2.0]), np.ptp(run["roll"][run.t >= 8.0])
        assert last > 5.0 * first, (first, last)
    e = _errors(tr, ref)
    assert e["roll"] < 1.5 * 3.9e-4 and e["steer"] < 1.5 * 4.6e-4, e



def test_weave_and_capsize_speeds(ex):
    """The engine's own linearisation (monodromy at dt = 1e-2): the weave changes stability and the
    capsize root changes sign within 1e-3 m/s of the reference's speeds (the issue's goal; the study
    finds both within 3.4e-5 m/s at the default Newton tolerance, 1e-8 with 1e-14), and the weave
    eigenvalue at 5 m/s is the trapezoidal rule's image (2/h) atanh(h lam / 2) of the reference's
    (at the Newton tolerance 1e-12: measured 4.1e-7, bound 4e-6; the default 1e-10 leaves 8.5e-5
    of Newton noise in the differences)."""
    st = {"dt": 1e-2}
    vw, vc = linear.weave_speed(), linear.capsize_speed()
    assert weave_real_part(vw - 1e-3, st) > 0.0 > weave_real_part(vw + 1e-3, st)
    assert capsize_root(vc - 1e-3, st) < 0.0 < capsize_root(vc + 1e-3, st)
    lam = monodromy(5.0, {**st, "newton_rtol": 1e-12, "newton_atol": 1e-12})
    h = 1e-2
    want = [(2.0 / h) * np.arctanh(h * z / 2.0) for z in linear.eigenvalues(5.0)]
    weave = lambda zs: [z for z in zs if z.imag > 1e-6][0]  # noqa: E731
    assert abs(weave(lam) - weave(want)) < 4e-6, (weave(lam), weave(want))


# --- inputs, events, stepping ------------------------------------------------------------------
# 3 s at dt = 1e-2 from the benchmark's kick; (measured roll, steer error) against the reference
# with the same torques; bounds 1.5x. Each torque changes the motion by far more (x > 100).
INPUTS = {"T_phi": (2.0, 3.69e-5, 4.85e-5), "T_delta": (0.5, 5.36e-5, 6.74e-5), "T_theta": (-3.0, 3.56e-5, 4.75e-5)}


@pytest.mark.parametrize("name", list(INPUTS))
def test_inputs(ex, name):
    """Each input torque, applied as the tree's joint force on its own joint, moves the bicycle as
    the reference's (roll and steer within 1.5x the study's O(h^2) errors), and what it changes
    (against the run without it) is at least 100x that error: a wrong sign or axis would show."""
    value, roll, steer = INPUTS[name]
    sc = _custom(3.0, v=5.0, roll_rate=0.5, **{name: value})
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("exudyn", sc, {"dt": 1e-2})
    e = _errors(tr, ref)
    assert e["roll"] < 1.5 * roll and e["steer"] < 1.5 * steer, e
    free = engines.simulate("kane", _custom(3.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
    assert moved > 100 * max(e["roll"], e["steer"])


class _Replay:
    rate_hz = 20.0

    def __init__(self, values):
        self.values = values

    def __call__(self, t, x):
        return self.values


def test_held_inputs_replay_the_open_loop_run(ex):
    """set_inputs (a controller's zero-order hold) sets the joint forces: a controller replaying
    constant torques gives the open-loop run with those torques bit for bit."""
    torques = (1.0, -0.3, 2.0)
    open_loop = engines.simulate("exudyn", _custom(1.0, v=5.0, roll_rate=0.5, T_phi=1.0, T_delta=-0.3, T_theta=2.0),
                                 {"dt": 1e-2})
    closed = engines.simulate("exudyn", _custom(1.0, v=5.0, roll_rate=0.5), {"dt": 1e-2}, controller=_Replay(torques))
    np.testing.assert_array_equal(closed.q, open_loop.q)
    np.testing.assert_array_equal(closed.u, open_loop.u)
    free = engines.simulate("exudyn", _custom(1.0, v=5.0, roll_rate=0.5), {"dt": 1e-2})
    assert np.max(np.abs(free["steer"] - closed["steer"])) > 1e-3


# (scenario initial state, event, measured |stop time - the reference's| at dt = 1e-3); bound 3x
EVENTS = [({"v": 0.0, "roll_rate": 0.3}, "fall", 4.7e-7), ({"v": 2.0, "roll_rate": 0.5}, "domain", 1.1e-5)]


@pytest.mark.parametrize("initial,reason,measured", EVENTS, ids=[e[1] for e in EVENTS])
def test_events_stop_the_run_as_the_reference(ex, initial, reason, measured):
    """The model's events (the fall at 60 deg of roll; the domain's end at 90 deg of steer) stop the
    run with the model's own message where the run loop locates them on the engine's dense output:
    the stop row on the limit, the stop time within 3x the study's O(h^2) difference."""
    sc = _custom(3.0, **initial)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("exudyn", sc, {"dt": 1e-3})
    assert ref.stop.reason == tr.stop.reason == reason
    ev = next(e for e in sc.spec.events if e.reason == reason)
    assert tr.stop.message == ev.message(math.degrees(ev.limit(sc)), tr.stop.t)
    assert abs(tr.stop.t - ref.stop.t) < 3 * measured
    assert abs(abs(tr[ev.column][-1]) - ev.limit(sc)) < 1e-9


def test_chunks_and_diagnostics_do_not_change_the_numbers(ex):
    """SolveSteps chunk by chunk gives one long solve's states to the last bit, whatever the chunk,
    and so does a run without the diagnostics sensors; the residual from the coordinates (no
    diagnostics) is as small as Exudyn's (both rounding level: bound 1e-8 m/s)."""
    sc = scenarios.load("whipple_benchmark").with_duration(1.0)
    runs = [engines.simulate("exudyn", sc, {"dt": 1e-2, **s})
            for s in ({"chunk": 0.25}, {"chunk": 0.07}, {"chunk": 10.0}, {"diagnostics": False})]
    for tr in runs[1:]:
        np.testing.assert_array_equal(tr.q, runs[0].q)
        np.testing.assert_array_equal(tr.u, runs[0].u)
        assert tr.meta["stats"]["newton_iterations"] == runs[0].meta["stats"]["newton_iterations"]
    assert np.max(runs[-1]["constraint_residual"]) < 1e-8 and np.max(runs[0]["constraint_residual"]) < 1e-8
    assert "engine_energy" not in runs[-1].extra


def test_a_solver_that_ignores_the_rolling_joints_is_caught(ex, monkeypatch):
    """Exudyn's explicit solver with constraints not eliminated ignores both rolling joints; the
    run's constraint check stops it with reason 'error' (with and without the diagnostics)."""
    sc = scenarios.load("whipple_benchmark").with_duration(0.1)
    exu = ex.make(sc).exu

    def explicit(ss):
        ss.timeIntegration.solverType = exu.DynamicSolverType.RK44
        ss.timeIntegration.explicit.eliminateConstraints = False
        return exu.MainSolverExplicit()

    for diagnostics in (True, False):
        sim = ex.make(sc, {"diagnostics": diagnostics})
        monkeypatch.setattr(sim, "_solver", explicit)
        res = runloop.run(sim, sc, engines.sample_times(0.1, 1e-3))
        assert res.stop.reason == "error" and "rolling constraints" in res.stop.message


def test_explicit_integrators_and_other_knobs(ex):
    sc = scenarios.load("whipple_benchmark")
    with pytest.raises(EngineError, match="explicit.*rolling joint"):
        ex.make(sc, {"integrator": "rk44"})
    from gyrowheel.contract import SettingsError

    with pytest.raises(SettingsError, match="root"):
        ex.make(sc, {"root": "saddle"})
    with pytest.raises(SettingsError, match="unknown setting 'rotor'"):  # the robot's build knob
        ex.make(sc, {"rotor": "free"})
    assert ex.make(sc).settings["root"] == "contact"
    assert ex.make(scenarios.load("paper_disk")).settings["root"] == "centre"  # the robot's default stays


def test_silent(ex, capfd):
    """No console output from building, running, stopping at an event or refusing."""
    engines.simulate("exudyn", scenarios.load("whipple_benchmark"), {"dt": 1e-2}, duration=0.2)
    engines.simulate("exudyn", _custom(2.0, v=0.0, roll_rate=0.3), {"dt": 1e-2})
    with pytest.raises(EngineError):
        ex.make(scenarios.load("whipple_benchmark"), {"integrator": "dopri5"})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_cli_compare(ex, tmp_path):
    from gyrowheel.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "whipple_benchmark", "--engines", "kane,exudyn", "--duration", "0.5",
                 "--dt", "0.01", "--repeats", "1", "--out", str(out), "--quiet"]) == 0
    text = (out / "compare.md").read_text()
    assert "exudyn" in text and "kane" in text


# --- the study behind the numbers (docs/engines/exudyn.md#the-bicycle) ------------------------------
def _fit_weave(t, roll, v, t0=1.0):
    """(sigma, omega, capsize root, rms) of A e^(sigma t) cos(omega t + phase) + B e^(lam t) fitted to
    the roll signal for t >= t0 (the castering mode, -14 1/s, gone by then)."""
    from scipy.optimize import curve_fit

    def f(t, A, s, w, ph, B, lam):
        return A * np.exp(s * t) * np.cos(w * t + ph) + B * np.exp(lam * t)

    ev = linear.eigenvalues(v)
    pair = ev[ev.imag > 1e-9][0]
    real = ev[np.abs(ev.imag) <= 1e-9].real
    k = t >= t0
    best = None
    for ph in np.linspace(-math.pi, math.pi, 8, endpoint=False):
        try:
            p, _ = curve_fit(f, t[k], roll[k], p0=[np.ptp(roll[k]), pair.real, pair.imag, ph, 0.0, real.max()],
                             maxfev=20000)
        except RuntimeError:
            continue
        r = float(np.sqrt(np.mean((f(t[k], *p) - roll[k]) ** 2)))
        if best is None or r < best[3]:
            best = (p[1], p[2], p[5], r)
    return best



def _run(sc, settings, repeats=1):
    """(trajectory, the least wall time per simulated second over the repeats)."""
    best = math.inf
    for _ in range(repeats):
        tr = engines.simulate("exudyn", sc, settings)
        best = min(best, tr.meta["timing"]["run_s"] / tr.t[-1])
    return tr, best


def _pen(tr):
    return f"{np.max(np.abs(tr['penetration'])):.2g}" if "penetration" in tr.extra else "-"


def study_convergence():
    """whipple_benchmark over 5 s: errors, residual, height drift, energy drift, Newton, wall; fitted orders."""
    sc = scenarios.load("whipple_benchmark").with_duration(5.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    print("dt | roll | steer | yaw | path | speeds | residual | penetration | energy drift J | Newton/step | "
          "wall/sim s")
    rows = []
    for dt in (2e-2, 1e-2, 5e-3, 2.5e-3, 1e-3, 5e-4, 2.5e-4):
        tr, w = _run(sc, {"dt": dt})
        e = _errors(tr, ref)
        e["speeds"] = max(float(np.max(np.abs(tr[k] - ref[k]))) for k in sc.spec.speeds)
        rows.append((dt, e))
        _line(f"{dt:g}", *(f"{e[k]:.3g}" for k in ("roll", "steer", "yaw", "path", "speeds")),
              f"{np.max(tr['constraint_residual']):.2g}", _pen(tr),
              f"{np.max(np.abs(tr['energy'] - tr['energy'][0])):.2g}", f"{tr.meta['stats']['newton_per_step']:.2f}",
              f"{w:.3f}")
    h = np.log([r[0] for r in rows])
    for k in ("roll", "steer", "yaw", "path", "speeds"):
        print(f"fitted order {k}: {np.polyfit(h, np.log([r[1][k] for r in rows]), 1)[0]:.3f}")


def study_newton():
    """Roots, Newton and integrator variants on whipple_benchmark, 5 s (wall: least of 3)."""
    sc = scenarios.load("whipple_benchmark").with_duration(5.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    print("settings | roll | steer | path | residual | penetration | Newton/step | Jacobians | wall/sim s")
    for s in ({"dt": 1e-3}, {"dt": 1e-3, "root": "centre"}, {"dt": 1e-2}, {"dt": 1e-2, "root": "centre"},
              {"dt": 1e-3, "newton_jacobian": "kept"}, {"dt": 1e-3, "modified_newton": False},
              {"dt": 1e-3, "newton_rtol": 1e-8, "newton_atol": 1e-8},
              {"dt": 1e-3, "newton_rtol": 1e-12, "newton_atol": 1e-12}, {"dt": 1e-3, "diagnostics": False},
              {"dt": 1e-3, "integrator": "generalized_alpha", "spectral_radius": 1.0},
              {"dt": 1e-3, "integrator": "generalized_alpha"}):
        tr, w = _run(sc, s, repeats=3)
        e = _errors(tr, ref)
        st = tr.meta["stats"]
        _line(s, *(f"{e[k]:.3g}" for k in ("roll", "steer", "path")), f"{np.max(tr['constraint_residual']):.2g}",
              _pen(tr), f"{st['newton_per_step']:.2f}", st["jacobians"], f"{w:.3f}")


def study_scenarios():
    """Every built-in bicycle scenario over its 10 s at dt = 1e-2 and 1e-3."""
    print("scenario | dt | roll | steer | yaw | path | energy drift (rel) | residual | wall/sim s")
    for name in scenarios.builtin_names("whipple"):
        sc = scenarios.load(name)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        for dt in (1e-2, 1e-3):
            tr, w = _run(sc, {"dt": dt})
            e = _errors(tr, ref)
            _line(name, f"{dt:g}", *(f"{e[k]:.3g}" for k in ("roll", "steer", "yaw", "path")),
                  f"{np.max(np.abs(tr['energy'] - tr['energy'][0])) / abs(tr['energy'][0]):.2g}",
                  f"{np.max(tr['constraint_residual']):.2g}", f"{w:.3f}")


def study_weave():
    """The weave's decay rate and frequency (and the capsize root) fitted to the roll signal, in the
    reference's run and the engine's: the benchmark's kick and a small one."""
    print(f"eigenvalues at 5 m/s: {linear.eigenvalues(5.0)}")
    print("run | engine | sigma | omega | capsize root | rms")
    for label, sc in (("benchmark", scenarios.load("whipple_benchmark").with_duration(5.0)),
                      ("kick 0.005 rad/s", _custom(5.0, v=5.0, roll_rate=0.005))):
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        _line(label, "kane", *(f"{x:.7g}" for x in _fit_weave(ref.t, ref["roll"], 5.0)))
        for dt in (1e-2, 5e-3, 1e-3):
            tr, _ = _run(sc, {"dt": dt})
            _line(label, f"exudyn {dt:g}", *(f"{x:.7g}" for x in _fit_weave(tr.t, tr["roll"], 5.0)))


def study_linear():
    """The engine's own linearisation (monodromy): eigenvalues at 5 m/s against the trapezoidal
    image of the reference's, and the weave and capsize speeds (brentq on the engine's)."""
    import time

    from scipy.optimize import brentq

    vw0, vc0 = linear.weave_speed(), linear.capsize_speed()

    def speeds(s, engine="exudyn"):
        vw = brentq(lambda v: weave_real_part(v, s, engine=engine), vw0 - 0.05, vw0 + 0.05, xtol=1e-11)
        vc = brentq(lambda v: capsize_root(v, s, engine=engine), vc0 - 0.05, vc0 + 0.05, xtol=1e-11)
        return vw, vc

    print("settings | eigenvalues at 5 m/s | trapezoidal image of the reference's | weave | error | capsize | error")
    for s in ({"dt": 1e-2}, {"dt": 1e-3}, {"dt": 1e-2, "newton_rtol": 1e-12, "newton_atol": 1e-12},
              {"dt": 1e-2, "newton_rtol": 1e-14, "newton_atol": 1e-14},
              {"dt": 1e-3, "newton_rtol": 1e-14, "newton_atol": 1e-14}):
        t0 = time.perf_counter()
        lam = monodromy(5.0, s)
        vw, vc = speeds(s)
        h = s["dt"]
        trap = [(2.0 / h) * np.arctanh(h * z / 2.0) for z in linear.eigenvalues(5.0)]
        _line(s, np.round(np.sort_complex(lam), 8), np.round(np.sort_complex(trap), 8), f"{vw:.10f}",
              f"{vw - vw0:.2g}", f"{vc:.10f}", f"{vc - vc0:.2g}", f"{time.perf_counter() - t0:.0f} s")
    vw, vc = speeds({"rtol": 1e-12, "atol": 1e-12}, engine="kane")
    _line("kane rtol 1e-12 (the procedure's own error)", f"{vw - vw0:.2g}", f"{vc - vc0:.2g}")


def study_timing():
    """Wall time per simulated second, the least of 5 interleaved repeats of 3 s (the robot's
    paper_robot as the same session's baseline)."""
    cases = [("whipple_benchmark", {"dt": 1e-2}), ("whipple_benchmark", {"dt": 5e-3}),
             ("whipple_benchmark", {"dt": 1e-3}), ("whipple_benchmark", {"dt": 1e-3, "diagnostics": False}),
             ("whipple_benchmark", {"dt": 1e-3, "newton_jacobian": "kept"}),
             ("whipple_benchmark", {"dt": 1e-3, "root": "centre"}), ("whipple_large", {"dt": 1e-3}),
             ("paper_robot", {"dt": 1e-3})]
    best = [math.inf] * len(cases)
    for _ in range(5):
        for i, (name, s) in enumerate(cases):
            tr = engines.simulate("exudyn", scenarios.load(name), s, duration=3.0)
            best[i] = min(best[i], tr.meta["timing"]["run_s"] / 3.0)
    for (name, s), b in zip(cases, best):
        _line(name, s, f"{b:.3f}")


SECTIONS = {"convergence": study_convergence, "newton": study_newton, "scenarios": study_scenarios,
            "weave": study_weave, "linear": study_linear, "timing": study_timing}


if __name__ == "__main__":  # pragma: no cover - python tests/test_engine_exudyn_whipple.py [SECTION ...] (~15 min)
    for name in sys.argv[1:] or SECTIONS:
        print(f"\n## {name}: {SECTIONS[name].__doc__.split(chr(10))[0]}")
        SECTIONS[name]()
