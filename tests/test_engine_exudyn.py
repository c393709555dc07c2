"""The Exudyn engine: agreement with the Kane reference, the state mapping, the model's mass
properties, the guards (explicit solvers, silence), inputs, chunked stepping and held inputs.

The shared contract test (tests/test_engine_contract.py) covers the interface, unknown settings,
the missing-package message, the fall stop, the mapping round trip and the trivial controller.

Tolerances cite the convergence study in docs/engines/exudyn.md (bench/exudyn_study.py); the
errors there are measured at the same horizon and step, and each bound leaves the stated
headroom above them. Horizons are short (<= 2 s) to keep the file fast.
"""

import math

import numpy as np
import pytest

from conftest import require_engine

from gyrowheel import engines, runloop, scenarios
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.models.gyrover import kinematics as K


@pytest.fixture(scope="module")
def ex():
    return require_engine("exudyn")


def _err(tr, ref):
    n = len(tr.t)
    return {
        "lean": float(np.max(np.abs(tr["q2"] - ref["q2"][:n]))),
        "heading": float(np.max(np.abs(tr["q1"] - ref["q1"][:n]))),
        "path": float(np.max(np.hypot(tr["q4"] - ref["q4"][:n], tr["q5"] - ref["q5"][:n]))),
    }


# --- agreement with the reference ---------------------------------------------------------------
# docs/engines/exudyn.md, table "Convergence", columns *_1s: the errors of the default settings
# (h = 1e-3) over the first second. Bounds: about 2x those errors (3x-10x for the steady turns,
# whose errors sit near the reference's own tolerance).
AGREEMENT = {
    # scenario: (lean rad, heading rad, path m, heading change at least, rad)
    "paper_robot": (4e-4, 1.5e-3, 1e-4, 0.3),          # measured 1.9e-4, 7.2e-4, 4.2e-5
    "paper_disk": (7e-5, 1e-4, 1.5e-5, 0.3),           # measured 3.3e-5, 4.8e-5, 6.5e-6
    "steady_turn_robot": (2e-10, 2e-8, 3e-7, 0.3),     # measured 1.7e-11, 3.9e-9, 1.1e-7
    "steady_turn_disk": (2e-8, 3e-7, 1.5e-6, 0.3),     # measured 6.4e-9, 1.0e-7, 4.7e-7
}


@pytest.mark.parametrize("name", list(AGREEMENT))
def test_agrees_with_reference(ex, reference, name):
    lean, heading, path, turned = AGREEMENT[name]
    sc = scenarios.load(name)
    ref = reference(name, 1.0)
    tr = engines.simulate("exudyn", sc, {"dt": 1e-3}, duration=1.0)
    assert tr.meta["stop"]["reason"] == "end"
    assert len(tr.t) == len(ref.t) and np.allclose(tr.t, ref.t)
    e = _err(tr, ref)
    assert e["lean"] < lean and e["heading"] < heading and e["path"] < path, e
    # something happened: the robot turned (and rolled) by more than the bound
    assert abs(tr["q1"][-1] - tr["q1"][0]) > turned
    assert abs(tr["q3"][-1] - tr["q3"][0]) > 5.0
    # the rolling constraint held throughout (m/s), and the harness columns are there
    assert np.max(tr["constraint_residual"]) < 1e-8
    assert np.max(np.abs(tr["penetration"])) < 5e-8  # study: 1.7e-8 m (paper_disk), O(h^2), not growing
    st = tr.meta["stats"]
    assert st["steps"] == 1000 and st["newton_iterations"] > st["steps"]


def test_second_order(ex, reference):
    """Halving h divides the error by 4 (study: fitted order 2.00 on every scenario)."""
    sc = scenarios.load("paper_disk")
    ref = reference("paper_disk", 1.0)
    e = [_err(engines.simulate("exudyn", sc, {"dt": h}, duration=1.0), ref)["lean"] for h in (2e-3, 1e-3)]
    assert 1.8 < math.log2(e[0] / e[1]) < 2.2, e


