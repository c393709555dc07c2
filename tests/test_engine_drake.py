"""Drake engine: settings, model, mass properties, geometry, contact properties, mapping, the
pitfalls of the study, and agreement with the Kane reference.

Tolerances cite docs/engines/drake.md (bench/drake_study.py; "short" = its 1 s table) and keep
about 2x headroom. No timing assertions: the machine is shared.
"""

import math

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines, scenarios
from gyrowheel.contract import SettingsError
from gyrowheel.models.gyrover import kinematics as kin
from gyrowheel.models.gyrover.params import DEFAULTS


@pytest.fixture(scope="module")
def dk():
    return require_engine("drake")


def _stepper(dk, scenario="paper_robot", **settings):
    from gyrowheel.engines.drake.gyrover.sim import DrakeStepper

    sc = scenarios.load(scenario) if isinstance(scenario, str) else scenario
    return DrakeStepper(sc, dk.resolve(settings))


def _set(s, q, u, q7dot=0.3, Omega=1500.0, height=None):
    """Put the paper state (q (6,), u (3,)) into the stepper's plant context."""
    from gyrowheel.engines.drake.gyrover import mapping

    c, r = mapping.to_engine(q, u, q7dot, Omega, DEFAULTS.Rw, s.rotor, height=height)
    s.plant.SetPositionsAndVelocities(s.pctx, np.concatenate([c[s.perm_q], r[s.perm_v]]))


STATES = [(np.array([0.7, 0.35, 1.1, -0.3, 0.2, 0.4]), np.array([1.3, -2.2, 14.0])),
          (np.array([-2.1, -0.6, 4.0, 1.5, -0.8, -0.25]), np.array([-0.9, 3.1, -8.0])),
          (np.array([0.0, 0.349, 0.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 15.0]))]


# ----------------------------------------------------------------------------- settings


def test_settings_parse_and_cross_checks(dk):
    sc = scenarios.load("paper_robot")
    s = dk.make(sc)
    assert s.settings["plant"] == "discrete" and s.settings["approximation"] == "sap" and s.dt == 1e-3
    assert s.pd and not dk.make(sc, {"approximation": "tamsi"}).pd  # motors = auto
    assert dk.resolve({"stiffness": "default"})["stiffness"] == "default"
    assert dk.resolve({"stiffness": "1e7"})["stiffness"] == 1e7
    c = dk.make(sc, {"plant": "continuous"})
    assert c.settings["integrator"] == "radau3" and c.settings["accuracy"] == 1e-3
    assert c.dt is None and not c.pd and c.integrator.get_target_accuracy() == c.settings["accuracy"]
    for bad, match in (({"approximation": "pgs"}, "approximation"), ({"stiffness": "-1"}, "stiffness"),
                       ({"integrator": "verlet"}, "integrator"), ({"plant": "hybrid"}, "plant")):
        with pytest.raises(SettingsError, match=match) as e:
            dk.make(sc, bad)
        assert "\n" not in str(e.value)
    for bad in ({"plant": "continuous", "motors": "pd"}, {"approximation": "tamsi", "motors": "pd"}):
        # pitfall (docs "motors"): TAMSI takes the PD gains explicitly and the robot fell at 0.14 s
        with pytest.raises(SettingsError, match="motors = pd needs plant = discrete with the SAP solver"):
            dk.make(sc, bad)
    with pytest.raises(SettingsError, match="hydroelastic_modulus"):
        dk.make(sc, {"contact_model": "hydroelastic"})


def test_armature_with_the_sap_solver_is_refused(dk):
    """Pitfall (docs "motors"): with a 1e3 kg m^2 armature spinning at 1500 rad/s SAP's relative
    convergence test passes at the previous velocities: the robot froze (no gravity, no contact).
    The engine refuses the combination for the SAP solver's three approximations; TAMSI runs it."""
    sc = scenarios.load("paper_robot")
    for appr in ("sap", "similar", "lagged"):
        with pytest.raises(SettingsError, match="freezes the robot"):
            dk.make(sc, {"approximation": appr, "motors": "armature"})
    # the convex integrator (SAP's solver in a continuous plant) froze it the same way
    with pytest.raises(SettingsError, match="cenic freezes the robot"):
        dk.make(sc, {"plant": "continuous", "integrator": "cenic"})
    assert not dk.make(sc, {"approximation": "tamsi"}).pd
    dk.make(scenarios.load("paper_disk"), {"approximation": "sap", "motors": "armature"})  # no rotor


