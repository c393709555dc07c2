"""The Pinocchio bicycle (model ``whipple``): the URDF tree's masses and mass matrix, its frames against the
model's geometry and kinematics, the state mapping, the projected equations against the Kane reference's
right-hand side, agreement with the reference's runs, the weave and capsize boundaries, inputs, events,
the other integrators, guards.

The shared contract test (tests/test_engine_contract.py) covers the declaration, the mapping round
trip of every built-in scenario and the body read-back at the benchmark's and uneven parameters;
tests/test_trajectory.py the committed URDF (models/whipple/urdf/bicycle_pinocchio.urdf).

Tolerances cite the study in docs/engines/pinocchio.md, section "The bicycle" (its numbers come
from ``python tests/test_engine_pinocchio_whipple.py``, the ``study`` at the bottom). The engine
integrates with the same DOP853 algorithm as the reference, so its errors are the integrator's
tolerance-level ones (deterministic on one build): each bound is the measurement times 10, and
the issue's goals (1e-8 rad on roll and steer over 5 s, the weave and capsize speeds within
1e-6 m/s) are asserted as well. The weave and capsize speeds use the monodromy fit of
tests/test_engine_exudyn_whipple.py with engine="pinocchio".
"""

import dataclasses
import math
import sys

import numpy as np
import pytest

from conftest import require_engine
from test_engine_exudyn_whipple import UNEVEN, _errors, _fit_weave, _states
from whipple_helpers import Linearised
from whipple_helpers import custom as _custom
from whipple_helpers import line as _line

from gyrowheel import engines, scenarios
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.models.whipple import linear
from gyrowheel.models.whipple.bodies import by_name
from gyrowheel.models.whipple.dynamics import energy, pitch, rhs_py, state_speeds
from gyrowheel.models.whipple.packed import pack

ENGINE = "pinocchio"
# the monodromy as the Exudyn bicycle's (T = 0.5 s, eps = 1e-4)
_LIN = Linearised(ENGINE, T=0.5, eps=1e-4)
monodromy, weave_real_part, capsize_root = _LIN.monodromy, _LIN.weave_real_part, _LIN.capsize_root


@pytest.fixture(scope="module")
def pe():
    return require_engine(ENGINE)


def _scenario(name="whipple_benchmark", uneven=False, **inputs):
    sc = scenarios.load(name)
    if uneven:
        sc = dataclasses.replace(sc, params=sc.params.replace(**UNEVEN))
    if inputs:
        sc = dataclasses.replace(sc, inputs=dataclasses.replace(sc.inputs, **inputs))
    return sc


def _tree(sc):
    """(model, data, Layout) of the scenario's bicycle."""
    from gyrowheel.engines.pinocchio.whipple.build import build_model
    from gyrowheel.engines.pinocchio.whipple.dynamics import Layout

    model, _ = build_model(sc.params)
    return model, model.createData(), Layout(model)


def _random_rows(sc, n, seed):
    """Asymmetric rows on the constraint (the pitch solved): every coordinate and speed nonzero."""
    rng = np.random.default_rng(seed)
    p = pack(sc.params)
    rows = []
    for _ in range(n):
        row = np.r_[rng.uniform(-1, 1, 3) * (2.0, 2.0, 3.0), rng.uniform(-0.4, 0.4), 0.0, rng.uniform(-0.5, 0.5),
                    rng.uniform(-5, 5, 2), rng.uniform(-1, 1, 3) * (1.0, 15.0, 2.0)]
        row[4] = pitch(row[3], row[5], 0.0, p)
        rows.append(row)
    return rows


# --- the model: masses, mass matrix, frames ---------------------------------------------------------
@pytest.mark.parametrize("uneven", [False, True])
def test_masses_and_centres_read_back(pe, uneven):
    """Each body's joint holds its body's mass and central inertia tensor exactly (the link frames are
    the reference configuration's axes: no rotation), and its mass centre, placed by Pinocchio's
    forward kinematics at the reference configuration, is the table's to rounding; the four stages
    (x, y, yaw, roll) are massless."""
    import pinocchio as pin

    from gyrowheel.engines.pinocchio.whipple.bodies import read_bodies
    from gyrowheel.engines.pinocchio.whipple.build import LINK_BODY

    sc = _scenario(uneven=uneven)
    st = pe.make(sc)
    table = by_name(sc.params)
    model = st.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(8))
    parts = read_bodies(st)
    assert sum(p.mass for p in parts) == pytest.approx(sum(b.mass for b in table.values()), rel=1e-15)
    for part in parts:
        if not part.carries:
            assert part.mass == 0.0 and not np.any(part.inertia)
            continue
        b = table[part.carries[0]]
        assert part.mass == b.mass
        np.testing.assert_array_equal(part.inertia, np.array(b.inertia, dtype=float))
    for joint, body in LINK_BODY.items():
        j = model.getJointId(joint)
        centre = data.oMi[j].act(model.inertias[j].lever)
        np.testing.assert_allclose(centre, table[body].centre, rtol=0, atol=1e-15)