def test_integrators_agree(ex, reference):
    """The other integrators and the contact root run and agree: docs/engines/exudyn.md, tables
    "Solvers" and "Where the tree is rooted", paper_disk lean over 3 s at h = 1e-3: 9.9e-5
    (generalized_alpha 0.9), 9.8e-5 (newmark_index2 with beta 1/4), 9.1e-5 (contact root); over
    the first second a third of that (3.3e-5, table "Convergence"); bound 7e-5 (2x)."""
    sc = scenarios.load("paper_disk")
    ref = reference("paper_disk", 1.0)
    for st in ({"integrator": "generalized_alpha", "spectral_radius": 0.9},
               {"integrator": "newmark_index2", "newmark_beta": 0.25}, {"root": "contact"}):
        tr = engines.simulate("exudyn", sc, {"dt": 1e-3, **st}, duration=1.0)
        assert tr.meta["stop"]["reason"] == "end", st
        assert _err(tr, ref)["lean"] < 7e-5, st


def test_off_grid_step_is_interpolated(ex, reference):
    """dt = 3e-4 does not land on the 1 ms samples: cubic Hermite between steps. Its error must
    stay below the h = 5e-4 error (study: paper_disk lean 8.2e-6 over 1 s at 5e-4)."""
    sc = scenarios.load("paper_disk")
    ref = reference("paper_disk", 1.0)
    tr = engines.simulate("exudyn", sc, {"dt": 3e-4}, duration=1.0)
    assert len(tr.t) == len(ref.t)
    assert _err(tr, ref)["lean"] < 8.2e-6


# --- mapping --------------------------------------------------------------------------------------
STATES = [  # q1..q5, q7, u1..u3, q7dot, Omega, q8: asymmetric, heading past 90 deg, negative lean
    (2.1, 0.35, -1.3, 0.7, -0.4, 0.2, 0.31, -0.45, 12.0, 0.15, 1500.0, 0.8),
    (-2.9, -0.6, 4.0, -3.0, 2.5, -0.5, -1.2, 0.8, -7.5, -0.3, -900.0, -2.0),
    (0.4, 1.2, 0.1, 0.0, 0.0, 0.05, 0.02, 2.0, 3.0, 0.0, 10.0, 3.1),
]


@pytest.mark.parametrize("root", ["centre", "contact"])
@pytest.mark.parametrize("rotor", [True, False])
def test_mapping_round_trip(ex, root, rotor):
    from gyrowheel.engines.exudyn.gyrover import mapping

    lay = mapping.layout(root, rotor)
    Rw = 0.17
    for s in STATES:
        q, u = np.array(s[:6]), np.array(s[6:9])
        c, cd = mapping.coordinates_from_paper(lay, q, u, q7dot=s[9], q8=s[11], q8dot=s[10], Rw=Rw)
        back = mapping.paper_from_coordinates(lay, c, cd, Rw)
        if not rotor:
            q = q.copy()
            q[5] = 0.0
        np.testing.assert_allclose(back["q"], q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back["u"], u, rtol=0, atol=1e-12)
        if rotor:
            assert abs(back["q8"] - s[11]) < 1e-12 and abs(back["q8dot"] - s[10]) < 1e-12
        # the scalar form used inside the load user function
        fast = mapping.speeds_from_tree_rates(c[lay.i_theta], cd[lay.i_psi], cd[lay.i_theta], cd[lay.i_phi])
        np.testing.assert_allclose(fast, [q[1], *u], rtol=0, atol=1e-12)
    # vectorised over samples
    Q = np.array([s[:6] for s in STATES])
    U = np.array([s[6:9] for s in STATES])
    c, cd = mapping.coordinates_from_paper(lay, Q, U, q7dot=0.1, q8dot=1500.0, Rw=Rw)
    assert c.shape == (3, lay.n)
    back = mapping.paper_from_coordinates(lay, c, cd, Rw)
    np.testing.assert_allclose(back["u"], U, atol=1e-12)


