"""Drake engine, the Whipple bicycle (model ``whipple``): the model, its mass properties, the state
mapping, the inputs, events, and the agreement with the Kane reference.

The shared contract test (tests/test_engine_contract.py) covers the declaration, the mapping round
trip of every built-in scenario and the body read-back at the benchmark's and uneven parameters.

Tolerances: the structural checks are exact to rounding (stated beside each). The agreement checks
come from the study in docs/engines/drake.md "The bicycle" (``python tests/test_engine_drake_whipple.py``,
the ``study_*`` functions at the bottom, which pytest does not collect): Drake's discrete plant is
deterministic on one build and its errors are first order in dt (the semi-implicit Euler step), so
each bound is the measurement at the same settings and horizon times the headroom stated beside it
(1.5x on errors, 2.5x on contact-solver quantities: slip, penetration). No timing assertions: the
machine is shared.
"""

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import require_engine
from whipple_helpers import Linearised, body_jacobians, mass_matrix_from_bodies
from whipple_helpers import custom as _custom
from whipple_helpers import fit_weave as _fit
from whipple_helpers import line as _line
from whipple_helpers import states as _states

from gyrowheel import engines, metrics, scenarios
from gyrowheel.contract import SettingsError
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
# the contract's uneven bicycle (tests/test_engine_contract.py), with the geometry moved too
UNEVEN = BENCHMARK.replace(mR=2.5, IRxx=0.08, IRyy=0.15, mB=70.0, IBxx=8.0, IByy=10.0, IBzz=2.5, IBxz=-2.0, mH=5.0,
                           IHxx=0.06, IHyy=0.07, IHzz=0.01, IHxz=-0.005, mF=3.5, IFxx=0.09, IFyy=0.17, w=1.1,
                           c=0.1, lam=0.4, rR=0.32, rF=0.34, xB=0.35, zB=-0.95, xH=0.95, zH=-0.75)
PARAMS = pytest.mark.parametrize("params", [BENCHMARK, UNEVEN], ids=["benchmark", "uneven"])


@pytest.fixture(scope="module")
def dk():
    return require_engine("drake")


def _bench():
    return scenarios.load("whipple_benchmark")



def _at(dk, params, row):
    """A stepper of the benchmark scenario with ``params``, its plant set to the mapped ``row``:
    (stepper, joint coordinates, joint rates) in build.JOINTS order."""
    from gyrowheel.engines.drake.whipple import mapping

    st = dk.make(dataclasses.replace(_bench(), params=params))
    c, r = mapping.to_engine(row, params)
    st.plant.SetPositionsAndVelocities(st.pctx, np.concatenate([c[st.perm_q], r[st.perm_v]]))
    return st, c, r


# ----------------------------------------------------------------------------- settings, model


def test_the_bicycles_settings(dk):
    sc = _bench()
    st = dk.make(sc)
    s = st.settings
    assert s["plant"] == "discrete" and s["dt"] == 1e-3 and s["approximation"] == "sap" and s["rim"] == "ellipsoid"
    assert st.opts["rim_halfwidth"] == 1e-3 and st.opts["relaxation_time"] == 0.1
    assert {"inputs.T_phi", "inputs.T_delta", "inputs.T_theta"} <= dk.supports and dk.builds("whipple")
    for bad, match in (({"motors": "pd"}, "unknown setting 'motors'"), ({"pd_kp": 1.0}, "unknown setting 'pd_kp'"),
                       ({"rim": "torus"}, "rim"), ({"plant": "hybrid"}, "plant")):
        with pytest.raises(SettingsError, match=match) as e:
            dk.make(sc, bad)
        assert "\n" not in str(e.value)
    with pytest.raises(SettingsError, match="hydroelastic_modulus"):
        dk.make(sc, {"contact_model": "hydroelastic"})