def test_friction_models_are_refused(dk):
    assert not any(f.startswith("friction.") for f in dk.supports)
    sc = scenarios.from_dict({"name": "f", "duration": 1.0, "friction": {"model": "bearing", "mu": 0.1}})
    with pytest.raises(engines.EngineError):
        dk.make(sc)


# ----------------------------------------------------------------------------- model


def test_mass_properties(dk):
    """Masses, inertias and mass centres read back from Drake's plant; the total is M and every
    mass centre is C*; the stages and the gimbal are massless."""
    for name, p in (("paper_robot", DEFAULTS), ("paper_disk", DEFAULTS.replace(Rg=0.0))):
        s = _stepper(dk, name)
        pl = s.plant
        _set(s, *STATES[0])
        total = 0.0
        for b in pl.GetBodyIndices(pl.GetModelInstanceByName("gyrowheel")):
            body = pl.get_body(b)
            total += body.default_mass()
            if body.default_mass() == 0.0:
                assert body.name() in ("x_stage", "y_stage", "z_stage", "heading_stage", "gimbal")
                continue
            X = pl.EvalBodyPoseInWorld(s.pctx, body)
            com = X.multiply(body.default_com())
            np.testing.assert_allclose(com, kin.centre(0.7, 0.35, -0.3, 0.2, p.Rw), atol=1e-14)
        assert total == pytest.approx(p.M, rel=1e-14)

        def inertia(name):
            body = pl.GetBodyByName(name)
            return body.default_mass(), body.default_rotational_inertia().CopyToFullMatrix3()

        m, I = inertia("wheel")
        assert m == p.Mw
        np.testing.assert_allclose(I, np.diag([p.I_C, p.I_C, 2 * p.I_C]), atol=1e-16)
        m, I = inertia("rotor")
        assert m == p.Mg
        np.testing.assert_allclose(I, np.diag([p.I_G, p.I_G, 2 * p.I_G]), atol=1e-16)
        m, I = inertia("carrier")
        assert m == p.Mp
        np.testing.assert_allclose(I, 0.0, atol=0)


def test_chain_is_the_papers_geometry(dk):
    """Drake's body poses and spatial velocities equal gyrowheel.models.gyrover.kinematics at asymmetric
    states: the joint readings are the paper's angles and the carrier is the lean frame B."""
    s = _stepper(dk, plant="continuous")
    pl = s.plant
    Rw = DEFAULTS.Rw
    for q, u in STATES:
        q7d, Omega, q8 = 0.3, 1500.0, 0.0
        _set(s, q, u, q7d, Omega)
        q1, q2, q3, q4, q5, q7 = q
        bv = kin.body_velocities(q1, q2, q7, *u, q7d, Omega, Rw)
        want = {"carrier": (kin.R_AB(q1, q2), bv["w_B"]), "wheel": (kin.R_AC(q1, q2, q3), bv["w_C"]),
                "gimbal": (kin.R_AF(q1, q2, q7), bv["w_F"]), "rotor": (kin.R_AG(q1, q2, q7, q8), bv["w_G"])}
        for name, (R, w) in want.items():
            body = pl.GetBodyByName(name)
            X = pl.EvalBodyPoseInWorld(s.pctx, body)
            V = pl.EvalBodySpatialVelocityInWorld(s.pctx, body)
            np.testing.assert_allclose(X.rotation().matrix(), R, atol=1e-14)
            np.testing.assert_allclose(X.translation(), kin.centre(q1, q2, q4, q5, Rw), atol=1e-14)
            np.testing.assert_allclose(V.rotational(), w, atol=1e-12)
            np.testing.assert_allclose(V.translational(), bv["v_C"], atol=1e-12)


