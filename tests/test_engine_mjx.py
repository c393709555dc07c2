"""MuJoCo MJX engine (``mjx``): the ``mujoco`` engine's model stepped by MJX on JAX (CPU here), against
C MuJoCo on the same model and against the reference.

Tolerances come from bench/mjx_study.py (docs/engines/mjx.md, "Against C MuJoCo" and "Against the
reference") and keep 2x headroom. Runs here are short (0.02-0.3 s): an MJX chunk's first compilation
costs minutes on this CPU (docs "Cost"), so the file shares a few compilations (the robot at the
defaults, the bicycle at the defaults) and the engine's persistent compilation cache
(GYROWHEEL_JAX_CACHE or ~/.cache/gyrowheel/jax) keeps them for the next run. No timing assertions.
"""

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines, metrics, scenarios
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.kane.engine import REFERENCE_SETTINGS


@pytest.fixture(scope="module")
def mx():
    return require_engine("mjx")


@pytest.fixture(scope="module")
def robot(mx):
    return mx.make(scenarios.load("paper_robot"), {})


def test_settings_are_mujocos_with_mjxs_integrators_solvers_and_precision(mx):
    mj = require_engine("mujoco")
    assert set(mx.schema("gyrover")) == set(mj.schema("gyrover")) | {"precision"}
    r = mx.resolve({})
    assert r["integrator"] == "RK4" and r["precision"] == "float64" and r["preload"] == 0.0
    for bad in ({"integrator": "discrete"}, {"integrator": "implicit"}, {"solver": "PGS"},
                {"precision": "float16"}):
        with pytest.raises(SettingsError) as e:
            mx.resolve(bad)
        assert next(iter(bad)) in str(e.value) and "\n" not in str(e.value)


def test_what_mjx_cannot_take_is_one_line(mx):
    """The robot's preload is a body-transmission actuator, which MJX 3.17 lacks: the setting is
    refused, and the mujoco engine's own model (preload on) is refused by MJX's put_model."""
    from gyrowheel.engines.mujoco.mjx.rollout import MjxRollout

    sc = scenarios.load("paper_robot")
    with pytest.raises(SettingsError) as e:
        mx.make(sc, {"preload": 3e4})
    assert "preload" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(EngineError) as e:
        MjxRollout(engines.spec("mujoco").make(sc, {}).model)
    assert "mjTRN_BODY" in str(e.value) and "\n" not in str(e.value)


def test_float64_steps_are_the_textbook_rk4_of_c_mujocos_forward(robot):
    """From the same state and ctrl, MJX at float64 against a textbook RK4 built on C MuJoCo's
    ``mj_forward`` (MJX's scheme) within 2x the study's difference after 100 steps (qpos 2.0e-12,
    qvel 2.16e-11: summation order); and against C MuJoCo's ``mj_step`` within 2x the study's
    after 1 step (qpos 1.19e-8, qvel 1.45e-7: C MuJoCo 4.0's RK4 differs from the textbook
    scheme in a step with a contact, docs "Against C MuJoCo")."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from mjx_study import c_states

    st = robot
    m = st.model
    ctrl = st.controls(0, 100)
    xs = st.mjx(m, st.data, st.state0, ctrl, np.zeros((1, m.nv)), 100)[0]
    tb = c_states(m, st.state0, ctrl, 100, textbook=True)
    np.testing.assert_allclose(xs[:, 1:1 + m.nq], tb[:, 1:1 + m.nq], rtol=0, atol=2 * TEXTBOOK_100["qpos"])
    np.testing.assert_allclose(xs[:, 1 + m.nq:], tb[:, 1 + m.nq:], rtol=0, atol=2 * TEXTBOOK_100["qvel"])
    cs = c_states(m, st.state0, ctrl, 1)
    np.testing.assert_allclose(xs[0, 1:1 + m.nq], cs[0, 1:1 + m.nq], rtol=0, atol=2 * C_STEP_1["qpos"])
    np.testing.assert_allclose(xs[0, 1 + m.nq:], cs[0, 1 + m.nq:], rtol=0, atol=2 * C_STEP_1["qvel"])
    assert np.abs(xs[-1, 1:1 + m.nq] - st.state0[1:1 + m.nq]).max() > 1e-3  # the robot really moved


def test_sensors_are_c_mujocos_energy_sensors_included(robot):
    """MJX has no energy sensors: their slots are refilled from MJX's mass matrix and body positions;
    all sensors within 1e-8 relative of C MuJoCo's at the start (the kinetic energy is 1.1e9 J,
    mostly the armatures'). C MuJoCo 4.0's e_kinetic reads the kinetic energy of the previous
    forward pass (docs "Sensors"), so C's forward runs twice on the state first."""
    st = robot
    ctrl = st.controls(0, 1)[0]
    c = engines.spec("mujoco").make(scenarios.load("paper_robot"), {"preload": 0.0})
    c.sensors(st.state0, ctrl)
    np.testing.assert_allclose(st.sensors(st.state0, ctrl), c.sensors(st.state0, ctrl), rtol=1e-8, atol=1e-9)


