"""DART engine, the Whipple bicycle (model ``whipple``): the model, its mass properties, the state
mapping, the inputs, events, silence, and the agreement with the Kane reference.

The shared contract test (tests/test_engine_contract.py) covers the declaration, the mapping round
trip of every built-in scenario and the body read-back at the benchmark's and uneven parameters.

Tolerances: the structural checks are exact to rounding (stated beside each). The agreement
checks come from the study in docs/engines/dart.md "The bicycle" (bench/dart_whipple_study.py,
results in bench/results/dart_whipple_*.json): the runs are deterministic on one dartpy build, so
each bound is the measurement at the same settings and horizon times the headroom stated beside
it (1.5x on the errors, 2.5x on slip and penetration: contact-solver quantities). No timing
assertions: the machine is shared.
"""

import dataclasses
import math

import numpy as np
import pytest

from conftest import require_engine
from whipple_helpers import Linearised, body_jacobians, fit_weave, mass_matrix_from_bodies
from whipple_helpers import custom as _custom
from whipple_helpers import states as _states

from gyrowheel import engines, metrics, scenarios
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.kane.engine import REFERENCE_SETTINGS
from gyrowheel.models.whipple import geometry as geo
from gyrowheel.models.whipple import kinematics as kin
from gyrowheel.models.whipple import linear
from gyrowheel.models.whipple.bodies import bodies as body_table
from gyrowheel.models.whipple.dynamics import energy
from gyrowheel.models.whipple.packed import pack
from gyrowheel.models.whipple.params import BENCHMARK

DEG = math.pi / 180
# the contract's uneven bicycle, with the geometry moved too (tests/test_engine_mujoco_whipple.py)
UNEVEN = BENCHMARK.replace(mR=2.5, IRxx=0.08, IRyy=0.15, mB=70.0, IBxx=8.0, IByy=10.0, IBzz=2.5, IBxz=-2.0, mH=5.0,
                           IHxx=0.06, IHyy=0.07, IHzz=0.01, IHxz=-0.005, mF=3.5, IFxx=0.09, IFyy=0.17, w=1.1,
                           c=0.1, lam=0.4, rR=0.32, rF=0.34, xB=0.35, zB=-0.95, xH=0.95, zH=-0.75)


@pytest.fixture(scope="module")
def dart():
    return require_engine("dart")


def _bench(params=None):
    sc = scenarios.load("whipple_benchmark")
    return sc if params is None else dataclasses.replace(sc, params=params)


def _errors(tr, ref):
    m = metrics.all_metrics(tr, ref)
    return {"roll": m["err_roll_max"], "steer": m["err_steer_max"], "yaw": m["err_yaw_max"], "path": m["err_path_max"]}


# ----------------------------------------------------------------------------- settings, model


