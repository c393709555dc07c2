"""The Pinocchio engine: model, mapping, projected equations, and agreement with the Kane reference.

What every engine must do (interface, settings refused, missing package, fall stop, mapping
round trip, a trivial controller) is tests/test_engine_contract.py; this file keeps what is
Pinocchio's own. Tolerances cite docs/engines/pinocchio.md ("Convergence study", bench/pinocchio_study.py,
bench/results/pinocchio_convergence.csv); the 10-s, 1e-9 goal itself is shown there, CI
uses 3-s horizons.
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines, scenarios
from gyrowheel.models.gyrover import kinematics as kin
from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.packed import pack
from gyrowheel.models.gyrover.params import DEFAULTS, Params

ROOT = Path(__file__).resolve().parents[1]
CUSTOM = Params(g=9.7, Mw=2.0, Mp=3.1, Mg=1.7, Rw=0.23, Rg=0.07)

# asymmetric paper states: (q1, q2, q3, q4, q5, q7), (u1, u2, u3), q7dot, Omega, q8
STATES = [
    ((0.3, 0.25, -1.1, 0.7, -0.4, 0.15), (0.2, -0.7, 12.0), 0.3, 1500.0, 0.9),
    ((-2.2, -0.6, 4.0, -1.3, 2.1, -0.4), (-1.1, 2.3, -7.5), -0.8, -900.0, -2.0),
    ((1.4, 1.1, 0.2, 0.05, -0.02, 0.9), (0.6, 0.35, 3.3), 1.7, 40.0, 5.5),
]


@pytest.fixture(scope="module")
def pe():
    return require_engine("pinocchio")


def _model(pe, params=DEFAULTS):
    from gyrowheel.engines.pinocchio.gyrover.build import build_model

    model, _ = build_model(params)
    return model


def _hand_mass_matrix(par, layout, qp, q8):
    """The unconstrained mass matrix from docs/conventions.md's frames (gyrowheel.models.gyrover.kinematics), by hand.

    Angular velocities from the rotation sequence: w_B = q1d a_z - q2d b1, w_C = w_B + q3d b3,
    w_F = w_B - q7d b1, w_G = w_F + q8d f3; all masses at C*: v(C*) = (q4d, q5d, 0) + Rw w_B x b2.
    Columns in the paper's rates (q4, q5, q1, q2, q3, q7, q8), then the joint signs.
    """
    from gyrowheel.engines.pinocchio.gyrover.mapping import SIGN

    q1, q2, q3, q4, q5, q7 = qp
    RB = kin.R_AB(q1, q2)
    b1, b2, b3 = RB[:, 0], RB[:, 1], RB[:, 2]
    f3 = kin.R_AF(q1, q2, q7)[:, 2]
    az, ex, ey, o = np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.zeros(3)
    Jw = {
        "C": [o, o, az, -b1, b3, o, o],
        "G": [o, o, az, -b1, o, -b1, f3],
    }
    Jv = [ex, ey, par.Rw * np.cross(az, b2), par.Rw * np.cross(-b1, b2), o, o, o]
    inertia = {
        "C": kin.R_AC(q1, q2, q3) @ np.diag([par.I_C, par.I_C, 2 * par.I_C]) @ kin.R_AC(q1, q2, q3).T,
        "G": kin.R_AG(q1, q2, q7, q8) @ np.diag([par.I_G, par.I_G, 2 * par.I_G]) @ kin.R_AG(q1, q2, q7, q8).T,
    }

    def to_joint(cols):
        J = np.zeros((3, 7))
        for k in range(7):
            J[:, layout.iq[k]] = SIGN[k] * cols[k]
        return J

    Jv_ = to_joint(Jv)
    M = par.M * Jv_.T @ Jv_
    for body in ("C", "G"):
        J = to_joint(Jw[body])
        M += J.T @ inertia[body] @ J
    return M


# -- model ------------------------------------------------------------------------------


def test_committed_urdf_is_generated_and_parses(pe):
    from gyrowheel.models.gyrover import MODEL_FILE_HEADER as HEADER
    from gyrowheel.engines.pinocchio.gyrover.build import urdf

    text = (ROOT / "models/gyrover/urdf/gyrowheel_pinocchio.urdf").read_text()
    assert text == urdf(DEFAULTS)
    assert text.splitlines()[1] == f"<!-- {HEADER} -->"
    import pinocchio as pin

    m = pin.buildModelFromXML(text)
    assert (m.nq, m.nv) == (7, 7)
    assert [j.shortname() for j in m.joints[1:]].count("JointModelRZ") == 3  # heading, wheel, rotor


@pytest.mark.parametrize("par", [DEFAULTS, CUSTOM, DEFAULTS.replace(Rg=0.0)], ids=["paper", "custom", "disk"])
def test_mass_properties_read_back(pe, par):
    import pinocchio as pin

    from gyrowheel.engines.pinocchio.gyrover.mapping import Layout, to_pin

    model = _model(pe, par)
    lay = Layout.of(model)
    expect = {  # joint -> (mass, lever in the joint frame, principal inertias)
        "contact_x": (0.0, (0, 0, 0), (0, 0, 0)), "contact_y": (0.0, (0, 0, 0), (0, 0, 0)),
        "heading": (0.0, (0, 0, 0), (0, 0, 0)),
        "lean": (par.Mp, (0, par.Rw, 0), (0, 0, 0)),  # carrier: point mass Mp at C*
        "wheel": (par.Mw, (0, 0, 0), (par.I_C, par.I_C, 2 * par.I_C)),
        "tilt": (0.0, (0, 0, 0), (0, 0, 0)),  # gimbal: massless
        "rotor": (par.Mg, (0, 0, 0), (par.I_G, par.I_G, 2 * par.I_G)),
    }
    for name, (m, c, I) in expect.items():
        Y = model.inertias[model.getJointId(name)]
        assert Y.mass == pytest.approx(m, abs=0, rel=1e-15), name
        np.testing.assert_allclose(Y.lever, c, rtol=0, atol=1e-15, err_msg=name)
        np.testing.assert_allclose(Y.inertia, np.diag(I), rtol=0, atol=1e-15, err_msg=name)
    assert np.allclose(model.gravity.linear, [0, 0, -par.g], rtol=0, atol=0)
    assert pin.computeTotalMass(model) == pytest.approx(par.M, rel=1e-15)
    data = model.createData()
    for qp, u, q7d, Om, q8 in STATES:
        q, _ = to_pin(lay, qp, u, q7d, Om, q8, par.Rw)
        com = pin.centerOfMass(model, data, q)
        np.testing.assert_allclose(com, kin.centre(qp[0], qp[1], qp[3], qp[4], par.Rw), rtol=0, atol=1e-15)
        M = pin.crba(model, data, q)
        Mh = _hand_mass_matrix(par, lay, qp, q8)
        np.testing.assert_allclose(M, Mh, rtol=0, atol=1e-14 * np.abs(Mh).max())


@pytest.mark.parametrize("path", ["kinematic", "jacobian"])
def test_projected_mass_matrix_is_the_papers(pe, path):
    """S^T M S = Mtilde = diag(m11, m22, m33) as printed (docs/conventions.md), at any q7."""
    import pinocchio as pin

    from gyrowheel.engines.pinocchio.gyrover.mapping import to_pin, y_from_pin

    sc = scenarios.from_dict({"name": "c", "duration": 1.0, "params": CUSTOM.as_dict()})
    sim = pe.make(sc, {"path": path})
    par = sc.params
    data = sim.model.createData()
    for qp, u, q7d, Om, q8 in STATES:
        q, v = to_pin(sim.layout, qp, u, q7d, Om, q8, par.Rw)  # tilt = -q7 of this state
        S, _ = sim.dyn.S_a0(0.0, y_from_pin(sim.layout, q, v))  # S does not depend on q7
        Mt = S.T @ pin.crba(sim.model, data, q) @ S
        q2, q7 = qp[1], qp[5]
        m11 = par.I_C + par.I_G + par.Rw**2 * par.M
        m22 = par.I_C + par.I_G * (1 + math.sin(q7 + q2) ** 2) / math.cos(q2) ** 2
        m33 = 2 * par.I_C + par.Rw**2 * par.M
        np.testing.assert_allclose(Mt, np.diag([m11, m22, m33]), rtol=0, atol=1e-14 * m22)


# -- mapping ----------------------------------------------------------------------------


def test_state_mapping_round_trip_and_frames(pe):
    import pinocchio as pin

    from gyrowheel.engines.pinocchio.gyrover.mapping import Layout, from_pin, paper_from_y, to_pin, y_from_pin

    par = CUSTOM
    model = _model(pe, par)
    data = model.createData()
    lay = Layout.of(model)
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jid = dict(zip(("contact_x", "contact_y", "heading", "lean", "wheel", "tilt", "rotor"), lay.jid))
    for qp, u, q7d, Om, q8 in STATES:
        q, v = to_pin(lay, qp, u, q7d, Om, q8, par.Rw)
        qp2, u2, q7d2, Om2, q82 = from_pin(lay, q, v)
        np.testing.assert_allclose(qp2, qp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(u2, u, rtol=0, atol=1e-12)
        assert (q7d2, Om2, q82) == pytest.approx((q7d, Om, q8), abs=1e-12)
        y = y_from_pin(lay, q, v)
        qq, uu = paper_from_y(y[None, :], [qp[5]])
        np.testing.assert_allclose(qq[0], qp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(uu[0], u, rtol=0, atol=1e-12)
        # Pinocchio's frames and velocities are docs/conventions.md's
        pin.forwardKinematics(model, data, q, v)
        q1, q2, q3, q4, q5, q7 = qp
        bv = kin.body_velocities(q1, q2, q7, *u, q7d, Om, par.Rw)
        for name, R, w in (("lean", kin.R_AB(q1, q2), bv["w_B"]), ("wheel", kin.R_AC(q1, q2, q3), bv["w_C"]),
                           ("tilt", kin.R_AF(q1, q2, q7), bv["w_F"]), ("rotor", kin.R_AG(q1, q2, q7, q8), bv["w_G"])):
            np.testing.assert_allclose(data.oMi[jid[name]].rotation, R, rtol=0, atol=1e-14, err_msg=name)
            np.testing.assert_allclose(pin.getVelocity(model, data, jid[name], LWA).angular, w, rtol=0,
                                       atol=1e-12 * max(1, abs(Om)), err_msg=name)
        xC = data.oMi[jid["wheel"]].translation
        vC = pin.getVelocity(model, data, jid["wheel"], LWA)
        np.testing.assert_allclose(xC, kin.centre(q1, q2, q4, q5, par.Rw), rtol=0, atol=1e-15)
        np.testing.assert_allclose(vC.linear, bv["v_C"], rtol=0, atol=1e-13)
        # and back through the shared inverse map of the wheel's pose
        st = np.array(kin.state_from_wheel(data.oMi[jid["wheel"]].rotation, xC, vC.angular, par.Rw))
        d = st - (q1, q2, q3, q4, q5, *u)
        d[[0, 2]] = (d[[0, 2]] + np.pi) % (2 * np.pi) - np.pi  # angles in (-pi, pi] there
        np.testing.assert_allclose(d, 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["paper_robot", "paper_disk", "steady_turn_robot", "steady_turn_disk"])
def test_initial_state_and_contact_velocity_zero(pe, name):
    sc = scenarios.load(name)
    sim = pe.make(sc)
    seg = sim.start()
    x = seg.x[0]
    ini = sc.initial
    assert seg.t.tolist() == [0.0]
    np.testing.assert_array_equal(x[:6], [ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7])
    np.testing.assert_allclose(x[6:], ini.u, rtol=0, atol=1e-13)
    d = sim.diagnostics(np.array([0.0]), sim.y0[None, :])
    assert d["constraint_residual"][0] < 1e-13  # m/s: Pinocchio's velocity of the rim point under C*
    assert abs(d["penetration"][0]) < 1e-15


def test_contact_velocity_zero_at_asymmetric_states(pe):
    from gyrowheel.engines.pinocchio.gyrover.mapping import to_pin, y_from_pin

    sc = scenarios.from_dict({"name": "c", "duration": 1.0, "params": CUSTOM.as_dict()})
    for path in ("kinematic", "jacobian"):
        sim = pe.make(sc, {"path": path})
        for qp, u, q7d, Om, q8 in STATES:
            q, v = to_pin(sim.layout, qp, u, 0.0, sc.initial.Omega, 0.0, CUSTOM.Rw)
            d = sim.diagnostics(np.array([0.0]), y_from_pin(sim.layout, q, v)[None, :])
            assert d["constraint_residual"][0] < 1e-13, path


# -- equations --------------------------------------------------------------------------


def _golden_scenarios():
    base = {"name": "golden", "duration": 1.0, "params": CUSTOM.as_dict(),
            "inputs": {"T1eq": {"type": "sine", "amplitude": 0.3, "frequency": 1.3, "phase": 0.4, "offset": 0.1},
                       "T2": 0.7},
            "initial": {"q7": 0.2, "Omega": -1200.0}}
    out = [dict(base)]
    for fr in ({"model": "bearing", "mu": 0.1}, {"model": "rolling", "mu": 0.05},
               {"model": "yaw_pitch", "mu_yaw": 0.3, "mu_pitch": 0.02}):
        out.append(dict(base, friction=fr))
    out.append({"name": "disk", "duration": 1.0, "params": {"Rg": 0.0}})
    return [scenarios.from_dict(d) for d in out]


@pytest.mark.parametrize("path", ["kinematic", "jacobian"])
def test_golden_udot_equals_reference_rhs(pe, path):
    """udot from the Pinocchio projection = the Kane right-hand side (compared, never used)."""
    from gyrowheel.engines.pinocchio.gyrover.mapping import JOINT_ORDER, SIGN

    paper_index = {"contact_x": 3, "contact_y": 4, "heading": 0, "lean": 1, "wheel": 2}
    rng = np.random.default_rng(7)
    for sc in _golden_scenarios():
        sim = pe.make(sc, {"path": path})
        p = pack(sc)
        for _ in range(4):
            x = np.array([rng.uniform(-3, 3), rng.uniform(-1.2, 1.2), rng.uniform(-5, 5), rng.uniform(-2, 2),
                          rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-20, 20)])
            t = rng.uniform(0, 3)
            y = np.array([SIGN[k] * x[paper_index[JOINT_ORDER[k]]] for k in range(5)] + list(x[5:]))
            yd = sim.dyn.rhs(t, y)
            ref = rhs_py(t, x, p)
            np.testing.assert_allclose(yd[5:], ref[5:], rtol=1e-12, atol=1e-11, err_msg=sc.name)
            rates = [SIGN[k] * ref[paper_index[JOINT_ORDER[k]]] for k in range(5)]
            np.testing.assert_allclose(yd[:5], rates, rtol=1e-13, atol=1e-13, err_msg=sc.name)


def test_S_and_drift_from_jacobians_equal_closed_form(pe):
    sc = _golden_scenarios()[0]
    kin_sim, jac_sim = pe.make(sc, {"path": "kinematic"}), pe.make(sc, {"path": "jacobian"})
    rng = np.random.default_rng(3)
    for _ in range(5):
        y = np.concatenate([rng.uniform(-2, 2, 3), [rng.uniform(-1.2, 1.2)], rng.uniform(-5, 5, 1),
                            rng.uniform(-10, 10, 3)])
        t = rng.uniform(0, 2)
        S1, a1 = kin_sim.dyn.S_a0(t, y)
        S2, a2 = jac_sim.dyn.S_a0(t, y)
        np.testing.assert_allclose(S2, S1, rtol=0, atol=1e-14)
        np.testing.assert_allclose(a2, a1, rtol=0, atol=1e-12 * max(1.0, np.abs(a1).max()))
        np.testing.assert_allclose(jac_sim.dyn.v, kin_sim.dyn.v, rtol=0, atol=1e-12 * np.abs(kin_sim.dyn.v).max())


# -- runs against the reference ----------------------------------------------------------

# max |error| allowed over 3 s at rtol 1e-12 against the Kane reference at rtol 1e-12, over
# all of q1..q5 (rad, m) and u1..u3 (rad/s). Measured: docs/engines/pinocchio.md, "Test
# horizon" table (bench/results/pinocchio_test_horizon.csv); the worst coordinate is u2 in
# every case. The 10-s study ("Convergence study") gives 1.3e-11 (robot) and 1.9e-11 (disk).
AGREE = {
    "paper_robot": 1e-9,        # measured 1.3e-11: ~75x headroom
    "paper_disk": 1e-9,         # measured 5.3e-12: ~190x
    "steady_turn_robot": 3e-9,  # measured 9.0e-11 (unresolved nutation under ~40-ms steps, see docs): ~33x
    "steady_turn_disk": 1e-9,   # measured 3.8e-12: ~260x
}
# |q1(3 s) - q1(0)| is 1.78 (robots), 4.5 (paper_disk), 3.9 rad (steady_turn_disk)
MOVES = {"paper_robot": 1.0, "paper_disk": 3.0, "steady_turn_robot": 1.0, "steady_turn_disk": 3.0}  # rad


@pytest.mark.parametrize("name", list(AGREE))
def test_agrees_with_reference(pe, reference, name):
    ref = reference(name, 3.0)
    tr = engines.simulate("pinocchio", scenarios.load(name), {"rtol": 1e-12, "atol": 1e-12}, duration=3.0)
    assert tr.meta["stop"]["reason"] == "end"
    np.testing.assert_array_equal(tr.t, ref.t)
    err = np.abs(np.column_stack([tr.q, tr.u]) - np.column_stack([ref.q, ref.u])).max(axis=0)
    assert err.max() < AGREE[name], dict(zip(("q1", "q2", "q3", "q4", "q5", "q7", "u1", "u2", "u3"), err))
    assert abs(tr["q1"][-1] - tr["q1"][0]) > MOVES[name]  # the heading really turned
    # diagnostics: rolling holds by construction; Pinocchio's own T + V is the analytic one
    assert tr["constraint_residual"].max() < 1e-12
    assert np.abs(tr["penetration"]).max() < 1e-15
    np.testing.assert_allclose(tr["engine_energy"], tr["energy"], rtol=1e-12, atol=0)
    st = tr.meta["stats"]
    assert st["steps"] > 0 and st["nfev"] > 12 * st["steps"] and 0 < st["h_min"] <= st["h_max"]


def test_jacobian_path_and_scipy_agree(pe, reference):
    """The second path (S from Pinocchio's Jacobians) and SciPy's own DOP853 class, 2 s of
    paper_robot: as close to the reference as the default (docs: same table, 'jacobian' rows)."""
    ref = reference("paper_robot", 3.0)
    n = 2001
    stats = {}
    for st in ({}, {"path": "jacobian"}, {"method": "scipy-dop853"}):
        tr = engines.simulate("pinocchio", scenarios.load("paper_robot"),
                              {"rtol": 1e-12, "atol": 1e-12, "diagnostics": False, **st}, duration=2.0)
        err = np.abs(np.column_stack([tr.q, tr.u]) - np.column_stack([ref.q[:n], ref.u[:n]])).max()
        assert err < 1e-9, (st, err)  # measured 1.3e-11 both (Test horizon table): ~75x headroom
        stats[str(st)] = (tr.meta["stats"]["steps"], tr.meta["stats"]["nfev"])
    # the engine's own DOP853 steps exactly like SciPy's class
    assert stats["{}"] == stats[str({"method": "scipy-dop853"})]


@pytest.mark.parametrize("path", ["kinematic", "jacobian"])
def test_inputs_and_friction_run(pe, path):
    """Prescribed tilt (sine), drive torque and yaw/pitch friction over 3 s, both paths."""
    sc = scenarios.from_dict({"name": "inputs_friction", "duration": 3.0,
                              "inputs": {"T1eq": {"type": "sine", "amplitude": 0.2, "frequency": 0.5}, "T2": 0.3},
                              "friction": {"model": "yaw_pitch", "mu_yaw": 0.1, "mu_pitch": 0.01}})
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("pinocchio", sc, {"rtol": 1e-12, "atol": 1e-12, "path": path})
    np.testing.assert_allclose(tr["q7"], ref["q7"], rtol=0, atol=1e-15)
    assert np.ptp(tr["q7"]) > 0.1  # the tilt really moved
    err = np.abs(np.column_stack([tr.q, tr.u]) - np.column_stack([ref.q, ref.u])).max()
    assert err < 1e-9, err  # measured 2.8e-11 (Test horizon table, inputs_friction): ~35x headroom


def test_fall_event_located_on_the_dense_output(pe):
    """|q2| reaching the fall angle stops the run at the reference's instant: the run loop
    locates it on Pinocchio's own dense output (the stepper's last step), to 1e-13 s."""
    sc = scenarios.from_dict({"name": "fall", "duration": 3.0, "params": {"Rg": 0.0},
                              "initial": {"q2_deg": 20.0, "u3": 15.0}, "events": {"fall_angle_deg": 22.0}})
    tr = engines.simulate("pinocchio", sc, {"rtol": 1e-12}, duration=3.0)
    ref = engines.simulate("kane", sc, {"rtol": 1e-12}, duration=3.0)
    assert tr.meta["stop"]["reason"] == ref.meta["stop"]["reason"] == "fall"
    assert tr.meta["stop"]["t"] == pytest.approx(ref.meta["stop"]["t"], abs=1e-9)
    assert abs(tr["q2"][-1]) == pytest.approx(math.radians(22.0), abs=1e-10)
    assert tr.t[-1] == tr.meta["stop"]["t"]
    # the crossing step ends the advance, with its start and its dense output
    st = pe.make(sc, {"rtol": 1e-12})
    st.start()
    t = 0.0
    while True:
        seg = st.advance(min(3.0, t + 0.1), np.array([]))
        t = float(seg.t[-1])
        if abs(seg.x[-1, 1]) >= math.radians(22.0):
            break
    assert seg.dense is not None and seg.dense_span[0] <= seg.t[-2] < seg.t[-1] <= seg.dense_span[1]
    assert t < 3.0
    np.testing.assert_allclose(seg.dense(seg.t[-1]), seg.x[-1], rtol=0, atol=1e-12)


def test_settings_and_rows(pe):
    sc = scenarios.load("paper_disk").with_duration(0.5)
    with pytest.raises(engines.SettingsError, match="method"):
        pe.make(sc, {"method": "euler"})
    with pytest.raises(engines.SettingsError, match="rtol"):
        pe.make(sc, {"rtol": 0})
    assert pe.resolve({"max_step": "inf"})["max_step"] == math.inf
    sim = pe.make(sc, {"rtol": 1e-8, "method": "rk45", "max_step": 0.01, "diagnostics": False})
    assert sim.settings == {"rtol": 1e-8, "atol": 1e-12, "method": "rk45", "max_step": 0.01,
                            "path": "kinematic", "diagnostics": False}
    tr = engines.simulate("pinocchio", sc, {"rtol": 1e-8, "method": "rk45", "max_step": 0.01,
                                            "diagnostics": False}, sample=0.01)
    assert tr.meta["stop"]["reason"] == "end" and tr.t[-1] == pytest.approx(0.5)
    assert "constraint_residual" not in tr.columns
    assert tr.meta["stats"]["h_max"] <= 0.01 + 1e-15
    # rows at the wanted times only, the last at the target
    sim.start()
    seg = sim.advance(0.05, np.array([0.01, 0.02, 0.03, 0.04, 0.05]))
    np.testing.assert_array_equal(seg.t, [0.01, 0.02, 0.03, 0.04, 0.05])
    seg = sim.advance(0.125, np.array([0.06, 0.12]))
    np.testing.assert_array_equal(seg.t, [0.06, 0.12, 0.125])


@pytest.mark.parametrize("method", ["dop853", "scipy-dop853"])
def test_held_inputs_restart_the_solver(pe, reference, method):
    """A controller holding the scenario's own (constant) inputs at 50 Hz: each tick restarts
    the solver from the tick's state; the run stays on the reference."""
    sc = scenarios.load("paper_robot")

    def hold(t, x):
        return 0.0, 0.0

    hold.rate_hz = 50.0
    tr = engines.simulate("pinocchio", sc, {"rtol": 1e-12, "atol": 1e-12, "method": method, "diagnostics": False},
                          duration=0.5, controller=hold)
    ref = reference("paper_robot", 3.0)
    err = np.abs(np.column_stack([tr.q, tr.u]) - np.column_stack([ref.q[:501], ref.u[:501]])).max()
    assert err < 1e-9, err


