"""The PyBullet engine: model, mapping, pitfall guards, the stepper and short-horizon agreement
with Kane. What every engine must do (interface, unknown settings, missing package, fall stop,
mapping round trip, controller) is tests/test_engine_contract.py.

Every tolerance cites the measurement it comes from (docs/engines/pybullet.md, bench/results/
pybullet_*.csv) and states its headroom. No timing assertions. The file runs in ~5 s.
"""

import math

import numpy as np
import pytest

from conftest import require_engine
from chain_helpers import chain_mass_matrix


@pytest.fixture(scope="module")
def E():
    return require_engine("pybullet")


@pytest.fixture(scope="module")
def pb(E):
    import pybullet

    return pybullet


def _sc(name="paper_robot"):
    from gyrowheel import scenarios

    return scenarios.load(name)


def _make(E, sc=None, **settings):
    """A stepper (PyBulletStepper) for the scenario at the given settings."""
    return E.make(sc if sc is not None else _sc(), settings)


# ---------------------------------------------------------------------------------------------
# the model

def test_mass_properties_read_back(E, pb):
    from gyrowheel.engines.pybullet.gyrover import build as U

    p = _sc().params
    sim = _make(E)
    expect = {  # link: (mass, inertia diagonal); links the model has no mass for are exactly 0
        "slide_x": (0.0, (0, 0, 0)), "slide_y": (0.0, (0, 0, 0)), "slide_z": (0.0, (0, 0, 0)),
        "heading": (0.0, (0, 0, 0)), "carrier": (p.Mp, (0, 0, 0)),
        "wheel": (p.Mw, (p.I_C, p.I_C, 2 * p.I_C)), "gimbal": (0.0, (0, 0, 0)),
        "rotor": (p.Mg, (p.I_G, p.I_G, 2 * p.I_G)),
    }
    total = 0.0
    for j, name in enumerate(U.LINKS):
        info = pb.getDynamicsInfo(sim.body, j, physicsClientId=sim.cid)
        assert pb.getJointInfo(sim.body, j, physicsClientId=sim.cid)[12].decode() == name
        m, I = expect[name]
        assert info[0] == pytest.approx(m, rel=1e-15, abs=0), name
        np.testing.assert_allclose(info[2], I, rtol=1e-14, atol=0, err_msg=name)
        np.testing.assert_allclose(info[3], (0, 0, 0), atol=1e-15, err_msg=name)  # inertial frame origin
        np.testing.assert_allclose(info[4], (0, 0, 0, 1), atol=1e-15, err_msg=name)  # and orientation
        total += info[0]
    assert total == pytest.approx(p.M, rel=1e-15)
    assert pb.getDynamicsInfo(sim.body, -1, physicsClientId=sim.cid)[0] == 0.0  # the world link
    sim.close()


def test_bare_disk_rotor_is_a_point_mass(E, pb):
    sc = _sc("paper_disk")
    sim = _make(E, sc)
    types = [pb.getJointInfo(sim.body, j, physicsClientId=sim.cid)[2] for j in range(8)]
    assert types[6] == types[7] == pb.JOINT_FIXED  # tilt and rotor fixed: no zero-inertia joint
    info = pb.getDynamicsInfo(sim.body, 7, physicsClientId=sim.cid)
    assert info[0] == sc.params.Mg and tuple(info[2]) == (0.0, 0.0, 0.0)
    sim.close()


@pytest.mark.parametrize("name", ["paper_robot", "paper_disk"])
def test_mass_matrix_against_independent(E, pb, name):
    sc = _sc(name)
    sim = _make(E, sc)
    n = sim.n_dof
    for q in ([0.3, -0.2, 0.15, 0.7, 0.35, -1.1, 0.25, 2.0], [-1.0, 2.0, 0.1, -2.5, -0.6, 4.0, -0.4, -1.3]):
        M = np.array(pb.calculateMassMatrix(sim.body, q[:n], physicsClientId=sim.cid))
        np.testing.assert_allclose(M, chain_mass_matrix(np.array(q), sc.params, n), rtol=0, atol=1e-15)
    sim.close()