@pytest.mark.parametrize("root", ["centre", "contact"])
def test_engine_frames_match_physics(ex, root):
    """Exudyn's own link poses and velocities, at mapped states, are docs/conventions.md's frames: the
    tree's joint axes and signs are those of the mapping."""
    from gyrowheel.engines.exudyn.gyrover import mapping

    sim = ex.make(scenarios.load("paper_robot"), {"root": root})
    Rw = sim.scenario.params.Rw
    for s in STATES:
        q1, q2, q3, q4, q5, q7, u1, u2, u3, q7d, Om, q8 = s
        c, cd = mapping.coordinates_from_paper(sim.lay, s[:6], s[6:9], q7dot=q7d, q8=q8, q8dot=Om, Rw=Rw)
        bv = K.body_velocities(q1, q2, q7, u1, u2, u3, q7d, Om, Rw)
        R, x, v, w = sim.model.link_pose(c, cd, "wheel")
        np.testing.assert_allclose(R, K.R_AC(q1, q2, q3), atol=1e-12)
        np.testing.assert_allclose(x, K.centre(q1, q2, q4, q5, Rw), atol=1e-12)
        np.testing.assert_allclose(v, bv["v_C"], atol=1e-12)
        np.testing.assert_allclose(w, bv["w_C"], atol=1e-12)
        # rolling without slip: the wheel's material point at the contact is at rest
        ck = mapping.contact_kinematics(R, x, v, w, Rw)
        assert np.linalg.norm(ck["vP"]) < 1e-12 and abs(ck["penetration"]) < 1e-12
        # the mapping's own forward kinematics (the residual without diagnostics) is Exudyn's
        for a, b in zip(mapping.wheel_from_coordinates(sim.lay, c, cd, Rw), (R, x, v, w)):
            np.testing.assert_allclose(a, b, atol=1e-12)
        R, _, _, w = sim.model.link_pose(c, cd, "carrier")
        np.testing.assert_allclose(R, K.R_AB(q1, q2), atol=1e-12)
        np.testing.assert_allclose(w, bv["w_B"], atol=1e-12)
        R, _, _, w = sim.model.link_pose(c, cd, "gimbal")
        np.testing.assert_allclose(R, K.R_AF(q1, q2, q7), atol=1e-12)
        np.testing.assert_allclose(w, bv["w_F"], atol=1e-12)
        R, x, _, w = sim.model.link_pose(c, cd, "rotor")
        np.testing.assert_allclose(R, K.R_AG(q1, q2, q7, q8), atol=1e-12)
        np.testing.assert_allclose(x, K.centre(q1, q2, q4, q5, Rw), atol=1e-12)
        np.testing.assert_allclose(w, bv["w_G"], atol=1e-12)


def test_initial_state_is_exact(ex):
    """At t = 0 the engine holds the scenario's state exactly, the contact point is at rest, and
    angles are continuous from the scenario's initial values (heading past pi)."""
    sc = scenarios.from_dict({"name": "asym", "duration": 0.5,
                              "initial": {"q1": 3.0, "q2_deg": -25.0, "q3": -2.5, "q4": 0.3, "q5": -0.2,
                                          "u1": 0.2, "u2": -0.5, "u3": -14.0, "Omega": 1500.0}})
    sim = ex.make(sc)
    R, x, v, w = sim.model.link_pose(sim.model.c0, sim.model.v0, "wheel")
    from gyrowheel.engines.exudyn.gyrover import mapping

    assert np.linalg.norm(mapping.contact_kinematics(R, x, v, w, sc.params.Rw)["vP"]) < 1e-12
    tr = engines.simulate("exudyn", sc, duration=0.5)
    ini = sc.initial
    np.testing.assert_allclose(tr.q[0, :5], ini.q, atol=1e-12)
    np.testing.assert_allclose(tr.u[0], ini.u, atol=1e-12)
    assert tr["constraint_residual"][0] < 1e-12
    assert np.max(np.abs(np.diff(tr["q1"]))) < 0.05 and np.max(np.abs(np.diff(tr["q3"]))) < 0.05
    assert tr["q1"][-1] > math.pi or tr["q1"][-1] < 3.0 - 0.1  # it moved, continuously