@PARAMS
def test_model_builds_from_strings_for_the_scenarios_params(dk, params):
    from gyrowheel.engines.drake.whipple import build

    st = dk.make(dataclasses.replace(_bench(), params=params))
    pl = st.plant
    assert pl.num_positions() == pl.num_velocities() == 9 and pl.num_actuators() == 3
    assert sorted(st.b.actuators) == sorted(build.ACTUATED)
    assert [pl.get_joint(pl.GetJointByName(j).index()).name() for j in build.JOINTS] == list(build.JOINTS)
    np.testing.assert_array_equal(pl.gravity_field().gravity_vector(), [0.0, 0.0, params.g])
    assert st.dt == 1e-3 and pl.time_step() == 1e-3


def test_committed_file_matches_the_generator_and_parses(dk):
    """models/whipple/sdf/bicycle.sdf is what the generator writes at the benchmark's parameters
    (`gyrowheel models`), and Drake parses it from disk into the same plant."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from gyrowheel.engines.drake.whipple import build

    f = ROOT / "models" / "whipple" / "sdf" / "bicycle.sdf"
    assert f.read_text() == build.bicycle_sdf(BENCHMARK)
    assert build.HEADER in "\n".join(f.read_text().splitlines()[:3])
    pl = MultibodyPlant(1e-3)
    Parser(pl).AddModels(str(f))
    pl.Finalize()
    assert pl.num_positions() == 9 and pl.num_actuators() == 3
    total = sum(pl.get_body(b).default_mass() for b in pl.GetBodyIndices(pl.GetModelInstanceByName("whipple")))
    assert abs(total - sum(b.mass for b in body_table(BENCHMARK))) < 1e-12
    assert build.bicycle_sdf(BENCHMARK) != build.bicycle_sdf(UNEVEN)  # the generator reads Params
    with pytest.raises(TypeError, match="whipple.Params"):
        from gyrowheel.models.gyrover import DEFAULTS

        build.bicycle_sdf(DEFAULTS)


@PARAMS
def test_masses_and_centres_read_back(dk, params):
    """Each link holds its body's mass exactly, its central inertia to rounding (1e-15 of it) and its
    mass centre where the body table puts it at the reference configuration (Drake's own forward
    kinematics, 1e-15 m); the five stages are massless."""
    from gyrowheel.engines.drake.whipple.bodies import read_bodies

    tab = {b.name: b for b in body_table(params)}
    st = dk.make(dataclasses.replace(_bench(), params=params))
    pl = st.plant
    ctx = pl.CreateDefaultContext()  # all joint coordinates zero: the reference configuration
    n_massive = 0
    for part in read_bodies(st):
        if not part.carries:
            assert part.mass == 0.0 and not np.any(part.inertia), part.name
            continue
        b = tab[part.carries[0]]
        assert part.mass == b.mass
        np.testing.assert_allclose(part.inertia, b.inertia, rtol=0, atol=1e-15 * np.abs(b.inertia).max())
        body = pl.GetBodyByName(part.name)
        com = pl.EvalBodyPoseInWorld(ctx, body).multiply(body.default_com())
        np.testing.assert_allclose(com, b.centre, rtol=0, atol=1e-15, err_msg=part.name)
        n_massive += 1
    assert n_massive == 4


def _jacobians(params, c, h=1e-3):
    """Mass-centre velocity and angular velocity Jacobians (3 x 9 each) of the four bodies from the
    model's geometry and body table alone (whipple_helpers.body_jacobians), in the joint coordinates (build.JOINTS order; the plant's translations are C_R's, its height among them)."""
    return body_jacobians(params, c, lambda t: t - np.array([0.0, 0.0, params.rR]), h)


@PARAMS
def test_mass_matrix_against_the_body_table_and_the_geometry(dk, params):
    """Drake's M(q) (CalcMassMatrix) at asymmetric states equals sum m Jv'Jv + Jw' I Jw built from
    the body table (masses, tensors in the reference axes turned with each body) and geometry.py's
    poses alone (fourth-order differences with h = 1e-3: 1e-9 of the largest entry)."""
    for row in _states(params, n=3):
        st, c, _ = _at(dk, params, row)
        M = st.plant.CalcMassMatrix(st.pctx)[np.ix_(st.perm_v, st.perm_v)]  # build.JOINTS order
        J, P0 = _jacobians(params, c)
        want = mass_matrix_from_bodies(params, J, P0)
        np.testing.assert_allclose(M, want, rtol=0, atol=1e-9 * np.abs(want).max())


