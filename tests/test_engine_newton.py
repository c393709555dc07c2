"""The Newton engine (``newton``): model, mapping, the stepper and agreement with Kane. What every
engine must do (interface, unknown settings, missing package, fall stop, mapping round trip,
controller, bodies) is tests/test_engine_contract.py.

Every tolerance cites the measurement it comes from (docs/engines/newton.md, bench/results/
newton_*.json, bench/newton_study.py) and states its headroom. Newton holds everything in float32
(a state written to it is rounded once: 2^-24 relative). Runs here are short (0.3 s at the
defaults, 0.05 s for Featherstone): Warp compiles Newton's kernels on first use (minutes on a CPU,
cached after in Warp's kernel cache), so the suite's first run on a machine is slow. No timing
assertions.
"""

import math
import sys

import numpy as np
import pytest
from conftest import require_engine
from chain_helpers import chain_mass_matrix

from gyrowheel import engines, metrics, scenarios
from gyrowheel.contract import EngineError, EngineUnavailable, SettingsError
from gyrowheel.kane.engine import REFERENCE_SETTINGS

CPU = {"device": "cpu"}
FS = {"device": "cpu", "solver": "featherstone", "dt": 1e-4, "tilt_kd": 5.0}  # the study's Featherstone row


@pytest.fixture(scope="module")
def E():
    return require_engine("newton")


def _sc(name="paper_robot"):
    return scenarios.load(name)


def _make(E, sc=None, **settings):
    return E.make(sc if sc is not None else _sc(), {**CPU, **settings})


# ---------------------------------------------------------------------------------------------
# the model

def test_links_joints_and_mass_properties(E):
    """Three links, the body table's masses and inertias (float32), mass centres at C*; the
    carrier's point mass keeps a zero inertia for Featherstone and gets the placeholder for MuJoCo."""
    from gyrowheel.engines.newton.gyrover import build as B

    p = _sc().params
    for solver, ph in (("featherstone", 0.0), ("mujoco", B.PLACEHOLDER_INERTIA)):
        sim = _make(E, solver=solver)
        m = sim.model
        assert list(m.body_label) == list(B.BODIES)
        assert [lab.split("/")[-1] for lab in m.joint_label] == list(B.JOINTS)
        assert m.joint_dof_count == m.joint_coord_count == 8
        expect = {"carrier": (p.Mp, (ph, ph, ph)), "wheel": (p.Mw, (p.I_C, p.I_C, 2 * p.I_C)),
                  "rotor": (p.Mg, (p.I_G, p.I_G, 2 * p.I_G))}
        for i, name in enumerate(B.BODIES):
            mass, I = expect[name]
            assert m.body_mass.numpy()[i] == np.float32(mass), name
            np.testing.assert_array_equal(m.body_inertia.numpy()[i], np.diag(I).astype(np.float32), err_msg=name)
            np.testing.assert_array_equal(m.body_com.numpy()[i], 0.0, err_msg=name)
        assert sim.placeholders == ({} if ph == 0.0 else {"carrier": ph})


def test_frames_are_the_papers(E):
    """The link frames at an asymmetric state are B, C, G of gyrowheel.models.gyrover.kinematics
    (Newton's forward kinematics in float32: measured 1.2e-7 (about one float32 ulp of a unit
    entry); tolerance 5e-7) and every origin at C*."""
    import newton

    from gyrowheel.models.gyrover import kinematics as kin

    sim = _make(E, solver="featherstone")
    q = np.array([0.1, -0.2, 0.3, 0.3, 0.35, -0.7, 0.2, 0.5])
    st = sim.model.state()
    st.joint_q.assign(q.astype(np.float32))
    newton.eval_fk(sim.model, st.joint_q, st.joint_qd, st)
    bq = st.body_q.numpy().astype(float)
    want = {"carrier": kin.R_AB(0.3, 0.35), "wheel": kin.R_AC(0.3, 0.35, -0.7), "rotor": kin.R_AG(0.3, 0.35, 0.2, 0.5)}
    for i, name in enumerate(("carrier", "wheel", "rotor")):
        np.testing.assert_allclose(_rot(bq[i, 3:]), want[name], rtol=0, atol=5e-7, err_msg=name)
        np.testing.assert_allclose(bq[i, :3], q[:3], rtol=0, atol=5e-7, err_msg=name)


