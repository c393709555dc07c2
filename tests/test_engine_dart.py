"""The DART engine: model, mapping, the stepper and agreement with Kane. What every engine must
do (interface, unknown settings, missing package, fall stop, mapping round trip, controller,
bodies) is tests/test_engine_contract.py.

Every tolerance cites the measurement it comes from (docs/engines/dart.md, bench/results/
dart_*.csv, bench/dart_study.py) and states its headroom. No timing assertions.
"""

import math

import numpy as np
import pytest

from conftest import require_engine
from chain_helpers import chain_mass_matrix


@pytest.fixture(scope="module")
def E():
    return require_engine("dart")


def _sc(name="paper_robot"):
    from gyrowheel import scenarios

    return scenarios.load(name)


def _make(E, sc=None, **settings):
    """A stepper (DartStepper) for the scenario at the given settings."""
    return E.make(sc if sc is not None else _sc(), settings)


# ---------------------------------------------------------------------------------------------
# the model

def test_skeleton_layout_and_mass_properties(E):
    from gyrowheel.engines.dart.gyrover import build as B

    p = _sc().params
    sim = _make(E)
    sk = sim.sk
    assert [sk.getBodyNode(i).getName() for i in range(sk.getNumBodyNodes())] == list(B.BODIES)
    assert [sk.getJoint(i).getName() for i in range(sk.getNumJoints())] == list(B.JOINTS)
    assert sk.getNumDofs() == 8
    expect = {"slide": (0.0, (0, 0, 0)), "carrier": (p.Mp, (0, 0, 0)), "wheel": (p.Mw, (p.I_C, p.I_C, 2 * p.I_C)),
              "gimbal": (0.0, (0, 0, 0)), "rotor": (p.Mg, (p.I_G, p.I_G, 2 * p.I_G))}
    for name, (m, I) in expect.items():
        b = sk.getBodyNode(name)
        assert b.getMass() == m, name
        np.testing.assert_array_equal(np.array(b.getInertia().getMoment()), np.diag(I), err_msg=name)
        np.testing.assert_array_equal(np.array(b.getInertia().getLocalCOM()), 0.0, err_msg=name)
    assert sk.getMass() == pytest.approx(p.M, rel=1e-15)
    # the prescribed joints: the tilt and the held rotor are VELOCITY actuators, the rest FORCE
    import dartpy as dart

    A = dart.dynamics.ActuatorType
    assert sk.getJoint("tilt").getActuatorType() == A.VELOCITY and sk.getJoint("rotor").getActuatorType() == A.VELOCITY
    assert sk.getJoint("wheel").getActuatorType() == A.FORCE
    sim.close()
    free = _make(E, rotor="free")
    assert free.sk.getJoint("rotor").getActuatorType() == A.PASSIVE
    free.close()


def test_frames_are_the_papers(E):
    """The body frames at an asymmetric state are B, C, F, G of gyrowheel.models.gyrover.kinematics."""
    from gyrowheel.models.gyrover import kinematics as kin

    sim = _make(E)
    q = np.array([0.1, -0.2, 0.3, 0.3, 0.35, -0.7, 0.2, 0.5])
    sim.sk.setPositions(q)
    R = {n: np.array(sim.sk.getBodyNode(n).getWorldTransform().rotation()) for n in ("carrier", "wheel", "gimbal", "rotor")}
    np.testing.assert_allclose(R["carrier"], kin.R_AB(0.3, 0.35), rtol=0, atol=1e-15)
    np.testing.assert_allclose(R["wheel"], kin.R_AC(0.3, 0.35, -0.7), rtol=0, atol=1e-15)
    np.testing.assert_allclose(R["gimbal"], kin.R_AF(0.3, 0.35, 0.2), rtol=0, atol=1e-15)
    np.testing.assert_allclose(R["rotor"], kin.R_AG(0.3, 0.35, 0.2, 0.5), rtol=0, atol=1e-15)
    for n in R:
        np.testing.assert_allclose(np.array(sim.sk.getBodyNode(n).getWorldTransform().translation()), q[:3],
                                   rtol=0, atol=1e-15)
    sim.close()


def test_bare_disk_rotor_is_welded(E):
    sc = _sc("paper_disk")
    sim = _make(E, sc)
    assert sim.n_dof == 6
    assert sim.sk.getJoint("tilt").getType() == sim.sk.getJoint("rotor").getType() == "WeldJoint"
    assert sim.sk.getBodyNode("rotor").getMass() == sc.params.Mg
    sim.close()