def test_short_run_agrees_with_the_reference_and_with_c_mujoco(mx):
    """paper_robot over 0.3 s at the defaults: MJX's lean and heading errors against the reference
    within 2x C MuJoCo's at preload 0 (the same model: lean 5.11e-5 rad, heading 2.10e-4 rad), the
    two runs' lean errors within 2x the study's float64 difference from C MuJoCo; and the wheel
    rolled (0.77 m)."""
    sc = scenarios.load("paper_robot")
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=0.3)
    tr = engines.simulate("mjx", sc, duration=0.3)
    c = engines.simulate("mujoco", sc, {"preload": 0.0}, duration=0.3)
    assert tr.stop.reason == "end" and len(tr.t) == len(ref.t)
    m, mc = metrics.all_metrics(tr, ref), metrics.all_metrics(c, ref)
    assert m["err_lean_max"] < 2 * LEAN_03 and m["err_heading_max"] < 2 * HEADING_03, m
    assert abs(m["err_lean_max"] - mc["err_lean_max"]) < 2 * C_STEP_300_QPOS
    assert np.hypot(tr["q4"][-1] - tr["q4"][0], tr["q5"][-1] - tr["q5"][0]) > 0.5  # rolled 0.77 m
    assert tr.meta["stats"]["precision"] == "float64"


def test_the_bicycle_runs_as_c_mujocos(mx):
    """whipple_benchmark over 0.2 s: roll and steer within 2x the study's difference from C
    MuJoCo's run of the same model (docs "The bicycle")."""
    sc = scenarios.load("whipple_benchmark")
    tr = engines.simulate("mjx", sc, duration=0.2)
    c = engines.simulate("mujoco", sc, duration=0.2)
    assert tr.stop.reason == "end"
    for k in ("roll", "steer"):
        np.testing.assert_allclose(tr[k], c[k], rtol=0, atol=2 * BIKE_02[k])
    assert np.ptp(c["roll"]) > 0.05  # the kick really rolled it


def test_silent_and_not_in_the_default_set(mx, capfd, tmp_path):
    """No console output from JAX or MJX in a run or a refusal; run only when named."""
    from gyrowheel.cli import main
    from gyrowheel.cli.common import default_engines

    engines.simulate("mjx", scenarios.load("paper_robot"), duration=0.01)
    with pytest.raises(SettingsError):
        mx.resolve({"integrator": "Verlet"})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""
    assert "mjx" not in default_engines(scenarios.load("paper_robot"), quiet=True)
    cmp = tmp_path / "cmp"
    assert main(["compare", "--scenario", "paper_robot", "--engines", "kane,mjx", "--duration", "0.02",
                 "--repeats", "1", "--out", str(cmp), "--quiet"]) == 0
    assert "mjx" in (cmp / "compare.md").read_text()


# measured with bench/mjx_study.py (docs/engines/mjx.md): paper_robot, RK4, dt 1 ms, preload 0,
# float64, mujoco 4.0.0, mujoco-mjx 3.17.0, jax 0.10.2 (CPU)
TEXTBOOK_100 = {"qpos": 2.45e-13, "qvel": 2.16e-11}  # study part 1, against the textbook RK4, 100 steps
C_STEP_1 = {"qpos": 1.19e-8, "qvel": 1.45e-7}  # study part 1, against C's mj_step, 1 step
C_STEP_300_QPOS = 6.31e-6  # study part 1, against C's mj_step: qpos after 1000 steps (an upper bound for 300)
LEAN_03 = 5.11e-5  # rad, C MuJoCo's at preload 0 over 0.3 s (the same model)
HEADING_03 = 2.10e-4  # rad
# study part 4: roll 5.6e-17, steer 1.1e-16 rad (float64 rounding: C's RK4 and MJX's agree on the
# bicycle); 2x of that is below one ulp of summation-order noise, so the bound is 1e-15
BIKE_02 = {"roll": 1e-15, "steer": 1e-15}


def test_a_batch_gives_the_one_by_one_rows(mx):
    """engines/batched.py through MJX's vmapped chunk (MjxRollout.batch_steps): two runs of
    paper_robot that differ in u3, 0.03 s (30 steps), the rows of one-by-one runs to 1e-12 rad in
    q and 1e-10 rad/s in u: XLA compiles the vmapped chunk to other float operations than the
    one-world chunk (measured over the 30 steps: q apart by at most 9.6e-14 rad, u by 1.5e-11
    rad/s; about 10x and 7x headroom), not bit for bit as C MuJoCo's and MuJoCo Warp's batches
    (tests/test_batched.py)."""
    from gyrowheel.engines.batched import simulate_batch

    base = scenarios.load("paper_robot").with_duration(0.03).to_dict()
    runs = [scenarios.from_dict({**base, "initial": {**base["initial"], "u3": base["initial"]["u3"] + k}},
                                source="test") for k in (0.0, 3.0)]
    one = [engines.simulate("mjx", sc) for sc in runs]
    many = simulate_batch("mjx", runs)
    for a, b in zip(one, many):
        assert not isinstance(b, BaseException), repr(b)
        assert b.meta["batch"]["worlds"] == 2
        np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-10)
    assert np.abs(many[0].u[-1] - many[1].u[-1]).max() > 1.0  # the two runs differ