def test_mapping_round_trip_against_reference_states(dk, reference):
    from gyrowheel.engines.drake.gyrover import mapping

    ref = reference("paper_robot", 1.0)
    for i in (0, 250, 999):
        q, u = ref.q[i], ref.u[i]
        c, r = mapping.to_engine(q, u, 0.0, 1500.0, DEFAULTS.Rw, True)
        qb, ub = mapping.from_engine(c, r, DEFAULTS.Rw, True)
        np.testing.assert_allclose(qb[0], q, atol=1e-12)
        np.testing.assert_allclose(ub[0], u, atol=1e-12)
        # the ideal contact's material point is at rest in the state the mapping makes
        np.testing.assert_allclose(mapping.contact_diagnostics(c, r, DEFAULTS.Rw)["slip"], 0.0, atol=1e-12)


def _contact(s):
    from pydrake.multibody.plant import ContactResults

    res = s.plant.get_contact_results_output_port().Eval(s.pctx)
    assert isinstance(res, ContactResults) and res.num_point_pair_contacts() == 1
    return res.point_pair_contact_info(0)


def test_the_pairs_contact_properties_are_the_rims(dk):
    """Pitfall (docs "stiffness"): Drake combines the two geometries' stiffnesses in series and
    weights their dissipations; the ground is made (nearly) rigid, finite because an infinite
    stiffness turned SAP's Hessian into NaN, so the pair's stiffness is the rim's setting:
    at rest with 1 um of penetration the continuous plant's normal force is k x 1 um."""
    from gyrowheel.engines.drake.gyrover.build import GROUND_STIFFNESS

    assert math.isfinite(GROUND_STIFFNESS)
    for k in (1e6, 1e8):
        s = _stepper(dk, plant="continuous", stiffness=k, dissipation=10.0)
        q = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
        depth = 1e-6
        _set(s, q, np.zeros(3), 0.0, 0.0, height=float(kin.centre(0, 0.3, 0, 0, DEFAULTS.Rw)[2]) - depth)
        info = _contact(s)
        f = info.contact_force()
        # point pair depth: the ellipsoid's lowest point (0.3 um above the knife edge at 0.3 rad)
        d = info.point_pair().depth
        assert abs(d - depth) < 1e-6
        assert np.linalg.norm(f) == pytest.approx(k * d, rel=1e-9)


def test_rim_touches_where_the_analytic_model_does(dk):
    """The ellipsoid's contact point is the knife edge's (2.4 um off at 20 deg and 1 um of
    penetration: w^2 tan q2 / Rw = 2.1 um, plus Drake's reporting the middle of the overlap);
    a cylinder touches at the edge of its face, w off the wheel plane; a sphere below C*."""
    q = np.array([0.4, 0.349, 0.0, 0.1, -0.2, 0.0])
    P = kin.contact_point(0.1, -0.2)
    Rw = DEFAULTS.Rw
    for rim, lo, hi in (("ellipsoid", 0.0, 3e-6), ("cylinder", 0.5e-3, 1.5e-3), ("sphere", 0.05, 0.07)):
        s = _stepper(dk, plant="continuous", rim=rim)
        _set(s, q, np.zeros(3), 0.0, 0.0, height=float(kin.centre(0.4, 0.349, 0.1, -0.2, Rw)[2]) - 1e-6)
        pp = _contact(s).point_pair()
        p_ground = pp.p_WCb if pp.id_B == s.b.ground else pp.p_WCa
        off = np.hypot(*(np.asarray(p_ground)[:2] - P[:2]))
        assert lo <= off <= hi, (rim, off)


def test_the_convex_integrator_runs(dk):
    """Pitfall: Drake's convex integrator (cenic) refused massless bodies ("Composite for body
    'x_stage' has zero mass"); with it the stages and the gimbal carry STAGE_MASS of Mp."""
    from gyrowheel.engines.drake.gyrover.build import STAGE_MASS

    s = _stepper(dk, "paper_disk", plant="continuous", integrator="cenic")
    assert s.plant.GetBodyByName("x_stage").default_mass() == STAGE_MASS
    assert _stepper(dk, "paper_disk").plant.GetBodyByName("x_stage").default_mass() == 0.0
    tr = engines.simulate("drake", scenarios.load("paper_disk"), {"plant": "continuous", "integrator": "cenic"},
                          duration=0.02)
    assert tr.stop.reason == "end", tr.stop.message


# ----------------------------------------------------------------------------- agreement


# the study's "short" table (1 s, lean / heading deg, path mm), 2x headroom
SHORT = {"paper_robot": (0.78, 2.9, 2.9), "paper_disk": (1.24, 2.5, 15.2)}


