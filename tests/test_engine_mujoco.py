"""MuJoCo engine: model, mass properties, state mapping, and agreement with the Kane reference.

Tolerances cite the measurements in docs/engines/mujoco.md (produced by bench/mujoco_study.py;
"short" = its 1 s table at the default settings) and keep about 2x headroom. No timing
assertions: the machine is shared. The model checks run for both chains (ball, the default,
and hinge, the earlier one); the agreement checks for the default.
"""

from conftest import require_engine

import math

import numpy as np
import pytest

from gyrowheel import engines, scenarios
from gyrowheel.models.gyrover import kinematics as kin
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.models.gyrover.params import DEFAULTS


@pytest.fixture(scope="module")
def mj():
    return require_engine("mujoco")


@pytest.fixture(scope="module")
def mujoco_mod(mj):
    import mujoco

    return mujoco


CHAINS = ("ball", "hinge")


def _model(mj, params=DEFAULTS, **settings):
    from gyrowheel.engines.mujoco.gyrover import build as model
    from gyrowheel.engines.mujoco.engine import model_options

    return model.compile_model(params, **model_options(mj.resolve(settings)))


# ----------------------------------------------------------------------------- settings


def test_settings_parse_and_cross_checks(mj):
    sc = scenarios.load("paper_robot")
    sim = mj.make(sc)
    assert sim.settings["dt"] == 1e-3 and sim.settings["integrator"] == "RK4" and sim.settings["chain"] == "ball"
    assert sim.dt == 1e-3 and sim.chunk == pytest.approx(0.25)
    # composite values are parsed by the settings themselves, into tuples
    st = mj.resolve({"solref": "0.002", "solreffriction": "0.001, 0.7", "solimp": "0.99,0.99",
                     "pitch_solref": (-1e4, -10)})
    assert st["solref"] == (0.002, 1.0) and st["solreffriction"] == (0.001, 0.7)
    assert st["solimp"] == (0.99, 0.99, 0.001, 0.5, 2.0) and st["pitch_solref"] == (-1e4, -10.0)
    assert mj.resolve({})["solref"] == "auto" and mj.resolve({"solreffriction": "same"})["solreffriction"] == "same"
    for bad, match in (({"solref": "0.002,-1"}, "solref"), ({"solref": "fast"}, "solref"),
                       ({"solimp": "1.5"}, "solimp"), ({"integrator": "Verlet"}, "integrator"),
                       ({"chain": "free"}, "chain"), ({"preload": -1.0}, "preload"),
                       ({"noslip_iterations": 1.5}, "noslip_iterations"), ({"condim": 5}, "condim")):
        with pytest.raises(SettingsError, match=match) as e:
            mj.make(sc, bad)
        assert "\n" not in str(e.value)
    with pytest.raises(SettingsError, match="rotor = servo needs chain = hinge"):
        mj.make(sc, {"rotor": "servo"})
    mj.make(sc, {"rotor": "servo", "chain": "hinge"})
    # auto: 1 dt with RK4, 2 dt otherwise (docs "Settings")
    from gyrowheel.engines.mujoco.engine import model_options

    assert model_options(mj.resolve({"dt": 5e-4}))["solref"] == (5e-4, 1.0)
    assert model_options(mj.resolve({"integrator": "implicit"}))["solref"] == (2e-3, 1.0)


def test_friction_models_are_refused_in_one_line(mj):
    """MuJoCo's model has no bearing/rolling friction: EngineSpec.supports refuses them before a run."""
    assert not any(f.startswith("friction.") for f in mj.supports)
    sc = scenarios.from_dict({"name": "f", "duration": 1.0, "friction": {"model": "bearing", "mu": 0.1}})
    with pytest.raises(EngineError) as e:
        mj.make(sc)
    assert "friction.bearing" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("chain", CHAINS)
def test_model_compiles_from_strings_for_the_scenarios_params(mj, mujoco_mod, chain):
    from gyrowheel.engines.mujoco.gyrover import build as mjcf

    p = DEFAULTS.replace(Rw=0.2, Mp=3.0)
    m = _model(mj, p, chain=chain)
    if chain == "ball":
        # slides, ball (4 qpos, 3 dofs), carrier hinge, tilt, spin; drive, tilt, spin, preload
        assert (m.nq, m.nv, m.nu, m.neq) == (10, 9, 4, 1)
        assert m.body("carrier").mass[0] + m.body("centre").mass[0] == pytest.approx(3.0, rel=1e-15)
        assert m.body("centre").mass[0] == mjcf.CENTRE_MASS
    else:
        assert m.nq == 8 and m.nu == 4  # drive, tilt, spin, preload
        assert m.body("carrier").mass[0] == 3.0
    assert m.geom("rim").size[0] == 0.2
    disk = _model(mj, DEFAULTS.replace(Rg=0.0), chain=chain)
    # no rotor joints, only the drive and the preload
    assert (disk.nq, disk.nu) == ((7, 2) if chain == "ball" else (6, 2))
    assert _model(mj, DEFAULTS.replace(Rg=0.0), chain=chain, preload=0.0).nu == 1
    # one contact pair, nothing else collides
    assert m.npair == 1 and all(m.geom_contype == 0) and all(m.geom_conaffinity == 0)