def _mass_matrix_from_table(row, params, h=1e-5):
    """sum_b m_b Jv^T Jv + Jw^T R I R^T Jw from the body table and the model's geometry
    (geometry.bodies), each Jacobian column a central difference along one coordinate: the
    angular one vee(dR/dq R^T), the linear one of the body's mass centre."""
    from gyrowheel.models.whipple.geometry import bodies as places

    table = by_name(params)
    ref = places(np.zeros(8), params)
    # each body: (its frame's key, the anchor point's key, the anchor in the reference configuration)
    keys = {"B": ("R_B", "C_R"), "R": ("R_wR", "C_R"), "H": ("R_H", "C_F"), "F": ("R_wF", "C_F")}

    def frames(c):
        b = places(c, params)
        out = {}
        for name, (rk, ck) in keys.items():
            R = b[rk]
            R0 = ref[rk]
            out[name] = (R, b[ck] + R @ R0.T @ (np.array(table[name].centre) - ref[ck]))
        return out

    M = np.zeros((8, 8))
    base = frames(row[:8])
    cols = {name: ([], []) for name in keys}
    for k in range(8):
        e = np.zeros(8)
        e[k] = h
        fp, fm = frames(row[:8] + e), frames(row[:8] - e)
        for name in keys:
            R = base[name][0]
            dR = (fp[name][0] - fm[name][0]) / (2 * h)
            W = dR @ R.T
            cols[name][0].append(np.array([W[2, 1], W[0, 2], W[1, 0]]))
            cols[name][1].append((fp[name][1] - fm[name][1]) / (2 * h))
    for name in keys:
        b = table[name]
        Jw, Jv = np.column_stack(cols[name][0]), np.column_stack(cols[name][1])
        R = base[name][0] @ ref[keys[name][0]].T  # the body turned from the reference configuration
        M += b.mass * Jv.T @ Jv + Jw.T @ (R @ np.array(b.inertia) @ R.T) @ Jw
    return M


def test_mass_matrix(pe):
    """Pinocchio's crba at asymmetric states equals the mass matrix built from the body table and
    the model's geometry (central-difference Jacobians, h = 1e-5: measured 3.3e-11 of its largest
    entry, the differences' own error; bound 1e-9), and 1/2 v^T M v at the model's own rates
    (kinematics.velocities) is the Kane derivation's kinetic energy (dynamics.energy; measured
    1e-15 relative, bound 1e-14)."""
    import pinocchio as pin

    from gyrowheel.engines.pinocchio.whipple.mapping import to_pin

    for uneven in (False, True):
        sc = _scenario(uneven=uneven)
        model, data, lay = _tree(sc)
        p = pack(sc.params)
        for row in _states(sc) + _random_rows(sc, 2, 3):
            q, v = to_pin(lay, row, sc.params, p)
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            Mt = _mass_matrix_from_table(row, sc.params)
            Mc = M[np.ix_(lay.iq, lay.iq)]  # the model's coordinate order
            np.testing.assert_allclose(Mc, Mt, rtol=0, atol=1e-9 * np.abs(Mt).max())
            assert 0.5 * v @ M @ v == pytest.approx(energy(row, p)[0], rel=1e-14)
            assert pin.computeKineticEnergy(model, data, q, v) == pytest.approx(energy(row, p)[0], rel=1e-14)


def test_pinocchio_frames_are_the_models(pe):
    """Pinocchio's joint placements, velocities and angular velocities at the round-trip states and
    random ones (yaw, roll, steer of both signs, the wheels turned) equal the model's geometry and
    kinematics (measured 3.6e-15), the row read back from Pinocchio's poses is the row (unwrapped
    wheel angles), and both wheels' contact material points are at rest and on the ground there
    (rounding)."""
    import pinocchio as pin

    from gyrowheel.engines.pinocchio.whipple import mapping as M

    for uneven in (False, True):
        sc = _scenario(uneven=uneven)
        par, p = sc.params, pack(sc.params)
        model, data, lay = _tree(sc)
        for row in _states(sc) + _random_rows(sc, 3, 7):
            q, v = M.to_pin(lay, row, par, p)
            got = M.poses(pin, model, data, lay, q, v)
            want = M.poses_from_row(row, par, p)
            for k in want:
                np.testing.assert_allclose(got[k], want[k], rtol=0, atol=1e-13, err_msg=k)
            np.testing.assert_allclose(M.row_from_poses(got, par, near=(row[6] + 2.0, row[7] - 2.0)), row,
                                       rtol=0, atol=1e-13)
            for w, r in (("R", par.rR), ("F", par.rF)):
                ck = M.contact_points(got[f"R_{w}"], got[f"C_{w}"], got[f"v_C{w}"], got[f"w_{w}"], r)
                assert np.linalg.norm(ck["vP"]) < 1e-13 and abs(ck["penetration"]) < 1e-14