# --- mass properties ------------------------------------------------------------------------------
def _mass_matrix_from_params(par, lay, c):
    """M(c) = sum_b m_b Jv^T Jv + Jw^T (R I R^T) Jw, from Params and kinematics' frames only."""

    n = lay.n
    q1 = c[lay.i_psi]
    q2 = -c[lay.i_theta]
    q3 = c[lay.i_phi]
    RB = K.R_AB(q1, q2)
    b1, b2, b3 = RB[:, 0], RB[:, 1], RB[:, 2]
    az = np.array([0.0, 0.0, 1.0])
    Jv = np.zeros((3, n))  # all mass centres are at C*
    if lay.root == "centre":
        Jv[:, 0:3] = np.eye(3)
    else:
        Jv[:, 0:2] = np.eye(3)[:, 0:2]
        Jv[:, lay.i_psi] = par.Rw * np.cross(az, b2)
        Jv[:, lay.i_theta] = par.Rw * np.cross(b1, b2)
    JwC = np.zeros((3, n))
    JwC[:, lay.i_psi], JwC[:, lay.i_theta], JwC[:, lay.i_phi] = az, b1, b3
    RC = K.R_AC(q1, q2, q3)
    M = par.M * Jv.T @ Jv
    M += JwC.T @ (RC @ np.diag([par.I_C, par.I_C, 2 * par.I_C]) @ RC.T) @ JwC
    if lay.rotor:
        q7 = -c[lay.i_tilt]
        RG = K.R_AG(q1, q2, q7, c[lay.i_spin])
        JwG = np.zeros((3, n))
        JwG[:, lay.i_psi], JwG[:, lay.i_theta] = az, b1
        JwG[:, lay.i_tilt], JwG[:, lay.i_spin] = b1, RG[:, 2]
        M += JwG.T @ (RG @ np.diag([par.I_G, par.I_G, 2 * par.I_G]) @ RG.T) @ JwG
    return M


@pytest.mark.parametrize("name,root", [("paper_robot", "centre"), ("paper_robot", "contact"),
                                       ("paper_disk", "centre")])
def test_mass_properties(ex, name, root):
    sc = scenarios.load(name)
    par = sc.params
    sim = ex.make(sc, {"root": root})
    mbs, oKT, tree = sim.model.mbs, sim.model.oKT, sim.model.tree
    masses = np.asarray(mbs.GetObjectParameter(oKT, "linkMasses"))
    inert = [np.asarray(J) for J in mbs.GetObjectParameter(oKT, "linkInertiasCOM")]
    assert masses.sum() == pytest.approx(par.M, abs=1e-14)
    assert masses[tree["wheel"]] == par.Mw
    np.testing.assert_allclose(inert[tree["wheel"]], np.diag([par.I_C, par.I_C, 2 * par.I_C]), atol=1e-15)
    if sc.params.has_rotor:
        assert masses[tree["carrier"]] == par.Mp and masses[tree["rotor"]] == par.Mg
        np.testing.assert_allclose(inert[tree["rotor"]], np.diag([par.I_G, par.I_G, 2 * par.I_G]), atol=1e-15)
        assert masses[tree["gimbal"]] == 0.0
    else:  # bare disk: the rotor is a point mass on the carrier
        assert masses[tree["carrier"]] == par.Mp + par.Mg
    rng = np.random.default_rng(7)
    for _ in range(3):
        c = rng.uniform(-1.0, 1.0, sim.lay.n) * np.array([3.0] * sim.lay.n)
        c[sim.lay.i_theta] = rng.uniform(-1.2, 1.2)
        Mx = sim.mass_matrix(c)
        np.testing.assert_allclose(Mx, _mass_matrix_from_params(par, sim.lay, c), rtol=0, atol=1e-13)