def test_committed_files_load_and_match_the_generator(mj, mujoco_mod):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    m_file = mujoco_mod.MjModel.from_xml_path(str(root / "models/gyrover/mjcf/scene.xml"))
    m_str = _model(mj)
    assert (m_file.nq, m_file.nv, m_file.nu) == (m_str.nq, m_str.nv, m_str.nu)
    np.testing.assert_array_equal(m_file.body_mass, m_str.body_mass)
    np.testing.assert_array_equal(m_file.body_inertia, m_str.body_inertia)
    assert m_file.opt.timestep == m_str.opt.timestep
    # the keyframe is the paper's initial state, rolling without slip
    from gyrowheel.engines.mujoco.gyrover import mapping

    lay = mapping.layout(True)
    d = mujoco_mod.MjData(m_file)
    mujoco_mod.mj_resetDataKeyframe(m_file, d, 0)
    q, u = mapping.from_engine(d.qpos, d.qvel, DEFAULTS.Rw, lay)
    assert q[0, 1] == pytest.approx(math.radians(20.0), abs=1e-15) and u[0, 2] == pytest.approx(15.0, abs=1e-13)
    assert d.qvel[lay.spin_dof] == 1500.0


# ---------------------------------------------------------------------- mass properties


@pytest.mark.parametrize("chain", CHAINS)
def test_mass_properties(mj, mujoco_mod, chain):
    from gyrowheel.engines.mujoco.gyrover import mapping
    from gyrowheel.engines.mujoco.gyrover import build as mjcf

    p = DEFAULTS
    ci = mj.schema("gyrover")["carrier_inertia"].default
    for params, rotor_inertia in ((p, (p.I_G, p.I_G, 2 * p.I_G)), (p.replace(Rg=0.0), (0.0, 0.0, 0.0))):
        m = _model(mj, params, chain=chain)
        d = mujoco_mod.MjData(m)
        if chain == "ball":
            # the driving unit's point mass Mp at C*: CENTRE_MASS of it on the translating centre
            assert m.body("centre").mass[0] == mjcf.CENTRE_MASS
            assert m.body("carrier").mass[0] == params.Mp - mjcf.CENTRE_MASS
        else:
            assert m.body("carrier").mass[0] == params.Mp
        assert m.body("wheel").mass[0] == params.Mw
        assert m.body("rotor").mass[0] == params.Mg
        np.testing.assert_allclose(m.body("wheel").inertia, [params.I_C, params.I_C, 2 * params.I_C], rtol=1e-15)
        np.testing.assert_allclose(m.body("rotor").inertia, rotor_inertia, rtol=1e-15, atol=0)
        np.testing.assert_allclose(m.body("carrier").inertia, [ci, ci, ci], rtol=1e-15)
        assert mujoco_mod.mj_getTotalmass(m) == pytest.approx(params.M, rel=1e-15)
        # centre of mass at C*, at an arbitrary configuration
        lay = mapping.layout(params.I_G > 0, chain)
        qpos, _ = mapping.to_engine(np.array([0.7, 0.35, 1.1, 0.0, 0.0, 0.4]), np.zeros(3), 0.0, 0.0, params.Rw,
                                    lay, q8=2.0)
        qpos[:3] = [0.3, -0.2, 0.15]
        d.qpos[:] = qpos
        mujoco_mod.mj_forward(m, d)
        np.testing.assert_allclose(d.subtree_com[m.body("carrier").id], [0.3, -0.2, 0.15], atol=1e-15)
        # every body's mass centre is C* (docs/conventions.md: all mass centres coincide)
        for b in ("carrier", "wheel", "rotor") + (("centre",) if chain == "ball" else ()):
            np.testing.assert_allclose(d.xipos[m.body(b).id], [0.3, -0.2, 0.15], atol=1e-15)