def test_the_bicycles_settings(dart):
    sc = _bench()
    st = dart.make(sc)
    s = st.settings
    # the bicycle's own rim default (the band's edge: study "rim"), the robot's kept
    assert s["dt"] == 1e-4 and s["half_height"] == 1e-6 and s["rim_offset"] == 0.0
    assert s["collision"] == "fcl" and s["lcp"] == "dantzig" and s["friction"] == 10.0
    assert set(dart.model_settings["whipple"]) == {"half_height", "rim_offset"}
    assert dart.builds("whipple") and {"inputs.T_phi", "inputs.T_delta", "inputs.T_theta"} <= dart.supports
    with pytest.raises(SettingsError, match="unknown setting 'rotor'") as e:
        dart.make(sc, {"rotor": "free"})
    assert "\n" not in str(e.value)
    with pytest.raises(EngineError, match="thinner rim") as e:
        dart.make(sc, {"half_height": 0.2})
    assert "\n" not in str(e.value)
    # the robot's defaults stay (a model-less schema merges both models' knobs)
    assert dart.resolve({})["rotor"] == "motor" and dart.resolve({}, "gyrover")["half_height"] == 2.5e-5
    assert dart.resolve({})["half_height"] == 2.5e-5
    names = [st.sk.getDof(i).getName() for i in range(st.sk.getNumDofs())]
    assert len(names) == 9 and st.sk.getNumBodyNodes() == 7


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_masses_and_mass_centres_read_back(dart, params):
    """Each body node holds its body's mass exactly and its central tensor (turned back by C) to
    rounding (1e-14 of the largest moment), the three helpers nothing; at the reference
    configuration (every angle 0, C_R at Z = rR) DART's mass centres sit where the body table puts
    them (C p; 1e-15 m)."""
    from gyrowheel.engines.dart.whipple import mapping
    from gyrowheel.engines.dart.whipple.bodies import read_bodies

    st = dart.make(_bench(params))
    tab = {b.name: b for b in body_table(params)}
    parts = read_bodies(st)
    assert sum(1 for p in parts if p.carries) == 4 and len(parts) == 7
    for part in parts:
        if not part.carries:
            assert part.mass == 0.0 and not np.any(part.inertia), part.name
            continue
        b = tab[part.carries[0]]
        assert part.mass == b.mass
        np.testing.assert_allclose(part.inertia, b.inertia, rtol=0, atol=1e-14 * np.abs(b.inertia).max())
    st.set_state(np.array([0.0, 0.0, params.rR] + [0.0] * 6), np.zeros(9))
    for node, name in {"rear_frame": "B", "rear_wheel": "R", "front_frame": "H", "front_wheel": "F"}.items():
        com = np.array(st.sk.getBodyNode(node).getCOM())
        np.testing.assert_allclose(com, mapping.C @ np.array(tab[name].centre), rtol=0, atol=1e-15, err_msg=name)


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_mass_matrix_against_the_body_table_and_the_geometry(dart, params):
    """DART's mass matrix at asymmetric states equals sum m Jv'Jv + Jw' I Jw built from the body
    table and geometry.py's poses alone (whipple_helpers; fourth-order differences with h = 1e-3:
    1e-9 of the largest entry), and at rolling states 1/2 qdot' M qdot is the reference's kinetic
    energy, DART's potential energy its V (dynamics.energy: 1e-12 relative)."""
    from gyrowheel.engines.dart.whipple import mapping

    st = dart.make(_bench(params))
    for row in _states(params, n=3):
        jp, jv = mapping.to_engine(row, params)
        M = st.mass_matrix(jp)
        J, P0 = body_jacobians(params, jp, lambda t: mapping.C @ t)
        want = mass_matrix_from_bodies(params, J, P0)
        np.testing.assert_allclose(M, want, rtol=0, atol=1e-9 * np.abs(want).max())
        T, V, _ = energy(row, pack(params))
        assert abs(0.5 * jv @ M @ jv - T) <= 1e-12 * T
        st.set_state(jp, jv)
        assert abs(st.sk.computeKineticEnergy() - T) <= 1e-12 * T
        assert abs(st.sk.computePotentialEnergy() - V) <= 1e-12 * abs(V)