def test_the_engine_runs_the_generated_urdf(pe):
    """The stepper parses the URDF rendered for the scenario's own parameters (the committed file is
    the benchmark's: tests/test_trajectory.py), with gravity +g along z (down)."""
    from gyrowheel.engines.pinocchio.whipple.build import urdf

    sc = _scenario(uneven=True)
    st = pe.make(sc)
    assert st.urdf == urdf(sc.params) != urdf(_scenario().params)
    np.testing.assert_array_equal(st.model.gravity.linear, [0.0, 0.0, sc.params.g])
    assert [st.model.names[j] for j in range(1, st.model.njoints)] == [
        "x", "y", "yaw", "roll", "pitch", "rear_wheel", "steer", "front_wheel"]  # depth first
    assert st.model.joints[st.model.getJointId("steer")].shortname() == "JointModelRevoluteUnaligned"
    # the committed file (the benchmark's) loads from disk into the model the benchmark's run uses
    import pinocchio as pin
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    disk = pin.buildModelFromUrdf(str(root / "models/whipple/urdf/bicycle_pinocchio.urdf"))
    bench = pe.make(_scenario()).model
    q = np.array([0.3, -0.2, 0.4, 0.15, 0.05, 0.3, -0.5, 0.1])
    np.testing.assert_array_equal(pin.crba(disk, disk.createData(), q), pin.crba(bench, bench.createData(), q))


def test_mapping_round_trip(pe):
    """Every built-in scenario's state -> (q, v) -> state, and through Pinocchio's poses, to rounding
    (measured 3.6e-15; the contract's bound 1e-12); a run starts on the scenario's own initial row,
    its rolling constraints held to rounding."""
    from gyrowheel.engines.pinocchio.whipple.mapping import roundtrip_error

    for name in scenarios.builtin_names("whipple"):
        sc = scenarios.load(name)
        assert roundtrip_error(sc) < 1e-13, name
        seg = pe.make(sc).start()
        np.testing.assert_array_equal(seg.x[0], sc.spec.initial_row(sc))
        assert seg.extra["constraint_residual"][0] < 1e-13 and abs(seg.extra["penetration"][0]) < 1e-14