def test_committed_urdf_matches_generator(E):
    from pathlib import Path

    from gyrowheel.models.gyrover import MODEL_FILE_HEADER as HEADER
    from gyrowheel.engines.pybullet.gyrover.build import urdf

    path = Path(__file__).resolve().parents[1] / "models" / "gyrover" / "urdf" / "gyrowheel_pybullet.urdf"
    text = path.read_text()
    assert text.splitlines()[1] == f"<!-- {HEADER} -->"
    assert text == urdf()


def test_build_uses_the_scenarios_params(E):
    from gyrowheel import scenarios

    sc = scenarios.from_dict({"name": "x", "description": "x", "duration": 1.0,
                              "params": {"Rw": 0.2, "Mw": 2.0}, "initial": {"q2_deg": 10.0, "u3": 10.0}})
    sim = _make(E, sc)
    assert 'radius="0.2"' in sim.urdf_text and '<mass value="2.0"/>' in sim.urdf_text
    sim.close()


# ---------------------------------------------------------------------------------------------
# the state mapping

STATES = [  # (q1..q5, q7), (u1..u3), Omega, q7dot: asymmetric, every component non-zero
    ((0.3, 0.35, -0.7, 0.12, -0.05, 0.2), (0.4, -0.9, 14.0), 1500.0, 0.3),
    ((-2.9, -0.6, 5.1, -3.0, 2.0, -0.4), (-1.3, 0.25, -7.5), -800.0, -0.1),
    ((7.0, 1.2, -12.0, 0.5, 0.5, 0.9), (0.05, 2.0, 3.0), 200.0, 0.0),
]


@pytest.mark.parametrize("q,u,Omega,q7d", STATES)
def test_mapping_round_trip(E, q, u, Omega, q7d):
    from gyrowheel.engines.pybullet.gyrover import mapping
    from gyrowheel.engines.pybullet.gyrover.build import BULLET_MARGIN

    Rw = 0.17
    for rim in (None, mapping.Rim.cylinder(Rw, 1e-3, BULLET_MARGIN)):
        jp, jv = mapping.to_engine(q, u, Rw, rim=rim, Omega=Omega, q7d=q7d)
        q2, u2, extra = mapping.from_engine(jp, jv, Rw, rim=rim)
        np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(u2, u, rtol=0, atol=1e-12)
        assert jv[7] == Omega and jv[6] == q7d
        assert extra["slip"] < 1e-12  # no-slip at the rim's contact point
        if rim is not None:
            # the centre's height puts the rounded rim on the ground: Rw cos q2 + rho (1 - cos q2) for hh = 0
            assert jp[2] == pytest.approx(Rw * math.cos(q[1]) + BULLET_MARGIN * (1 - math.cos(q[1])), abs=1e-15)


@pytest.mark.parametrize("q,u,Omega,q7d", STATES[:2])
def test_mapping_round_trip_through_the_engine(E, q, u, Omega, q7d):
    """Paper state -> PyBullet joint states (resetJointState) -> read back -> paper state."""
    from gyrowheel.engines.pybullet.gyrover import mapping

    sim = _make(E)
    jp, jv = mapping.to_engine(q, u, 0.17, rim=sim.rim, Omega=Omega, q7d=q7d)
    sim.set_state(jp, jv)
    jp2, jv2, _ = sim.joint_state()
    q2, u2, _ = mapping.from_engine(jp2, jv2, 0.17, rim=sim.rim)
    np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(u2, u, rtol=0, atol=1e-12)
    sim.close()


@pytest.mark.parametrize("name", ["paper_robot", "paper_disk"])
def test_roundtrip_error_is_at_rounding_level(E, name):
    """The contract's round trip (knife edge and rounded rim, and the floating variant's chain ->
    floating -> chain) at this engine's tolerance: 1e-11 (the floating base's velocities)."""
    from gyrowheel.engines.pybullet.gyrover.mapping import roundtrip_error

    assert roundtrip_error(_sc(name)) < 1e-11