def _rot(qxyzw):
    x, y, z, w = qxyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# Newton's composite-rigid-body mass matrix (Featherstone's H, float32) against the float64 one
# above: measured max |difference| 1.4e-7 to 4.74e-7 of the largest entry (8.05 kg) at these states
# (paper_robot, paper_disk; float32 sums of products); 4x headroom
MASS_ERR = 4.74e-7
QS = ([0.3, -0.2, 0.15, 0.7, 0.35, -1.1, 0.25, 2.0], [-1.0, 2.0, 0.1, -2.5, -0.6, 4.0, -0.4, -1.3])


@pytest.mark.parametrize("name", ["paper_robot", "paper_disk"])
def test_mass_matrix_at_asymmetric_states(E, name):
    sc = _sc(name)
    sim = _make(E, sc, solver="featherstone")
    n = sim.n_dof
    assert n == (6 if name == "paper_disk" else 8)
    for q in QS:
        M = sim.mass_matrix(q[:n])
        np.testing.assert_allclose(M, chain_mass_matrix(np.array(q), sc.params, n), rtol=0,
                                   atol=4 * MASS_ERR * np.abs(M).max())


def test_mass_matrix_at_uneven_parameters(E):
    """A builder that read a default instead of the scenario's parameters fails here."""
    import dataclasses

    sc = _sc()
    sc = dataclasses.replace(sc, params=sc.params.replace(Mw=1.7, Mp=3.1, Mg=2.9, Rw=0.21, Rg=0.07))
    sim = _make(E, sc, solver="featherstone")
    M = sim.mass_matrix(QS[0])
    np.testing.assert_allclose(M, chain_mass_matrix(np.array(QS[0]), sc.params, 8), rtol=0,
                               atol=4 * MASS_ERR * np.abs(M).max())
    assert sim.rim.R == 0.21 and float(sim.model.shape_scale.numpy()[0][0]) == np.float32(0.21)


# ---------------------------------------------------------------------------------------------
# the state mapping

STATES = [  # (q1..q5, q7), (u1..u3), Omega, q7dot: asymmetric, every component non-zero
    ((0.3, 0.35, -0.7, 0.12, -0.05, 0.2), (0.4, -0.9, 14.0), 1500.0, 0.3),
    ((-2.9, -0.6, 5.1, -3.0, 2.0, -0.4), (-1.3, 0.25, -7.5), -800.0, -0.1),
    ((7.0, 1.2, -12.0, 0.5, 0.5, 0.9), (0.05, 2.0, 3.0), 200.0, 0.0),
]


@pytest.mark.parametrize("q,u,Omega,q7d", STATES)
def test_mapping_round_trip(E, q, u, Omega, q7d):
    from gyrowheel.engines.newton.gyrover import mapping

    Rw = 0.17
    for rim in (None, mapping.Rim(Rw, 1e-3, "ellipsoid"), mapping.Rim(Rw, 1e-3, "cylinder")):
        jp, jv = mapping.to_engine(q, u, Rw, rim=rim, Omega=Omega, q7d=q7d)
        q2, u2, extra = mapping.from_engine(jp, jv, Rw, rim=rim)
        np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(u2, u, rtol=0, atol=1e-12)
        assert jv[7] == Omega and jv[6] == q7d
        assert extra["slip"] < 1e-12  # no slip at the rim's lowest point
    c, s = math.cos(q[1]), math.sin(q[1])
    assert mapping.Rim(Rw, 1e-3, "cylinder").height(q[1]) == pytest.approx(Rw * c + 1e-3 * abs(s), abs=1e-15)
    assert mapping.Rim(Rw, 1e-3).height(q[1]) == pytest.approx(math.hypot(Rw * c, 1e-3 * s), abs=1e-15)