# --- the equations -------------------------------------------------------------------------------
def test_equations_are_the_references(pe):
    """The golden test: at random states off the solved pitch (the pitch carried 1e-3 rad off), with
    all three torques and at uneven parameters, the engine's right-hand side (Pinocchio's pitch
    solve, rolling rows, projection, crba and rnea) equals the reference's (dynamics.rhs_py, Kane's
    equations) to 1e-12 relative (measured 1.6e-14 of the largest entry); its pitch is the reference's Newton solution
    (1e-15) and its dependent rates the reference's (state_speeds, 1e-13)."""
    for uneven in (False, True):
        sc = _scenario(uneven=uneven, T_phi=0.7, T_delta=-0.3, T_theta=1.1)
        st = pe.make(sc)
        dyn, p = st.dyn, st.p
        for row in _random_rows(sc, 6, 11):
            x = row.copy()
            x[4] += 1e-3  # the carried pitch is only the Newton guess
            f, want = dyn.rhs(0.0, x), rhs_py(0.0, x, p)
            np.testing.assert_allclose(f, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
            assert abs(dyn.pitch(x) - row[4]) < 1e-15
            out = np.empty(7)
            state_speeds(x, p, out)  # (theta_B, u_psi, u_phi, u_theta_B, u_delta, u_theta_R, u_theta_F)
            v = dyn.velocity(x)[dyn.iq]  # the engine's eight rates, in the model's order
            np.testing.assert_allclose(v[2:], out[1:], rtol=0, atol=1e-13)
            # the dependent rates are those that make both contact points' material velocity zero
            A = dyn.constraint_rows(0.0, x)
            assert np.max(np.abs(A @ dyn.velocity(x))) < 1e-13


def test_drift_is_the_time_derivative_of_S_u(pe):
    """a0 = Sdot u: the engine's drift equals the central difference of S(q(t)) u along the motion
    at fixed u (measured 3.7e-10 of its size at h = 1e-5, the difference's own error; bound 1e-8)."""
    sc = _scenario(uneven=True)
    st = pe.make(sc)
    dyn = st.dyn
    for row in _random_rows(sc, 3, 5):
        S, a0 = dyn.S_a0(0.0, row)
        v = S @ row[8:]
        h = 1e-5

        def Su(sign):
            y = row.copy()
            y[:8] += sign * h * v[dyn.iq]  # along the motion
            y[4] = dyn.pitch(y)
            Sx, _ = dyn.S_a0(0.0, y)
            return Sx @ row[8:]

        fd = (Su(1.0) - Su(-1.0)) / (2 * h)
        np.testing.assert_allclose(a0, fd, rtol=0, atol=1e-8 * np.abs(a0).max())


# --- agreement with the reference --------------------------------------------------------------
# docs/engines/pinocchio.md#the-bicycle, table "Convergence" (whipple_benchmark, 5 s, atol 1e-12):
# rtol -> measured (roll, steer, path) against the reference (rtol = atol = 1e-12), the constraint
# residual (m/s) and the contact height (m, the rows' pitch between steps is the dense output's);
# bounds 10x.
BENCHMARK = {1e-10: (1.36e-11, 5.59e-11, 1.14e-11, 1.0e-13, 9.5e-14),
             1e-8: (1.60e-9, 6.54e-9, 8.84e-10, 7.8e-13, 1.2e-11)}


@pytest.mark.parametrize("rtol", list(BENCHMARK))
def test_benchmark(pe, reference, rtol):
    """whipple_benchmark (5 m/s, roll-rate kick 0.5 rad/s) over 5 s at the default tolerances and
    at rtol 1e-8: roll, steer and the rear contact's path within 10x the study's errors, and inside
    the issue's 1e-8 rad; the weave really decays; both contact points' material velocity and height
    within 10x the study's (rounding at the steps, the dense output's error between them);
    Pinocchio's own T + V is the model's energy of the rows (measured 6e-11 J; bound 1e-8)."""
    roll, steer, path, residual, height = BENCHMARK[rtol]
    sc = scenarios.load("whipple_benchmark")
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate(ENGINE, sc, {"rtol": rtol}, duration=5.0)
    assert tr.stop.reason == "end"
    e = _errors(tr, ref)
    assert e["roll"] < 10 * roll and e["steer"] < 10 * steer and e["path"] < 10 * path, e
    assert e["roll"] < 1e-8 and e["steer"] < 1e-8
    w = tr["roll_rate"]
    assert np.ptp(w[tr.t >= 4.0]) < 0.1 * np.ptp(w[tr.t <= 1.0])
    assert np.max(tr["constraint_residual"]) < 10 * residual and np.max(np.abs(tr["penetration"])) < 10 * height
    assert np.max(np.abs(tr["engine_energy"] - tr["energy"])) < 1e-8


def test_scipy_dop853_takes_the_same_steps(pe):
    """method = scipy-dop853 (SciPy's own DOP853 class on the same right-hand side) takes the same steps
    as the engine's numba-stepped DOP853 and lands on the same state to the tolerance."""
    sc = scenarios.load("whipple_benchmark").with_duration(2.0)
    a = engines.simulate(ENGINE, sc, {})
    b = engines.simulate(ENGINE, sc, {"method": "scipy-dop853"})
    assert a.meta["stats"]["steps"] == b.meta["stats"]["steps"] and a.meta["stats"]["nfev"] == b.meta["stats"]["nfev"]
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-10)


# method -> measured max(roll, steer error) over 2 s at rtol 1e-8, atol 1e-10; bounds 10x
OTHER = {"rk45": 6.85e-10, "radau": 1.22e-10, "lsoda": 1.65e-9}


@pytest.mark.parametrize("method", list(OTHER))
def test_other_integrators(pe, reference, method):
    """SciPy's RK45, Radau and LSODA on the same equations follow the reference over 2 s at their
    own errors (at rtol 1e-8; bounds 10x the measurement)."""
    bound = 10 * OTHER[method]
    sc = scenarios.load("whipple_benchmark")
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate(ENGINE, sc, {"method": method, "rtol": 1e-8, "atol": 1e-10}, duration=2.0)
    assert tr.stop.reason == "end"
    e = _errors(tr, ref)
    assert e["roll"] < bound and e["steer"] < bound, e