@pytest.mark.parametrize("name", ["paper_robot", "paper_disk"])
def test_mass_matrix_against_independent(E, name):
    sc = _sc(name)
    sim = _make(E, sc)
    n = sim.n_dof
    for q in ([0.3, -0.2, 0.15, 0.7, 0.35, -1.1, 0.25, 2.0], [-1.0, 2.0, 0.1, -2.5, -0.6, 4.0, -0.4, -1.3]):
        M = sim.mass_matrix(q[:n])
        # DART's recursion rounds (measured: 1.8e-15 on the 8.05 kg diagonal): 2e-15 of the largest entry
        np.testing.assert_allclose(M, chain_mass_matrix(np.array(q), sc.params, n), rtol=0, atol=2e-15 * np.abs(M).max())
    sim.close()


def test_mass_matrix_at_uneven_parameters(E):
    """A builder that read a default instead of the scenario's parameters fails here."""
    import dataclasses

    sc = _sc()
    sc = dataclasses.replace(sc, params=sc.params.replace(Mw=1.7, Mp=3.1, Mg=2.9, Rw=0.21, Rg=0.07))
    sim = _make(E, sc)
    q = [0.3, -0.2, 0.15, 0.7, 0.35, -1.1, 0.25, 2.0]
    M = sim.mass_matrix(q)
    np.testing.assert_allclose(M, chain_mass_matrix(np.array(q), sc.params, 8), rtol=0, atol=2e-15 * np.abs(M).max())
    assert float(sim.sk.getBodyNode("wheel").getShapeNode(0).getShape().getRadius()) == 0.21
    sim.close()


def test_engine_energy_is_the_mass_matrix_quadratic_form(E):
    sim = _make(E)
    jp, jv = sim.joint_state()
    M = sim.mass_matrix(jp)
    p = _sc().params
    assert sim.engine_energy() == pytest.approx(0.5 * jv @ M @ jv + p.g * p.M * jp[2], rel=1e-13)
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
    from gyrowheel.engines.dart.gyrover import mapping

    Rw = 0.17
    for rim in (None, mapping.Rim.cylinder(Rw, 1e-3), mapping.Rim.cylinder(Rw, 1e-3, 1e-4)):
        jp, jv = mapping.to_engine(q, u, Rw, rim=rim, Omega=Omega, q7d=q7d)
        q2, u2, extra = mapping.from_engine(jp, jv, Rw, rim=rim)
        np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(u2, u, rtol=0, atol=1e-12)
        assert jv[7] == Omega and jv[6] == q7d
        assert extra["slip"] < 1e-12  # no slip at the rim's contact point
        if rim is not None and rim.rho == 0.0:  # the exact cylinder's edge on the ground
            assert jp[2] == pytest.approx(Rw * math.cos(q[1]) + 1e-3 * abs(math.sin(q[1])), abs=1e-15)


def test_friction_one_lets_the_falling_disk_slide(E):
    """Why friction defaults to 10: at DART's mu = 1 the disk's contact saturates within 15 ms
    and it slides (bench/results/dart_friction.csv: paper_disk falls at 0.47 s, slip 2.8 m/s);
    from mu = 2 on it rolls (slip max 0.8 mm/s). Here 0.3 s: slip above 0.1 m/s at mu = 1,
    below 5 mm/s at the default."""
    from gyrowheel import engines

    sc = _sc("paper_disk")
    assert engines.simulate("dart", sc, {"friction": 1.0}, duration=0.3)["slip"].max() > 0.1
    assert engines.simulate("dart", sc, duration=0.3)["slip"].max() < 5e-3


@pytest.mark.parametrize("q,u,Omega,q7d", STATES[:2])
def test_mapping_round_trip_through_the_engine(E, q, u, Omega, q7d):
    """Paper state -> DART positions and velocities -> read back -> paper state."""
    from gyrowheel.engines.dart.gyrover import mapping

    sim = _make(E)
    jp, jv = mapping.to_engine(q, u, 0.17, rim=sim.rim, Omega=Omega, q7d=q7d)
    sim.set_state(jp, jv)
    jp2, jv2 = sim.joint_state()
    q2, u2, _ = mapping.from_engine(jp2, jv2, 0.17, rim=sim.rim)
    np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(u2, u, rtol=0, atol=1e-12)
    # the wheel's material point at the rim's lowest point is at rest in DART's own kinematics
    wheel = sim.sk.getBodyNode("wheel")
    P = sim.rim.lowest(jp[3], jp[4], jp[:3])
    vP = np.array(wheel.getLinearVelocity(_local(wheel, P)))  # offset in the wheel's frame, velocity in A
    assert np.linalg.norm(vP) < 1e-12
    sim.close()