# --- guards ---------------------------------------------------------------------------------------
def test_explicit_solvers_are_refused(ex):
    sc = scenarios.load("paper_disk")
    for integ in ("rk44", "explicit_euler", "dopri5"):
        with pytest.raises(EngineError, match="explicit.*rolling joint"):
            ex.make(sc, {"integrator": integ})


def test_a_solver_that_ignores_the_rolling_joint_is_caught(ex, monkeypatch):
    """Exudyn's explicit solver with constraints not eliminated reports success while the disk
    falls through the ground; the run's constraint check turns that into a stop with a reason."""
    sc = scenarios.load("paper_disk").with_duration(0.1)
    exu = ex.make(sc).exu

    def explicit(ss):
        ss.timeIntegration.solverType = exu.DynamicSolverType.RK44
        ss.timeIntegration.explicit.eliminateConstraints = False
        return exu.MainSolverExplicit()

    for diagnostics in (True, False):
        sim = ex.make(sc, {"diagnostics": diagnostics})
        monkeypatch.setattr(sim, "_solver", explicit)
        res = runloop.run(sim, sc, engines.sample_times(0.1, 1e-3))
        assert res.stop.reason == "error" and "rolling constraint" in res.stop.message
        assert np.max(res.extra["constraint_residual"]) > 0.1  # it really fell


def test_settings_are_checked(ex):
    sc = scenarios.load("paper_disk")
    with pytest.raises(SettingsError, match="spectral_radius"):
        ex.make(sc, {"integrator": "generalized_alpha", "spectral_radius": 1.5})
    with pytest.raises(SettingsError, match="newmark_gamma"):
        ex.make(sc, {"integrator": "newmark_index2", "newmark_gamma": 0.4})
    with pytest.raises(SettingsError, match="integrator"):
        ex.make(sc, {"integrator": "euler"})
    with pytest.raises(SettingsError, match="newton_max_iterations"):
        ex.make(sc, {"newton_max_iterations": 1.5})


def test_silent(ex, capfd):
    """No console output from building, running, failing or refusing."""
    sc = scenarios.load("paper_robot")
    engines.simulate("exudyn", sc, duration=0.05)
    slow = scenarios.from_dict({"name": "slow", "duration": 1.0, "params": {"Rg": 0.0}, "initial": {"u3": 2.0}})
    engines.simulate("exudyn", slow, {"root": "contact"})  # its Newton iteration fails near the fall
    with pytest.raises(EngineError):
        ex.make(sc, {"integrator": "rk44"})
    out, err = capfd.readouterr()
    assert out == "" and err == ""


# --- inputs ---------------------------------------------------------------------------------------
# docs/engines/exudyn.md, table "Inputs" (2 s, h = 1e-3): lean 3.3e-4 ... 4.0e-4, heading 1.2e-3 ...
# 1.5e-3 for every case (the nutation's phase error, common to all). The differential check below
# compares what each input changes (case minus paper_robot) in the engine and in the reference:
# the common error cancels, so its bound is much tighter.
INPUTS = {
    "tilt step": {"inputs": {"T1eq": {"type": "step", "t0": 0.2, "before": 0.0, "after": 0.3, "rise": 0.3}}},
    "tilt sine": {"inputs": {"T1eq": {"type": "sine", "amplitude": 0.3, "frequency": 1.0, "phase": 0.0}}},
    "constant tilt": {"initial": {"q2_deg": 20.0, "u3": 15.0, "q7": 0.3}},
    "T2 sine": {"inputs": {"T2": {"type": "sine", "amplitude": 0.3, "frequency": 2.0}}},
    "bearing": {"friction": {"model": "bearing", "mu": 0.1}},
    "rolling": {"friction": {"model": "rolling", "mu": 0.1}},
    "yaw_pitch": {"friction": {"model": "yaw_pitch", "mu_yaw": 0.1, "mu_pitch": 0.01}},
}


@pytest.fixture(scope="module")
def base_runs(ex, reference):
    T = 2.0
    return reference("paper_robot", T), engines.simulate("exudyn", scenarios.load("paper_robot"), duration=T)