@pytest.mark.parametrize("name", ["paper_robot", "steady_turn_disk"])
def test_initial_contact_point_at_rest_in_the_engine(E, pb, name):
    """PyBullet's own contact point and link velocity at t = 0: touching, no slip."""
    sim = _make(E, _sc(name))
    c, b = sim.cid, sim.body
    pb.performCollisionDetection(physicsClientId=c)
    cps = pb.getContactPoints(sim.ground, b, -1, sim.jw, physicsClientId=c)
    assert len(cps) == 1
    assert abs(cps[0][8]) < 1e-12  # the rim just touches
    P = np.array(cps[0][6])  # on the wheel
    ls = pb.getLinkState(b, sim.jw, computeLinkVelocity=1, physicsClientId=c)
    # ls[0], the COM (= the link origin here); ls[4], the link frame, comes back 1.4e-9 m off
    vP = np.array(ls[6]) + np.cross(ls[7], P - np.array(ls[0]))
    assert np.linalg.norm(vP) < 1e-12
    np.testing.assert_allclose(P, sim.rim.lowest(sim.jpos0[3], sim.jpos0[4], sim.jpos0[:3]), atol=1e-12)
    sim.close()


# ---------------------------------------------------------------------------------------------
# guards for the PyBullet pitfalls (docs/engines/pybullet.md, "Pitfalls")

def _in_the_air(E, pb, steps=2000, **settings):
    """Rotor and wheel rates after ``steps`` steps in the air, gravity off, rotor free."""
    sim = _make(E, rotor="free", **settings)
    pb.setGravity(0, 0, 0, physicsClientId=sim.cid)
    jp, jv = sim.jpos0.copy(), np.zeros(8)
    jp[2] += 1.0
    jv[5], jv[7] = 15.0, 1500.0
    sim.set_state(jp, jv)
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=sim.cid)
    v = sim.joint_state()[1]
    sim.close()
    return v[5], v[7]


def test_guard_damping_and_motors_off(E, pb):
    w, r = _in_the_air(E, pb)  # defaults: damping 0, default motors disabled
    assert w == pytest.approx(15.0, abs=1e-9) and r == pytest.approx(1500.0, abs=1e-9)
    s = E.resolve({})
    assert s["damping"] == 0.0 and s["joint_damping"] == 0.0 and s["motors_off"] is True
    # what the guards prevent (bench/results/pybullet_facts.csv: 98 % / 40 % lost per second)
    w, r = _in_the_air(E, pb, damping=0.04)
    assert r < 1400.0 and w < 15.0
    w, r = _in_the_air(E, pb, steps=10, motors_off=False)
    assert abs(w) < 1.0 and abs(r) < 1.0


def test_guard_max_joint_velocity(E, pb):
    assert E.resolve({})["max_joint_velocity"] > 1500.0
    sim = _make(E)
    pb.stepSimulation(physicsClientId=sim.cid)
    assert sim.joint_state()[1][7] == pytest.approx(1500.0, abs=1e-6)
    sim.close()
    sim = _make(E, max_joint_velocity=100.0)  # PyBullet's default clamps the rotor
    pb.stepSimulation(physicsClientId=sim.cid)
    assert sim.joint_state()[1][7] == pytest.approx(100.0, abs=1e-9)
    sim.close()


def test_guard_inertia_from_file(E, pb):
    assert E.resolve({})["inertia_from_file"] is True
    sim = _make(E, inertia_from_file=False)  # PyBullet's default: the rotor (no shape) is wrong
    I = pb.getDynamicsInfo(sim.body, 7, physicsClientId=sim.cid)[2]
    assert I[2] < 1e-3 * 2 * _sc().params.I_G
    sim.close()