def _expected_mass_matrix(params, qpos, carrier_inertia, armature):
    """M(q) from the parameters and gyrowheel.models.gyrover.kinematics (independent of MuJoCo): the Jacobians
    of each body's angular velocity come from kinematics.body_velocities with unit joint rates;
    every body's mass centre moves with (xdot, ydot, zdot)."""
    rotor = len(qpos) == 8
    q1, q2, q3 = qpos[3:6]
    q7, q8 = (qpos[6], qpos[7]) if rotor else (0.0, 0.0)
    n = len(qpos)
    J = {k: np.zeros((3, n)) for k in ("B", "C", "G")}
    for j in range(n):
        e = np.zeros(8)
        e[j] = 1.0
        # joint rates -> the paper's speeds: u1 = -q2dot, u2 = q1dot cos q2, u3 = q1dot sin q2 + q3dot
        bv = kin.body_velocities(q1, q2, q7, -e[4], e[3] * np.cos(q2), e[3] * np.sin(q2) + e[5], e[6], e[7],
                                 params.Rw)
        J["B"][:, j], J["C"][:, j], J["G"][:, j] = bv["w_B"], bv["w_C"], bv["w_G"]
    Jv = np.zeros((3, n))
    Jv[:, :3] = np.eye(3)
    RC = kin.R_AC(q1, q2, q3)
    I_C = RC @ np.diag([params.I_C, params.I_C, 2 * params.I_C]) @ RC.T
    M = params.M * Jv.T @ Jv + J["C"].T @ I_C @ J["C"] + carrier_inertia * J["B"].T @ J["B"]
    if rotor:
        RG = kin.R_AG(q1, q2, q7, q8)
        I_G = RG @ np.diag([params.I_G, params.I_G, 2 * params.I_G]) @ RG.T
        M = M + J["G"].T @ I_G @ J["G"]
    return M + np.diag(armature)


@pytest.mark.parametrize("params", [DEFAULTS, DEFAULTS.replace(Rg=0.0)], ids=["robot", "disk"])
def test_mass_matrix_and_bias_forces_against_the_parameters(mj, mujoco_mod, params):
    """Hinge chain: M(q) and the Lagrangian's bias terms in its joint coordinates."""
    m = _model(mj, params, chain="hinge")
    d = mujoco_mod.MjData(m)
    ci = mj.schema("gyrover")["carrier_inertia"].default
    rng = np.random.default_rng(7)
    qpos = np.array([0.3, -0.2, 0.15, 0.7, 0.35, 1.1, 0.4, 2.0])[: m.nq]
    qvel = rng.normal(size=m.nv)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco_mod.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco_mod.mj_fullM(m, d, M)
    Me = _expected_mass_matrix(params, qpos, ci, m.dof_armature)
    np.testing.assert_allclose(M, Me, rtol=0, atol=1e-14 * np.abs(Me).max())
    # Coriolis, centrifugal and gravity: c = Mdot v - 1/2 d(v' M v)/dq + g terms (Lagrange)
    eps = 1e-6
    dM = [(_expected_mass_matrix(params, qpos + eps * np.eye(m.nq)[k], ci, m.dof_armature)
           - _expected_mass_matrix(params, qpos - eps * np.eye(m.nq)[k], ci, m.dof_armature)) / (2 * eps)
          for k in range(m.nq)]
    c = sum(dM[k] * qvel[k] for k in range(m.nq)) @ qvel - 0.5 * np.array([qvel @ dMk @ qvel for dMk in dM])
    c[2] += params.M * params.g
    np.testing.assert_allclose(d.qfrc_bias, c, rtol=0, atol=1e-8)


def _ball_bodies(params, qpos, ci):
    """Ball chain from the parameters alone (independent of MuJoCo): for each body its world
    inertia and the Jacobian of its angular velocity over the dofs [xdot, ydot, zdot, w (wheel
    frame), q3dot, q7dot, q8dot]. Wheel R_AC = R_B0 R(quat); carrier R_AC R_z(-q3) (hinge
    about -c3); gimbal R_x(-q7), rotor R_z(q8) (kinematics' conventions)."""
    from gyrowheel.engines.mujoco.gyrover import mapping

    rotor = len(qpos) == 10
    nv = 9 if rotor else 6
    RW = mapping.R_B0 @ mapping.quat_to_mat(qpos[3:7])
    out = []
    J = np.zeros((3, nv))
    J[:, 3:6] = RW
    out.append((RW @ np.diag([params.I_C, params.I_C, 2 * params.I_C]) @ RW.T, J.copy()))
    if not rotor:
        # Mp and Mg point masses welded to the wheel; the carrier's tiny inertia turns with it
        out.append((ci * np.eye(3), J.copy()))
        return out
    RB = RW @ kin.R_z(-qpos[7])
    J[:, 6] = -RB[:, 2]
    out.append((ci * np.eye(3), J.copy()))
    RF = RB @ kin.R_x(-qpos[8])
    RG = RF @ kin.R_z(qpos[9])
    J[:, 7] = -RB[:, 0]
    J[:, 8] = RF[:, 2]
    out.append((RG @ np.diag([params.I_G, params.I_G, 2 * params.I_G]) @ RG.T, J.copy()))
    return out


def _ball_advance(qpos, qvel, h):
    """The configuration h seconds along the velocity qvel (the quaternion turned by the
    wheel-frame angular velocity, the rest linear)."""
    q = qpos.copy()
    q[:3] += h * qvel[:3]
    w = qvel[3:6]
    a = np.linalg.norm(w) * h
    e = np.r_[np.cos(a / 2), np.sin(a / 2) * w / np.linalg.norm(w)]
    qw, qx, qy, qz = q[3:7]
    ew, ex, ey, ez = e
    q[3:7] = [qw * ew - qx * ex - qy * ey - qz * ez, qw * ex + qx * ew + qy * ez - qz * ey,
              qw * ey - qx * ez + qy * ew + qz * ex, qw * ez + qx * ey - qy * ex + qz * ew]
    q[7:] += h * qvel[6:]
    return q