@pytest.mark.parametrize("case", list(INPUTS))
def test_inputs(ex, base_runs, case):
    T = 2.0
    spec = {"name": case, "duration": T, "initial": {"q2_deg": 20.0, "u3": 15.0}}
    spec.update(INPUTS[case])
    sc = scenarios.from_dict(spec)
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("exudyn", sc)
    assert tr.meta["stop"]["reason"] == "end"
    e = _err(tr, ref)
    assert e["lean"] < 8e-4 and e["heading"] < 3e-3 and e["path"] < 2e-4, e  # 2x the table
    ref0, tr0 = base_runs
    X = lambda t: np.column_stack([t.q[:, :5], t.u[:, 2]])  # noqa: E731  q1..q5, u3
    effect_ref = X(ref) - X(ref0)
    effect_exu = X(tr) - X(tr0)
    size = np.max(np.abs(effect_ref), axis=0)
    miss = np.max(np.abs(effect_exu - effect_ref), axis=0)
    # every one of q1..q5, u3 that the input moves by more than 1e-2 moves the same in the engine,
    # to 10 % of that motion (measured: at most 5 %, q1 under T2 sine and bearing friction; a sign
    # or a factor wrong in an input would miss by the size of its effect)
    moved = size > 1e-2
    assert moved.sum() >= 2
    assert np.all(miss[moved] < 0.1 * size[moved]), (size, miss)
    if "tilt" in case:
        np.testing.assert_allclose(tr["q7"], ref["q7"], atol=1e-6)  # the engine's tilt coordinate
        assert np.max(np.abs(tr["tilt_residual"])) < 1e-6


def test_tilt_at_index_3(ex):
    """generalized_alpha (index 3) uses the tilt's position offset: q7 is then exact; lean as at
    index 2 (study: 3.6e-4 vs 3.5e-4 over 2 s at h = 1e-3; the bound of test_inputs)."""
    spec = {"name": "tilt", "duration": 2.0, "initial": {"q2_deg": 20.0, "u3": 15.0}}
    spec.update(INPUTS["tilt step"])
    sc = scenarios.from_dict(spec)
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12})
    tr = engines.simulate("exudyn", sc, {"integrator": "generalized_alpha"})
    assert np.max(np.abs(tr["q7"] - ref["q7"])) < 1e-12
    assert _err(tr, ref)["lean"] < 8e-4


def test_free_rotor_conserves_energy(ex, reference):
    """rotor = free: no motor, so the engine's own T + V is conserved (docs/engines/exudyn.md:
    drift 1.5e-5 J of 3416 J over 3 s at h = 1e-3; bound 1e-4 J over 1 s), and the motion differs
    from the held rotor's."""
    sc = scenarios.load("paper_robot")
    tr = engines.simulate("exudyn", sc, {"rotor": "free"}, duration=1.0)
    E = tr["engine_energy"]
    assert np.ptp(E) < 1e-4
    assert np.max(np.abs(tr["q2"] - reference("paper_robot", 1.0)["q2"])) > 5e-4
    assert np.ptp(tr["rotor_rate_deviation"]) > 0.1  # the spin is no longer held (0.41 rad/s in 1 s)


def test_held_rotor_energy_matches_harness(ex):
    """engine_energy (from Exudyn's link outputs and its own masses) equals the analytic T + V."""
    tr = engines.simulate("exudyn", scenarios.load("paper_robot"), duration=0.3)
    # to the height drift of the centre held at velocity level (M g 5e-10 m = 4e-8 J)
    np.testing.assert_allclose(tr["engine_energy"], tr["energy"], rtol=0, atol=2e-7)
    assert np.max(np.abs(tr["rotor_rate_deviation"])) < 1e-9


def test_fall_time(ex):
    """The slow bare disk falls at t = 0.2983 s (reference); the engine's fall, located by the
    run loop between its steps, is within 2e-3 s of it."""
    sc = scenarios.from_dict({"name": "slow", "duration": 1.0, "params": {"Rg": 0.0}, "initial": {"u3": 2.0}})
    tr = engines.simulate("exudyn", sc)
    st = tr.meta["stop"]
    assert st["reason"] == "fall" and abs(st["t"] - 0.29834) < 2e-3