@PARAMS
def test_energies_are_the_references(dk, params):
    """At rolling states (mapping.to_engine) Drake's own kinetic and potential energies are the
    reference's T and V (dynamics.energy, from the derivation): 1e-13 relative."""
    for row in _states(params):
        st, _, _ = _at(dk, params, row)
        T_d, V_d = st.plant.CalcKineticEnergy(st.pctx), st.plant.CalcPotentialEnergy(st.pctx)
        T, V, _ = energy(row, pack(params))
        assert abs(T_d - T) <= 1e-13 * T and abs(V_d - V) <= 1e-13 * abs(V), (T_d, T, V_d, V)


def test_chain_is_the_models_geometry(dk):
    """Every body's pose and spatial velocity in Drake at asymmetric states is geometry.py's and
    kinematics.py's (1e-13 m, 1e-14 in rotation, 1e-12 m/s), and mapping.poses (the diagnostics'
    vectorized forward kinematics) agrees with both."""
    from gyrowheel.engines.drake.whipple import mapping

    for params in (BENCHMARK, UNEVEN):
        for row in _states(params):
            st, c, r = _at(dk, params, row)
            pl, ctx = st.plant, st.pctx
            v = kin.velocities(row, params)
            P = mapping.poses(c, r, params)
            tab = {b.name: b for b in body_table(params)}
            ref = geo.bodies(np.zeros(8), params)
            for name, pt, R, w, b in (("rear_frame", "C_R", "R_B", "w_B", "B"),
                                      ("rear_wheel", "C_R", "R_wR", "w_R", "R"),
                                      ("front_frame", "S_ground", "R_H", "w_H", "H"),
                                      ("front_wheel", "C_F", "R_wF", "w_F", "F")):
                body = pl.GetBodyByName(name)
                X = pl.EvalBodyPoseInWorld(ctx, body)
                # each link's origin is its body's mass centre, carried with the body from the reference
                frame = {"B": "R_B", "H": "R_H"}.get(b, R)
                origin = v[pt] + v[frame] @ (np.array(tab[b].centre) - ref[pt])
                np.testing.assert_allclose(X.translation(), origin, rtol=0, atol=1e-13, err_msg=name)
                np.testing.assert_allclose(X.rotation().matrix(), v[R], rtol=0, atol=1e-14, err_msg=name)
                V = pl.EvalBodySpatialVelocityInWorld(ctx, body)  # at the body origin
                np.testing.assert_allclose(V.rotational(), v[w], rtol=0, atol=1e-13, err_msg=name)
                np.testing.assert_allclose(V.translational(), kin.point_velocity(v, b, X.translation()), rtol=0,
                                           atol=1e-12, err_msg=name)
                np.testing.assert_allclose(P[w][0], v[w], rtol=0, atol=1e-13)
            np.testing.assert_allclose(P["C_F"][0], v["C_F"], rtol=0, atol=1e-14)
            np.testing.assert_allclose(P["v_CF"][0], v["v_CF"], rtol=0, atol=1e-12)
            diag = mapping.contact_diagnostics(c, r, params)  # both knife edges on the ground, at rest
            assert diag["slip"][0] < 1e-12 and abs(diag["penetration"][0]) < 1e-14


def test_mapping_round_trip_of_random_and_reference_states(dk, reference):
    from gyrowheel.engines.drake.whipple import mapping

    for params in (BENCHMARK, UNEVEN):
        for row in _states(params, n=12, seed=11):
            c, r = mapping.to_engine(row, params)
            np.testing.assert_allclose(mapping.from_engine(c, r, params)[0], row, rtol=0, atol=1e-12)
    ref = reference("whipple_large", 2.0, 0.1)
    X = np.column_stack([ref[k] for k in ref.coordinates + ref.speeds])
    back = np.array([mapping.from_engine(*mapping.to_engine(x, BENCHMARK), BENCHMARK)[0] for x in X])
    np.testing.assert_allclose(back, X, rtol=0, atol=1e-12)
    assert mapping.roundtrip_error(_bench()) <= 1e-12