def test_cli_simulate(tmp_path):
    require_engine("pinocchio")
    out = tmp_path / "x.csv"
    exe = Path(sys.executable).with_name("gyrowheel")
    r = subprocess.run([str(exe), "simulate", "--engine", "pinocchio", "--scenario", "paper_robot", "--duration",
                        "0.2", "--rtol", "1e-12", "--set", "path=jacobian", "--quiet", "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    from gyrowheel.trajectory import Trajectory

    tr = Trajectory.read_csv(out)
    assert tr.meta["engine"] == "pinocchio" and tr.meta["settings"]["path"] == "jacobian"
    assert tr.t[-1] == pytest.approx(0.2) and "constraint_residual" in tr.columns


@pytest.mark.parametrize("path", ["kinematic", "jacobian"])
def test_batched_states_equal_the_right_hand_sides(pe, path):
    """Dynamics.states (every row's (q, v) in one call, for the diagnostics; issue 22) is
    Dynamics.state row by row, bit for bit."""
    from gyrowheel.engines.pinocchio.gyrover.sim import PinocchioStepper
    from gyrowheel.engines.pinocchio import ENGINE

    st = ENGINE.make(scenarios.load("paper_robot"), {"path": path})
    assert isinstance(st, PinocchioStepper)
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(0.0, 2.0, 15))
    Y = st.y0[None, :] + 0.1 * rng.normal(size=(15, st.N_Y))
    Q, V = st.dyn.states(t, Y)
    for i in range(len(t)):
        q, v = st.dyn.state(float(t[i]), Y[i])
        np.testing.assert_array_equal(Q[i], q)
        np.testing.assert_array_equal(V[i], v)