def test_the_ellipsoids_lowest_point_is_its_support_point(E):
    """The ellipsoid rim's lowest point (mapping.Rim.offset) is the lowest of points sampled on its
    surface (to the sampling's resolution)."""
    from gyrowheel.engines.newton.gyrover import mapping
    from gyrowheel.models.gyrover import kinematics as kin

    rim = mapping.Rim(0.17, 0.01, "ellipsoid")
    q1, q2 = 0.4, -0.5
    RB = kin.R_AB(q1, q2)
    a, b = np.meshgrid(np.linspace(0, 2 * np.pi, 2001), np.linspace(-np.pi / 2, np.pi / 2, 1001))
    pts = np.stack([0.17 * np.cos(b) * np.cos(a), 0.17 * np.cos(b) * np.sin(a), 0.01 * np.sin(b)], -1) @ RB.T
    low = pts.reshape(-1, 3)[np.argmin(pts[..., 2])]
    np.testing.assert_allclose(rim.offset(q2, RB), low, rtol=0, atol=2e-5)
    # the grid's lowest sample lies above the true lowest point by at most 0.17 m x (3.1e-3 rad)^2 / 2 = 8e-7 m
    assert 0.0 <= rim.height(q2) - (-low[2]) < 1e-6


def test_state_through_the_engine_is_rounded_once(E):
    """Paper state -> Newton joint_q, joint_qd (float32) -> read back -> paper state: within the
    float32 rounding of the coordinates (2^-24 relative of |q| <= 5 and of the 1500 rad/s spin)."""
    from gyrowheel.engines.newton.gyrover import mapping

    sim = _make(E, solver="featherstone")
    for q, u, Omega, q7d in STATES[:2]:
        jp, jv = mapping.to_engine(q, u, 0.17, rim=sim.rim, Omega=Omega, q7d=q7d)
        sim.set_state(jp, jv)
        jp2, jv2 = sim.joint_state()
        np.testing.assert_allclose(jp2, jp, rtol=2.0**-24, atol=0)
        np.testing.assert_allclose(jv2, jv, rtol=2.0**-24, atol=0)


# ---------------------------------------------------------------------------------------------
# runs against the reference

# paper_robot at the defaults (MuJoCo solver, C MuJoCo backend on the CPU, 1 ms), this test's 0.3 s
# run, measured while writing the engine: lean 2.08e-3 rad, heading 7.75e-3 rad, path 1.28e-3 m (the
# contact model's, not float32's: the MuJoCo Warp backend gave 1.99e-3, 7.42e-3, 1.26e-3); over 3 s
# the study gives 0.171 deg, 0.585 deg, 16.8 mm (bench/results/newton_accuracy.json). 1.5x headroom
# (deterministic on one build; the float32 roundings differ between builds and devices)
LEAN_03, HEADING_03, PATH_03 = 2.08e-3, 7.75e-3, 1.28e-3


def test_short_run_at_the_defaults_rolls_with_the_reference(E):
    sc = _sc()
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=0.3)
    tr = engines.simulate("newton", sc, CPU, duration=0.3)
    assert tr.stop.reason == "end" and len(tr.t) == len(ref.t)
    m = metrics.all_metrics(tr, ref)
    assert m["err_lean_max"] < 1.5 * LEAN_03 and m["err_heading_max"] < 1.5 * HEADING_03, m
    assert m["err_path_max"] < 1.5 * PATH_03, m
    assert np.hypot(tr["q4"][-1] - tr["q4"][0], tr["q5"][-1] - tr["q5"][0]) > 0.5  # rolled 0.77 m
    assert tr["slip"].max() < 0.15 and tr["penetration"].max() < 1e-4  # measured 0.096 m/s, 40 um
    assert abs(tr["q8dot"] - 1500.0).max() < 0.05  # the motor holds Omega (measured within 0.029 rad/s)
    st = tr.meta["stats"]
    assert st["device"] == "cpu" and st["solver"] == "mujoco" and st["mujoco_backend"] == "cpu"


# Featherstone at 0.1 ms (the study's row), this test's first 0.05 s, measured while writing the
# engine: lean 8.94e-4 rad, heading 2.76e-3 rad; 2x headroom. (Over 3 s it slips: path 0.74 m,
# bench/results/newton_solvers.json; this checks only that it holds the contact at the start.)
FS_005 = {"err_lean_max": 8.94e-4, "err_heading_max": 2.76e-3}