def test_inputs_act_as_the_references_torques(dk):
    """T_phi, T_delta, T_theta are generalized forces on roll, steer and the rear wheel alone (the
    reference's loads: each does power T x its angle's rate, models/whipple/README.md): Drake's
    actuation matrix times the stepper's fixed input, exactly."""
    from gyrowheel.engines.drake.whipple import mapping

    st = dk.make(_bench())
    st.set_inputs(0.0, 1.5, -0.7, 2.5)
    u = st.plant.get_actuation_input_port().Eval(st.pctx)
    tau = (st.plant.MakeActuationMatrix() @ u)[st.perm_v]  # build.JOINTS order
    want = np.zeros(9)
    want[mapping.INDEX["roll"]], want[mapping.INDEX["steer"]], want[mapping.INDEX["rear_wheel"]] = 1.5, -0.7, 2.5
    np.testing.assert_array_equal(tau, want)


# ----------------------------------------------------------------------------- agreement
# docs/engines/drake.md#the-bicycle, table "Time step" (whipple_benchmark over 5 s at the defaults:
# discrete SAP, dt 1 ms): roll 0.1001 deg, steer 0.1003 deg, rear contact path 61.2 mm (61.1 of it
# across the heading: the yaw error, 0.243 deg, over 25 m), weave rate -0.7858 1/s against the
# reference's -0.8014 fitted the same way (-1.95 %); slip 7.2 mm/s, penetration 398 um at most.
# The errors are first order in dt (0.0497 deg, 30.4 mm at 0.5 ms; 0.0247 deg, 15.0 mm at 0.25 ms).
BENCH = {"roll": 0.1001, "steer": 0.1003, "path": 61.2e-3, "sigma": 0.0195, "slip": 7.2e-3, "penetration": 398e-6}


def test_benchmark_run_agrees_and_its_weave_decays(dk, reference):
    """whipple_benchmark over 5 s at the defaults: roll, steer and path within 1.5x the study's
    errors (the issue's goals: roll 0.05 deg and path 5 mm are missed at the defaults, steer 0.2 deg
    and the weave's 2 % are met; the doc says by how much and what limits it: dt); slip and
    penetration within 2.5x; the weave's rate within 1.5x the measured -1.95 %."""
    sc = _bench()
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate("drake", sc, duration=5.0)
    m = metrics.all_metrics(tr, ref)
    assert tr.stop.reason == "end"
    assert m["err_roll_max"] < 1.5 * BENCH["roll"] * DEG, m["err_roll_max"] / DEG
    assert m["err_steer_max"] < 1.5 * BENCH["steer"] * DEG, m["err_steer_max"] / DEG
    assert m["err_path_max"] < 1.5 * BENCH["path"], m["err_path_max"]
    assert np.nanmax(tr["slip"]) < 2.5 * BENCH["slip"] and np.nanmax(tr["penetration"]) < 2.5 * BENCH["penetration"]
    assert np.nanmax(tr["penetration"]) > 0.0 and np.nanmin(tr["rear_penetration"]) > -1e-6  # both rims stay down
    # something happened: the roll swings to 6 deg and decays (under a fifth in the last second)
    roll = np.abs(tr["roll"])
    assert roll[tr.t <= 1.0].max() > 5 * DEG and roll[tr.t >= 4.0].max() < 0.2 * roll[tr.t <= 1.0].max()
    assert abs(tr["x"][-1]) > 24.0  # it rolled 25 m
    s_dk, w_dk = _fit(tr.t, tr["roll"])
    s_ref, w_ref = _fit(ref.t, ref["roll"])
    assert abs(s_ref - (-0.8014)) < 2e-3  # the reference's fitted rate (the linear weave's -0.7753 at 6 deg)
    assert s_dk > s_ref and abs(s_dk / s_ref - 1) < 1.5 * BENCH["sigma"], (s_dk, s_ref)  # under-damped by dt
    assert abs(w_dk / w_ref - 1) < 0.005  # measured +0.28 %


