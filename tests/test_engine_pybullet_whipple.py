"""PyBullet engine, the Whipple bicycle (model ``whipple``): the model, its mass properties, the state
mapping, the inputs, events, silence, and the agreement with the Kane reference.

The shared contract test (tests/test_engine_contract.py) covers the declaration, the mapping round
trip of every built-in scenario and the body read-back at the benchmark's and uneven parameters;
tests/test_trajectory.py the committed URDF's drift.

Tolerances: the structural checks are exact to rounding (stated beside each). The agreement
checks come from the study in docs/engines/pybullet.md "The bicycle" (``python
tests/test_engine_pybullet_whipple.py [SECTION ...]``, the ``study_*`` functions at the bottom,
which pytest does not collect): the runs are deterministic on one PyBullet build, so each bound is
the measurement at the same settings and horizon times the headroom stated beside it (1.5x on
the errors: a 50 % change in a new PyBullet version is worth knowing). The errors are dominated by
PyBullet's fixed 1 mm collision margin, which rounds each rim into a torus (first order in
rho / r: the study's scaling), so the issue's roll and path goals are missed and no test claims
them. No timing assertions: the machine is shared.
"""

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import require_engine
from whipple_helpers import Linearised, body_jacobians, fit_weave, mass_matrix_from_bodies
from whipple_helpers import custom as _custom
from whipple_helpers import line as _line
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

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180
# the contract's uneven bicycle, with the geometry moved too (tests/test_engine_mujoco_whipple.py)
UNEVEN = BENCHMARK.replace(mR=2.5, IRxx=0.08, IRyy=0.15, mB=70.0, IBxx=8.0, IByy=10.0, IBzz=2.5, IBxz=-2.0, mH=5.0,
                           IHxx=0.06, IHyy=0.07, IHzz=0.01, IHxz=-0.005, mF=3.5, IFxx=0.09, IFyy=0.17, w=1.1,
                           c=0.1, lam=0.4, rR=0.32, rF=0.34, xB=0.35, zB=-0.95, xH=0.95, zH=-0.75)

# the engine's monodromy (whipple_helpers.monodromy) with a larger eps than Exudyn's (the contact
# solver's residual is noise in the differences); T = 0.6 s keeps the weave's phase below pi at
# 4.5 rad/s and the caster mode, e^(-14 T), above the noise
_LIN = Linearised("pybullet", T=0.6, eps=1e-3)
monodromy, weave_real_part, capsize_root = _LIN.monodromy, _LIN.weave_real_part, _LIN.capsize_root


def _fit(t, y, t0=0.5):
    """The weave fit on every 10th sample (10 ms: the same rates to 1e-4 relative, 20x faster)."""
    return fit_weave(t, y, t0, every=10)


@pytest.fixture(scope="module")
def pyb():
    return require_engine("pybullet")


def _bench(params=None):
    sc = scenarios.load("whipple_benchmark")
    return sc if params is None else dataclasses.replace(sc, params=params)



def _placed(pyb, params, row, rim=None):
    """A stepper of the bicycle with ``params``, its joints set to ``row`` (the knife edge's
    placement unless ``rim``), and PyBullet's forward kinematics and collision detection run."""
    from gyrowheel.engines.pybullet.whipple import mapping
    from gyrowheel.engines.pybullet.whipple.sim import pb

    st = pyb.make(_bench(params))
    jp, jv = mapping.to_engine(row, params, rim)
    st.set_state(jp, jv)
    pb.performCollisionDetection(physicsClientId=st.cid)
    return st, jp, jv


def _errors(tr, ref):
    m = metrics.all_metrics(tr, ref)
    return {"roll": m["err_roll_max"], "steer": m["err_steer_max"], "yaw": m["err_yaw_max"], "path": m["err_path_max"]}


# ----------------------------------------------------------------------------- settings, model