def test_cli(ex, tmp_path):
    from gyrowheel.cli import main
    from gyrowheel.trajectory import Trajectory

    out = tmp_path / "x.csv"
    assert main(["simulate", "--engine", "exudyn", "--scenario", "paper_robot", "--out", str(out),
                 "--dt", "0.001", "--duration", "0.2", "--set", "integrator=generalized_alpha", "--quiet"]) == 0
    tr = Trajectory.read_csv(out)
    assert len(tr.t) == 201 and tr.meta["settings"]["dt"] == 0.001
    assert tr.meta["settings"]["integrator"] == "generalized_alpha"
    assert "constraint_residual" in tr.columns and "engine_energy" in tr.columns


# --- chunked stepping and held inputs -----------------------------------------------------------
def test_chunks_do_not_change_the_numbers(ex):
    """SolveSteps chunk by chunk gives the states of one SolveSystem over the whole duration, to
    the last bit, and the same Newton iterations, whatever the chunk."""
    sc = scenarios.load("paper_robot").with_duration(0.5)
    from gyrowheel.engines.exudyn.gyrover.sim import simulation_settings

    one = ex.make(sc)
    ss = simulation_settings(one.exu, one.settings, 0.5, one.nsteps)
    solver = one.exu.MainSolverImplicitSecondOrder()
    assert solver.SolveSystem(one.model.mbs, ss)
    C = np.asarray(one.model.mbs.GetSensorStoredData(one.model.sensors["c"]))[:, 1:]
    for chunk in (0.25, 0.037, 10.0):
        tr = engines.simulate("exudyn", sc, {"chunk": chunk})
        assert tr.meta["stats"]["newton_iterations"] == int(solver.it.newtonStepsCount), chunk
        st = ex.make(sc)
        q1 = C[:, st.lay.i_psi]
        np.testing.assert_array_equal(tr["q1"], q1)
        np.testing.assert_array_equal(tr["q2"], -C[:, st.lay.i_theta])
        np.testing.assert_array_equal(tr["q3"], C[:, st.lay.i_phi])


class _Hold:
    """A controller replaying a piecewise-constant tilt rate and drive torque at 50 Hz."""

    rate_hz = 50.0

    def __call__(self, t, x):
        return 0.2 * math.sin(3.0 * t), 0.05 * math.cos(2.0 * t)


def test_held_inputs(ex):
    """set_inputs holds the tilt rate and T2 from the tick on: constants replayed by a controller
    give the open-loop run with those constant signals bit for bit; a changing hold keeps the
    tilt exactly on the reference's q7(t) (the tilt rate jumps at the tick as in the reference)
    and the lean within the error of the run without inputs (1.9e-4 over 1 s, table
    "Convergence"; bound 4e-4 as in test_agrees_with_reference)."""

    class Const:
        rate_hz = 10.0

        def __call__(self, t, x):
            return 0.3, 0.1

    base = {"name": "c", "duration": 1.0, "initial": {"q2_deg": 20.0, "u3": 15.0}}
    sig = scenarios.from_dict({**base, "inputs": {"T1eq": {"type": "constant", "value": 0.3},
                                                  "T2": {"type": "constant", "value": 0.1}}})
    a = engines.simulate("exudyn", scenarios.from_dict(base), controller=Const())
    b = engines.simulate("exudyn", sig)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.u, b.u)
    sc = scenarios.load("paper_robot")
    ref = engines.simulate("kane", sc, {"rtol": 1e-12, "atol": 1e-12}, duration=1.0, controller=_Hold())
    tr = engines.simulate("exudyn", sc, duration=1.0, controller=_Hold())
    assert np.max(np.abs(tr["q7"] - ref["q7"])) < 1e-12
    assert np.max(np.abs(tr["tilt_residual"])) < 1e-12
    assert _err(tr, ref)["lean"] < 4e-4