def test_weave_grows(pe, reference):
    """whipple_weave (4 m/s, below the weave speed) over its 10 s: the roll oscillation grows as the
    reference's (the last two seconds' swing 9.1x the first two's) and the errors stay at the
    integrator's tolerance (measured roll 1.13e-11, steer 7.85e-11; bound 10x)."""
    sc = scenarios.load("whipple_weave")
    ref = reference("whipple_weave", 10.0)
    tr = engines.simulate(ENGINE, sc, {})
    assert tr.stop.reason == "end"
    first, last = np.ptp(tr["roll"][tr.t <= 2.0]), np.ptp(tr["roll"][tr.t >= 8.0])
    assert last > 5.0 * first, (first, last)
    e = _errors(tr, ref)
    assert e["roll"] < 1.13e-10 and e["steer"] < 7.85e-10, e


def test_weave_and_capsize_speeds(pe):
    """The engine's own linearisation (the monodromy fit of tests/test_engine_exudyn_whipple.py with
    engine="pinocchio", at the default tolerances): the weave changes stability and the capsize root
    changes sign within 1e-6 m/s of the reference's speeds (the issue's goal; the study finds both
    within 2e-8 m/s, the procedure's own resolution), and its eigenvalues at 5 m/s are the
    reference's linearisation's (measured 3e-6 1/s on the castering root, 2e-8 on the weave; bounds
    3e-5, 2e-7)."""
    st = {}
    vw, vc = linear.weave_speed(), linear.capsize_speed()
    assert weave_real_part(vw - 1e-6, st, engine=ENGINE) > 0.0 > weave_real_part(vw + 1e-6, st, engine=ENGINE)
    assert capsize_root(vc - 1e-6, st, engine=ENGINE) < 0.0 < capsize_root(vc + 1e-6, st, engine=ENGINE)
    lam = np.sort_complex(monodromy(5.0, st, engine=ENGINE))
    want = np.sort_complex(np.asarray(linear.eigenvalues(5.0), dtype=complex))
    weave = lambda zs: [z for z in zs if z.imag > 1e-6][0]  # noqa: E731
    assert abs(weave(lam) - weave(want)) < 2e-7, (weave(lam), weave(want))
    assert np.max(np.abs(lam - want)) < 3e-5, (lam, want)


# --- inputs, events, stepping ------------------------------------------------------------------
# 3 s from the benchmark's kick at the default tolerances; (measured roll, steer error) against
# the reference with the same torques; bounds 10x. Each torque changes the motion by far more.
INPUTS = {"T_phi": (2.0, 1.60e-11, 8.97e-11), "T_delta": (0.5, 1.00e-11, 1.62e-10),
          "T_theta": (-3.0, 1.34e-11, 5.56e-11)}