def test_guard_implicit_cylinder_and_margin(E, pb):
    """The implicit cylinder keeps the rim round (depth constant as it turns); PyBullet's default
    32-gon hull has 0.77 mm facets (facts table); below the 1 mm margin the cylinder inverts."""
    from gyrowheel.contract import EngineError

    for implicit, lo in ((True, 1e-9), (False, 5e-4)):
        sim = _make(E, implicit_cylinder=implicit)
        d = sim.rim_depth_profile()
        if implicit:
            assert max(map(abs, d)) < lo
        else:
            assert max(d) - min(d) > lo
        sim.close()
    with pytest.raises(EngineError, match="margin"):
        _make(E, half_height=5e-4)


def test_guard_contact_breaking_threshold_is_set_on_every_build(E, pb):
    """Bullet's threshold is process-global and survives a disconnect: a build with a tiny one
    must not leak into the next build."""
    _make(E, contact_breaking_threshold=1e-5).close()
    sim = _make(E)  # default 0.02 (x the wheel's size: 3.4 mm)
    jp = sim.jpos0.copy()
    jp[2] += 1e-3  # 1 mm above the ground
    sim.set_state(jp, sim.jvel0)
    pb.performCollisionDetection(physicsClientId=sim.cid)
    assert len(pb.getContactPoints(sim.ground, sim.body, physicsClientId=sim.cid)) == 1
    sim.close()


def test_guard_friction_coefficients(E, pb):
    """Bullet multiplies the two bodies' coefficients: the ground is 1, the wheel carries mu."""
    sim = _make(E, friction=2.5)
    assert pb.getDynamicsInfo(sim.ground, -1, physicsClientId=sim.cid)[1] == 1.0
    info = pb.getDynamicsInfo(sim.body, sim.jw, physicsClientId=sim.cid)
    assert info[1] == 2.5 and info[6] == 0.0 and info[7] == 0.0 and info[5] == 0.0  # rolling, spinning, restitution
    sim.close()


def test_each_build_has_its_own_client(E, pb):
    a, b = _make(E), _make(E)
    assert a.cid != b.cid and pb.isConnected(a.cid) and pb.isConnected(b.cid)
    cid = a.cid
    a.close()
    assert not pb.isConnected(cid) and pb.isConnected(b.cid)
    b.close()


def test_substeps_change_nothing_but_the_call_count(E):
    from gyrowheel import engines
    from gyrowheel.engines.pybullet.gyrover.sim import bullet_substep_count

    r1 = engines.simulate("pybullet", _sc(), {"substeps": 1}, duration=0.05)
    r0 = engines.simulate("pybullet", _sc(), duration=0.05)
    s0, s1 = r0.meta["stats"], r1.meta["stats"]
    assert s1["steps"] == s0["steps"] == 500
    assert s0["step_calls"] == 50 and s1["step_calls"] == 500
    np.testing.assert_allclose(r0.q, r1.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(r0.u, r1.u, rtol=0, atol=1e-12)
    assert bullet_substep_count(4 * 2.5e-4, 4, 3) == [4, 4, 4]


def test_friction_on_the_floating_base_is_refused_in_one_line(E):
    from gyrowheel import scenarios
    from gyrowheel.contract import EngineError

    sc = scenarios.from_dict({"name": "f", "description": "f", "duration": 1.0,
                              "friction": {"model": "bearing", "mu": 0.1}})
    with pytest.raises(EngineError) as e:
        _make(E, sc, model="floating")  # the chain takes the friction torques from its joints
    assert "\n" not in str(e.value) and "bearing" in str(e.value)


def test_settings_parse_their_values(E):
    from gyrowheel.settings import SettingsError

    with pytest.raises(SettingsError, match="integer"):
        E.resolve({"substeps": 1.5})
    with pytest.raises(SettingsError, match="positive"):
        E.resolve({"dt": "0"})
    with pytest.raises(SettingsError, match="choose one of"):
        E.resolve({"rotor": "held"})
    assert E.resolve({"mesh_vertices": "1e3", "motors_off": "no"})["mesh_vertices"] == 1000


def test_pybullet_preset_fills_pybullets_defaults(E):
    from gyrowheel.engines.pybullet.engine import PYBULLET_DEFAULTS

    s = E.resolve({"preset": "pybullet", "dt": 1e-3})
    assert s["dt"] == 1e-3  # given explicitly: kept
    for k, v in PYBULLET_DEFAULTS.items():
        if k != "dt":
            assert s[k] == v, k
    # a value given equal to this engine's default is kept too (the preset sees what was given)
    s = E.resolve({"preset": "pybullet", "damping": "0"})
    assert s["damping"] == 0.0 and s["dt"] == PYBULLET_DEFAULTS["dt"]
    assert E.resolve({})["dt"] == 1e-4  # no preset: this engine's defaults
    # the stepper runs with them and says so
    st = _make(E, preset="pybullet", solver_iterations=7)
    assert st.settings["dt"] == PYBULLET_DEFAULTS["dt"] and st.settings["damping"] == 0.04
    assert st.settings["solver_iterations"] == 7
    st.close()


def test_off_grid_time_step_samples_on_the_grid(E):
    """dt = 1/240 s (the preset's) does not divide 1 ms: the rows are still the sample grid, the
    states between steps from the run loop's Hermite; the steps are the engine's own."""
    from gyrowheel import engines

    tr = engines.simulate("pybullet", _sc(), {"preset": "pybullet"}, duration=0.05)
    np.testing.assert_allclose(tr.t, np.arange(51) * 1e-3, rtol=0, atol=1e-15)
    st = tr.meta["stats"]
    assert st["steps"] == 12 and st["times_on_sample_grid"] is False
    assert np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.u))


