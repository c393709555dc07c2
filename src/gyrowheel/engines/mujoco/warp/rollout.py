"""Steps of a compiled MjModel on a Warp device (``mujoco_warp.step``), in the shape of
``engines.mujoco.common.rollout``: the same MJCF and the same stepper as the ``mujoco`` engine,
only the steps are MuJoCo Warp's.

MuJoCo Warp holds every number in float32 (the model's masses, the state, the solver): a
state put on the device is rounded to float32, and each step's result is read back (float64
copies of float32 values). Sensors at a step's start, as C MuJoCo's rollout gives them, are the
device data's ``sensordata`` after the step (``step`` computes them in its forward pass, before
integrating). Warp compiles its kernels on first use (minutes on a CPU, cached after; the cache
folder is Warp's, ``WARP_CACHE_PATH`` or ``~/.cache/warp``); docs/engines/mujoco_warp.md.
"""

from __future__ import annotations

import importlib
import time

import numpy as np

from ....contract import EngineError

__all__ = ["WarpRollout", "OnWarp", "warp_device", "quiet_import"]

_INITIALISED = []


def quiet_import(module: str):
    """Import ``module`` (EngineSpec.importer) with Warp initialised quietly first: Warp's log level
    at warnings (no banner, no per-kernel load lines) and its native start-up line about a missing
    CUDA driver (printed by C on a machine without a GPU) silenced; nothing else is."""
    try:
        import warp as wp
    except ModuleNotFoundError:
        return importlib.import_module(module)  # its own error names what is missing
    if not _INITIALISED:
        from ...console import quiet

        wp.config.log_level = wp.LOG_WARNING
        quiet(wp.init)
        _INITIALISED.append(True)
    return importlib.import_module(module)


def warp_device(choice: str) -> str:
    """The Warp device of the setting ``device``: auto (the first CUDA device, else the CPU), cpu, cuda."""
    import warp as wp

    quiet_import("warp")
    if choice == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if choice == "cuda" and not wp.is_cuda_available():
        raise EngineError("engine 'mujoco_warp': device = cuda, but Warp finds no CUDA device (device = cpu or auto)")
    return "cuda:0" if choice == "cuda" else "cpu"


class WarpRollout:
    """The MjModel ``model`` on the Warp device ``device`` (one world), stepped from full-physics
    states of C MuJoCo's layout (time, qpos, qvel: the models here have no activations)."""

    def __init__(self, model, device: str, nworld: int = 1):
        import mujoco
        import mujoco_warp as mjw
        import warp as wp

        self._mj, self._mjw, self._wp = mujoco, mjw, wp
        self.model, self.device, self.nworld = model, device, nworld
        self.nq, self.nv, self.nu = model.nq, model.nv, model.nu
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        if mujoco.mj_stateSize(model, spec) != 1 + model.nq + model.nv:
            raise EngineError("engine 'mujoco_warp': the model has state beyond time, qpos and qvel "
                              "(activations, plugins), which this stepper does not carry")
        with wp.ScopedDevice(device):
            try:
                self.m = mjw.put_model(model)
            except NotImplementedError as e:
                raise EngineError(f"engine 'mujoco_warp': MuJoCo Warp cannot run this model: {e}") from None
            self.d = mjw.make_data(model, nworld=nworld)

    def put(self, states: np.ndarray, ctrl: np.ndarray | None = None, warm: np.ndarray | None = None) -> None:
        """Set every world's time, qpos, qvel (``states`` (nworld, 1 + nq + nv)), ctrl and warm start."""
        d, nq = self.d, self.nq
        states = np.atleast_2d(states)
        d.time.assign(states[:, 0].astype(np.float32))
        d.qpos.assign(states[:, 1:1 + nq].astype(np.float32))
        d.qvel.assign(states[:, 1 + nq:].astype(np.float32))
        if ctrl is not None:
            d.ctrl.assign(np.atleast_2d(ctrl).astype(np.float32))
        if warm is not None:
            d.qacc_warmstart.assign(np.atleast_2d(warm).astype(np.float32))

    def state(self) -> np.ndarray:
        """(nworld, 1 + nq + nv): every world's time, qpos, qvel (float64 copies)."""
        d = self.d
        return np.hstack([d.time.numpy()[:, None], d.qpos.numpy(), d.qvel.numpy()]).astype(float)

    def sensors(self, state: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        """The sensors of one state under one ctrl row (MuJoCo Warp's forward pass)."""
        with self._wp.ScopedDevice(self.device):
            self.put(np.broadcast_to(state, (self.nworld, len(state))), np.broadcast_to(ctrl, (self.nworld, len(ctrl))))
            self._mjw.forward(self.m, self.d)
            return self.d.sensordata.numpy()[0].astype(float)

    def __call__(self, model, data, state: np.ndarray, ctrl: np.ndarray, warm: np.ndarray, n: int):
        """n steps of one world from ``state`` with one ``ctrl`` row per step: (states (n, nstate),
        sensors at each step's start (n, nsensordata), "" (MuJoCo Warp has no warnings to catch),
        the new warm start (1, nv), seconds spent stepping)."""
        wp, mjw = self._wp, self._mjw
        states = np.empty((n, 1 + self.nq + self.nv))
        sens = np.empty((n, self.model.nsensordata))
        with wp.ScopedDevice(self.device):
            self.put(state[None], None, warm)
            d = self.d
            t0 = time.perf_counter()
            for i in range(n):
                d.ctrl.assign(ctrl[i:i + 1].astype(np.float32))
                mjw.step(self.m, d)
                states[i] = self.state()[0]
                sens[i] = d.sensordata.numpy()[0]
            wp.synchronize()
            elapsed = time.perf_counter() - t0
            warm = d.qacc_warmstart.numpy().astype(float)
        return states, sens, "", warm, elapsed


class OnWarp:
    """A ``mujoco`` engine stepper's steps and sensors on a Warp device: mixed in before the
    stepper's class (``class S(OnWarp, MujocoStepper)``), after whose ``__init__`` (which compiles
    the MjModel) it puts the model on the device of the setting ``device``."""

    def __init__(self, scenario, settings: dict, opts: dict):
        super().__init__(scenario, settings, opts)
        self.device = warp_device(settings["device"])
        # in a batch (engines/batched.py) the batch's device model of nworld worlds, else its own
        self.warp = WarpRollout(self.model, self.device) if self.member is None else self.member.shared(self)
        self.roll = self.warp
        self._stats["device"] = self.device

    def sensors(self, state, ctrl):
        return self.warp.sensors(state, ctrl)
