"""Batched runs: many scenarios of one engine stepped at once (MJX's vmap, MuJoCo Warp's worlds,
C MuJoCo's multi-state rollout), each scenario still run by the shared run loop.

An engine that can step many worlds in one call declares ``EngineSpec.batch`` ("module:function",
``function(n_worlds, settings) -> Batcher``). :func:`simulate_batch` runs every scenario of a batch
through :func:`gyrowheel.engines.simulate`, each in its own thread, so that each run has its own
run loop (events, sampling, diagnostics, provenance: everything a one-by-one run does). The
runs' steppers find their batch through :func:`member` and send each chunk of steps to it; the
batch's :class:`Group` waits until every run still going has asked for its chunk, then steps them
all in one call of the engine (``Batcher.step_many``) and hands each run its own rows. A run that
stops (a fall, an error, its end) leaves the batch; the others go on without waiting for it.

What a batch holds in common is checked by :func:`batch_key`: the same model, parameters,
settings, duration and inputs (the compiled model is then the same); the initial state and the
stop events (each run loop's own) may differ. A scenario with a controller is never batched (its inputs come from its own
state at each tick); :func:`simulate_batch` runs it on its own. The rows are those of one-by-one
runs of the same engine (tests/test_batched.py asserts it per engine).

A Batcher has ``shared(stepper)`` (what a member stepper uses between chunks, e.g. the device
model's one-state sensors, thread-safe) and ``step_many(requests) -> results``: ``requests``
``{i: (model, state (nstate,), ctrl (n, nu), warm (1, nv), n)}`` -> ``{i: (states (n, nstate),
sensors (n, ns), warning, warm (1, nv), seconds)}`` (the shape of
``engines.mujoco.common.rollout``), the seconds one call's share per world.
"""

from __future__ import annotations

import contextvars
import json
import threading
import time

__all__ = ["Group", "Member", "member", "simulate_batch", "batch_key", "batchable"]

_MEMBER: contextvars.ContextVar = contextvars.ContextVar("gyrowheel_batch_member", default=None)


class Member:
    """One run's place in a :class:`Group`: a rollout callable of the shape of
    ``engines.mujoco.common.rollout`` that steps through the group."""

    def __init__(self, group: "Group", i: int):
        self.group, self.i = group, i

    def shared(self, stepper):
        return self.group.shared(stepper)

    def __call__(self, model, data, state, ctrl, warm, n):
        return self.group.call(self.i, (model, state, ctrl, warm, n))


def member() -> Member | None:
    """The batch member of the run going on in this thread (None outside a batch)."""
    return _MEMBER.get()


class Group:
    """The pooled chunk calls of ``n`` runs (see the module docstring)."""

    def __init__(self, n: int, batcher):
        self.n, self.batcher = n, batcher
        self.cv = threading.Condition()
        self.active = set(range(n))
        self.pending: dict = {}
        self.results: dict = {}
        self.calls = 0  # batched engine calls made
        self.worlds_stepped = 0  # sum over calls of the worlds stepped together
        self._shared_lock = threading.Lock()

    def shared(self, stepper):
        with self._shared_lock:
            return self.batcher.shared(stepper)

    def _flush(self) -> None:
        """Step every pending request in one engine call (under the lock; the waiting runs wake)."""
        reqs, self.pending = self.pending, {}
        try:
            out = self.batcher.step_many(reqs)
        except BaseException as e:  # noqa: BLE001 - every waiting run gets the engine's error
            out = {i: e for i in reqs}
        self.calls += 1
        self.worlds_stepped += len(reqs)
        self.results.update(out)
        self.cv.notify_all()

    def call(self, i: int, request):
        with self.cv:
            self.pending[i] = request
            if self.active <= set(self.pending):
                self._flush()
            else:
                self.cv.wait_for(lambda: i in self.results)
            r = self.results.pop(i)
        if isinstance(r, BaseException):
            raise r
        return r

    def leave(self, i: int) -> None:
        """Run ``i`` asks for no more chunks (it ended, stopped or failed)."""
        with self.cv:
            self.active.discard(i)
            if self.pending and self.active <= set(self.pending):
                self._flush()


def batch_key(scenario, settings: dict) -> str:
    """What the runs of one batch share: the scenario without its initial state and name, and the
    settings (equal keys: the same compiled model and step grid)."""
    doc = scenario.to_dict()
    for k in ("initial", "events", "name", "description"):  # per run: the state and the run loop's events
        doc.pop(k, None)
    return json.dumps([doc, settings], sort_keys=True, default=str)


def batchable(name: str, scenario) -> bool:
    """Whether ``scenario`` can join a batch of engine ``name`` (the engine declares one; no controller)."""
    from . import spec

    return spec(name).batch is not None and getattr(scenario, "controller", None) is None


def simulate_batch(name: str, scenarios: list, settings: dict | None = None, *, sample: float = 1e-3,
                   max_wall_s: float | None = None, max_steps: int | None = None, batcher_options: dict | None = None
                   ) -> list:
    """Every scenario run by engine ``name``, batched where the engine and the scenario allow:
    a list of Trajectory or, per run, the exception it raised (as a one-by-one run would). Runs
    that share a :func:`batch_key` form one batch; the others run one by one. ``batcher_options``
    go to the engine's batch function (C MuJoCo: ``threads``)."""
    from . import simulate, spec

    sp = spec(name)
    out: list = [None] * len(scenarios)
    groups: dict = {}
    for i, sc in enumerate(scenarios):
        if batchable(name, sc):
            try:
                st = sp.resolve(settings, getattr(sc, "model", None))
            except Exception as e:  # noqa: BLE001 - the run's own refusal, as one by one
                out[i] = e
                continue
            groups.setdefault(batch_key(sc, st), []).append(i)
        else:
            groups.setdefault(("alone", i), []).append(i)
    for key, idx in groups.items():
        if isinstance(key, tuple) or len(idx) == 1:
            for i in idx:
                try:
                    out[i] = simulate(name, scenarios[i], settings, sample=sample, max_wall_s=max_wall_s,
                                      max_steps=max_steps)
                except Exception as e:  # noqa: BLE001
                    out[i] = e
            continue
        st = sp.resolve(settings, getattr(scenarios[idx[0]], "model", None))
        from ..contract import load_ref

        batcher = load_ref(sp.batch)(len(idx), st, **(batcher_options or {}))
        group = Group(len(idx), batcher)
        t0 = time.perf_counter()

        def run(j: int, i: int) -> None:
            _MEMBER.set(Member(group, j))
            try:
                out[i] = simulate(name, scenarios[i], settings, sample=sample, max_wall_s=max_wall_s,
                                  max_steps=max_steps)
            except BaseException as e:  # noqa: BLE001 - the run's own error, reported in its place
                out[i] = e
            finally:
                group.leave(j)

        threads = [threading.Thread(target=run, args=(j, i), daemon=True, name=f"gyrowheel-batch-{j}")
                   for j, i in enumerate(idx)]
        for t in threads:
            t.start()
        for t in threads:
            while t.is_alive():
                t.join(0.2)  # in slices: a Ctrl-C reaches the main thread
        wall = time.perf_counter() - t0
        for j, i in enumerate(idx):
            tr = out[i]
            if hasattr(tr, "meta"):
                tr.meta["batch"] = {"worlds": len(idx), "index": j, "engine_calls": group.calls,
                                    "worlds_per_call": group.worlds_stepped / max(group.calls, 1),
                                    "batch_wall_s": wall}
    return out