def test_controller_holds_like_the_scenarios_constant_inputs(E):
    """set_inputs: a controller holding T1eq = 0.3 rad/s and T2 = 0.2 N m at 50 Hz moves the engine
    as the scenario's own constant inputs do (the same tilt target and torque every step)."""
    from gyrowheel import engines, scenarios

    base = {"name": "c", "description": "c", "duration": 0.2, "initial": {"q2_deg": 20.0, "u3": 15.0}}
    sc = scenarios.from_dict(base)
    sc_in = scenarios.from_dict({**base, "inputs": {"T1eq": {"type": "constant", "value": 0.3},
                                                    "T2": {"type": "constant", "value": 0.2}}})

    def ctrl(t, x):
        return 0.3, 0.2

    ctrl.rate_hz = 50.0
    a = engines.simulate("pybullet", sc, controller=ctrl)
    b = engines.simulate("pybullet", sc_in)
    assert a.meta["stats"]["step_calls"] == a.meta["stats"]["steps"]  # a tilt rate: one step per call
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-8)
    assert abs(a["q7"][-1] - a["q7"][0] - 0.3 * 0.2) < 1e-9  # the tilt motor tracks to 6.5e-11 rad


def test_constant_drive_torque_acts_on_every_batched_step(E):
    """Bullet clears joint torques after each stepSimulation call: a constant T2 (no tilt rate, so
    a sample interval's steps are one call) is given again before every call. Measured over 0.5 s:
    the wheel gains 0.59 rad/s, u3 2.0e-3 rad/s off the reference (x3 below); batched and one step
    per call identical."""
    from gyrowheel import engines, scenarios

    sc = scenarios.from_dict({"name": "t2", "description": "t2", "duration": 0.5,
                              "initial": {"q2_deg": 20.0, "u3": 15.0},
                              "inputs": {"T2": {"type": "constant", "value": 0.3}}})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("pybullet", sc)
    one = engines.simulate("pybullet", sc, {"substeps": 1})
    assert tr.meta["stats"]["step_calls"] * 10 == tr.meta["stats"]["steps"]  # batched
    np.testing.assert_allclose(tr.u, one.u, rtol=0, atol=1e-12)
    gain = ref["u3"][-1] - ref["u3"][0]
    assert abs(gain) > 0.5
    assert np.abs(tr.u[:, 2] - ref.u[:, 2]).max() < 6e-3