def test_continuous_plant_meets_every_goal(dk, reference):
    """The continuous plant at accuracy 1e-5 (radau3; table "The continuous plant"): whipple_benchmark
    over 5 s within every one of the issue's goals (roll 0.05 deg, steer 0.2 deg, path 5 mm, the
    weave's rate 2 %) and within 1.5x the study's errors: roll 0.0022 deg, steer 0.0028 deg, path
    2.15 mm (along the heading: the integrator's speed error), weave rate -0.08 % (bound 0.5 %)."""
    ref = reference("whipple_benchmark", 5.0)
    tr = engines.simulate("drake", _bench(), {"plant": "continuous", "accuracy": 1e-5}, duration=5.0)
    m = metrics.all_metrics(tr, ref)
    assert tr.stop.reason == "end"
    assert m["err_roll_max"] < min(0.05, 1.5 * 0.0022) * DEG, m["err_roll_max"] / DEG
    assert m["err_steer_max"] < min(0.2, 1.5 * 0.0028) * DEG, m["err_steer_max"] / DEG
    assert m["err_path_max"] < min(5e-3, 1.5 * 2.15e-3), m["err_path_max"]
    s_dk, _ = _fit(tr.t, tr["roll"])
    s_ref, _ = _fit(ref.t, ref["roll"])
    assert abs(s_dk / s_ref - 1) < 0.005, (s_dk, s_ref)
    assert tr.meta["stats"]["evaluations"] > tr.meta["stats"]["steps"] > 1000  # the error-controlled integrator ran


def test_weave_grows_below_the_weave_speed(dk, reference):
    """whipple_weave (4 m/s, below the weave speed) over 5 s: the oscillation grows as the
    reference's; measured growth 0.3902 against 0.3824 1/s (+2.0 %: under-damped by dt, as at 5 m/s;
    bound 3 %), roll 0.269 deg, steer 0.311 deg, path 10.2 mm (bounds 1.5x)."""
    sc = scenarios.load("whipple_weave")
    ref = reference("whipple_weave", 5.0)
    tr = engines.simulate("drake", sc, duration=5.0)
    roll = np.abs(tr["roll"])
    assert roll[tr.t >= 4.0].max() > 3 * roll[(tr.t >= 0.5) & (tr.t <= 1.5)].max()  # it grows
    s_dk, _ = _fit(tr.t, tr["roll"])
    s_ref, _ = _fit(ref.t, ref["roll"])
    assert s_ref > 0.35 and s_dk > s_ref and abs(s_dk / s_ref - 1) < 0.03, (s_dk, s_ref)
    m = metrics.all_metrics(tr, ref)
    assert m["err_roll_max"] < 1.5 * 0.269 * DEG and m["err_steer_max"] < 1.5 * 0.311 * DEG
    assert m["err_path_max"] < 1.5 * 10.2e-3


def test_constant_torques_agree_with_the_reference(dk):
    """A steer, roll and rear wheel torque together for 2 s (the bicycle steers 5 deg and speeds up
    to 5.34 m/s): measured roll 0.0222 deg, steer 0.0303 deg, path 2.15 mm, final speed 6.6e-3 m/s
    off; 1.5x. Each torque moves the bicycle far more than that (the reference without them)."""
    sc = _custom(2.0, v=5.0, T_phi=1.0, T_delta=0.5, T_theta=-3.0)
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("drake", sc)
    m = metrics.all_metrics(tr, ref)
    assert m["err_roll_max"] < 1.5 * 0.0222 * DEG and m["err_steer_max"] < 1.5 * 0.0303 * DEG, m
    assert m["err_path_max"] < 1.5 * 2.15e-3
    assert abs(ref["steer"]).max() > 2 * DEG and ref["v"][-1] > 5.2 and abs(tr["v"][-1] - ref["v"][-1]) < 1.5 * 6.6e-3