@pytest.mark.parametrize("params", [DEFAULTS, DEFAULTS.replace(Rg=0.0)], ids=["robot", "disk"])
def test_ball_chain_mass_matrix_and_bias_forces_against_the_parameters(mj, mujoco_mod, params):
    """Ball chain: M = M_total Jv'Jv + sum J_w' I J_w + armature from the parameters, and the bias
    (Newton-Euler: J_w' (I Jdot_w v + w x I w) plus gravity, Jdot_w v by central differences along
    the motion), both independent of MuJoCo."""
    from gyrowheel.engines.mujoco.gyrover import mapping

    m = _model(mj, params)
    d = mujoco_mod.MjData(m)
    ci = mj.schema("gyrover")["carrier_inertia"].default
    rng = np.random.default_rng(7)
    lay = mapping.layout(params.I_G > 0)
    qpos, _ = mapping.to_engine(np.array([0.7, 0.35, 1.1, 0.0, 0.0, 0.4]), np.zeros(3), 0.0, 0.0, params.Rw,
                                lay, q8=2.0)
    qpos[:3] = [0.3, -0.2, 0.15]
    qvel = rng.normal(size=m.nv)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco_mod.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco_mod.mj_fullM(m, d, M)
    bodies = _ball_bodies(params, qpos, ci)
    Me = np.zeros((m.nv, m.nv))
    Me[:3, :3] = params.M * np.eye(3)
    for I, J in bodies:
        Me += J.T @ I @ J
    Me += np.diag(m.dof_armature)
    np.testing.assert_allclose(M, Me, rtol=0, atol=1e-14 * np.abs(Me).max())
    h = 1e-6
    plus = _ball_bodies(params, _ball_advance(qpos, qvel, h), ci)
    minus = _ball_bodies(params, _ball_advance(qpos, qvel, -h), ci)
    c = np.zeros(m.nv)
    c[2] = params.M * params.g
    for (I, J), (_, Jp), (_, Jm) in zip(bodies, plus, minus):
        w = J @ qvel
        c += J.T @ (I @ ((Jp - Jm) / (2 * h) @ qvel) + np.cross(w, I @ w))
    np.testing.assert_allclose(d.qfrc_bias, c, rtol=0, atol=1e-7 * (1 + np.abs(c).max()))


def test_rim_touches_where_the_analytic_model_does(mj, mujoco_mod):
    """MuJoCo's plane-ellipsoid contact is the rim's lowest point: its depth matches the
    ellipsoid's analytic height to 1e-12 m, it lies w^2 sin(q2) / h ~ w^2 tan(q2) / Rw off the
    wheel plane (2.1 um at 20 deg for w = 1 mm), and so within 1e-5 tan(q2) m of the knife
    edge's contact point."""
    from gyrowheel.engines.mujoco.gyrover import mapping

    m = _model(mj)
    d = mujoco_mod.MjData(m)
    w = mj.schema("gyrover")["rim_halfwidth"].default
    lay = mapping.layout(True)
    for q2 in np.radians([5.0, 20.0, -25.0, 40.0]):
        for q3 in (0.0, 1.3, 4.0):
            h = mapping.rim_height(q2, DEFAULTS.Rw, "ellipsoid", w)
            qpos, _ = mapping.to_engine(np.array([0.4, q2, q3, 0.0, 0.0, 0.0]), np.zeros(3), 0.0, 0.0, DEFAULTS.Rw,
                                        lay, height=h - 1e-6)  # 1 um into the floor
            qpos[:2] = [0.2, -0.1]
            d.qpos[:] = qpos
            mujoco_mod.mj_forward(m, d)
            assert d.ncon == 1
            c = d.contact[0]
            assert c.dist == pytest.approx(-1e-6, abs=1e-12)
            RB = kin.R_AB(0.4, q2)
            P_knife = d.body("wheel").xpos - DEFAULTS.Rw * RB[:, 1]
            # the ellipsoid's support point is -w^2 sin(q2) / h along b3; MuJoCo's contact point is
            # midway through the 1 um overlap, 0.5 um up along a_z (whose b3 component is sin q2)
            off_plane = np.dot(c.pos - d.body("wheel").xpos, RB[:, 2])
            assert off_plane == pytest.approx(-w**2 * np.sin(q2) / h + 0.5e-6 * np.sin(q2), rel=1e-9, abs=1e-15)
            assert np.linalg.norm((c.pos - P_knife)[:2]) < 1e-5 * abs(np.tan(q2)) + 1e-9


# ------------------------------------------------------------------------- state mapping