def test_featherstone_holds_the_rolling_contact(E):
    sc = _sc()
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=0.05)
    tr = engines.simulate("newton", sc, FS, duration=0.05)
    assert tr.stop.reason == "end"
    m = metrics.all_metrics(tr, ref)
    for k, v in FS_005.items():
        assert m[k] < 2 * v, (k, m[k])
    assert tr.meta["stats"]["steps"] == 500


def test_free_rotor_keeps_its_spin_free(E):
    """rotor = free: no drive on q8 (its rate moves with the gimbal's turn, T + V the invariant)."""
    tr = engines.simulate("newton", _sc(), {**CPU, "rotor": "free"}, duration=0.05)
    assert tr.meta["invariant"] != engines.simulate("newton", _sc(), CPU, duration=0.01).meta["invariant"]
    assert tr.stop.reason == "end"


# ---------------------------------------------------------------------------------------------
# settings and refusals

def test_settings_and_their_refusals(E):
    d = E.resolve({}, "gyrover")
    assert (d["solver"], d["dt"], d["device"], d["mujoco_backend"], d["rim"]) == ("mujoco", 1e-3, "auto", "auto",
                                                                                   "ellipsoid")
    for bad in ({"solver": "vbd"}, {"device": "tpu"}, {"rim": "sphere"}, {"mujoco_backend": "gpu"},
                {"dt": "-1"}, {"iterations": "1.5"}):
        with pytest.raises(SettingsError) as e:
            E.resolve(bad)
        assert next(iter(bad)) in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(EngineError, match="thinner rim") as e:
        _make(E, half_width=0.1)
    assert "\n" not in str(e.value)
    with pytest.raises(SettingsError, match="mujoco_backend = warp") as e:
        _make(E, mujoco_backend="cpu", mujoco_contacts="newton")
    assert "\n" not in str(e.value)
    with pytest.raises(EngineError, match="does not build model 'whipple'"):
        E.make(scenarios.load("whipple_benchmark"), CPU)


def test_no_cuda_device_is_one_line(E):
    import warp as wp

    if wp.is_cuda_available():
        pytest.skip("a CUDA device is there")
    with pytest.raises(EngineError) as e:
        E.make(_sc(), {"device": "cuda"})
    assert "no CUDA device" in str(e.value) and "\n" not in str(e.value)


def test_missing_newton_names_pip_install_newton(E, monkeypatch):
    for m in [m for m in sys.modules if m == "newton" or m.startswith("newton.")]:
        monkeypatch.delitem(sys.modules, m)
    monkeypatch.setitem(sys.modules, "newton", None)
    with pytest.raises(EngineUnavailable) as e:
        engines.simulate("newton", _sc("paper_disk"), duration=0.01)
    assert "pip install newton" in str(e.value) and "\n" not in str(e.value)


def test_silent(E, capfd):
    """No console output from Warp's start-up, Newton's build (its mujoco version warning), a run
    or a refusal."""
    engines.simulate("newton", _sc(), CPU, duration=0.01)
    with pytest.raises(SettingsError):
        E.resolve({"solver": "Verlet"})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_not_in_the_default_set_but_runs_when_named(E, tmp_path):
    from gyrowheel.cli import main
    from gyrowheel.cli.common import default_engines

    assert "newton" not in default_engines(scenarios.load("paper_robot"), quiet=True)
    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "paper_robot", "--engines", "kane,newton", "--duration", "0.02",
                 "--repeats", "1", "--set", "newton.device=cpu", "--out", str(out), "--quiet"]) == 0
    assert "newton" in (out / "compare.md").read_text()


def test_solver_mujoco_without_mujoco_names_what_to_install(E, monkeypatch):
    """Newton does not require mujoco and mujoco-warp; its MuJoCo solver needs both."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco_warp" else real(name, *a))
    with pytest.raises(EngineUnavailable) as e:
        _make(E)
    assert "pip install mujoco-warp" in str(e.value) and "\n" not in str(e.value)