class _Replay:
    rate_hz = 100.0
    calls = 0

    def __init__(self, values):
        self.values = values

    def __call__(self, t, x):
        _Replay.calls += 1
        return self.values


def test_a_controller_holding_the_torques_reproduces_the_open_loop_run(dk):
    """set_inputs (a controller's zero-order hold) fixes the actuation input: a controller returning
    constant torques gives the open-loop run with those torques to rounding (1e-12), and a run
    without them differs (the torques act)."""
    torques = (0.2, 0.4, -1.0)
    sc = _custom(0.3, v=5.0, T_phi=0.2, T_delta=0.4, T_theta=-1.0)
    open_loop = engines.simulate("drake", sc)
    _Replay.calls = 0
    closed = engines.simulate("drake", _custom(0.3, v=5.0), controller=_Replay(torques))
    assert _Replay.calls == 30
    np.testing.assert_allclose(closed.q, open_loop.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(closed.u, open_loop.u, rtol=0, atol=1e-12)
    free = engines.simulate("drake", _custom(0.3, v=5.0))
    assert abs(open_loop["steer"][-1]) > 1e-3 and abs(free["steer"][-1]) < 1e-6


# (scenario initial state, event, measured stop time - the reference's at the defaults); bound 1.5x
# (a slow run at 2 m/s from 2 deg of roll to a 30 deg fall angle: 2.02e-3 s early, in the study only)
EVENTS = [({"v": 0.0, "roll_rate": 0.3}, "fall", 1.45e-4), ({"v": 2.0, "roll_rate": 0.5}, "domain", 1.75e-3)]


@pytest.mark.parametrize("initial,reason,measured", EVENTS, ids=["fall", "domain"])
def test_events_stop_the_run_as_the_reference(dk, initial, reason, measured):
    """The model's events (the fall angle; the steer's domain end at 90 deg) stop the run with the
    model's own message, the stop row on the limit (the run loop's location, 1e-9), the stop time
    within 1.5x the measured difference from the reference's (first order in dt: Drake falls early)."""
    sc = _custom(3.0, **dict(initial))
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    tr = engines.simulate("drake", sc)
    assert ref.stop.reason == tr.stop.reason == reason
    ev = next(e for e in sc.spec.events if e.reason == reason)
    assert tr.stop.message == ev.message(math.degrees(ev.limit(sc)), tr.stop.t)
    assert tr.t[-1] == tr.stop.t and abs(abs(tr[ev.column][-1]) - ev.limit(sc)) < 1e-9
    assert abs(tr.stop.t - ref.stop.t) < 1.5 * measured, (tr.stop.t, ref.stop.t)


def test_silent(dk, capfd):
    """No console output from building, running, stopping at an event or refusing."""
    engines.simulate("drake", _bench(), duration=0.2)
    engines.simulate("drake", _custom(2.0, v=0.0, roll_rate=0.3))
    with pytest.raises(SettingsError):
        dk.make(_bench(), {"contact_model": "hydroelastic"})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_cli_compare(dk, tmp_path):
    from gyrowheel.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "whipple_benchmark", "--engines", "kane,drake", "--duration", "0.2",
                 "--repeats", "1", "--out", str(out), "--quiet"]) == 0
    text = (out / "compare.md").read_text()
    assert "drake" in text and "kane" in text



# the study's brentq on the engine's monodromy at the defaults (study_linear): weave 4.30382 m/s
# (+0.0114 against the reference's 4.29238), capsize 6.02705 m/s (+0.0028 against 6.02426); the
# issue's goal is 0.05 m/s
_LIN = Linearised("drake", T=0.5, eps=1e-3)
monodromy, weave_real_part, capsize_root = _LIN.monodromy, _LIN.weave_real_part, _LIN.capsize_root
SPEEDS = {"weave": 0.0114, "capsize": 0.0028}