@pytest.mark.parametrize("name", list(INPUTS))
def test_inputs(pe, name):
    """Each input torque, a joint torque on its own joint (roll, steer, rear_wheel), moves the bicycle
    as the reference's: roll and steer at the integrator's tolerance, while what the torque changes
    (against the run without it) is 1e6 times more: a wrong sign or axis would show."""
    value, roll, steer = INPUTS[name]
    sc = _custom(3.0, v=5.0, roll_rate=0.5, **{name: value})
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate(ENGINE, sc, {})
    e = _errors(tr, ref)
    assert e["roll"] < 10 * roll and e["steer"] < 10 * steer, e
    free = engines.simulate("kane", _custom(3.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
    assert moved > 1e6 * max(e["roll"], e["steer"])


class _Replay:
    rate_hz = 20.0

    def __init__(self, values):
        self.values = values

    def __call__(self, t, x):
        return self.values


def test_held_inputs_replay_the_open_loop_run(pe):
    """set_inputs (a controller's zero-order hold) sets the torques the right-hand side reads and
    restarts the solver: a controller replaying constant torques gives the open-loop run to the
    integrator's tolerance (the 20 restarts change the steps: measured 1.0e-10 on the coordinates,
    1.5e-9 rad/s on the steer rate; bounds 10x), and without them the run differs."""
    torques = (1.0, -0.3, 2.0)
    open_loop = engines.simulate(ENGINE, _custom(1.0, v=5.0, roll_rate=0.5, T_phi=1.0, T_delta=-0.3, T_theta=2.0), {})
    closed = engines.simulate(ENGINE, _custom(1.0, v=5.0, roll_rate=0.5), {}, controller=_Replay(torques))
    np.testing.assert_allclose(closed.q, open_loop.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(closed.u, open_loop.u, rtol=0, atol=1.5e-8)
    free = engines.simulate(ENGINE, _custom(1.0, v=5.0, roll_rate=0.5), {})
    assert np.max(np.abs(free["steer"] - closed["steer"])) > 1e-3


# (scenario initial state, event); the stop time is the reference's to the integrators' tolerance
EVENTS = [({"v": 0.0, "roll_rate": 0.3}, "fall"), ({"v": 2.0, "roll_rate": 0.5}, "domain")]


@pytest.mark.parametrize("initial,reason", EVENTS, ids=[e[1] for e in EVENTS])
def test_events_stop_the_run_as_the_reference(pe, initial, reason):
    """The model's events (the fall at 60 deg of roll; the domain's end at 90 deg of steer) stop the
    run with the model's own message where the run loop locates them on the engine's dense output:
    the stop row on the limit (1e-9 rad), the stop time the reference's (measured 6.4e-13 s and
    1.0e-10 s; bound 1e-8)."""
    sc = _custom(3.0, **initial)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate(ENGINE, sc, {})
    assert ref.stop.reason == tr.stop.reason == reason
    ev = next(e for e in sc.spec.events if e.reason == reason)
    assert tr.stop.message == ev.message(math.degrees(ev.limit(sc)), tr.stop.t)
    assert abs(tr.stop.t - ref.stop.t) < 1e-8
    assert abs(abs(tr[ev.column][-1]) - ev.limit(sc)) < 1e-9


def test_chunks_samples_and_diagnostics_do_not_change_the_numbers(pe):
    """The states do not depend on the run loop's advances or on the diagnostics (the rows are the
    dense output of the same steps); a run without the diagnostics has none of their columns."""
    from gyrowheel import runloop

    sc = scenarios.load("whipple_benchmark").with_duration(1.0)
    a = engines.simulate(ENGINE, sc, {})
    b = engines.simulate(ENGINE, sc, {"diagnostics": False})
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.u, b.u)
    assert "engine_energy" not in b.extra and "constraint_residual" in a.extra
    st = pe.make(sc)
    st.chunk = 0.07
    res = runloop.run(st, sc, engines.sample_times(1.0, 1e-3))
    np.testing.assert_array_equal(np.hstack([res.q, res.u]), np.hstack([a.q, a.u]))


def test_the_pitch_is_projected_before_each_step(pe):
    """The carried pitch is the solved one at every step's start (the reference's projection), so the
    rows' contact height stays at rounding over whipple_large's 10 s (measured 2.0e-13 m; bound
    2e-12); radau carries the integrated pitch (its height error the integrator's: 5.3e-13 m over
    2 s at rtol 1e-8; bound 1e-11)."""
    sc = scenarios.load("whipple_large")
    tr = engines.simulate(ENGINE, sc, {}, sample=1e-2)
    assert np.max(np.abs(tr["penetration"])) < 2e-12
    tr = engines.simulate(ENGINE, sc, {"method": "radau", "rtol": 1e-8, "atol": 1e-10}, duration=2.0, sample=1e-2)
    assert np.max(np.abs(tr["penetration"])) < 1e-11


def test_settings(pe):
    """The robot's build knob (path) is refused on a bicycle scenario; the engine's knobs apply; a
    scenario whose pitch has no solution is refused in one line."""
    sc = scenarios.load("whipple_benchmark")
    with pytest.raises(SettingsError, match="unknown setting 'path'"):
        pe.make(sc, {"path": "jacobian"})
    assert pe.make(sc, {"rtol": 1e-9}).settings["rtol"] == 1e-9
    assert pe.make(scenarios.load("paper_disk")).settings["path"] == "kinematic"  # the robot's default stays
    st = pe.make(sc)
    st.y0[3] = 1.4  # a roll at which no pitch puts the front wheel on the ground
    st.y0[5] = 1.5
    with pytest.raises(EngineError, match="no pitch puts the front wheel on the ground"):
        st._check_initial(sc)


def test_silent(pe, capfd):
    """No console output from building, running, stopping at an event or refusing."""
    engines.simulate(ENGINE, scenarios.load("whipple_benchmark"), {}, duration=0.2)
    engines.simulate(ENGINE, _custom(2.0, v=0.0, roll_rate=0.3), {})
    with pytest.raises(SettingsError):
        pe.make(scenarios.load("whipple_benchmark"), {"path": "jacobian"})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_cli_compare(pe, tmp_path):
    from gyrowheel.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "whipple_benchmark", "--engines", "kane,pinocchio", "--duration", "0.5",
                 "--repeats", "1", "--out", str(out), "--quiet"]) == 0
    text = (out / "compare.md").read_text()
    assert "pinocchio" in text and "kane" in text


