"""MuJoCo Warp engine (``mujoco_warp``): the ``mujoco`` engine's model stepped by MuJoCo Warp on a
Warp device (float32), against C MuJoCo on the same model and against the reference.

Tolerances come from bench/mujoco_warp_study.py (docs/engines/mujoco_warp.md, "Against C
MuJoCo" and "Against the reference"), measured on Warp's CPU device, and keep 2x headroom (the
float32 roundings are deterministic on one build but differ between builds and devices). Runs
here are short (0.1-0.3 s): on Warp's CPU device a step of this model costs 30-70 ms (kernel
launches from Python), so the 3 s runs are the study's, not the suite's. No timing assertions.
"""

import numpy as np
import pytest
from conftest import require_engine

from gyrowheel import engines, metrics, scenarios
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.kane.engine import REFERENCE_SETTINGS

CPU = {"device": "cpu"}


@pytest.fixture(scope="module")
def mw():
    return require_engine("mujoco_warp")


def test_settings_are_mujocos_with_warps_integrators_solvers_and_device(mw):
    mj = require_engine("mujoco")
    assert set(mw.schema("gyrover")) == set(mj.schema("gyrover")) | {"device"}
    assert mw.resolve({})["integrator"] == "RK4" and mw.resolve({})["device"] == "auto"
    for bad in ({"integrator": "discrete"}, {"solver": "PGS"}, {"device": "tpu"}):
        with pytest.raises(SettingsError) as e:
            mw.resolve(bad)
        assert next(iter(bad)) in str(e.value) and "\n" not in str(e.value)


def test_no_cuda_device_is_one_line(mw):
    import warp as wp

    if wp.is_cuda_available():
        pytest.skip("a CUDA device is there")
    with pytest.raises(EngineError) as e:
        mw.make(scenarios.load("paper_robot"), {"device": "cuda"})
    assert "no CUDA device" in str(e.value) and "\n" not in str(e.value)


def test_one_step_differs_from_c_mujoco_by_float32_rounding(mw):
    """From the same state and ctrl, one step of the same compiled model: MuJoCo Warp's qpos within
    2x the study's 1.19e-7 (a float32 ulp of the unit quaternion's entries and of the angles) and
    qvel within 2x its 2.1e-5 (the ulp of the rotor's 200 rad/s spin rate) of C MuJoCo's; after
    100 steps 2x the study's 1.52e-5 and 4.4e-4 (the roundings' growth, not a different step)."""
    import mujoco

    st = mw.make(scenarios.load("paper_robot"), CPU)
    m = st.model
    ctrl = st.controls(0, 100)
    ws = st.warp(m, st.data, st.state0, ctrl, np.zeros((1, m.nv)), 100)[0]
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, st.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    for k in range(100):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
        if k == 0:
            np.testing.assert_allclose(ws[0, 1:1 + m.nq], d.qpos, rtol=0, atol=2 * 1.19e-7)
            np.testing.assert_allclose(ws[0, 1 + m.nq:], d.qvel, rtol=0, atol=2 * 2.11e-5)
    np.testing.assert_allclose(ws[-1, 1:1 + m.nq], d.qpos, rtol=0, atol=2 * 1.52e-5)
    np.testing.assert_allclose(ws[-1, 1 + m.nq:], d.qvel, rtol=0, atol=2 * 4.37e-4)
    assert np.abs(d.qpos - st.state0[1:1 + m.nq]).max() > 1e-3  # the robot really moved


def test_short_run_agrees_with_the_reference_and_with_c_mujoco(mw):
    """paper_robot over 0.3 s at the defaults: MuJoCo Warp's lean and heading errors against the
    reference within 2x the study's 0.3 s numbers (lean 5.44e-5 rad, heading 2.02e-4 rad; C MuJoCo's
    5.27e-5, 2.16e-4: the same contact model), the two lean errors within 2x the float32 growth
    of 100 steps apart; and the wheel rolled (0.77 m)."""
    sc = scenarios.load("paper_robot")
    ref = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=0.3)
    tr = engines.simulate("mujoco_warp", sc, CPU, duration=0.3)
    c = engines.simulate("mujoco", sc, duration=0.3)
    assert tr.stop.reason == "end" and len(tr.t) == len(ref.t)
    m, mc = metrics.all_metrics(tr, ref), metrics.all_metrics(c, ref)
    assert m["err_lean_max"] < 2 * LEAN_03 and m["err_heading_max"] < 2 * HEADING_03, m
    assert abs(m["err_lean_max"] - mc["err_lean_max"]) < 2 * 1.52e-5
    assert np.hypot(tr["q4"][-1] - tr["q4"][0], tr["q5"][-1] - tr["q5"][0]) > 0.5  # rolled 0.77 m
    assert tr.meta["stats"]["device"] == "cpu"


def test_the_bicycle_runs_as_c_mujocos(mw):
    """whipple_benchmark over 0.2 s: roll and steer within 2x the study's float32 difference from C
    MuJoCo's run of the same model (docs "The bicycle")."""
    sc = scenarios.load("whipple_benchmark")
    tr = engines.simulate("mujoco_warp", sc, CPU, duration=0.2)
    c = engines.simulate("mujoco", sc, duration=0.2)
    assert tr.stop.reason == "end"
    for k in ("roll", "steer"):
        np.testing.assert_allclose(tr[k], c[k], rtol=0, atol=2 * BIKE_02[k])
    assert np.ptp(c["roll"]) > 0.05  # the kick really rolled it


def test_silent(mw, capfd):
    """No console output from Warp's start-up, kernels, a run or a refusal."""
    engines.simulate("mujoco_warp", scenarios.load("paper_robot"), CPU, duration=0.01)
    with pytest.raises(SettingsError):
        mw.resolve({"integrator": "Verlet"})
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_not_in_the_default_set_but_runs_when_named(mw, tmp_path):
    from gyrowheel.cli import main
    from gyrowheel.cli.common import default_engines

    assert "mujoco_warp" not in default_engines(scenarios.load("paper_robot"), quiet=True)
    out = tmp_path / "cmp"
    assert main(["compare", "--scenario", "paper_robot", "--engines", "kane,mujoco_warp", "--duration", "0.02",
                 "--repeats", "1", "--set", "mujoco_warp.device=cpu", "--out", str(out), "--quiet"]) == 0
    assert "mujoco_warp" in (out / "compare.md").read_text()


# measured with bench/mujoco_warp_study.py's runs at 0.3 s (robot) and 0.2 s (bicycle), Warp's CPU
# device, warp-lang 1.20.1, mujoco-warp 4.0.0 (docs/engines/mujoco_warp.md)
LEAN_03 = 5.44e-5  # rad
HEADING_03 = 2.02e-4  # rad
BIKE_02 = {"roll": 1.39e-6, "steer": 1.95e-5}  # rad, the largest difference from C MuJoCo's run