# ---------------------------------------------------------------------------------------------
# short-horizon agreement with the Kane reference (1 s, engine defaults, dt = 1e-4 s).
# Measured (docs/engines/pybullet.md, "Short horizon", bench/results/pybullet_short.csv):
#   scenario           lean   heading  path     heading change
#   paper_robot        0.053  0.36     4.5 mm   33.8 deg
#   paper_disk         0.072  0.63     12.2 mm  81.2 deg
#   steady_turn_robot  0.0016 0.20     4.5 mm   33.9 deg
#   steady_turn_disk   0.032  0.47     10.7 mm  74.4 deg
# Tolerances below are these x ~3 (headroom for other platforms' floating point; the errors are
# deterministic here).

SHORT = {  # name: (lean deg, heading deg, path m, minimal heading change deg)
    "paper_robot": (0.16, 1.1, 0.015, 25.0),
    "paper_disk": (0.22, 1.9, 0.037, 60.0),
    "steady_turn_robot": (0.005, 0.6, 0.015, 25.0),
    "steady_turn_disk": (0.1, 1.4, 0.033, 55.0),
}


@pytest.mark.parametrize("name", list(SHORT))
def test_short_horizon_agreement(E, reference, name):
    from gyrowheel import engines

    lean, heading, path, turned = SHORT[name]
    ref = reference(name, 1.0)
    tr = engines.simulate("pybullet", _sc(name), duration=1.0)
    assert tr.stop.reason == "end" and len(tr) == len(ref)
    np.testing.assert_array_equal(tr.t, ref.t)
    dq = tr.q - ref.q
    assert np.degrees(np.abs(dq[:, 1]).max()) < lean
    assert np.degrees(np.abs(dq[:, 0]).max()) < heading
    assert np.hypot(dq[:, 3], dq[:, 4]).max() < path
    assert np.degrees(abs(tr["q1"][-1] - tr["q1"][0])) > turned  # something happened
    assert tr["q1"][0] == _sc(name).initial.q1 and tr["q3"][0] == _sc(name).initial.q3
    for col in ("slip", "penetration", "engine_energy", "contact_depth"):
        assert np.all(np.isfinite(tr[col])), col
    # slip: median 0.15 mm/s, rare micro-hops up to 31 mm/s within 1 s (docs: "The slip floor")
    assert np.median(tr["slip"]) < 1e-3 and tr["slip"].max() < 0.1
    assert tr.meta["stats"]["engine_s"] > 0


def test_inputs_tilt_and_drive_torque(E):
    """T1eq sine (the tilt motor tracks q7(t)) and a T2 step (a joint torque on the wheel), 1 s.
    Measured (docs/engines/pybullet.md, "Inputs"): q7 6.5e-11 rad, lean 0.044 deg, heading
    0.30 deg, path 4.2 mm, u3 0.023 rad/s (T2 is applied at the start of each step: first order);
    tolerances x ~3."""
    from gyrowheel import engines, scenarios

    sc = scenarios.from_dict({
        "name": "inputs", "description": "inputs", "duration": 1.0,
        "initial": {"q2_deg": 20.0, "u3": 15.0, "Omega": 1500.0},
        "inputs": {"T1eq": {"type": "sine", "amplitude": 0.2, "frequency": 1.0},
                   "T2": {"type": "step", "t0": 0.2, "after": 0.3, "rise": 0.05}}})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("pybullet", sc)
    dq = tr.q - ref.q
    assert np.abs(dq[:, 5]).max() < 1e-9
    assert np.degrees(np.abs(dq[:, 1]).max()) < 0.13
    assert np.degrees(np.abs(dq[:, 0]).max()) < 0.9
    assert np.hypot(dq[:, 3], dq[:, 4]).max() < 0.013
    assert np.abs(tr.u[:, 2] - ref.u[:, 2]).max() < 0.07
    assert tr["u3"][-1] - tr["u3"][0] > 0.5  # the drive torque did something
    assert tr.meta["stats"]["step_calls"] == tr.meta["stats"]["steps"]  # varying inputs: one step per call


def test_free_rotor_conserves_the_engines_energy(E, reference):
    """rotor='free': T + V is the invariant (measured drift 0.0032 J of 3416 J in 1 s; x5)."""
    from gyrowheel import engines

    tr = engines.simulate("pybullet", _sc(), {"rotor": "free"}, duration=1.0)
    E_ = tr["engine_energy"]
    assert np.abs(E_ - E_[0]).max() < 0.016
    assert abs(tr["q8dot"][-1] - 1500.0) > 1e-3  # free indeed


