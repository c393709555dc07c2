"""Batched runs (engines/batched.py, issue 21 item 5): many scenarios of one engine stepped at once
give the rows of one-by-one runs of that engine, bit for bit (the same compiled model, the same
steps: no tolerance is needed and none is allowed), whatever each run does (a fall, an error);
a sweep that batches writes the rows of one that does not."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from gyrowheel import engines as eng
from gyrowheel import scenarios
from gyrowheel.engines.batched import Group, batch_key, simulate_batch
from gyrowheel.harness import sweep

from conftest import require_engine
from test_cluster import _assert_same_rows


def _robots(duration: float, n: int = 3):
    """Runs of paper_robot that differ in their initial state; the last falls early (its fall
    angle at 20.05 deg: the robot's lean nutates between 20.0 and 20.15 deg)."""
    base = scenarios.load("paper_robot").with_duration(duration).to_dict()
    out = []
    for k in range(n):
        d = {**base, "initial": {**base["initial"], "u3": base["initial"]["u3"] + 2.0 * k}}
        if k == n - 1:
            d["events"] = {**base.get("events", {}), "fall_angle_deg": 20.05}
        out.append(scenarios.from_dict(d, source="test"))
    return out


def _same_runs(one, many):
    for a, b in zip(one, many):
        assert not isinstance(b, BaseException), repr(b)
        assert a.stop.reason == b.stop.reason and a.stop.t == b.stop.t
        np.testing.assert_array_equal(b.t, a.t)
        np.testing.assert_array_equal(b.q, a.q)
        np.testing.assert_array_equal(b.u, a.u)
        for k, v in a.extra.items():
            np.testing.assert_array_equal(b.extra[k], v, err_msg=k)


BIT_FOR_BIT = [
    ("mujoco", 0.6, {}),  # three chunks of 0.25 s, the last shorter
    ("mujoco_warp", 0.03, {"device": "cpu"}),  # 30 steps (a step on Warp's CPU device: ~70 ms)
]
# engines whose batch is not bit for bit, with the test that bounds their difference instead
NOT_BIT_FOR_BIT = {"mjx": "tests/test_engine_mjx.py::test_a_batch_gives_the_one_by_one_rows"}


def test_every_engine_that_batches_is_checked_here_or_says_where():
    declared = {n for n in eng.ENGINES if eng.spec(n).batch is not None}
    assert declared == {n for n, _, _ in BIT_FOR_BIT} | set(NOT_BIT_FOR_BIT)
    assert {"mujoco", "mujoco_warp"} <= declared  # something is batched


@pytest.mark.parametrize("name, duration, settings", BIT_FOR_BIT)
def test_a_batch_gives_the_one_by_one_rows(name, duration, settings):
    require_engine(name)
    runs = _robots(duration)
    one = [eng.simulate(name, sc, settings) for sc in runs]
    many = simulate_batch(name, runs, settings)
    _same_runs(one, many)
    assert [b.meta["batch"]["worlds"] for b in many] == [3, 3, 3]
    # something happened: the runs differ, the last fell before the horizon, the others did not
    assert np.abs(many[0].u[-1] - many[1].u[-1]).max() > 1.0
    assert many[-1].stop.reason == "fall" and many[-1].stop.t < duration
    assert many[0].stop.reason == "end"


def test_the_bicycle_batches_too():
    require_engine("mujoco")
    base = scenarios.load("whipple_benchmark").with_duration(0.3).to_dict()
    runs = [scenarios.from_dict({**base, "initial": {**base["initial"], "roll_rate": r}}, source="test")
            for r in (0.3, 0.5)]
    _same_runs([eng.simulate("mujoco", sc) for sc in runs], simulate_batch("mujoco", runs))


def test_runs_that_cannot_share_a_model_run_alone():
    """Other parameters (another compiled model) or a controller: one by one, no batch."""
    require_engine("mujoco")
    a, b = _robots(0.1, 2)
    d = a.to_dict()
    d["params"] = {**d.get("params", {}), "Rw": 0.2}
    c = scenarios.from_dict(d, source="test")
    assert batch_key(a, {}) == batch_key(b, {}) != batch_key(c, {})
    ctrl = scenarios.load("ctrl_balance").with_duration(0.05)
    out = simulate_batch("mujoco", [a, c, ctrl])
    assert all("batch" not in tr.meta for tr in out)
    _same_runs([eng.simulate("mujoco", sc) for sc in (a, c, ctrl)], out)


class _Doubling:
    """A batcher of a toy engine: each state doubled n times, one call for all."""

    def __init__(self, fail_at=None):
        self.calls, self.fail_at = [], fail_at

    def shared(self, stepper):
        return None

    def step_many(self, requests):
        self.calls.append(sorted(requests))
        if self.fail_at is not None and len(self.calls) == self.fail_at:
            raise RuntimeError("engine failed")
        return {i: (r[1] * 2.0 ** r[4], None, "", r[3], 0.0) for i, r in requests.items()}


def _members(group, work):
    out = {}

    def run(i):
        try:
            out[i] = work(i)
        except Exception as e:  # noqa: BLE001
            out[i] = e
        finally:
            group.leave(i)

    ts = [threading.Thread(target=run, args=(i,)) for i in range(group.n)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(10)
    assert not any(t.is_alive() for t in ts), "a member waits for ever"
    return out


def test_the_group_steps_all_waiting_runs_in_one_call_and_goes_on_without_those_that_left():
    b = _Doubling()
    g = Group(3, b)

    def work(i):
        x = 1.0 + i
        for _ in range(3 - i):  # run 2 leaves after one chunk, run 1 after two
            x = g.call(i, (None, x, None, None, 1))[0]
        return x

    out = _members(g, work)
    assert out == {0: 8.0, 1: 8.0, 2: 6.0}
    assert b.calls == [[0, 1, 2], [0, 1], [0]]


def test_an_engine_error_in_a_batched_call_reaches_every_run_of_it():
    g = Group(2, _Doubling(fail_at=1))
    out = _members(g, lambda i: g.call(i, (None, 1.0, None, None, 1)))
    assert all(isinstance(v, RuntimeError) and "engine failed" in str(v) for v in out.values())


def test_a_sweep_that_batches_writes_the_rows_of_one_that_does_not(tmp_path):
    require_engine("mujoco")
    sc = scenarios.load("paper_robot")
    axes = [sweep.parse_grid("initial.u3=8:14:3")]
    one = sweep.run_sweep(sc, axes, ["kane", "mujoco"], tmp_path / "one", duration=0.3, workers=0, quiet=True,
                          batched=False)
    two = sweep.run_sweep(sc, axes, ["kane", "mujoco"], tmp_path / "two", duration=0.3, workers=0, quiet=True)
    assert len(two["rows"]) == 6 and {r["status"] for r in two["rows"]} == {"ok"}
    _assert_same_rows(one["rows"], two["rows"])
    doc = __import__("json").loads((tmp_path / "two" / "sweep.json").read_text())
    assert doc["batched"] is True and doc["tasks_per_batch"] == 6  # all three points' mujoco runs in one call
    assert all(r["err_q2_max"] > 1e-7 for r in two["rows"] if r["engine"] == "mujoco")  # compared, not round-off
