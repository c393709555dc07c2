"""Batched steps of the MuJoCo flavours (engines/batched.py's Batcher): the chunks of many runs of
one compiled model stepped in one call.

- ``mujoco``: C MuJoCo's ``rollout`` of all the runs' states at once (``nroll`` initial states,
  ``threads`` threads: 0 = the calling thread, as one-by-one runs use it);
- ``mujoco_warp``: one device model of ``nworld`` worlds (``WarpRollout``), every step one
  ``mujoco_warp.step`` of all worlds;
- ``mjx``: the vmapped chunk of MJX (``MjxRollout.batch_steps``), one compiled shape per batch size.

The device flavours step a fixed number of worlds (the batch's size: one compiled shape); a run
that has left is stood in for by a copy of a live world's state, its results dropped. Every run of
a batch has the same compiled model (engines.batched.batch_key); :meth:`_Batcher._check` refuses a
run whose compiled model differs in its sizes, masses, geometry or options (EngineError).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from ...contract import EngineError

__all__ = ["c_mujoco", "warp", "mjx"]


def _fingerprint(model) -> tuple:
    """What a batch's runs must share of their compiled MjModel."""
    return (model.nq, model.nv, model.nu, model.nsensordata, float(model.opt.timestep), int(model.opt.integrator),
            np.asarray(model.body_mass).tobytes(), np.asarray(model.body_inertia).tobytes(),
            np.asarray(model.geom_size).tobytes(), np.asarray(model.body_pos).tobytes(),
            np.asarray(model.actuator_gainprm).tobytes())


class _Locked:
    """A device model shared by a batch's runs: its one-state calls under the batch's lock."""

    def __init__(self, obj, lock):
        self._obj, self._lock = obj, lock

    def sensors(self, state, ctrl):
        with self._lock:
            return self._obj.sensors(state, ctrl)

    def __getattr__(self, name):
        return getattr(self._obj, name)


class _Batcher:
    name = "mujoco"

    def __init__(self, n_worlds: int, settings: dict):
        self.n, self.settings = int(n_worlds), settings
        self.lock = threading.RLock()
        self.device_model = None
        self.print = None

    def _check(self, model) -> None:
        fp = _fingerprint(model)
        if self.print is None:
            self.print = fp
        elif fp != self.print:
            raise EngineError(f"engine {self.name!r}: a batch's runs must share one compiled model (the same "
                              "parameters and settings; only the initial state may differ)")

    def shared(self, stepper):
        with self.lock:
            self._check(stepper.model)
            if self.device_model is None:
                self.device_model = self._device(stepper)
            return _Locked(self.device_model, self.lock)

    def _device(self, stepper):  # pragma: no cover - the device flavours'
        return None

    def step_many(self, requests: dict) -> dict:
        with self.lock:
            out = {}
            by_n: dict = {}
            for i, (model, state, ctrl, warm, n) in requests.items():
                self._check(model)
                by_n.setdefault(int(n), []).append(i)
            for n, idx in by_n.items():
                model = requests[idx[0]][0]
                states = np.stack([np.asarray(requests[i][1], dtype=float) for i in idx])
                ctrl = np.stack([np.asarray(requests[i][2], dtype=float) for i in idx])
                warm = np.concatenate([np.asarray(requests[i][3], dtype=float).reshape(1, -1) for i in idx])
                t0 = time.perf_counter()
                st, sd, why, w = self._steps(model, states, ctrl, warm, n)
                share = (time.perf_counter() - t0) / len(idx)
                for j, i in enumerate(idx):
                    out[i] = (st[j], sd[j], why[j], w[j:j + 1], share)
            return out

    def _pad(self, states, ctrl, warm):
        """The arrays padded to the batch's fixed size with copies of the first world."""
        k = len(states)
        if k == self.n:
            return states, ctrl, warm
        pad = lambda a: np.concatenate([a, np.repeat(a[:1], self.n - k, axis=0)])  # noqa: E731
        return pad(states), pad(ctrl), pad(warm)


class _C(_Batcher):
    """C MuJoCo: ``mujoco.rollout`` of every run's state in one call (``threads``: 0 = this thread)."""

    def __init__(self, n_worlds: int, settings: dict, threads: int = 0):
        super().__init__(n_worlds, settings)
        self.threads = int(threads)
        self.datas = None

    def _steps(self, model, states, ctrl, warm, n):
        import mujoco
        from mujoco import rollout as mj_rollout

        if self.settings.get("warmstart"):
            # the solver's warm start after each world's chunk is not in rollout's state: one world
            # a call (exactly a one-by-one run's chunk), no batching
            from .common import rollout

            data = mujoco.MjData(model)
            res = [rollout(model, data, states[j], ctrl[j], warm[j:j + 1], n) for j in range(len(states))]
            return ([r[0] for r in res], [r[1] for r in res], [r[2] for r in res],
                    np.concatenate([r[3] for r in res]))
        if self.datas is None:
            self.datas = [mujoco.MjData(model) for _ in range(max(1, self.threads))]
        warnings: list[str] = []
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(lambda msg: warnings.append(str(msg).strip()))
        try:
            with mj_rollout.Rollout(nthread=self.threads) as ro:
                st, sd = ro.rollout(model, self.datas, states, ctrl, initial_warmstart=warm, nstep=n)
        finally:
            mujoco.set_mju_user_warning(previous)
        # the warm start is not read back (warmstart off: the solver starts from zero each step)
        why = [warnings[0] if warnings else ""] * len(states)
        return st, sd, why, np.zeros_like(warm)


class _Warp(_Batcher):
    """MuJoCo Warp: one device model of the batch's worlds, every step all of them."""

    name = "mujoco_warp"

    def _device(self, stepper):
        from .warp.rollout import WarpRollout

        return WarpRollout(stepper.model, stepper.device, nworld=self.n)

    def _steps(self, model, states, ctrl, warm, n):
        k = len(states)
        wr = self.device_model
        wp, mjw = wr._wp, wr._mjw
        states, ctrl, warm = self._pad(states, ctrl, warm)
        out = np.empty((self.n, n, states.shape[1]))
        sens = np.empty((self.n, n, wr.model.nsensordata))
        with wp.ScopedDevice(wr.device):
            wr.put(states, None, warm)
            d = wr.d
            for s in range(n):
                d.ctrl.assign(ctrl[:, s].astype(np.float32))
                mjw.step(wr.m, d)
                out[:, s] = wr.state()
                sens[:, s] = d.sensordata.numpy()
            wp.synchronize()
            w = d.qacc_warmstart.numpy().astype(float)
        return out[:k], sens[:k], [""] * k, w[:k]


class _Mjx(_Batcher):
    """MJX: the vmapped chunk of the batch's worlds (one compiled shape per batch size)."""

    name = "mjx"

    def _device(self, stepper):
        from .mjx.rollout import MjxRollout

        return MjxRollout(stepper.model, self.settings["precision"], length=stepper.per_chunk)

    def _steps(self, model, states, ctrl, warm, n):
        k = len(states)
        states, ctrl, warm = self._pad(states, ctrl, warm)
        st, sd, w = self.device_model.batch_steps(states, ctrl, warm, n)
        return st[:k], sd[:k], [""] * k, w[:k]


def c_mujoco(n_worlds: int, settings: dict, threads: int = 0) -> _C:
    return _C(n_worlds, settings, threads)


def warp(n_worlds: int, settings: dict) -> _Warp:
    return _Warp(n_worlds, settings)


def mjx(n_worlds: int, settings: dict) -> _Mjx:
    return _Mjx(n_worlds, settings)