def test_chain_is_the_models_geometry(dart):
    """Every body's mass centre, orientation and angular velocity in DART at asymmetric states is
    geometry.py's and kinematics.py's turned into DART's axes (1e-12), and mapping.poses (the
    diagnostics' chain_poses) agrees with kinematics.py."""
    from gyrowheel.engines.dart.whipple import mapping

    C = mapping.C
    for params in (BENCHMARK, UNEVEN):
        st = dart.make(_bench(params))
        tab = {b.name: b for b in body_table(params)}
        ref = geo.bodies(np.zeros(8), params)
        for row in _states(params):
            jp, jv = mapping.to_engine(row, params)
            st.set_state(jp, jv)
            v = kin.velocities(row, params)
            P = mapping.poses(jp, jv, params)
            for node, name, origin, R_key, w_key in (("rear_frame", "B", "C_R", "R_B", "w_B"),
                                                     ("rear_wheel", "R", "C_R", "R_wR", "w_R"),
                                                     ("front_frame", "H", "S_ground", "R_H", "w_H"),
                                                     ("front_wheel", "F", "C_F", "R_wF", "w_F")):
                b = st.sk.getBodyNode(node)
                R = v[R_key]
                com = v[origin] + R @ (np.array(tab[name].centre) - ref[origin])
                np.testing.assert_allclose(b.getCOM(), C @ com, rtol=0, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(b.getWorldTransform().rotation(), C @ R @ C, rtol=0, atol=1e-12,
                                           err_msg=name)
                np.testing.assert_allclose(b.getAngularVelocity(), C @ v[w_key], rtol=0, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(b.getCOMLinearVelocity(), C @ kin.point_velocity(v, name, com), rtol=0,
                                           atol=1e-11, err_msg=name)
                np.testing.assert_allclose(P[w_key][0], v[w_key], rtol=0, atol=1e-13)
            np.testing.assert_allclose(P["v_CF"][0], v["v_CF"], rtol=0, atol=1e-12)
        st.close()


def test_rims_touch_and_do_not_slip_at_t0(dart):
    """A state placed for the engine's rims (the run's start) has both rims on the ground (DART's
    own contact depth 0 to 1e-12 m, the knife edges' gap hh |sin camber| at most) with the rear
    rim's material point at rest, and the start row is the scenario's initial row."""
    sc = _bench()
    st = dart.make(sc)
    stats = st.stats()
    assert abs(stats["rear_initial_contact_depth"]) < 1e-12 and abs(stats["front_initial_contact_depth"]) < 1e-12
    seg = st.start()
    assert seg.extra["rear_slip"][0] < 1e-14 and seg.extra["front_slip"][0] < 1e-14
    np.testing.assert_allclose(seg.x[0], sc.spec.initial_row(sc), rtol=0, atol=1e-15)
    # a rolled start: the depth of each rim 10 um below touch is DART's (FCL's exact cylinder)
    from gyrowheel.engines.dart.whipple import mapping

    row = _states(BENCHMARK, n=1)[0]
    jp, jv = mapping.to_engine(row, BENCHMARK, st.rims[0])
    jp[2] -= 1e-5
    st.set_state(jp, jv)
    d = st.contact_depths(check=True)
    assert abs(d["rear"] - 1e-5) < 1e-9, d


def test_mapping_round_trip_of_random_and_reference_states(dart, reference):
    from gyrowheel.engines.dart.whipple import mapping

    for params in (BENCHMARK, UNEVEN):
        rim = mapping.rims(params, 1e-4)[0]
        for row in _states(params, n=12, seed=11):
            for r in (None, rim):
                jp, jv = mapping.to_engine(row, params, r)
                np.testing.assert_allclose(mapping.from_engine(jp, jv, params)[0], row, rtol=0, atol=1e-12)
    ref = reference("whipple_large", 2.0, 0.1)
    X = np.column_stack([ref[c] for c in ref.coordinates + ref.speeds])
    back = np.array([mapping.from_engine(*mapping.to_engine(x, BENCHMARK), BENCHMARK)[0] for x in X])
    np.testing.assert_allclose(back, X, rtol=0, atol=1e-12)
    assert mapping.roundtrip_error(_bench()) <= 1e-12


def test_inputs_act_as_the_references_torques(dart):
    """T_phi, T_delta, T_theta are generalized forces on roll, steer and the rear wheel alone: one
    step of the bicycle lifted off the ground changes the joint rates by dt M^-1 tau (the torques'
    difference to a step without them; 1e-9 relative)."""
    from gyrowheel.engines.dart.whipple import mapping

    row = _states(BENCHMARK, n=1)[0]
    out = []
    for torques in ((0.0, 0.0, 0.0), (1.5, -0.7, 2.5)):
        st = dart.make(_bench())
        jp, jv = mapping.to_engine(row, BENCHMARK)
        jp[2] += 1.0  # a metre up: no contact
        st.set_state(jp, jv)
        st.set_inputs(0.0, *torques)
        st._step_to(st.dt)
        out.append(st.joint_state()[1])
        M = st.mass_matrix(jp)
        st.close()
    tau = np.zeros(9)
    tau[mapping.J["roll"]], tau[mapping.J["steer"]], tau[mapping.J["rear_wheel"]] = 1.5, -0.7, 2.5
    want = 1e-4 * np.linalg.solve(M, tau)
    np.testing.assert_allclose(out[1] - out[0], want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert np.abs(want).max() > 1e-5


# ----------------------------------------------------------------------------- against the reference
# the study (docs/engines/dart.md "The bicycle", bench/results/dart_whipple_scenarios.json):
# whipple_benchmark over 5 s at the defaults: measured roll, steer, yaw (rad), rear contact path (m)
# (the time step's first-order error at dt 1e-4; study "small_rim"): 1.5x headroom each
BENCHMARK_5S = {"roll": 1.506e-4, "steer": 1.599e-4, "yaw": 3.10e-4, "path": 4.526e-3}
# the knife edges' slip and penetration (m/s, m; 0.86 mm/s, 0.12 um): 2.5x headroom
SLIP_5S, SINK_5S = 8.59e-4, 1.20e-7
# the fitted weave decay rate against the reference's (relative: -0.128 %, the goal 2 %);
# bound 1.5x its size plus 0.1 % for the fit's own noise; the frequency measured within 0.5 %
WEAVE_RATE_5S = -1.28e-3


def test_benchmark_run_against_the_reference(dart, reference):
    """whipple_benchmark over 5 s at the defaults: roll, steer, yaw and the rear contact's path
    within 1.5x the study's (the issue's goals, roll 0.05 deg, steer 0.2 deg, path 5 mm, met:
    checked too); the weave really decays (roll swings to 6 deg, its last second
    under a fifth of that) at the reference's rate within 1.5x the study's difference; the slip
    and the knife edges' penetration within 2.5x the study's."""
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate("dart", _bench(), duration=5.0)
    assert tr.stop.reason == "end"
    e = _errors(tr, ref)
    for k, measured in BENCHMARK_5S.items():
        assert e[k] < 1.5 * measured, (k, e[k], measured)
    assert e["roll"] < 0.05 * DEG and e["steer"] < 0.2 * DEG and e["path"] < 5e-3
    roll = np.abs(tr["roll"])
    assert roll[tr.t <= 1.0].max() > 5 * DEG and roll[tr.t >= 4.0].max() < 0.2 * roll[tr.t <= 1.0].max()
    s_e, w_e = fit_weave(tr.t, tr["roll"], every=10)
    s_r, w_r = fit_weave(ref.t, ref["roll"], every=10)
    assert abs(s_e / s_r - 1) < 1.5 * abs(WEAVE_RATE_5S) + 1e-3, (s_e, s_r)
    assert abs(w_e / w_r - 1) < 5e-3, (w_e, w_r)
    assert np.nanmax(tr["slip"]) < 2.5 * SLIP_5S
    assert np.nanmax(tr["penetration"]) < 2.5 * SINK_5S


# the engine's own linearisation (whipple_helpers.monodromy) with eps = 1e-2: the rims' band edge is
# a torque N hh sgn(roll), which a perturbation of amplitude eps reads as a stiffness ~ N hh / eps
# (at eps 1e-3 the capsize speed moves by -0.083 m/s, at 1e-2 or with hh = 1e-7 by -0.009: study
# "linear"); the reference's own procedure error at 1e-2 is 3e-4 m/s
_LIN = Linearised("dart", T=0.4, eps=1e-2)
# (measured speed, error against the reference's, m/s; study "linear", T = 0.6 s, eps 1e-2)
WEAVE_SPEED = (4.2925, +0.0001)
CAPSIZE_SPEED = (6.0155, -0.0087)


def test_weave_and_capsize_speeds(dart):
    """The engine's linearisation about the upright straight run (monodromy over T = 0.4 s: a
    fixed-step engine's map is its discrete dynamics' over any T on its grid): the weave and the
    capsize root change sign within issue 20's 0.05 m/s of the reference's weave and capsize speeds
    (measured +0.0001 and -0.0087 m/s: more than 5x inside)."""
    vw, vc = linear.weave_speed(), linear.capsize_speed()
    assert _LIN.weave_real_part(vw - 0.05, {}) > 0.0 > _LIN.weave_real_part(vw + 0.05, {})
    assert _LIN.capsize_root(vc - 0.05, {}) < 0.0 < _LIN.capsize_root(vc + 0.05, {})


# (scenario initial state, event, measured |stop time - the reference's| in s at the defaults); bound 3x
# (study "events": the fall 13 us after the reference's)
EVENTS = [({"v": 0.0, "roll_rate": 0.3}, "fall", 1.3e-5)]


@pytest.mark.parametrize("initial,reason,measured", EVENTS, ids=[e[1] for e in EVENTS])
def test_events_stop_the_run_as_the_reference(dart, initial, reason, measured):
    """The model's fall event (60 deg of roll) stops the run with the model's own message, the stop
    row on the limit, the stop time within 3x the study's difference to the reference's."""
    sc = _custom(3.0, **initial)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("dart", sc)
    assert ref.stop.reason == tr.stop.reason == reason, (ref.stop, tr.stop)
    ev = next(e for e in sc.spec.events if e.reason == reason)
    assert tr.stop.message == ev.message(math.degrees(ev.limit(sc)), tr.stop.t)
    assert abs(tr.stop.t - ref.stop.t) < 3 * measured, (tr.stop.t, ref.stop.t)
    assert abs(abs(tr[ev.column][-1]) - ev.limit(sc)) < 1e-9
    assert tr.t[-1] == tr.stop.t


def test_a_controller_holding_the_torques_reproduces_the_open_loop_run(dart):
    """set_inputs: a controller that returns constant torques gives the open-loop run with those
    torques bit for bit, and the torques acted (the steer differs from the free run)."""

    class Hold:
        rate_hz = 100.0
        calls = 0

        def __call__(self, t, x):
            Hold.calls += 1
            return 0.2, 0.4, -1.0

    open_loop = engines.simulate("dart", _custom(0.3, v=5.0, T_phi=0.2, T_delta=0.4, T_theta=-1.0))
    closed = engines.simulate("dart", _custom(0.3, v=5.0), controller=Hold())
    free = engines.simulate("dart", _custom(0.3, v=5.0))
    assert Hold.calls == 30
    np.testing.assert_array_equal(closed.q, open_loop.q)
    np.testing.assert_array_equal(closed.u, open_loop.u)
    assert abs(open_loop["steer"][-1] - free["steer"][-1]) > 1e-3  # the steer torque acted


# (torque, measured roll and steer error against the reference with the same torque, rad) over
# 2 s from the benchmark's kick at the defaults (study "inputs"); bounds 1.5x. Each torque changes
# the motion by far more (more than 100x the error).
INPUTS = {"T_phi": (2.0, 1.46e-4, 1.54e-4), "T_delta": (0.5, 1.96e-4, 2.16e-4), "T_theta": (-3.0, 1.47e-4, 1.52e-4)}


@pytest.mark.parametrize("name", list(INPUTS))
def test_inputs_move_the_bicycle_as_the_references(dart, name):
    value, roll, steer = INPUTS[name]
    sc = _custom(2.0, v=5.0, roll_rate=0.5, **{name: value})
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    e = _errors(engines.simulate("dart", sc), ref)
    assert e["roll"] < 1.5 * roll and e["steer"] < 1.5 * steer, e
    free = engines.simulate("kane", _custom(2.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
    assert moved > 100 * max(e["roll"], e["steer"]), (moved, e)


def test_silent(dart, capfd):
    """No console output from building (the uneven bicycle, every detector), running, stopping at an
    event or refusing."""
    engines.simulate("dart", _bench(), duration=0.05)
    dart.make(_bench(UNEVEN)).close()
    for det in ("dart", "bullet", "ode"):
        engines.simulate("dart", _bench(), {"collision": det, "lcp": "pgs"}, duration=0.02)
    engines.simulate("dart", _custom(3.0, v=0.0, roll_rate=0.3), {"dt": 1e-3})
    with pytest.raises(EngineError):
        dart.make(_bench(), {"half_height": 0.2})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""