def _states():
    """Asymmetric states: every coordinate and speed nonzero, q2 of both signs."""
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-3, 3, 6), rng.uniform(-1.2, 1.2, 6), rng.uniform(-9, 9, 6),
                         rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6), rng.uniform(-0.5, 0.5, 6)])
    u = rng.uniform(-20, 20, (6, 3))
    return q, u


@pytest.mark.parametrize("chain", CHAINS)
@pytest.mark.parametrize("rotor", [True, False], ids=["robot", "disk"])
def test_mapping_round_trip_all_at_once(mj, rotor, chain):
    """Six random asymmetric states there and back in one vectorised call (one state at a time is
    mapping.roundtrip_error, the contract test's). The ball disk's q3 and the ball chain's q1 are
    unwrapped along the states, so they come back modulo 2 pi."""
    from gyrowheel.engines.mujoco.gyrover import mapping

    lay = mapping.layout(rotor, chain)
    q, u = _states()
    if not rotor:
        q[:, 5] = 0.0
    assert mapping.roundtrip_error(scenarios.load("paper_robot" if rotor else "paper_disk")) < 1e-12
    qpos, qvel = mapping.to_engine(q, u, 0.3, 1500.0, DEFAULTS.Rw, lay)
    q_back, u_back = mapping.from_engine(qpos, qvel, DEFAULTS.Rw, lay, q7=None if rotor else q[:, 5])
    dq = q_back - q
    if chain == "ball":
        dq[:, [0, 2]] = np.angle(np.exp(1j * dq[:, [0, 2]]))
    np.testing.assert_allclose(dq, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(u_back, u, rtol=0, atol=1e-12)


@pytest.mark.parametrize("chain", CHAINS)
def test_mapping_round_trip_of_reference_states(mj, reference, chain):
    from gyrowheel.engines.mujoco.gyrover import mapping

    ref = reference("paper_robot", 1.0)
    lay = mapping.layout(True, chain)
    idx = [0, 137, 501, 999]
    qpos, qvel = mapping.to_engine(ref.q[idx], ref.u[idx], 0.0, 1500.0, DEFAULTS.Rw, lay)
    q_back, u_back = mapping.from_engine(qpos, qvel, DEFAULTS.Rw, lay, like=(ref.q[0, 0], ref.q[0, 2]))
    np.testing.assert_allclose(q_back, ref.q[idx], rtol=0, atol=1e-12)
    np.testing.assert_allclose(u_back, ref.u[idx], rtol=0, atol=1e-12)


@pytest.mark.parametrize("chain", CHAINS)
def test_chain_is_the_papers_geometry(mj, mujoco_mod, chain):
    """MuJoCo's own body poses and velocities equal gyrowheel.models.gyrover.kinematics at mapped states (ball
    chain: also the pitch constraint is satisfied, b1 horizontal, and the centre never turns)."""
    from gyrowheel.engines.mujoco.gyrover import mapping

    m = _model(mj, chain=chain)
    d = mujoco_mod.MjData(m)
    lay = mapping.layout(True, chain)
    q, u = _states()
    v6 = np.zeros(6)
    for i in range(len(q)):
        q7d, Om = 0.3, 1500.0
        qpos, qvel = mapping.to_engine(q[i], u[i], q7d, Om, DEFAULTS.Rw, lay, q8=0.9)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco_mod.mj_forward(m, d)
        q1, q2, q3, q4, q5, q7 = q[i]
        np.testing.assert_allclose(d.body("carrier").xmat.reshape(3, 3), kin.R_AB(q1, q2), atol=1e-14)
        np.testing.assert_allclose(d.body("wheel").xmat.reshape(3, 3), kin.R_AC(q1, q2, q3), atol=1e-14)
        np.testing.assert_allclose(d.body("rotor").xmat.reshape(3, 3), kin.R_AG(q1, q2, q7, 0.9), atol=1e-14)
        np.testing.assert_allclose(d.body("wheel").xpos, kin.centre(q1, q2, q4, q5, DEFAULTS.Rw), atol=1e-14)
        bv = kin.body_velocities(q1, q2, q7, *u[i], q7d, Om, DEFAULTS.Rw)
        for body, w in (("carrier", "w_B"), ("wheel", "w_C"), ("rotor", "w_G")):
            mujoco_mod.mj_objectVelocity(m, d, mujoco_mod.mjtObj.mjOBJ_BODY, m.body(body).id, v6, 0)
            np.testing.assert_allclose(v6[:3], bv[w], atol=1e-11 * (1 + np.abs(bv[w]).max()))
            np.testing.assert_allclose(v6[3:], bv["v_C"], atol=1e-12)
        if chain == "ball":
            np.testing.assert_allclose(d.body("centre").xmat.reshape(3, 3), np.eye(3), atol=0)
            assert abs(d.efc_pos[0]) < 1e-15 and d.ten_length[0] == pytest.approx(d.ten_length[1], abs=1e-15)


def test_no_slip_at_t0(mj, mujoco_mod):
    """The mapped initial state rolls without slip: MuJoCo's own velocity of the wheel's material
    point at the ideal contact (C* - Rw b2, from MuJoCo's frames) is zero at t = 0. MuJoCo's
    contact point is midway through the ellipsoid's 0.37 um overlap with the floor, 2 um off the
    wheel plane: the material point there moves at u3 * 0.56 um = 8e-6 m/s."""
    sim = mj.make(scenarios.load("paper_robot"))
    m, d = sim.model, sim.data
    mujoco_mod.mj_setState(m, d, sim.state0, sim.spec)
    mujoco_mod.mj_forward(m, d)
    assert d.ncon == 1
    v6 = np.zeros(6)
    mujoco_mod.mj_objectVelocity(m, d, mujoco_mod.mjtObj.mjOBJ_BODY, m.body("wheel").id, v6, 0)
    b2 = d.body("carrier").xmat.reshape(3, 3)[:, 1]  # the carrier's frame is B
    r = -DEFAULTS.Rw * b2
    v_point = v6[3:] + np.cross(v6[:3], r)
    assert np.linalg.norm(v_point) < 1e-12
    sens = d.sensor("rim_contact").data  # found, force (3), dist, linvel (3) in the contact frame
    assert sens[0] > 0 and np.hypot(sens[6], sens[7]) < 2e-5
    tr = engines.simulate("mujoco", scenarios.load("paper_robot"), {}, duration=0.002)
    assert tr["slip"][0] < 1e-12


# ------------------------------------------------------------- agreement with the reference

# Maximum errors over 1 s at the default settings; measured values are the "short" table of
# docs/engines/mujoco.md (bench/mujoco_study.py short), asserted with ~2x headroom (the errors
# are smooth in the settings now, see "Robustness"; every bound is tighter than with the earlier
# hinge chain, whose measurements were 0.056/0.216/0.44, 0.197/0.379/2.0, 0.0052/0.024/0.41 and
# 0.023/0.077/0.77 with bounds 0.12/0.45/1.0, 0.40/0.80/4.0, 0.015/0.06/1.0, 0.05/0.16/1.6).
SHORT = {
    # scenario: (lean deg, heading deg, path mm, min |heading change| deg)
    "paper_robot": (0.025, 0.09, 0.2, 20.0),          # measured 0.0108, 0.0416, 0.094; turns -33.8 deg
    "paper_disk": (0.06, 0.12, 0.6, 50.0),            # measured 0.0288, 0.0560, 0.282; turns -81.2 deg
    "steady_turn_robot": (0.001, 0.004, 0.15, 20.0),  # measured 0.00026, 0.0014, 0.074; turns -33.9 deg
    "steady_turn_disk": (0.005, 0.015, 0.2, 50.0),    # measured 0.0023, 0.0067, 0.085; turns -74.4 deg
}


@pytest.mark.parametrize("name", list(SHORT))
def test_short_horizon_agreement(mj, reference, name):
    lean_tol, head_tol, path_tol, turn_min = SHORT[name]
    sc = scenarios.load(name)
    ref = reference(name, 1.0)
    tr = engines.simulate("mujoco", sc, {}, duration=1.0)
    assert tr.stop.reason == "end" and len(tr.t) == len(ref.t)
    np.testing.assert_array_equal(tr.t, ref.t)
    lean = np.degrees(np.abs(tr["q2"] - ref["q2"]).max())
    head = np.degrees(np.abs(kin.unwrap_like(tr["q1"], sc.initial.q1) - kin.unwrap_like(ref["q1"], sc.initial.q1)).max())
    path = 1e3 * np.hypot(tr["q4"] - ref["q4"], tr["q5"] - ref["q5"]).max()
    assert lean < lean_tol and head < head_tol and path < path_tol, (lean, head, path)
    # something happened: the robot really turned (and so did the engine)
    assert abs(np.degrees(tr["q1"][-1] - tr["q1"][0])) > turn_min
    # the wheel rolled: the slip stayed small (measured median 0.08 to 0.19 mm/s, max 0.43 mm/s;
    # the hinge chain's bound was a median of 5 mm/s, its contact losses reaching 0.05 m/s)
    assert np.median(tr["slip"]) < 5e-4 and tr["slip"].max() < 1e-3
    # the contact never opened (the preload keeps it closed) and carried the reference's load
    # (measured min/max 68.9/88.7, 70.0/89.2, 75.0/79.1, 70.3/79.3 N; the reference's 70 to 90 N)
    assert tr.meta["stats"]["contact_lost_steps"] == 0
    assert 60.0 < tr["normal_force"].min() and tr["normal_force"].max() < 100.0


def test_energy_balance(mj):
    """Held rotor: the Jacobi integral is the invariant (drift -4.8e-4 J in 1 s, docs "short"),
    MuJoCo's T + V (less the armature) starts at the analytic energy. Free rotor: MuJoCo's own
    T + V is conserved (measured -5.7e-4 J in 1 s), and so is the harness's analytic T + V, which
    then takes the rotor's rate from the q8dot column (measured -2.4e-5 J); evaluated with the
    constant Omega instead it would drift by about -1 J, so the check can tell the two apart."""
    sc = scenarios.load("paper_robot")
    held = engines.simulate("mujoco", sc, {}, duration=1.0)
    assert abs(held["jacobi"][-1] - held["jacobi"][0]) < 0.01
    # the same potential (C* at Rw cos q2) and kinetic energy; 1e-6 J: the 1.1e9 J of the spin
    # armature are subtracted from MuJoCo's kinetic energy (measured difference 1.1e-7 J)
    assert held["engine_energy"][0] == pytest.approx(held["energy"][0], abs=1e-6)
    free = engines.simulate("mujoco", sc, {"rotor": "free"}, duration=1.0)
    assert abs(free["engine_energy"][-1] - free["engine_energy"][0]) < 0.01
    assert abs(free["energy"][-1] - free["energy"][0]) < 0.01
    assert abs(free["q8dot"][-1] - 1500.0) > 1e-3  # the rotor really ran free


def test_time_varying_inputs(mj):
    """The tilt follows q7(t) (servo + feed-forward on a stiff armature; measured 1.2e-6 rad) and
    T2 drives the wheel (the change of u3 matches the reference to 1 %; measured 1.4838 vs 1.4839
    rad/s)."""
    sc = scenarios.from_dict({
        "name": "tilt_drive", "duration": 1.0, "initial": {"q2_deg": 20.0, "u3": 15.0, "Omega": 1500.0},
        "inputs": {"T1eq": {"type": "sine", "amplitude": 0.3, "frequency": 1.0},
                   "T2": {"type": "step", "t0": 0.2, "before": 0.0, "after": 0.5, "rise": 0.1}}})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("mujoco", sc, {})
    assert np.abs(tr["q7"] - ref["q7"]).max() < 5e-6
    du_ref, du_mj = ref["u3"][-1] - ref["u3"][0], tr["u3"][-1] - tr["u3"][0]
    assert du_ref > 1.0 and du_mj == pytest.approx(du_ref, rel=0.01)


class _SwitchTilt:
    """From 0.3 s on: tilt at 0.4 rad/s and drive with 0.5 N m (a zero-order hold at 100 Hz)."""

    rate_hz = 100.0

    def __call__(self, t, x):
        return (0.4, 0.5) if t >= 0.3 - 1e-12 else (0.0, 0.0)


def test_controller_overrides_the_inputs_from_its_tick_on(mj):
    """set_inputs replaces the ctrl rows (tilt servo target and feed-forward, drive torque) from
    the tick on: before it the tilt stays put; after the servo's transient (critically damped at
    50 rad/s: 3 mrad after the jump of the rate, decaying) it follows the held rate as in the
    reference within test_time_varying_inputs' 5e-6 rad, and the drive changes u3 as there (1 %)."""
    sc = scenarios.load("paper_robot").with_duration(0.6)
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12}, controller=_SwitchTilt())
    tr = engines.simulate("mujoco", sc, {}, controller=_SwitchTilt())
    assert tr.stop.reason == "end"
    assert np.abs(tr["q7"][tr.t <= 0.3]).max() < 5e-6  # the gyroscopic reaction: ~1e-6 rad (docs "motors")
    late = tr.t >= 0.55
    assert np.abs(tr["q7"][late] - ref["q7"][late]).max() < 5e-6 and abs(tr["q7"][-1] - 0.4 * 0.3) < 5e-6
    du_ref, du_mj = ref["u3"][-1] - ref["u3"][300], tr["u3"][-1] - tr["u3"][300]
    assert abs(du_ref) > 0.5 and du_mj == pytest.approx(du_ref, rel=0.01)