def _slope(v, which):
    """d/dv of the reference's linearised weave real part or capsize root at v (central differences)."""
    def part(v):
        ev = linear.eigenvalues(v)
        if which == "weave":
            return float(np.max(ev[np.abs(ev.imag) > 1e-9].real))
        real = ev[np.abs(ev.imag) <= 1e-9].real
        return float(real[np.argmin(np.abs(real))])

    return (part(v + 1e-4) - part(v - 1e-4)) / 2e-4


def test_weave_and_capsize_speeds(dk):
    """The engine's own linearisation (monodromy at the defaults, one at each of the reference's
    speeds): its weave real part and capsize root there, divided by the reference's slope in v, put
    the engine's speeds within 1.5x the study's shift from the reference's (and so within the
    issue's 0.05 m/s). Both shifted up: the discrete plant under-damps the weave by O(dt)."""
    vw0, vc0 = linear.weave_speed(), linear.capsize_speed()
    shift_w = -weave_real_part(vw0, {}) / _slope(vw0, "weave")
    shift_c = -capsize_root(vc0, {}) / _slope(vc0, "capsize")
    assert 0.0 < shift_w < 1.5 * SPEEDS["weave"], shift_w
    assert 0.0 < shift_c < 1.5 * SPEEDS["capsize"], shift_c


# --- the study behind the numbers (docs/engines/drake.md#the-bicycle) --------------------------------

def _errors(tr, ref):
    """Max errors against the reference on the same samples: roll, steer, yaw (deg), the rear
    contact's path (mm) split along and across the reference's heading."""
    n = len(tr.t)
    out = {k: float(np.max(np.abs(tr[k] - ref[k][:n]))) / DEG for k in ("roll", "steer", "yaw")}
    dx, dy, yw = tr["x"] - ref["x"][:n], tr["y"] - ref["y"][:n], ref["yaw"][:n]
    out["path"] = 1e3 * float(np.max(np.hypot(dx, dy)))
    out["along"] = 1e3 * float(np.max(np.abs(dx * np.cos(yw) + dy * np.sin(yw))))
    out["cross"] = 1e3 * float(np.max(np.abs(-dx * np.sin(yw) + dy * np.cos(yw))))
    return out


def _study_rows(sc, variants, fit=True):
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS)
    s_ref = _fit(ref.t, ref["roll"])[0] if fit else math.nan
    print(f"reference's fitted weave rate: {s_ref:.5g} 1/s")
    print("settings | roll | steer | yaw (deg) | path (along, cross) mm | sigma vs ref | slip max mm/s | "
          "penetration max um | drift (rel) | wall s per simulated s")
    for s in variants:
        t0 = time.perf_counter()
        try:
            tr = engines.simulate("drake", sc, s)
        except Exception as e:  # noqa: BLE001 - a study row
            _line(s, f"refused: {e}")
            continue
        w = (time.perf_counter() - t0) / sc.duration
        if tr.stop.reason != "end":
            _line(s, f"{tr.stop.reason} at {tr.stop.t:.3g} s: {tr.stop.message}")
            continue
        e = _errors(tr, ref)
        m = metrics.all_metrics(tr, ref)
        sig = f"{(_fit(tr.t, tr['roll'])[0] / s_ref - 1) * 100:+.2f} %" if fit else "-"
        _line(s, f"{e['roll']:.4g}", f"{e['steer']:.4g}", f"{e['yaw']:.4g}",
              f"{e['path']:.3g} ({e['along']:.3g}, {e['cross']:.3g})", sig, f"{np.nanmax(tr['slip']) * 1e3:.3g}",
              f"{np.nanmax(tr['penetration']) * 1e6:.3g}", f"{m['drift_max_rel']:.2g}", f"{w:.3f}")


def study_timestep():
    """whipple_benchmark over 5 s, the discrete plant (SAP) against dt."""
    sc = _bench().with_duration(5.0)
    _study_rows(sc, [{"dt": dt} for dt in (2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)])