def _local(body, P):
    T = body.getWorldTransform()
    R, x = np.array(T.rotation()), np.array(T.translation())
    return R.T @ (np.asarray(P) - x)


@pytest.mark.parametrize("name", ["paper_robot", "paper_disk"])
def test_roundtrip_error_is_at_rounding_level(E, name):
    from gyrowheel.engines.dart.gyrover.mapping import roundtrip_error

    assert roundtrip_error(_sc(name)) < 1e-12


@pytest.mark.parametrize("collision", ["fcl", "dart", "ode", "bullet"])
def test_the_rim_model_is_each_detectors_geometry(E, collision):
    """Each detector's own contact depth with the wheel centre 10 um below where the rim model
    (mapping.Rim) puts the rim on the plane: 10 um, to 1 nm, at two leans. Bullet's cylinder is
    rounded by its margin, 0.1 x the half-height (build.detector_margin); FCL, DART and ODE collide
    the exact cylinder. At exact touch FCL, DART and ODE report a contact of depth 0, Bullet none."""
    sim = _make(E, collision=collision)
    for q2 in (0.35, -0.8):
        jp, jv = sim.jpos0.copy(), sim.jvel0.copy()
        jp[4] = q2
        jp[2] = float(sim.rim.height(q2)) - 1e-5
        sim.set_state(jp, jv)
        assert sim.contact_depth(check=True) == pytest.approx(1e-5, abs=1e-9), (collision, q2)
    if collision != "bullet":
        assert abs(sim.initial_contact_depth) < 1e-12
    sim.close()


# ---------------------------------------------------------------------------------------------
# settings and the stepper

def test_settings_parse_their_values(E):
    from gyrowheel.settings import SettingsError

    with pytest.raises(SettingsError, match="choose one of"):
        E.resolve({"collision": "gjk"})
    with pytest.raises(SettingsError, match="choose one of"):
        E.resolve({"lcp": "lemke"})
    with pytest.raises(SettingsError, match="positive"):
        E.resolve({"dt": "0"})
    with pytest.raises(SettingsError, match="integer"):
        E.resolve({"pgs_iterations": 1.5})
    s = E.resolve({})
    assert (s["dt"], s["collision"], s["lcp"], s["friction"]) == (1e-4, "fcl", "dantzig", 10.0)


@pytest.mark.parametrize("lcp", ["dantzig", "pgs"])
def test_the_lcp_solver_is_the_one_asked_for(E, lcp):
    sim = _make(E, lcp=lcp)
    assert sim.world.getConstraintSolver().getBoxedLcpSolver().getType() == \
        {"dantzig": "DantzigBoxedLcpSolver", "pgs": "PgsBoxedLcpSolver"}[lcp]
    sim.close()


def test_off_grid_time_step_lands_on_the_samples(E):
    """dt = 3e-4 s does not divide 1 ms: a shorter step lands on each sample time."""
    from gyrowheel import engines

    tr = engines.simulate("dart", _sc(), {"dt": 3e-4}, duration=0.05)
    np.testing.assert_allclose(tr.t, np.arange(51) * 1e-3, rtol=0, atol=1e-15)
    assert tr.meta["stats"]["off_grid_steps"] > 0
    assert np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.u))
    on = engines.simulate("dart", _sc(), duration=0.05)
    assert on.meta["stats"]["off_grid_steps"] == 0 and on.meta["stats"]["steps"] == 500


def test_tilt_and_rotor_follow_their_commands(E):
    """The VELOCITY actuators: the tilt lands on q7(t) at every step (a sine input), the rotor
    stays at Omega; a drive torque step speeds the wheel up."""
    from gyrowheel import engines, scenarios

    sc = scenarios.from_dict({
        "name": "inputs", "description": "inputs", "duration": 0.5,
        "initial": {"q2_deg": 20.0, "u3": 15.0, "Omega": 1500.0},
        "inputs": {"T1eq": {"type": "sine", "amplitude": 0.2, "frequency": 1.0},
                   "T2": {"type": "step", "t0": 0.1, "after": 0.3, "rise": 0.05}}})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("dart", sc)
    assert np.abs(tr.q[:, 5] - ref.q[:, 5]).max() < 1e-12
    assert np.abs(tr["q8dot"] - 1500.0).max() < 1e-9
    assert tr["u3"][-1] - tr["u3"][0] > 0.2