def test_fall_stop_and_off_grid_samples(mj, reference):
    """A fall stops the run at the step that reached the fall angle (the reference's event time
    within two steps), and sample times off the step grid are interpolated."""
    sc = scenarios.from_dict({"name": "low_fall", "duration": 1.0, "params": {"Rg": 0.0},
                              "initial": {"q2_deg": 20.0, "u3": 15.0}, "events": {"fall_angle_deg": 22.0}})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("mujoco", sc, {})
    assert ref.stop.reason == "fall" and tr.stop.reason == "fall"
    assert tr.t[-1] == tr.stop.t and abs(tr.stop.t - ref.stop.t) < 2e-3
    assert abs(math.degrees(tr["q2"][-1])) >= 22.0
    off = engines.simulate("mujoco", scenarios.load("paper_robot"), {"dt": 7e-4}, duration=0.1, sample=1e-3)
    assert off.t[-1] == pytest.approx(0.1) and len(off.t) == 101
    # the first sample is the initial state; q2 is read back through the wheel's quaternion now, so
    # to roundoff (measured 1 ulp) instead of exactly as with the hinge chain's lean joint
    assert off["q2"][0] == pytest.approx(scenarios.load("paper_robot").initial.q2, abs=1e-15)
    ref = reference("paper_robot", 1.0)
    assert np.degrees(np.abs(off["q2"] - ref["q2"][:101]).max()) < 0.05