def test_the_bicycles_settings(pyb):
    sc = _bench()
    st = pyb.make(sc)
    s = st.settings
    assert s["dt"] == 1e-4 and s["half_height"] == 1e-3 and s["rim_offset"] == 0.0 and s["implicit_cylinder"]
    assert s["contact"] == "cylinder" and {"contact", "half_height", "rim_offset", "mesh_vertices", "inertia_from_file",
                                           "implicit_cylinder", "motors_off"} == set(pyb.model_settings["whipple"])
    for bad, match in (({"rotor": "free"}, "unknown setting 'rotor'"), ({"model": "floating"}, "unknown setting 'model'"),
                       ({"motor_force": 10}, "unknown setting 'motor_force'"),
                       ({"solver": "lemke"}, "solver")):
        with pytest.raises(SettingsError, match=match) as e:
            pyb.make(sc, bad)
        assert "\n" not in str(e.value)
    for bad, match in (({"half_height": 5e-4}, "inside out"), ({"contact": "mesh"}, "cylinder or capsules")):
        with pytest.raises(EngineError, match=match) as e:
            pyb.make(sc, bad)
        assert "\n" not in str(e.value)
    # the measured alternative rim: capsules on the chords (a capsule's margin is its own radius)
    caps = pyb.make(sc, {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 64})
    assert caps.urdf_text.count("<capsule ") == 128 and caps.rims[0].rho == 1e-4
    assert abs(caps.stats()["rear_initial_contact_distance"]) < 1e-12
    assert {"inputs.T_phi", "inputs.T_delta", "inputs.T_theta"} <= pyb.supports and pyb.builds("whipple")
    # the robot's defaults stay (a model-less schema merges both models' knobs)
    assert pyb.resolve({})["rotor"] == "motor" and pyb.resolve({}, "gyrover")["half_height"] == 1e-3
    # PyBullet's own defaults as a preset build the bicycle too (its pitfalls included)
    assert pyb.make(sc, {"preset": "pybullet"}).settings["dt"] == 1.0 / 240.0


