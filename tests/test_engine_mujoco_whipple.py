"""MuJoCo engine, the Whipple bicycle (model ``whipple``): the model, its mass properties, the state
mapping, the inputs, and the agreement with the Kane reference.

Tolerances: the structural checks are exact to rounding (stated beside each). The agreement
checks come from the study in docs/engines/mujoco.md "The bicycle" (whipple_benchmark over 5 s
at the defaults: roll 0.0266 deg, steer 0.0413 deg, rear contact path 1.33 mm, weave decay
-0.7945 1/s against the reference's -0.8014 1/s fitted the same way; whipple_weave over 5 s:
growth 0.3856 1/s against 0.3824 1/s) with 1.5x headroom on the errors (the runs are
deterministic on one MuJoCo build; the errors are first order in the contact time constant)
and the issue's 2 % on the weave's rate. No timing assertions: the machine is shared.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import require_engine
from whipple_helpers import body_jacobians, mass_matrix_from_bodies
from whipple_helpers import fit_weave as _fit
from whipple_helpers import states as _states

from gyrowheel import engines, scenarios
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.models.whipple import kinematics as kin
from gyrowheel.models.whipple.bodies import bodies as body_table
from gyrowheel.models.whipple.dynamics import energy
from gyrowheel.models.whipple.packed import pack
from gyrowheel.models.whipple.params import BENCHMARK

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180
# the contract's uneven bicycle (tests/test_engine_contract.py), with the geometry moved too
UNEVEN = BENCHMARK.replace(mR=2.5, IRxx=0.08, IRyy=0.15, mB=70.0, IBxx=8.0, IByy=10.0, IBzz=2.5, IBxz=-2.0, mH=5.0,
                           IHxx=0.06, IHyy=0.07, IHzz=0.01, IHxz=-0.005, mF=3.5, IFxx=0.09, IFyy=0.17, w=1.1,
                           c=0.1, lam=0.4, rR=0.32, rF=0.34, xB=0.35, zB=-0.95, xH=0.95, zH=-0.75)


@pytest.fixture(scope="module")
def mj():
    return require_engine("mujoco")


@pytest.fixture(scope="module")
def mujoco_mod(mj):
    import mujoco

    return mujoco


def _bench():
    return scenarios.load("whipple_benchmark")



def _compiled(mujoco_mod, params, row):
    from gyrowheel.engines.mujoco.whipple import build, mapping

    m = build.compile_model(params)
    d = mujoco_mod.MjData(m)
    d.qpos[:], d.qvel[:] = mapping.to_engine(row, params)
    mujoco_mod.mj_forward(m, d)
    return m, d


def _body(mujoco_mod, m, name):
    return mujoco_mod.mj_name2id(m, mujoco_mod.mjtObj.mjOBJ_BODY, name)


# ----------------------------------------------------------------------------- settings, model


def test_the_bicycles_settings(mj):
    sc = _bench()
    sim = mj.make(sc)
    st = sim.settings
    assert st["dt"] == 1e-3 and st["integrator"] == "RK4" and st["rim"] == "ellipsoid" and st["solimp"] == "auto"
    assert sim.opts["solimp"] == (0.99, 0.99, 0.001, 0.5, 2.0)  # auto: the bicycle's (the robot's: 0.9999)
    assert sim.opts["solref"] == (1e-3, 1.0)  # auto: 1 dt with RK4
    from gyrowheel.engines.mujoco.engine import model_options, whipple_options

    assert model_options(mj.resolve({}, "gyrover"))["solimp"][0] == 0.9999
    assert whipple_options(mj.resolve({"solimp": "0.95"}, "whipple"))["solimp"] == (0.95, 0.9999, 0.001, 0.5, 2.0)
    # a model-less schema (the CLI's first check, every model's knobs merged) keeps the robot's defaults
    assert mj.resolve({})["preload"] == 3e4 and mj.resolve({})["rim_halfwidth"] == 1e-3
    for bad, match in (({"chain": "ball"}, "unknown setting 'chain'"), ({"rotor": "free"}, "unknown setting 'rotor'"),
                       ({"preload": 1e3}, "unknown setting 'preload'"), ({"rim": "torus"}, "rim"),
                       ({"solimp": "1.5"}, "solimp")):
        with pytest.raises(SettingsError, match=match) as e:
            mj.make(sc, bad)
        assert "\n" not in str(e.value)
    assert {"inputs.T_phi", "inputs.T_delta", "inputs.T_theta"} <= mj.supports and mj.builds("whipple")


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_model_compiles_from_strings_for_the_scenarios_params(mj, mujoco_mod, params):
    from gyrowheel.engines.mujoco.whipple import mapping

    sc = dataclasses.replace(_bench(), params=params)
    sim = mj.make(sc)
    m = sim.model
    names = [mujoco_mod.mj_id2name(m, mujoco_mod.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    assert names == ["x", "y", "z", "yaw", "roll", "pitch", "rear_wheel", "steer", "front_wheel"]
    assert m.nq == m.nv == mapping.NQ and m.nu == 3 and m.opt.timestep == 1e-3
    assert m.opt.gravity[2] == -params.g and m.npair == 2
    # the keyframe: the default scenario's initial state, rolling without slip
    from gyrowheel.models.whipple.reference import initial_state

    qpos, qvel = mapping.to_engine(initial_state(sc), params)
    assert m.nkey == 1 and mujoco_mod.mj_id2name(m, mujoco_mod.mjtObj.mjOBJ_KEY, 0) == "benchmark"
    np.testing.assert_array_equal(m.key_qpos[0], qpos)
    np.testing.assert_array_equal(m.key_qvel[0], qvel)


def test_a_body_mujoco_cannot_take_is_refused_in_one_line(mj):
    sc = dataclasses.replace(_bench(), params=BENCHMARK.replace(mR=0.0, IRxx=0.0, IRyy=0.0))
    with pytest.raises(EngineError, match="rear_wheel.*params.mR") as e:
        mj.make(sc)
    assert "\n" not in str(e.value)


def test_committed_files_load_and_match_the_generator(mj, mujoco_mod):
    """models/whipple/mjcf/ is what the generator writes at the benchmark's parameters (`gyrowheel
    models`), and the scene loads from disk with the bicycle beside it."""
    from gyrowheel.engines.mujoco.whipple import build

    d = ROOT / "models" / "whipple" / "mjcf"
    assert (d / "bicycle.xml").read_text() == build.bicycle_xml(BENCHMARK)
    assert (d / "scene.xml").read_text() == build.scene_xml(BENCHMARK)
    assert build.HEADER in (d / "bicycle.xml").read_text().splitlines()[0]
    m = mujoco_mod.MjModel.from_xml_path(str(d / "scene.xml"))
    assert m.nq == 9 and abs(sum(m.body_mass) - sum(b.mass for b in body_table(BENCHMARK))) < 1e-12
    assert build.bicycle_xml(BENCHMARK) != build.bicycle_xml(UNEVEN)  # the generator reads Params
    with pytest.raises(TypeError, match="whipple.Params"):
        from gyrowheel.models.gyrover import DEFAULTS

        build.bicycle_xml(DEFAULTS)


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_mass_centres_are_the_body_tables(mj, mujoco_mod, params):
    """At qpos0 (the reference configuration) each body's mass centre sits where the body table
    puts it, in MuJoCo's axes C p (1e-15 m; masses and tensors: the contract test's read-back)."""
    from gyrowheel.engines.mujoco.whipple import build, mapping

    m = build.compile_model(params)
    d = mujoco_mod.MjData(m)
    mujoco_mod.mj_forward(m, d)
    for name, b in {"rear_frame": "B", "rear_wheel": "R", "front_frame": "H", "front_wheel": "F"}.items():
        tb = {x.name: x for x in body_table(params)}[b]
        np.testing.assert_allclose(d.xipos[_body(mujoco_mod, m, name)], mapping.C @ np.array(tb.centre), rtol=0,
                                   atol=1e-15, err_msg=name)


def _jacobians(params, qpos, h=1e-3):
    """Mass-centre velocity and angular velocity Jacobians (3 x 9 each) of the four bodies from the
    model's geometry and body table alone (whipple_helpers.body_jacobians), in MuJoCo's qpos (Meijaard's axes)."""
    from gyrowheel.engines.mujoco.whipple import mapping

    return body_jacobians(params, qpos, lambda t: mapping.C @ (t + np.array([0.0, 0.0, params.rR])), h)


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_mass_matrix_against_the_body_table_and_the_geometry(mj, mujoco_mod, params):
    """MuJoCo's M(q) at asymmetric states equals sum m Jv'Jv + Jw' I Jw built from the body table
    (masses, tensors in the reference axes turned with each body) and geometry.py's poses alone
    (fourth-order differences with h = 1e-3: 1e-9 of the largest entry)."""
    from gyrowheel.engines.mujoco.whipple import mapping

    for row in _states(params, n=3):
        m, d = _compiled(mujoco_mod, params, row)
        M = np.zeros((m.nv, m.nv))
        mujoco_mod.mj_fullM(m, d, M)
        J, P0 = _jacobians(params, np.array(d.qpos))
        want = mass_matrix_from_bodies(params, J, P0)
        np.testing.assert_allclose(M, want, rtol=0, atol=1e-9 * np.abs(want).max())
        assert mapping.QPOS["roll"] == 4  # the dof order the Jacobians assumed


@pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])
def test_energies_are_the_references(mj, mujoco_mod, params):
    """At rolling states (mapping.to_engine), MuJoCo's own kinetic and potential energies are the
    reference's T and V (dynamics.energy, from the derivation): 1e-13 relative."""
    for row in _states(params):
        m, d = _compiled(mujoco_mod, params, row)
        mujoco_mod.mj_energyPos(m, d)
        mujoco_mod.mj_energyVel(m, d)
        T, V, _ = energy(row, pack(params))
        assert abs(d.energy[1] - T) <= 1e-13 * T and abs(d.energy[0] - V) <= 1e-13 * abs(V), (d.energy, T, V)


def test_chain_is_the_models_geometry(mj, mujoco_mod):
    """Every body's pose and velocity in MuJoCo at asymmetric states is geometry.py's and
    kinematics.py's turned into MuJoCo's axes (1e-13), and mapping.poses (the diagnostics'
    vectorized forward kinematics) agrees with both."""
    from gyrowheel.engines.mujoco.whipple import mapping

    C = mapping.C
    for params in (BENCHMARK, UNEVEN):
        for row in _states(params):
            m, d = _compiled(mujoco_mod, params, row)
            v = kin.velocities(row, params)
            P = mapping.poses(d.qpos, d.qvel, params)
            for name, pt, R, w in (("rear_frame", "C_R", "R_B", "w_B"), ("rear_wheel", "C_R", "R_wR", "w_R"),
                                   ("front_frame", "S_ground", "R_H", "w_H"), ("front_wheel", "C_F", "R_wF", "w_F")):
                i = _body(mujoco_mod, m, name)
                np.testing.assert_allclose(d.xpos[i], C @ v[pt], rtol=0, atol=1e-13, err_msg=name)
                np.testing.assert_allclose(d.xmat[i].reshape(3, 3), C @ v[R] @ C, rtol=0, atol=1e-14, err_msg=name)
                vel = np.empty(6)  # (angular, linear) at the body's mass centre, world axes
                mujoco_mod.mj_objectVelocity(m, d, mujoco_mod.mjtObj.mjOBJ_BODY, i, vel, 0)
                np.testing.assert_allclose(vel[:3], C @ v[w], rtol=0, atol=1e-13, err_msg=name)
                want = kin.point_velocity(v, {"rear_frame": "B", "front_frame": "H"}.get(name, name[0].upper()),
                                          C @ d.xipos[i])
                np.testing.assert_allclose(vel[3:], C @ want, rtol=0, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(P[w][0], v[w], rtol=0, atol=1e-13)
            np.testing.assert_allclose(P["C_F"][0], v["C_F"], rtol=0, atol=1e-14)
            np.testing.assert_allclose(P["v_CF"][0], v["v_CF"], rtol=0, atol=1e-12)


def test_rims_touch_where_the_knife_edges_do_and_do_not_slip_at_t0(mj, mujoco_mod):
    """At mapped states both rim geoms touch the floor at the ideal contacts (the 1 mm ellipsoid's
    lowest point is w^2 tan(roll) / r, at most 0.8 um off the wheel plane at 0.4 rad, and 0.1 um
    below the knife edge), and both wheels' contact material points are at rest (1e-12 m/s)."""
    from gyrowheel.engines.mujoco.whipple import mapping

    for row in _states(BENCHMARK):
        m, d = _compiled(mujoco_mod, BENCHMARK, row)
        v = kin.velocities(row, BENCHMARK)
        assert d.ncon == 2
        rims = [mujoco_mod.mj_name2id(m, mujoco_mod.mjtObj.mjOBJ_GEOM, f"{w}_rim") for w in ("rear", "front")]
        got = {int(c.geom[0]) if int(c.geom[0]) in rims else int(c.geom[1]): np.array(c.pos) for c in d.contact}
        for p, want in zip((got[rims[0]], got[rims[1]]), (v["P_R"], v["P_F"])):
            np.testing.assert_allclose(p, mapping.C @ want, rtol=0, atol=1e-6)
            assert p[2] < 0 and -p[2] < 1e-7  # the contact midpoint: half the geom's overlap
        diag = mapping.contact_diagnostics(d.qpos, d.qvel, BENCHMARK)
        assert diag["slip"][0] < 1e-12 and abs(diag["penetration"][0]) < 1e-15
        assert np.abs(d.sensordata[[2 + 6, 2 + 7, 10 + 6, 10 + 7]]).max() < 2e-6  # MuJoCo's contact points


def test_mapping_round_trip_of_random_and_reference_states(mj, reference):
    from gyrowheel.engines.mujoco.whipple import mapping

    for params in (BENCHMARK, UNEVEN):
        for row in _states(params, n=12, seed=11):
            qpos, qvel = mapping.to_engine(row, params)
            np.testing.assert_allclose(mapping.from_engine(qpos, qvel, params)[0], row, rtol=0, atol=1e-12)
    ref = reference("whipple_large", 2.0, 0.1)
    X = np.column_stack([ref[c] for c in ref.coordinates + ref.speeds])
    back = np.array([mapping.from_engine(*mapping.to_engine(x, BENCHMARK), BENCHMARK)[0] for x in X])
    np.testing.assert_allclose(back, X, rtol=0, atol=1e-12)
    assert mapping.roundtrip_error(_bench()) <= 1e-12


def test_inputs_act_as_the_references_torques(mj, mujoco_mod):
    """T_phi, T_delta, T_theta are generalized forces on roll, steer and the rear wheel alone
    (the reference's loads: each does power T x its angle's rate, models/whipple/README.md)."""
    from gyrowheel.engines.mujoco.whipple import mapping

    row = _states(BENCHMARK, n=1)[0]
    m, d = _compiled(mujoco_mod, BENCHMARK, row)
    d.ctrl[:] = (1.5, -0.7, 2.5)
    mujoco_mod.mj_forward(m, d)
    want = np.zeros(9)
    want[mapping.QPOS["roll"]], want[mapping.QPOS["steer"]], want[mapping.QPOS["rear_wheel"]] = 1.5, -0.7, 2.5
    np.testing.assert_allclose(d.qfrc_actuator, want, rtol=0, atol=1e-15)


def test_constant_torques_agree_with_the_reference(mj, reference):
    """A steer, roll and rear wheel torque together for 2 s (the bicycle steers 5 deg and speeds up
    to 5.34 m/s): measured roll 0.0098 deg, steer 0.0157 deg, path 0.30 mm; 1.5x."""
    sc = scenarios.from_dict({"model": "whipple", "name": "torques", "duration": 2.0,
                              "initial": {"v": 5.0}, "inputs": {"T_phi": 1.0, "T_delta": 0.5, "T_theta": -3.0}})
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("mujoco", sc)
    from gyrowheel import metrics

    m = metrics.all_metrics(tr, ref)
    assert m["err_roll_max"] < 0.015 * DEG and m["err_steer_max"] < 0.024 * DEG and m["err_path_max"] < 4.5e-4, m
    assert abs(ref["steer"]).max() > 2 * DEG and ref["v"][-1] > 5.2 and abs(tr["v"][-1] - ref["v"][-1]) < 1e-3



def test_benchmark_run_agrees_and_its_weave_decays_at_the_references_rate(mj, reference):
    sc = _bench()
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate("mujoco", sc, duration=5.0)
    from gyrowheel import metrics

    m = metrics.all_metrics(tr, ref)
    assert tr.stop.reason == "end"
    assert m["err_roll_max"] < 0.040 * DEG  # measured 0.0266 deg (goal 0.05 deg)
    assert m["err_steer_max"] < 0.062 * DEG  # measured 0.0413 deg (goal 0.2 deg)
    assert m["err_path_max"] < 2.0e-3  # measured 1.33 mm (goal 5 mm)
    assert m["err_lean_max"] == m["err_roll_max"] and m["err_heading_max"] == m["err_yaw_max"]
    # something happened: the roll oscillation really decays (6 deg, then 0.6 deg in the last second)
    roll = np.abs(tr["roll"])
    assert roll[tr.t <= 1.0].max() > 5 * DEG and roll[tr.t >= 4.0].max() < 0.2 * roll[tr.t <= 1.0].max()
    s_mj, w_mj = _fit(tr.t, tr["roll"])
    s_ref, w_ref = _fit(ref.t, ref["roll"])
    assert abs(s_ref - (-0.8014)) < 2e-3  # the reference's fitted rate (the linear weave's -0.7753 at 6 deg)
    assert abs(s_mj / s_ref - 1) < 0.02 and abs(w_mj / w_ref - 1) < 0.005  # measured 0.87 %, 0.17 %
    assert np.nanmax(tr["slip"]) < 3e-3 and np.nanmax(tr["penetration"]) < 3e-6  # measured 1.9 mm/s, 1.8 um
    assert tr.meta["stats"]["rear_contact_lost_steps"] == tr.meta["stats"]["front_contact_lost_steps"] == 0


def test_weave_grows_below_the_weave_speed(mj, reference):
    sc = scenarios.load("whipple_weave")
    ref = reference("whipple_weave", 5.0)
    tr = engines.simulate("mujoco", sc, duration=5.0)
    roll = np.abs(tr["roll"])
    assert roll[tr.t >= 4.0].max() > 3 * roll[(tr.t >= 0.5) & (tr.t <= 1.5)].max()  # it grows
    s_mj, _ = _fit(tr.t, tr["roll"])
    s_ref, _ = _fit(ref.t, ref["roll"])
    assert s_ref > 0.35 and abs(s_mj / s_ref - 1) < 0.02  # measured 0.3856 vs 0.3824 1/s (0.8 %)
    from gyrowheel import metrics

    m = metrics.all_metrics(tr, ref)
    assert m["err_roll_max"] < 0.21 * DEG and m["err_path_max"] < 6.5e-3  # measured 0.140 deg, 4.2 mm


def test_a_controller_holding_the_torques_reproduces_the_open_loop_run(mj):
    """set_inputs: a controller that returns the scenario's own torques gives the open-loop run."""

    class Hold:
        rate_hz = 100.0
        calls = 0

        def __call__(self, t, x):
            Hold.calls += 1
            return 0.2, 0.4, -1.0

    sc = scenarios.from_dict({"model": "whipple", "name": "held", "duration": 0.3, "initial": {"v": 5.0},
                              "inputs": {"T_phi": 0.2, "T_delta": 0.4, "T_theta": -1.0}})
    open_loop = engines.simulate("mujoco", sc)
    closed = engines.simulate("mujoco", sc, controller=Hold())
    assert Hold.calls == 30
    np.testing.assert_allclose(closed.q, open_loop.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(closed.u, open_loop.u, rtol=0, atol=1e-12)
    assert abs(open_loop["steer"][-1]) > 1e-3  # the steer torque acted


def test_fall_is_stopped_on_the_fall_angle(mj, reference):
    """At 2 m/s the benchmark bicycle is unstable and falls (the reference at 1.656 s): the run loop
    stops both runs on the fall angle with the model's message; measured 0.48 ms early, 2x."""
    sc = scenarios.from_dict({"model": "whipple", "name": "slow", "duration": 5.0,
                              "initial": {"v": 2.0, "roll_deg": 2.0}, "events": {"fall_angle_deg": 30.0}})
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("mujoco", sc)
    assert ref.stop.reason == tr.stop.reason == "fall" and tr.stop.message.startswith("the bicycle fell")
    np.testing.assert_allclose(abs(tr["roll"][-1]), 30 * DEG, rtol=0, atol=1e-9)
    assert abs(tr.stop.t - ref.stop.t) < 1e-3, (tr.stop.t, ref.stop.t)