def test_cli_simulate(mj, tmp_path):
    from gyrowheel.cli import main
    from gyrowheel.trajectory import Trajectory

    out = tmp_path / "x.csv"
    rc = main(["simulate", "--engine", "mujoco", "--scenario", "paper_robot", "--out", str(out), "--dt", "0.001",
               "--integrator", "RK4", "--set", "cone=elliptic", "--duration", "0.2", "--quiet"])
    assert rc == 0
    tr = Trajectory.read_csv(out)
    for col in ("slip", "penetration", "engine_energy", "energy", "jacobi"):
        assert col in tr.columns
    assert tr.meta["settings"]["cone"] == "elliptic" and tr.meta["stats"]["engine_s"] > 0
    assert main(["simulate", "--engine", "mujoco", "--scenario", "paper_robot", "--out", str(out),
                 "--set", "nope=1", "--quiet"]) == 2


def test_pitch_constraint_and_closed_contact(mj, mujoco_mod):
    """Ball chain: over 1 s of paper_robot the carrier's b1 stays horizontal (the tendon equality;
    the carrier's pitch about b3, hinge reading minus the wheel-pose q3, measured <= 1.1e-6 rad,
    1.5e-6 after 3 s), and with the preload the contact is found at every step. Without the
    preload it opens at some steps (measured 1.3 % over 3 s)."""
    from mujoco import rollout

    sim = mj.make(scenarios.load("paper_robot"))
    m, d, lay = sim.model, sim.data, sim.lay
    n = 1000
    st, sd = rollout.rollout(m, d, sim.state0[None], sim.controls(0, n)[None], nstep=n)
    qpos = st[0, :, sim.i_qpos:sim.i_qpos + m.nq]
    qvel = st[0, :, sim.i_qvel:sim.i_qvel + m.nv]
    pitch = []
    for k in range(0, n, 50):
        d.qpos[:] = qpos[k]
        mujoco_mod.mj_kinematics(m, d)
        pitch.append(d.body("carrier").xmat.reshape(3, 3)[2, 0])
    assert np.abs(pitch).max() < 1e-5
    from gyrowheel.engines.mujoco.gyrover import mapping

    q, _ = mapping.from_engine(qpos, qvel, DEFAULTS.Rw, lay)
    R_AC = mapping.wheel_motion(qpos, qvel, lay)[0]
    q3_pose = kin.angles_from_wheel(R_AC)[2]
    assert np.abs(np.angle(np.exp(1j * (qpos[:, lay.wheel] - q3_pose)))).max() < 1e-5
    assert np.allclose(q[:, 2], qpos[:, lay.wheel], atol=1e-5)
    assert (sd[0, :, 0] > 0).all()
    open_ = engines.simulate("mujoco", scenarios.load("paper_robot"), {"preload": 0.0}, duration=3.0)
    assert open_.meta["stats"]["contact_lost_steps"] > 0