def test_free_rotor_conserves_the_engines_energy(E):
    """rotor = "free": T + V is the invariant. Measured drift over 1 s: see docs/engines/dart.md
    ("The rotor"); asserted: below 1e-4 relative (the rotor alone holds 2700 J)."""
    from gyrowheel import engines

    tr = engines.simulate("dart", _sc(), {"rotor": "free"}, duration=1.0)
    e = tr["engine_energy"]
    assert np.abs(e - e[0]).max() < 1e-4 * abs(e[0])
    assert abs(tr["q8dot"][-1] - 1500.0) > 1e-6  # free indeed


# ---------------------------------------------------------------------------------------------
# agreement with the Kane reference at the defaults (fcl, dantzig, friction 10, half_height 2.5e-5 m,
# dt = 1e-4 s), paper_robot over 3 s. Measured (docs/engines/dart.md "Accuracy",
# bench/results/dart_accuracy.csv): lean 0.047 deg, heading 0.185 deg, path 1.87 mm, slip max
# 18.3 mm/s (a solver micro-hop; median 0.17 mm/s), 0.13 % of the samples without a contact,
# heading change -102 deg. Tolerances: the errors x 1.5 (DART is deterministic on one build:
# headroom for other platforms' floating point), slip and contact-free samples x 2.5
# (contact-solver quantities); the turn: at least 90 of the 102 degrees.

PAPER_ROBOT = (0.07, 0.28, 2.8e-3, 0.046, 90.0)  # lean deg, heading deg, path m, slip max m/s, turned deg


def test_paper_robot_against_the_reference(E, reference):
    from gyrowheel import engines

    lean, heading, path, slip, turned = PAPER_ROBOT
    ref = reference("paper_robot", 3.0)
    tr = engines.simulate("dart", _sc(), duration=3.0)
    assert tr.stop.reason == "end" and len(tr) == len(ref)
    np.testing.assert_array_equal(tr.t, ref.t)
    dq = tr.q - ref.q
    assert np.degrees(np.abs(dq[:, 1]).max()) < lean
    assert np.degrees(np.abs(dq[:, 0]).max()) < heading
    assert np.hypot(dq[:, 3], dq[:, 4]).max() < path
    assert tr["slip"].max() < slip
    assert np.degrees(abs(tr["q1"][-1] - tr["q1"][0])) > turned  # something happened: the robot turned
    for col in ("slip", "penetration", "engine_energy"):
        assert np.all(np.isfinite(tr[col])), col
    assert np.mean(~np.isfinite(tr["contact_depth"])) < 3.3e-3  # the rim is on the ground (nan: no contact)
    assert np.median(tr["slip"]) < 5e-4  # rolling: median 0.17 mm/s
    assert tr.meta["stats"]["engine_s"] > 0


@pytest.mark.parametrize("model", [{"model": "bearing", "mu": 0.1}, {"model": "yaw_pitch", "mu_yaw": 0.05, "mu_pitch": 0.02}])
def test_friction_follows_the_scenarios_law(E, model):
    """The friction torques (the reference's law) applied per step slow the wheel as in the
    reference. Measured over 1 s at the defaults: bearing, slow-down 0.394 rad/s, u3 error median
    2.4e-4 rad/s (0.06 %), max 0.051 rad/s for 3 ms at a contact micro-hop (t = 0.986 s, slip
    17 mm/s); yaw_pitch, slow-down 1.146 rad/s, max error 3.3e-4 rad/s. Asserted: the median
    within 1 % of the slow-down (15x headroom), and the slow-down is real."""
    from gyrowheel import engines, scenarios

    sc = scenarios.from_dict({"name": "f", "duration": 1.0, "friction": model})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("dart", sc)
    slow = abs(ref["u3"][-1] - ref["u3"][0])
    assert slow > 0.3
    assert np.median(np.abs(tr["u3"] - ref["u3"])) < 0.01 * slow