def test_cli_simulate(E, tmp_path):
    from gyrowheel.cli import main
    from gyrowheel.trajectory import Trajectory

    out = tmp_path / "x.csv"
    rc = main(["simulate", "--engine", "pybullet", "--scenario", "paper_robot", "--out", str(out),
               "--dt", "0.00025", "--set", "solver_iterations=100", "--duration", "0.05", "--quiet"])
    assert rc == 0
    tr = Trajectory.read_csv(out)
    assert tr.meta["settings"]["dt"] == 0.00025 and tr.meta["settings"]["solver_iterations"] == 100
    assert "slip" in tr.extra and "engine_energy" in tr.extra


@pytest.mark.parametrize("model", [{"model": "bearing", "mu": 0.1}, {"model": "rolling", "mu": 0.1},
                                   {"model": "yaw_pitch", "mu_yaw": 0.05, "mu_pitch": 0.02}])
def test_friction_follows_the_scenarios_law(E, model, reference):
    """The friction torques (scenarios.friction, the reference's law) applied per step: the wheel
    slows as in the reference. Measured over 1 s at the defaults: u3 error 6.7e-3 / 7.0e-3 /
    2.1e-3 rad/s against a slow-down of 0.39 / 0.40 / 1.15 rad/s (bearing, rolling, yaw_pitch),
    i.e. 1.7 % / 1.8 % / 0.2 %; asserted: within 5 % of the slow-down, and the slow-down is real."""
    from gyrowheel import engines, metrics, scenarios

    sc = scenarios.from_dict({"name": "f", "duration": 1.0, "friction": model})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("pybullet", sc, {})
    slow = abs(ref["u3"][-1] - ref["u3"][0])
    assert slow > 0.1
    assert metrics.trajectory_errors(tr, ref)["err_u3_max"] < 0.05 * slow


@pytest.mark.parametrize("name,settings", [("paper_robot", {}), ("paper_disk", {}),
                                           ("paper_robot", {"carrier_inertia": 0.01})])
def test_vectorised_energy_is_the_mass_matrix_energy(E, pb, name, settings):
    """engine_energies (the chain's link masses and inertias, many states at once; issue 22) equals
    1/2 qdot^T M qdot + V with Bullet's calculateMassMatrix, state by state, to roundoff."""
    sim = _make(E, _sc(name), **settings)
    assert sim._links is not None
    rng = np.random.default_rng(3)
    jp = rng.normal(size=(20, sim.n_dof))
    jv = 10.0 * rng.normal(size=(20, sim.n_dof))
    E0 = np.array([sim.engine_energy(a, b) for a, b in zip(jp, jv)])
    np.testing.assert_allclose(sim.engine_energies(jp, jv), E0, rtol=1e-13, atol=1e-12)
    sim.close()


def test_on_grid_advance_reads_as_the_per_sample_path(E, monkeypatch):
    """The advance that maps a whole chunk at once gives the rows and diagnostics of the one that
    reads and maps each sample on its own (0.2 s of paper_robot)."""
    from gyrowheel import engines
    from gyrowheel.engines.pybullet.gyrover import sim as S

    fast = engines.simulate("pybullet", _sc(), duration=0.2)
    monkeypatch.setattr(S.PyBulletStepper, "_grid_steps", lambda self, goals: None)
    slow = engines.simulate("pybullet", _sc(), duration=0.2)
    np.testing.assert_array_equal(fast.t, slow.t)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(fast.u, slow.u, rtol=0, atol=1e-12)
    assert list(fast.extra) == list(slow.extra)
    for k in slow.extra:
        np.testing.assert_allclose(fast[k], slow[k], rtol=1e-13, atol=1e-14, err_msg=k)
    assert fast.meta["stats"]["steps"] == slow.meta["stats"]["steps"]