# --- the study behind the numbers (docs/engines/pinocchio.md#the-bicycle) ----------------------------

def _run(sc, settings, repeats=1, **kw):
    """(trajectory, the least wall time per simulated second over the repeats)."""
    best = math.inf
    for _ in range(repeats):
        tr = engines.simulate(ENGINE, sc, settings, **kw)
        best = min(best, tr.meta["timing"]["run_s"] / tr.t[-1])
    return tr, best


def study_convergence():
    """whipple_benchmark over 5 s: errors against the reference (rtol = atol = 1e-12) and a tighter
    one (rtol 1e-14, atol 1e-15), residual, height, energy, steps, wall."""
    sc = scenarios.load("whipple_benchmark").with_duration(5.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    ref14 = engines.simulate("kane", sc, {"rtol": 1e-14, "atol": 1e-15})
    e = _errors(ref, ref14)
    _line("kane rtol 1e-12 vs 1e-14", *(f"{e[k]:.3g}" for k in ("roll", "steer", "yaw", "path")), "", "", "", "", "",
          ref.meta["stats"].get("steps"), "")
    print("rtol | roll | steer | yaw | path | speeds | roll vs ref14 | steer vs ref14 | residual | penetration | "
          "energy drift J | steps | nfev | wall/sim s")
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
        tr, w = _run(sc, {"rtol": rtol})
        e = _errors(tr, ref)
        e14 = _errors(tr, ref14)
        e["speeds"] = max(float(np.max(np.abs(tr[k] - ref[k]))) for k in sc.spec.speeds)
        st = tr.meta["stats"]
        _line(f"{rtol:g}", *(f"{e[k]:.3g}" for k in ("roll", "steer", "yaw", "path", "speeds")),
              f"{e14['roll']:.3g}", f"{e14['steer']:.3g}", f"{np.max(tr['constraint_residual']):.2g}",
              f"{np.max(np.abs(tr['penetration'])):.2g}", f"{np.max(np.abs(tr['energy'] - tr['energy'][0])):.2g}",
              st["steps"], st["nfev"], f"{w:.3f}")


def study_integrators():
    """The other methods on whipple_benchmark, 5 s."""
    sc = scenarios.load("whipple_benchmark").with_duration(5.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    print("settings | roll | steer | path | penetration | steps | nfev | wall/sim s")
    for s in ({}, {"method": "scipy-dop853"}, {"max_step": 2e-3}, {"method": "rk45", "rtol": 1e-8, "atol": 1e-10},
              {"method": "radau", "rtol": 1e-8, "atol": 1e-10}, {"method": "lsoda", "rtol": 1e-8, "atol": 1e-10},
              {"diagnostics": False}):
        tr, w = _run(sc, s, repeats=3)
        e = _errors(tr, ref)
        st = tr.meta["stats"]
        pen = f"{np.max(np.abs(tr['penetration'])):.2g}" if "penetration" in tr.extra else "-"
        _line(s, *(f"{e[k]:.3g}" for k in ("roll", "steer", "path")), pen, st["steps"], st["nfev"], f"{w:.3f}")


def study_scenarios():
    """Every built-in bicycle scenario over its 10 s at the default tolerances."""
    print("scenario | roll | steer | yaw | path | energy drift (rel) | residual | penetration | steps | wall/sim s")
    for name in scenarios.builtin_names("whipple"):
        sc = scenarios.load(name)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        tr, w = _run(sc, {})
        e = _errors(tr, ref)
        _line(name, *(f"{e[k]:.3g}" for k in ("roll", "steer", "yaw", "path")),
              f"{np.max(np.abs(tr['energy'] - tr['energy'][0])) / abs(tr['energy'][0]):.2g}",
              f"{np.max(tr['constraint_residual']):.2g}", f"{np.max(np.abs(tr['penetration'])):.2g}",
              tr.meta["stats"]["steps"], f"{w:.3f}")


def study_inputs_events():
    """The three torques (3 s from the benchmark's kick) and the two events, against the reference."""
    free = engines.simulate("kane", _custom(3.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    for name, (value, _, _) in INPUTS.items():
        sc = _custom(3.0, v=5.0, roll_rate=0.5, **{name: value})
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        e = _errors(engines.simulate(ENGINE, sc, {}), ref)
        moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
        _line(f"{name} = {value:g}", f"{e['roll']:.3g}", f"{e['steer']:.3g}", f"moved {moved:.3g}")
    for initial, reason in EVENTS:
        sc = _custom(3.0, **initial)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        tr = engines.simulate(ENGINE, sc, {})
        _line(initial, reason, tr.stop.reason, f"{tr.stop.t:.9f}", f"{ref.stop.t:.9f}",
              f"{abs(tr.stop.t - ref.stop.t):.2g}")


def study_weave():
    """The weave's decay rate and frequency (and the capsize root) fitted to the roll signal."""
    print(f"eigenvalues at 5 m/s: {linear.eigenvalues(5.0)}")
    print("run | engine | sigma | omega | capsize root | rms")
    for label, sc in (("benchmark", scenarios.load("whipple_benchmark").with_duration(5.0)),
                      ("kick 0.005 rad/s", _custom(5.0, v=5.0, roll_rate=0.005))):
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        _line(label, "kane", *(f"{x:.7g}" for x in _fit_weave(ref.t, ref["roll"], 5.0)))
        tr = engines.simulate(ENGINE, sc, {})
        _line(label, ENGINE, *(f"{x:.7g}" for x in _fit_weave(tr.t, tr["roll"], 5.0)))


def study_linear():
    """The engine's own linearisation (monodromy): eigenvalues at 5 m/s against the reference's, and
    the weave and capsize speeds (Brent's method on the engine's)."""
    import time

    from scipy.optimize import brentq

    vw0, vc0 = linear.weave_speed(), linear.capsize_speed()

    def speeds(s, engine=ENGINE):
        vw = brentq(lambda v: weave_real_part(v, s, engine=engine), vw0 - 0.05, vw0 + 0.05, xtol=1e-11)
        vc = brentq(lambda v: capsize_root(v, s, engine=engine), vc0 - 0.05, vc0 + 0.05, xtol=1e-11)
        return vw, vc

    want = np.sort_complex(np.asarray(linear.eigenvalues(5.0), dtype=complex))
    print(f"reference eigenvalues at 5 m/s: {np.round(want, 9)}")
    print("settings | eigenvalues at 5 m/s | max error | weave | error | capsize | error | wall")
    for s in ({}, {"rtol": 1e-8}, {"rtol": 1e-12, "atol": 1e-14}):
        t0 = time.perf_counter()
        lam = np.sort_complex(monodromy(5.0, s, engine=ENGINE))
        vw, vc = speeds(s)
        _line(s, np.round(lam, 9), f"{np.max(np.abs(lam - want)):.2g}", f"{vw:.10f}", f"{vw - vw0:.2g}", f"{vc:.10f}",
              f"{vc - vc0:.2g}", f"{time.perf_counter() - t0:.0f} s")
    vw, vc = speeds({"rtol": 1e-12, "atol": 1e-12}, engine="kane")
    _line("kane rtol 1e-12 (the procedure's own error)", f"{vw - vw0:.2g}", f"{vc - vc0:.2g}")


def study_timing():
    """Wall time per simulated second, the least of 5 interleaved repeats of 3 s (the robot's
    paper_robot as the same session's baseline), and the right-hand side's cost per call."""
    import timeit

    cases = [("whipple_benchmark", {}), ("whipple_benchmark", {"diagnostics": False}),
             ("whipple_benchmark", {"rtol": 1e-12}), ("whipple_benchmark", {"rtol": 1e-12, "diagnostics": False}),
             ("whipple_large", {}), ("paper_robot", {})]
    best = [math.inf] * len(cases)
    for _ in range(5):
        for i, (name, s) in enumerate(cases):
            tr = engines.simulate(ENGINE, scenarios.load(name), s, duration=3.0)
            best[i] = min(best[i], tr.meta["timing"]["run_s"] / 3.0)
    for (name, s), b in zip(cases, best):
        _line(name, s, f"{b:.4f}")
    st = engines.spec(ENGINE).make(scenarios.load("whipple_benchmark"))
    y, out = st.y0.copy(), np.empty(11)
    n = 20000
    t = min(timeit.repeat(lambda: st.dyn.rhs_into(0.0, y, out), number=n, repeat=5)) / n
    _line("rhs_into, us per call (min of 5 x 20000)", f"{t * 1e6:.1f}")


SECTIONS = {"convergence": study_convergence, "integrators": study_integrators, "scenarios": study_scenarios,
            "inputs": study_inputs_events, "weave": study_weave, "linear": study_linear, "timing": study_timing}


if __name__ == "__main__":  # pragma: no cover - python tests/test_engine_pinocchio_whipple.py [SECTION ...]
    for name in sys.argv[1:] or SECTIONS:
        print(f"\n## {name}: {SECTIONS[name].__doc__.split(chr(10))[0]}")
        SECTIONS[name]()