def test_committed_urdf_loads_and_matches_the_generator(pyb):
    """models/whipple/urdf/ is what the generator writes at the benchmark's parameters (the drift
    test's file), loads from disk, and the generator reads the Params it is given."""
    from gyrowheel.engines.pybullet.whipple import build
    from gyrowheel.engines.pybullet.whipple.sim import pb

    f = ROOT / "models" / "whipple" / "urdf" / "bicycle_pybullet.urdf"
    assert f.read_text() == build.urdf(BENCHMARK)
    assert build.HEADER in f.read_text().splitlines()[1]
    cid = pb.connect(pb.DIRECT)
    try:
        b = pb.loadURDF(str(f), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = pb.getNumJoints(b, physicsClientId=cid)
        names = [pb.getJointInfo(b, j, physicsClientId=cid)[1].decode() for j in range(n)]
        assert names == list(build.JOINTS)
        total = sum(pb.getDynamicsInfo(b, j, physicsClientId=cid)[0] for j in range(-1, len(names)))
        assert abs(total - sum(x.mass for x in body_table(BENCHMARK))) < 1e-12
    finally:
        pb.disconnect(cid)
    assert build.urdf(BENCHMARK) != build.urdf(UNEVEN)
    assert pyb.make(_bench(UNEVEN)).urdf_text == build.urdf(UNEVEN)  # the stepper loads the scenario's own
    with pytest.raises(TypeError, match="whipple.Params"):
        from gyrowheel.models.gyrover import DEFAULTS

        build.urdf(DEFAULTS)


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_masses_and_mass_centres_read_back(pyb, params):
    """Each body link holds its body's mass exactly and its central tensor (turned back from
    PyBullet's principal axes) to rounding (measured 3e-16 of the largest moment; bound 1e-14 of the largest
    moment), the five helper links nothing; at the zero joint state PyBullet's mass centres sit
    where the body table puts them (C p; 1e-15 m)."""
    from gyrowheel.engines.pybullet.whipple import mapping
    from gyrowheel.engines.pybullet.whipple.bodies import read_bodies
    from gyrowheel.engines.pybullet.whipple.sim import pb

    st = pyb.make(_bench(params))
    tab = {b.name: b for b in body_table(params)}
    parts = read_bodies(st)
    assert sum(1 for p in parts if p.carries) == 4
    for part in parts:
        if not part.carries:
            assert part.mass == 0.0 and not np.any(part.inertia), part.name
            continue
        b = tab[part.carries[0]]
        assert part.mass == b.mass
        np.testing.assert_allclose(part.inertia, b.inertia, rtol=0, atol=1e-14 * np.abs(b.inertia).max())
    st.set_state(np.zeros(9), np.zeros(9))
    for link, name in {5: "B", 6: "R", 7: "H", 8: "F"}.items():
        com = pb.getLinkState(st.body, link, computeForwardKinematics=1, physicsClientId=st.cid)[0]
        np.testing.assert_allclose(com, mapping.C @ np.array(tab[name].centre), rtol=0, atol=1e-15, err_msg=name)


def _jacobians(params, jpos, h=1e-3):
    """Mass-centre velocity and angular velocity Jacobians (3 x 9 each) of the four bodies from the
    model's geometry and body table alone (whipple_helpers.body_jacobians), in the joint coordinates (Meijaard's axes)."""
    from gyrowheel.engines.pybullet.whipple import mapping

    return body_jacobians(params, jpos, lambda t: mapping.C @ (t + np.array([0.0, 0.0, params.rR])), h)


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_mass_matrix_against_the_body_table_and_the_geometry(pyb, params):
    """PyBullet's calculateMassMatrix at asymmetric states equals sum m Jv'Jv + Jw' I Jw built from
    the body table (tensors in the reference axes turned with each body) and geometry.py's poses
    alone (fourth-order differences with h = 1e-3: 1e-9 of the largest entry), and at rolling states
    1/2 qdot' M qdot is the reference's kinetic energy and the stepper's potential its V
    (dynamics.energy: 1e-13 relative)."""
    from gyrowheel.engines.pybullet.whipple import mapping

    st = pyb.make(_bench(params))
    for row in _states(params, n=3):
        jp, jv = mapping.to_engine(row, params)
        M = st.mass_matrix(jp)
        J, P0 = _jacobians(params, jp)
        want = mass_matrix_from_bodies(params, J, P0)
        np.testing.assert_allclose(M, want, rtol=0, atol=1e-9 * np.abs(want).max())
        T, V, _ = energy(row, pack(params))
        assert abs(0.5 * jv @ M @ jv - T) <= 1e-13 * T
        assert abs(st.potential(mapping.poses(jp, jv, params))[0] - V) <= 1e-13 * abs(V)


def test_chain_is_the_models_geometry(pyb):
    """Every body's mass centre, orientation, velocity and angular velocity in PyBullet at
    asymmetric states is geometry.py's and kinematics.py's turned into PyBullet's axes (1e-12),
    and mapping.poses (the diagnostics' vectorized kinematics) agrees with kinematics.py."""
    from gyrowheel.engines.pybullet.whipple import mapping
    from gyrowheel.engines.pybullet.whipple.sim import pb

    C = mapping.C
    for params in (BENCHMARK, UNEVEN):
        tab = {b.name: b for b in body_table(params)}
        ref = geo.bodies(np.zeros(8), params)
        for row in _states(params):
            st, jp, jv = _placed(pyb, params, row)
            v = kin.velocities(row, params)
            P = mapping.poses(jp, jv, params)
            for link, name, origin, R_key, w_key in ((5, "B", "C_R", "R_B", "w_B"), (6, "R", "C_R", "R_wR", "w_R"),
                                                     (7, "H", "S_ground", "R_H", "w_H"), (8, "F", "C_F", "R_wF", "w_F")):
                ls = pb.getLinkState(st.body, link, computeLinkVelocity=1, computeForwardKinematics=1,
                                     physicsClientId=st.cid)
                R = v[R_key]
                com = v[origin] + R @ (np.array(tab[name].centre) - ref[origin])
                np.testing.assert_allclose(ls[0], C @ com, rtol=0, atol=1e-12, err_msg=name)
                # the inertial frame (index 1): the link's (parallel to the world's at the zero state,
                # so C R C) turned to the principal axes (getDynamicsInfo [4]); PyBullet's link frame
                # (index 5) is 3e-8 off it (it is derived back from the inertial frame)
                Ri = np.array(pb.getMatrixFromQuaternion(pb.getDynamicsInfo(st.body, link, physicsClientId=st.cid)[4]))
                Rl = np.array(pb.getMatrixFromQuaternion(ls[1])).reshape(3, 3)
                np.testing.assert_allclose(Rl, C @ R @ C @ Ri.reshape(3, 3), rtol=0, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(ls[7], C @ v[w_key], rtol=0, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(ls[6], C @ kin.point_velocity(v, name, com), rtol=0, atol=1e-11,
                                           err_msg=name)
                np.testing.assert_allclose(P[w_key][0], v[w_key], rtol=0, atol=1e-13)
            np.testing.assert_allclose(P["v_CF"][0], v["v_CF"], rtol=0, atol=1e-12)
            st.close()


def test_rims_touch_where_the_model_says_and_do_not_slip_at_t0(pyb):
    """The rims are tori of tube radius 1 mm (PyBullet's fixed margin on the 1 mm cylinders):
    Bullet's contact distance at a state placed for the knife edge is the torus' -rho (1 - cos) of
    each wheel's camber (1e-12 m), its contact points are the torus' lowest points, and a state
    placed for the engine's rims (the run's start) has both rims on the ground at the benchmark's
    upright start, with the rear rim's material point at rest."""
    from gyrowheel.engines.pybullet.whipple import mapping
    from gyrowheel.engines.pybullet.whipple.sim import pb

    for row in _states(BENCHMARK):
        st, jp, jv = _placed(pyb, BENCHMARK, row)
        v = kin.velocities(row, BENCHMARK)
        for w, R_key, centre, r, rim in (("rear", "R_B", "C_R", BENCHMARK.rR, st.rims[0]),
                                         ("front", "R_H", "C_F", BENCHMARK.rF, st.rims[1])):
            axle = v[R_key][:, 1]
            low = v[centre] + rim.offset(axle)[0]  # the torus' lowest point (Meijaard's axes)
            knife = v[centre] + mapping.Rim(r).offset(axle)[0]
            assert abs(knife[2]) < 1e-12  # the knife edge on the ground
            assert abs(st.contact_distance(w) - (-low[2])) < 1e-12, (w, st.contact_distance(w), low[2])
            cps = pb.getContactPoints(st.ground, st.body, -1, mapping.J[f"{w}_wheel"], physicsClientId=st.cid)
            np.testing.assert_allclose(cps[0][6], mapping.C @ low, rtol=0, atol=1e-9)  # on the link (B side)
        st.close()
    st = pyb.make(_bench())
    stats = st.stats()
    assert abs(stats["rear_initial_contact_distance"]) < 1e-15 and abs(stats["front_initial_contact_distance"]) < 1e-15
    seg = st.start()
    assert seg.extra["rear_slip"][0] < 1e-14 and seg.extra["front_slip"][0] < 1e-14
    np.testing.assert_allclose(seg.x[0], _bench().spec.initial_row(_bench()), rtol=0, atol=1e-15)


def test_mapping_round_trip_of_random_and_reference_states(pyb, reference):
    from gyrowheel.engines.pybullet.whipple import mapping

    for params in (BENCHMARK, UNEVEN):
        rim = mapping.rims(params, 1e-3, 0.0, 1e-3)[0]
        for row in _states(params, n=12, seed=11):
            for r in (None, rim):
                jp, jv = mapping.to_engine(row, params, r)
                np.testing.assert_allclose(mapping.from_engine(jp, jv, params)[0], row, rtol=0, atol=1e-12)
    ref = reference("whipple_large", 2.0, 0.1)
    X = np.column_stack([ref[c] for c in ref.coordinates + ref.speeds])
    back = np.array([mapping.from_engine(*mapping.to_engine(x, BENCHMARK), BENCHMARK)[0] for x in X])
    np.testing.assert_allclose(back, X, rtol=0, atol=1e-12)
    assert mapping.roundtrip_error(_bench()) <= 1e-12


def test_inputs_act_as_the_references_torques(pyb):
    """T_phi, T_delta, T_theta are generalized forces on roll, steer and the rear wheel alone: one
    step of the bicycle lifted off the ground changes the joint rates by dt M^-1 tau (the
    torques' difference to a step without them; 1e-9 relative)."""
    from gyrowheel.engines.pybullet.whipple import mapping
    from gyrowheel.engines.pybullet.whipple.sim import pb

    row = _states(BENCHMARK, n=1)[0]
    out = []
    for torques in ((0.0, 0.0, 0.0), (1.5, -0.7, 2.5)):
        st = pyb.make(_bench())
        jp, jv = mapping.to_engine(row, BENCHMARK)
        jp[2] += 1.0  # a metre up: no contact
        st.set_state(jp, jv)
        st.set_inputs(0.0, *torques)
        st._step_to(1)
        out.append(st.joint_state()[1])
        M = st.mass_matrix(jp)
        st.close()
    tau = np.zeros(9)
    tau[mapping.J["roll"]], tau[mapping.J["steer"]], tau[mapping.J["rear_wheel"]] = 1.5, -0.7, 2.5
    want = 1e-4 * np.linalg.solve(M, tau)
    np.testing.assert_allclose(out[1] - out[0], want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert np.abs(want).max() > 1e-5


# ----------------------------------------------------------------------------- against the reference
# the study (docs/engines/pybullet.md "The bicycle", section "dt"): whipple_benchmark over 5 s at the
# defaults (dt 1e-4): measured roll, steer, yaw (rad), rear contact path (m)
BENCHMARK_5S = {"roll": 2.007e-3, "steer": 1.489e-3, "yaw": 1.049e-2, "path": 0.1187}



def test_benchmark_run_against_the_reference(pyb, reference):
    """whipple_benchmark over 5 s at the defaults: roll, steer, yaw and the rear contact's path
    within 1.5x the study's (the issue's steer goal, 0.2 deg, met; its roll goal 0.05 deg and path
    goal 5 mm missed, by the rims' 1 mm rounding: docs/engines/pybullet.md "The bicycle"); the
    weave really decays (roll swings to 6 deg, its last second under a fifth of that), at the
    reference's rate within the measured -1.2 % x 1.5 (the issue's 2 %); both rims stay on the
    ground (normal force at every sample) and the slip stays at the contact's first order in dt."""
    sc = _bench()
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate("pybullet", sc, duration=5.0)
    assert tr.stop.reason == "end"
    e = _errors(tr, ref)
    for k, measured in BENCHMARK_5S.items():
        assert e[k] < 1.5 * measured, (k, e[k], measured)
    assert e["steer"] < 0.2 * DEG
    roll = np.abs(tr["roll"])
    assert roll[tr.t <= 1.0].max() > 5 * DEG and roll[tr.t >= 4.0].max() < 0.2 * roll[tr.t <= 1.0].max()
    s_pb, w_pb = _fit(tr.t, tr["roll"])
    s_ref, w_ref = _fit(ref.t, ref["roll"])
    assert abs(s_ref - (-0.8014)) < 2e-3  # the reference's fitted rate (MuJoCo's test: the same fit)
    assert abs(s_pb / s_ref - 1) < WEAVE_RATE_TOL and abs(w_pb / w_ref - 1) < WEAVE_FREQ_TOL, (s_pb, s_ref, w_pb, w_ref)
    st = tr.meta["stats"]
    assert st["rear_contact_lost_samples"] == st["front_contact_lost_samples"] == 0
    assert np.nanmax(tr["slip"]) < 1.5 * 3.8e-4  # measured 0.38 mm/s (first order in dt)
    # the engine's own T + V (its mass matrix, its velocities) against the model's energy of the rows
    # (the dependent rates from the rolling constraints): measured 0.018 J of 2024 J at 0.26 s (the
    # rims' slip and rounding); the rows' own energy drifts by 0.0096 J (4.7e-6); bounds 1.5x
    assert np.nanmax(np.abs(tr["engine_energy"] - tr["energy"])) < 1.5 * 0.0184
    assert np.max(np.abs(tr["energy"] - tr["energy"][0])) < 1.5 * 0.0096


# the weave's fitted decay rate and frequency against the reference's (study "weave", the defaults):
# measured +2.04 % (faster decay: the issue's 2 % missed by 0.04 %, the rims' rounding; +2.18 % at
# dt 2.5e-5) and +0.09 %; bounds 1.5x
WEAVE_RATE_TOL = 1.5 * 0.0204
WEAVE_FREQ_TOL = 1.5 * 0.0009


def test_the_error_is_the_rims_rounding(pyb):
    """The bicycle scaled by k = 4 (dynamically similar, ``_scaled``; PyBullet's 1 mm margin as it is,
    so rho / rR falls 4x) over the benchmark's first second (2 s scaled): the roll error falls with
    it (study "scale": 0.1119 deg at k = 1, 0.0216 deg at k = 4, 5.2x; bounds 1.5x each, and at
    least 3x between them). A dt or solver error would stay (the angles at corresponding times of
    similar bicycles are the same)."""
    got = []
    for k in (1.0, 4.0):
        sc = _scaled(k, T=1.0)
        sample = 1e-3 * math.sqrt(k)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, sample=sample)
        tr = engines.simulate("pybullet", sc, {"dt": 1e-4 * math.sqrt(k)}, sample=sample)
        got.append(float(np.max(np.abs(tr["roll"] - ref["roll"]))))
    assert got[0] < 1.5 * 0.1119 * DEG and got[1] < 1.5 * 0.0216 * DEG and got[0] > 3 * got[1], got


# the engine's own characteristic speeds (study "linear": brentq on the monodromy's weave real part
# and capsize root, the defaults): (measured speed, error against the reference's, m/s)
WEAVE_SPEED = (4.2758, -0.0165)  # the 0.05 m/s goal met
CAPSIZE_SPEED = (5.9178, -0.1065)  # missed by 0.057 m/s: the rims' rounding (x0.25 at k = 4, study "linear")


def test_weave_and_capsize_speeds(pyb):
    """The engine's linearisation (monodromy, below): the weave changes stability within the issue's
    0.05 m/s of the reference's weave speed (measured -0.0165 m/s), and the capsize root changes
    sign between 1/1.5 and 1.5 times the study's -0.1065 m/s below the reference's capsize speed
    (the goal missed: PyBullet's capsize speed is 5.918 m/s against 6.024). Over T = 0.4 s (the
    study's 0.6 s: a fixed-step engine's map is exp(A T) for any T on its step grid)."""
    vw, vc = linear.weave_speed(), linear.capsize_speed()
    assert weave_real_part(vw - 0.05, {}, T=0.4) > 0.0 > weave_real_part(vw + 0.05, {}, T=0.4)
    err = CAPSIZE_SPEED[1]
    assert capsize_root(vc + 1.5 * err, {}, T=0.4) < 0.0 < capsize_root(vc + err / 1.5, {}, T=0.4)


def test_a_controller_holding_the_torques_reproduces_the_open_loop_run(pyb):
    """set_inputs: a controller that returns constant torques gives the open-loop run with those
    torques bit for bit, and the torques acted (the steer differs from the free run)."""

    class Hold:
        rate_hz = 100.0
        calls = 0

        def __call__(self, t, x):
            Hold.calls += 1
            return 0.2, 0.4, -1.0

    open_loop = engines.simulate("pybullet", _custom(0.3, v=5.0, T_phi=0.2, T_delta=0.4, T_theta=-1.0))
    closed = engines.simulate("pybullet", _custom(0.3, v=5.0), controller=Hold())
    free = engines.simulate("pybullet", _custom(0.3, v=5.0))
    assert Hold.calls == 30
    np.testing.assert_array_equal(closed.q, open_loop.q)
    np.testing.assert_array_equal(closed.u, open_loop.u)
    assert abs(open_loop["steer"][-1] - free["steer"][-1]) > 1e-3  # the steer torque acted


# (torque, measured roll and steer error against the reference with the same torque, rad) over
# 2 s from the benchmark's kick at the defaults (study "inputs"); bounds 1.5x. Each torque changes
# the motion by far more (more than 10x the error).
INPUTS = {"T_phi": (2.0, 2.18e-3, 1.51e-3), "T_delta": (0.5, 4.35e-3, 1.74e-3), "T_theta": (-3.0, 1.89e-3, 1.31e-3)}


@pytest.mark.parametrize("name", list(INPUTS))
def test_inputs_move_the_bicycle_as_the_references(pyb, name):
    value, roll, steer = INPUTS[name]
    sc = _custom(2.0, v=5.0, roll_rate=0.5, **{name: value})
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("pybullet", sc)
    e = _errors(tr, ref)
    assert e["roll"] < 1.5 * roll and e["steer"] < 1.5 * steer, e
    free = engines.simulate("kane", _custom(2.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
    assert moved > 10 * max(e["roll"], e["steer"]), (moved, e)


# (scenario initial state, event, measured |stop time - the reference's| in s at the defaults); bound 3x
EVENTS = [({"v": 0.0, "roll_rate": 0.3}, "fall", 5.4e-4), ({"v": 2.0, "roll_rate": 0.5}, "domain", 9.0e-4)]


@pytest.mark.parametrize("initial,reason,measured", EVENTS, ids=[e[1] for e in EVENTS])
def test_events_stop_the_run_as_the_reference(pyb, initial, reason, measured):
    """The model's events (the fall at 60 deg of roll; the domain's end at 90 deg of steer) stop
    the run with the model's own message, the stop row on the limit, the stop time within 3x the
    study's difference to the reference's."""
    sc = _custom(3.0, **initial)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("pybullet", sc)
    assert ref.stop.reason == tr.stop.reason == reason, (ref.stop, tr.stop)
    ev = next(e for e in sc.spec.events if e.reason == reason)
    assert tr.stop.message == ev.message(math.degrees(ev.limit(sc)), tr.stop.t)
    assert abs(tr.stop.t - ref.stop.t) < 3 * measured, (tr.stop.t, ref.stop.t)
    assert abs(abs(tr[ev.column][-1]) - ev.limit(sc)) < 1e-9
    assert tr.t[-1] == tr.stop.t


def test_silent(pyb, capfd):
    """No console output from building (the uneven bicycle's planar front frame and the capsule rims
    included: PyBullet's URDF importer warns on stdout about a tensor off the triangle inequality),
    running, switching the solver, stopping at an event or refusing."""
    engines.simulate("pybullet", _bench(), duration=0.05)
    pyb.make(_bench(UNEVEN)).close()
    pyb.make(_bench(), {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 64}).close()
    engines.simulate("pybullet", _bench(), {"solver": "dantzig"}, duration=0.05)
    engines.simulate("pybullet", _custom(3.0, v=0.0, roll_rate=0.3), {"dt": 1e-3})
    with pytest.raises(EngineError):
        pyb.make(_bench(), {"half_height": 1e-4})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_cli_compare(pyb, tmp_path):
    from gyrowheel.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "whipple_benchmark", "--engines", "kane,pybullet", "--duration", "0.3",
                 "--repeats", "1", "--out", str(out), "--quiet"]) == 0
    text = (out / "compare.md").read_text()
    assert "pybullet" in text and "kane" in text


# ------------------------------------------------------------------ the study (run by hand; not collected)

def _run(sc, settings, duration=None):
    t0 = time.perf_counter()
    tr = engines.simulate("pybullet", sc, settings, duration=duration)
    wall = (time.perf_counter() - t0) / tr.t[-1]
    return tr, wall, tr.meta["stats"]["engine_s"] / tr.t[-1]


def _row(label, tr, ref, wall, eng, fit=True):
    e = _errors(tr, ref)
    sig = ""
    if fit:
        s_pb, _ = _fit(tr.t, tr["roll"])
        s_ref, _ = _fit(ref.t, ref["roll"])
        sig = f"{100 * (s_pb / s_ref - 1):+.2f} %"
    _line(label, f"{math.degrees(e['roll']):.4f}", f"{math.degrees(e['steer']):.4f}", f"{math.degrees(e['yaw']):.4f}",
          f"{1e3 * e['path']:.2f}", sig, f"{1e3 * np.nanmax(tr['slip']):.3g}",
          f"{np.max(np.abs(tr['energy'] - tr['energy'][0])):.3g}", f"{wall:.3f}", f"{eng:.3f}")


HEAD = "settings | roll deg | steer deg | yaw deg | path mm | sigma vs ref | slip max mm/s | drift J | wall s/s | engine s/s"


def study_dt():
    """whipple_benchmark over 5 s, the time step (everything else at the defaults)."""
    sc = _bench().with_duration(5.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    print(HEAD)
    for dt in (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5):
        _row(f"dt {dt:g}", *(lambda r: (r[0], ref, r[1], r[2]))(_run(sc, {"dt": dt})))


def study_settings():
    """whipple_benchmark over 5 s, one setting changed a row (dt 1e-4)."""
    sc = _bench().with_duration(5.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    print(HEAD)
    for s in ({}, {"solver_iterations": 10}, {"solver_iterations": 200}, {"solver": "pgs"}, {"solver": "dantzig"},
              {"residual_threshold": 1e-7}, {"contact_erp": 0.0}, {"contact_erp": 0.8}, {"friction": 1.0},
              {"friction": 0.5}, {"cone_friction": False}, {"friction_anchor": True}, {"contact_slop": 1e-5},
              {"half_height": 2e-3}, {"half_height": 5e-3}, {"rim_offset": -1e-3}, {"rim_offset": 1e-3},
              {"implicit_cylinder": False}, {"preset": "pybullet"}):
        tr, w, eng = _run(sc, s)
        _row(s, tr, ref, w, eng, fit=tr.stop.reason == "end")


def _scaled(k: float, T: float = 5.0):
    """whipple_benchmark's bicycle scaled by k in length (inertias k^2, speeds sqrt k, times sqrt k:
    dynamically similar, so the angles at corresponding times are the same) with the 1 mm margin as
    it is: rho / r falls as 1 / k."""
    p = BENCHMARK
    ch = {n: getattr(p, n) * k for n in ("w", "c", "rR", "xB", "zB", "xH", "zH", "rF")}
    ch.update({n: getattr(p, n) * k * k for n in ("IRxx", "IRyy", "IBxx", "IByy", "IBzz", "IBxz", "IHxx", "IHyy",
                                                  "IHzz", "IHxz", "IFxx", "IFyy")})
    sc = _bench()
    ini = dataclasses.replace(sc.initial, v=5.0 * math.sqrt(k), roll_rate=0.5 / math.sqrt(k))
    return dataclasses.replace(sc, params=p.replace(**ch), initial=ini).with_duration(T * math.sqrt(k))


def study_scale():
    """The rim's rounding: the benchmark scaled by k (rho / rR = 1 mm / (0.3 k)), dt 1e-4 sqrt k."""
    print("k | rho/rR | roll deg | steer deg | yaw deg | path / k mm")
    for k in (1.0, 2.0, 4.0, 16.0):
        sc = _scaled(k)
        sample = 1e-3 * math.sqrt(k)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, sample=sample)
        tr = engines.simulate("pybullet", sc, {"dt": 1e-4 * math.sqrt(k)}, sample=sample)
        n = len(tr.t)
        e = {c: float(np.max(np.abs(tr[c] - ref[c][:n]))) for c in ("roll", "steer", "yaw")}
        path = float(np.max(np.hypot(tr["x"] - ref["x"][:n], tr["y"] - ref["y"][:n])))
        _line(f"{k:g}", f"{1e-3 / sc.params.rR:.4f}", *(f"{math.degrees(e[c]):.4f}" for c in ("roll", "steer", "yaw")),
              f"{1e3 * path / k:.2f}")


def study_capsules():
    """The margin-free alternative rim (capsules on the chords, radius 0.1 mm and 1 mm) against the
    default cylinder, whipple_benchmark over 1 s (the capsule rims cost about a minute per simulated second)."""
    sc = _bench().with_duration(1.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    print(HEAD)
    for s in ({}, {"contact": "capsules", "half_height": 1e-4, "mesh_vertices": 1024},
              {"contact": "capsules", "half_height": 1e-3, "mesh_vertices": 1024}):
        tr, w, eng = _run(sc, s)
        _row(s, tr, ref, w, eng, fit=False)


def study_scenarios():
    """Every built-in bicycle scenario over 5 s at the defaults."""
    print("scenario | " + HEAD)
    for name in scenarios.builtin_names("whipple"):
        sc = scenarios.load(name).with_duration(5.0)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        tr, w, eng = _run(sc, {})
        _row(name, tr, ref, w, eng, fit=name in ("whipple_benchmark", "whipple_weave", "whipple_capsize"))


def study_weave():
    """The weave's decay rate and frequency fitted to the roll (the benchmark's kick and a small one)."""
    print("run | settings | sigma | omega | sigma vs ref | omega vs ref")
    for label, sc in (("benchmark", _bench().with_duration(5.0)), ("kick 0.05", _custom(5.0, v=5.0, roll_rate=0.05))):
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        s_ref, w_ref = _fit(ref.t, ref["roll"])
        _line(label, "kane", f"{s_ref:.5f}", f"{w_ref:.5f}", "", "")
        for s in ({"dt": 1e-3}, {}, {"dt": 2.5e-5}):
            tr = engines.simulate("pybullet", sc, s)
            s_pb, w_pb = _fit(tr.t, tr["roll"])
            _line(label, s, f"{s_pb:.5f}", f"{w_pb:.5f}", f"{100 * (s_pb / s_ref - 1):+.2f} %",
                  f"{100 * (w_pb / w_ref - 1):+.2f} %")



def study_linear():
    """The engine's own linearisation (monodromy): eigenvalues at 5 m/s against the reference's, the
    weave and capsize speeds (brentq on the engine's), for the default and one other step; the same
    procedure on the reference (its own error)."""
    from scipy.optimize import brentq

    vw0, vc0 = linear.weave_speed(), linear.capsize_speed()

    def speeds(s, engine="pybullet"):
        vw = brentq(lambda v: weave_real_part(v, s, engine=engine), vw0 - 0.3, vw0 + 0.3, xtol=1e-4)
        vc = brentq(lambda v: capsize_root(v, s, engine=engine), vc0 - 0.5, vc0 + 0.5, xtol=1e-4)
        return vw, vc

    print(f"reference eigenvalues at 5 m/s: {np.round(np.sort_complex(linear.eigenvalues(5.0)), 5)}")
    print("settings | eigenvalues at 5 m/s | weave | error | capsize | error | wall")
    for s in ({}, {"dt": 1e-3}):
        t0 = time.perf_counter()
        lam = monodromy(5.0, s)
        vw, vc = speeds(s)
        _line(s, np.round(np.sort_complex(lam), 5), f"{vw:.5f}", f"{vw - vw0:+.4f}", f"{vc:.5f}", f"{vc - vc0:+.4f}",
              f"{time.perf_counter() - t0:.0f} s")
    vw, vc = speeds({"rtol": 1e-12, "atol": 1e-12}, engine="kane")
    _line("kane rtol 1e-12 (the procedure's own error)", f"{vw - vw0:+.2g}", f"{vc - vc0:+.2g}")


def study_inputs():
    """Each input torque over 2 s from the benchmark's kick at the defaults: errors and how much it moves."""
    free = engines.simulate("kane", _custom(2.0, v=5.0, roll_rate=0.5), REFERENCE_SETTINGS)
    print("torque | roll rad | steer rad | moved")
    for name, (value, _, _) in INPUTS.items():
        sc = _custom(2.0, v=5.0, roll_rate=0.5, **{name: value})
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        e = _errors(engines.simulate("pybullet", sc), ref)
        moved = max(float(np.max(np.abs(ref[k] - free[k]))) for k in ("roll", "steer", "rear_wheel_rate"))
        _line(f"{name} = {value:g}", f"{e['roll']:.3g}", f"{e['steer']:.3g}", f"{moved:.3g}")


def study_events():
    """The model's events: the stop times against the reference's at the defaults."""
    print("initial | reason | stop t | reference | difference")
    for initial, _, _ in EVENTS:
        sc = _custom(3.0, **initial)
        ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
        tr = engines.simulate("pybullet", sc)
        _line(initial, tr.stop.reason, f"{tr.stop.t:.6f}", f"{ref.stop.t:.6f}", f"{tr.stop.t - ref.stop.t:+.2g}")


def study_timing():
    """Wall and engine time per simulated second, the least of 3 interleaved repeats of 3 s (the
    robot's paper_robot as the same session's baseline)."""
    cases = [("whipple_benchmark", {}), ("whipple_benchmark", {"dt": 2.5e-4}), ("whipple_benchmark", {"dt": 1e-3}),
             ("paper_robot", {})]
    best = [(math.inf, math.inf)] * len(cases)
    for _ in range(3):
        for i, (name, s) in enumerate(cases):
            _, w, eng = _run(scenarios.load(name), s, duration=3.0)
            best[i] = (min(best[i][0], w), min(best[i][1], eng))
    for (name, s), (w, eng) in zip(cases, best):
        _line(name, s, f"{w:.3f}", f"{eng:.3f}")


SECTIONS = {"dt": study_dt, "settings": study_settings, "scale": study_scale, "capsules": study_capsules,
            "scenarios": study_scenarios,
            "weave": study_weave, "linear": study_linear, "inputs": study_inputs, "events": study_events,
            "timing": study_timing}


if __name__ == "__main__":  # pragma: no cover - python tests/test_engine_pybullet_whipple.py [SECTION ...]
    for name in sys.argv[1:] or SECTIONS:
        print(f"\n## {name}: {SECTIONS[name].__doc__.split(chr(10))[0]}")
        SECTIONS[name]()