def study_contact():
    """whipple_benchmark over 5 s: one contact or solver setting changed at a time (dt 1 ms)."""
    sc = _bench().with_duration(5.0)
    _study_rows(sc, [{}, {"approximation": "tamsi"}, {"approximation": "similar"}, {"approximation": "lagged"},
                     {"relaxation_time": 0.01}, {"relaxation_time": 1.0}, {"relaxation_time": 1e-3},
                     {"near_rigid_threshold": 0.0}, {"friction": 0.5}, {"friction": 5.0}, {"rim_halfwidth": 1e-4},
                     {"rim_halfwidth": 5e-3}, {"rim": "cylinder"}, {"height": "rest"}, {"dt": 1.5e-3}])


def study_continuous():
    """whipple_benchmark over 5 s, the continuous plant (compliant point contact, regularized friction)."""
    sc = _bench().with_duration(5.0)
    _study_rows(sc, [{"plant": "continuous"}, {"plant": "continuous", "accuracy": 1e-4},
                     {"plant": "continuous", "accuracy": 1e-4, "stiction_tolerance": 1e-3},
                     {"plant": "continuous", "accuracy": 1e-4, "dissipation": 1.0},
                     {"plant": "continuous", "accuracy": 1e-5}])


def study_scenarios():
    """Every built-in bicycle scenario over 5 s at the defaults."""
    for name in scenarios.builtin_names("whipple"):
        print(f"### {name}")
        _study_rows(scenarios.load(name).with_duration(5.0), [{}], fit=name != "whipple_large")


def study_linear():
    """The engine's own linearisation (monodromy) at the defaults: eigenvalues at 5 m/s and the weave
    and capsize speeds (brentq on the engine's)."""
    from scipy.optimize import brentq

    vw0, vc0 = linear.weave_speed(), linear.capsize_speed()
    for s in ({}, {"dt": 5e-4}):
        t0 = time.perf_counter()
        lam = monodromy(5.0, s)
        vw = brentq(lambda v: weave_real_part(v, s), vw0 - 0.3, vw0 + 0.3, xtol=1e-4)
        vc = brentq(lambda v: capsize_root(v, s), vc0 - 0.3, vc0 + 0.3, xtol=1e-4)
        _line(s, np.round(np.sort_complex(lam), 4), np.round(np.sort_complex(linear.eigenvalues(5.0)), 4),
              f"weave {vw:.5f} ({vw - vw0:+.4f})", f"capsize {vc:.5f} ({vc - vc0:+.4f})",
              f"{time.perf_counter() - t0:.0f} s")


def study_timing():
    """Wall and engine time per simulated second, the least of 3 interleaved repeats of 5 s
    (the robot's paper_robot at its defaults as the same session's baseline, 3 s)."""
    cases = [("whipple_benchmark", {}, 5.0), ("whipple_benchmark", {"dt": 5e-4}, 5.0),
             ("whipple_benchmark", {"dt": 1e-4}, 5.0), ("whipple_benchmark", {"plant": "continuous"}, 5.0),
             ("whipple_benchmark", {"plant": "continuous", "accuracy": 1e-4}, 5.0), ("paper_robot", {}, 3.0)]
    best = [(math.inf, math.inf)] * len(cases)
    for _ in range(3):
        for i, (name, s, d) in enumerate(cases):
            t0 = time.perf_counter()
            tr = engines.simulate("drake", scenarios.load(name), s, duration=d)
            w = (time.perf_counter() - t0) / d
            best[i] = (min(best[i][0], w), min(best[i][1], tr.meta["stats"]["engine_s"] / d))
    for (name, s, _), (w, e) in zip(cases, best):
        _line(name, s, f"wall {w:.3f}", f"engine {e:.3f}")


SECTIONS = {"timestep": study_timestep, "contact": study_contact, "continuous": study_continuous,
            "scenarios": study_scenarios, "linear": study_linear, "timing": study_timing}


if __name__ == "__main__":  # pragma: no cover - python tests/test_engine_drake_whipple.py [SECTION ...]
    for name in sys.argv[1:] or SECTIONS:
        print(f"\n## {name}: {SECTIONS[name].__doc__.split(chr(10))[0]}")
        SECTIONS[name]()