def test_hinge_chain_still_runs(mj, reference):
    """chain = hinge (the earlier model) runs and stays within its own 1 s bounds (measured with
    its former settings solref 0.8 dt, no preload: 0.056 deg, 0.216 deg, 0.44 mm)."""
    sc = scenarios.load("paper_robot")
    tr = engines.simulate("mujoco", sc, {"chain": "hinge", "solref": "0.0008,1", "preload": 0.0}, duration=1.0)
    ref = reference("paper_robot", 1.0)
    assert tr.stop.reason == "end"
    assert np.degrees(np.abs(tr["q2"] - ref["q2"]).max()) < 0.12


def test_preload_acts_along_the_contact_normal_at_the_contact(mj, mujoco_mod):
    """The preload's generalized force is -preload times the contact's normal Jacobian row (so
    the contact's extra normal force cancels it exactly), and the contact sensor's force less
    the preload is the normal_force column."""
    sim = mj.make(scenarios.load("paper_robot"))
    m, d = sim.model, sim.data
    mujoco_mod.mj_setState(m, d, sim.state0, sim.spec)
    mujoco_mod.mj_forward(m, d)
    F = sim.opts["preload"]
    assert d.ncon == 1 and F == 3e4
    i = int(np.flatnonzero(d.efc_type == mujoco_mod.mjtConstraint.mjCNSTR_CONTACT_ELLIPTIC)[0])
    J = d.efc_J.reshape(d.nefc, m.nv)[i]
    a = m.actuator("preload").id
    moment = np.zeros((m.nu, m.nv))
    mujoco_mod.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
    np.testing.assert_allclose(moment[a] * d.actuator_force[a], -F * J, rtol=0, atol=1e-9 * F)
    tr = engines.simulate("mujoco", scenarios.load("paper_robot"), {}, duration=0.01)
    assert tr["normal_force"][0] == pytest.approx(d.sensor("rim_contact").data[1] - F, abs=1e-9)