def _errors(tr, ref):
    n = min(len(tr.t), len(ref.t))
    lean = np.degrees(np.max(np.abs(tr["q2"][:n] - ref["q2"][:n])))
    head = np.degrees(np.max(np.abs(tr["q1"][:n] - ref["q1"][:n])))
    path = 1e3 * np.max(np.hypot(tr["q4"][:n] - ref["q4"][:n], tr["q5"][:n] - ref["q5"][:n]))
    return lean, head, path


@pytest.mark.parametrize("name", sorted(SHORT))
def test_agreement_with_reference_short(dk, reference, name):
    ref = reference(name, 1.0)
    tr = engines.simulate("drake", scenarios.load(name), duration=1.0)
    assert tr.stop.reason == "end", tr.stop.message
    lean, head, path = _errors(tr, ref)
    lim = SHORT[name]
    assert lean < lim[0] and head < lim[1] and path < lim[2], (lean, head, path)
    assert abs(tr["q1"][-1] - tr["q1"][0]) > 0.5  # it really turned
    if name == "paper_robot":  # the rotor is held (docs "motors")
        assert np.max(np.abs(tr["q8dot"] - 1500.0)) < 1e-3 and np.max(np.abs(tr["q7"])) < 1e-4


def test_continuous_plant_agreement(dk, reference):
    """radau3 at accuracy 1e-3 (docs "continuous": 0.0029 deg, 0.012 deg, 0.11 mm at 1 s)."""
    ref = reference("paper_robot", 0.3)
    tr = engines.simulate("drake", scenarios.load("paper_robot"), {"plant": "continuous"}, duration=0.3)
    assert tr.stop.reason == "end", tr.stop.message
    lean, head, path = _errors(tr, ref)
    assert lean < 2e-3 and head < 8e-3 and path < 0.03, (lean, head, path)


def test_relaxation_time_zero_bounces(dk):
    """Pitfall (docs "stiffness"): SAP with relaxation_time 0 has no dissipation in the normal
    direction; the near-rigid contact bounces, the rim leaves the ground and the robot falls
    within a second. The default is 0.1 s (Drake's own)."""
    assert dk.settings["relaxation_time"].default == 0.1
    tr = engines.simulate("drake", scenarios.load("paper_robot"), {"approximation": "sap", "relaxation_time": 0.0},
                          duration=1.0)
    assert tr.stop.reason == "fall" or np.min(tr["penetration"]) < -1e-4


def test_time_varying_inputs_are_followed(dk):
    """A sine tilt rate and a T2 step: the PD-held tilt (SAP) and the armature servo (TAMSI)
    follow q7(t)."""
    from gyrowheel.models.gyrover.packed import pack, q7_at

    sc = scenarios.from_dict({"name": "sine", "duration": 0.5, "inputs": {
        "T1eq": {"type": "sine", "amplitude": 0.2, "frequency": 2.0},
        "T2": {"type": "step", "t0": 0.1, "after": 0.5, "rise": 0.0}}})
    want = q7_at(np.linspace(0, 0.5, 501), pack(sc))
    # the discrete plant integrates q from the new v (semi-implicit Euler): q7 runs dt/2 x q7dot ahead
    for st, tol in (({}, 1e-4), ({"approximation": "tamsi"}, 2.5e-4)):
        tr = engines.simulate("drake", sc, st)
        assert tr.stop.reason == "end", tr.stop.message
        assert np.max(np.abs(tr["q7"] - want)) < tol, (st, np.max(np.abs(tr["q7"] - want)))


def test_the_committed_model_is_the_default_model(dk):
    """models/gyrover/sdf/gyrowheel_drake.sdf (robot_sdf with the model's OPTIONS) is what the engine
    builds at its default settings; it parses, with the three actuators."""
    from gyrowheel.engines.drake.gyrover.build import model_options
    from gyrowheel.engines.drake.gyrover.build import robot_sdf

    assert robot_sdf(DEFAULTS, **model_options(dk.resolve({}))) == robot_sdf(DEFAULTS)
    s = _stepper(dk)
    assert sorted(s.b.actuators) == ["axle", "spin", "tilt"]
    assert s.plant.num_positions() == 8 and s.plant.num_velocities() == 8
