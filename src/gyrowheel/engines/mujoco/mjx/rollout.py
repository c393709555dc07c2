"""Steps of a compiled MjModel in MuJoCo MJX (JAX), in the shape of ``engines.mujoco.common.rollout``:
the same MJCF and the same stepper as the ``mujoco`` engine, only the steps are MJX's.

One chunk of steps is one call of a jitted function: a ``jax.lax.scan`` over the chunk's steps,
each MJX's ``forward`` (whose sensors are the step's start's, as C MuJoCo's rollout gives them)
then the integrator (MJX's ``euler``, ``rungekutta4`` or ``implicit``, exactly what ``mjx.step``
does after its ``forward``). The scan has one length per run (the stepper's steps per chunk):
shorter chunks run the same compiled function with the steps past ``n`` skipped (``lax.cond``), so
a run compiles the chunk once and the sensors' forward pass once.

What MJX 3.17 lacks of these models (docs/engines/mjx.md "What MJX cannot take"):

- the energy sensors (``e_kinetic``, ``e_potential``) and the energy flag: the model put into MJX is
  a copy with those two sensors retyped to ``clock`` (same slots, same layout) and the flag off;
  their slots are then filled with MuJoCo's definitions evaluated on MJX's data (1/2 qvel' M qvel
  with MJX's mass matrix, armatures included; -sum m_b g . xipos_b), as ``mj_energyVel/Pos`` do;
- actuators with a body transmission (the robot's ``preload``, an adhesion-type actuator): refused
  (EngineError), so the engine's ``preload`` defaults to 0;
- the ``implicit`` and ``discrete`` integrators and the PGS solver (the settings refuse them).

``precision``: float64 needs JAX's x64 mode. Its global switch (``jax_enable_x64``) is
process-global; this engine never sets it, but runs every MJX call of a run inside
``jax.enable_x64(precision == "float64")`` (x64 as a context), so each run has its own precision and
the rest of the process keeps its own. The persistent compilation cache this engine turns on where
none is set (``use_compilation_cache``) is process-global.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ....contract import EngineError

__all__ = ["MjxRollout", "OnMjx", "x64", "use_compilation_cache"]

_ENERGY_SENSORS = ("mjSENS_E_KINETIC", "mjSENS_E_POTENTIAL")


def x64(precision: str):
    """JAX's x64 mode for ``precision``, as a context (``jax.enable_x64``): every MJX call of a run
    happens inside it, so float64 here does not switch x64 on for the rest of the process."""
    import jax

    return jax.enable_x64(precision == "float64")


def use_compilation_cache() -> None:
    """JAX's persistent compilation cache (process-global), where the user has not chosen one:
    ``GYROWHEEL_JAX_CACHE`` or ~/.cache/gyrowheel/jax. A compiled chunk is then loaded in seconds
    instead of compiled in minutes (docs/engines/mjx.md "Cost")."""
    import os

    import jax

    if _CACHE or jax.config.jax_compilation_cache_dir or os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        _CACHE.append(True)
        return
    path = os.environ.get("GYROWHEEL_JAX_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "gyrowheel", "jax")
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    _CACHE.append(True)


_CACHE: list = []


def mjx_source(model):
    """A copy of ``model`` that MJX accepts, with the same sensor layout: the energy sensors retyped
    to clock (their slots refilled by ``_energies``) and the energy flag off. Returns (copy, the
    sensordata slots of kinetic and potential energy, or None where the model has none)."""
    import mujoco

    m = copy.copy(model)
    slots = {}
    for i, t in enumerate(model.sensor_type):
        for name in _ENERGY_SENSORS:
            if t == int(getattr(mujoco.mjtSensor, name)):
                slots[name] = int(model.sensor_adr[i])
                m.sensor_type[i] = int(mujoco.mjtSensor.mjSENS_CLOCK)
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    if slots and (np.any(model.jnt_stiffness) or np.any(model.tendon_stiffness)):
        raise EngineError("engine 'mjx': the energy sensors of a model with springs are not carried (MJX has "
                          "no energy sensors; docs/engines/mjx.md)")
    return m, (slots.get("mjSENS_E_KINETIC"), slots.get("mjSENS_E_POTENTIAL"))


# -------------------------------------------------------------------------- traced functions
# module-level, so that every rollout of the same model (an MJX Model's numpy fields are static,
# hashed by content) and the same chunk length shares one compiled function; ``cfg`` is static:
# (nq, the energy sensors' slots)


def _energies(cfg, m, d, sens):
    """The energy sensors' slots filled as C MuJoCo's mj_energyVel / mj_energyPos fill them."""
    import jax.numpy as jnp
    from mujoco import mjx

    kin, pot = cfg[1]
    if kin is not None:
        sens = sens.at[kin].set(0.5 * jnp.dot(d.qvel, mjx.mul_m(m, d, d.qvel)))
    if pot is not None:
        sens = sens.at[pot].set(-jnp.sum(m.body_mass[1:] * (d.xipos[1:] @ m.opt.gravity)))
    return sens


def _set(cfg, d, state, ctrl, warm):
    nq = cfg[0]
    return d.replace(time=state[0], qpos=state[1:1 + nq], qvel=state[1 + nq:], ctrl=ctrl, qacc_warmstart=warm)


def _step(cfg, m, d):
    """One step (mjx.step: forward, then the integrator) with the sensors of its start."""
    from mujoco import mjx
    from mujoco.mjx._src.types import IntegratorType

    d = mjx.forward(m, d)
    sens = _energies(cfg, m, d, d.sensordata)
    integ = m.opt.integrator
    if integ == IntegratorType.EULER:
        d = mjx.euler(m, d)
    elif integ == IntegratorType.RK4:
        d = mjx.rungekutta4(m, d)
    else:  # IMPLICITFAST (the settings refuse the rest)
        d = mjx.implicit(m, d)
    return d, sens


def _scan(cfg, m, d0, state, ctrl, warm, n):
    """``len(ctrl)`` scan steps of which the first ``n`` are taken (the rest keep the state). The
    carry is the state and the warm start only: each step sets them into ``d0`` and MJX's forward
    pass recomputes every other field from them, as C MuJoCo's does."""
    import jax
    import jax.numpy as jnp

    def body(carry, xs):
        i, c = xs

        def take(carry):
            s, w = carry
            d, sens = _step(cfg, m, _set(cfg, d0, s, c, w))
            row = jnp.concatenate([d.time[None], d.qpos, d.qvel])
            return (row, d.qacc_warmstart), (row, sens)

        def skip(carry):
            return carry, (carry[0], jnp.zeros(d0.sensordata.shape, carry[0].dtype))

        return jax.lax.cond(i < n, take, skip, carry)

    (_, warm), (rows, sens) = jax.lax.scan(body, (state, warm), (jnp.arange(len(ctrl)), ctrl))
    return rows, sens, warm


def _sensors_of(cfg, m, d0, state, ctrl):
    from mujoco import mjx

    d = mjx.forward(m, _set(cfg, d0, state, ctrl, d0.qacc_warmstart))
    return _energies(cfg, m, d, d.sensordata)


_JIT: dict = {}
_COMPILED: dict = {}
_LAST_X64: list = []


def _jitted(name):
    if name not in _JIT:
        import jax

        if name == "chunk":
            _JIT[name] = jax.jit(_scan, static_argnums=0)
        elif name == "sensors":
            _JIT[name] = jax.jit(_sensors_of, static_argnums=0)
        else:  # batch: nworld worlds, one vmapped chunk
            _JIT[name] = jax.jit(jax.vmap(_scan, in_axes=(None, None, None, 0, 0, 0, None)), static_argnums=0)
    return _JIT[name]


def compiled(name, cfg, m, *args):
    """The compiled function ``name`` (chunk, sensors, batch) for this model and these argument
    shapes, compiled once per process (a model's MJX pytree structure holds its numpy fields by
    content, so equal models share one). XLA prints a "Very slow compile?" alarm on stderr while
    compiling these (minutes on a CPU): the compilation alone runs inside ``console.quiet``."""
    import jax

    from ...console import quiet

    key = (name, cfg, jax.config.jax_enable_x64, jax.tree_util.tree_structure(m),
           tuple((np.shape(a), np.dtype(getattr(a, "dtype", None) or np.asarray(a).dtype).str)
                 for a in jax.tree_util.tree_leaves(args)))
    fn = _COMPILED.get(key)
    if fn is None:
        if _LAST_X64 and _LAST_X64[-1] != jax.config.jax_enable_x64:
            # JAX's inner jit caches (MJX's RK4 calls jnp.tril on a module constant) keep functions
            # traced under the other x64 mode, which then fail to lower: cleared when it changes
            jax.clear_caches()
        _LAST_X64[:] = [jax.config.jax_enable_x64]
        fn = _COMPILED[key] = quiet(lambda: _jitted(name).lower(cfg, m, *args).compile())
    return fn


class MjxRollout:
    """The MjModel ``model`` in MJX at ``precision`` (float64 | float32), stepped from full-physics
    states of C MuJoCo's layout (time, qpos, qvel: the models here have no activations), ``length``
    steps per compiled chunk."""

    def __init__(self, model, precision: str = "float64", length: int = 250):
        import mujoco

        use_compilation_cache()
        from mujoco import mjx

        self.model, self.precision, self.length = model, precision, int(length)
        self.dtype = np.float64 if precision == "float64" else np.float32
        self.nq, self.nv, self.nu, self.ns = model.nq, model.nv, model.nu, model.nsensordata
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        if mujoco.mj_stateSize(model, spec) != 1 + model.nq + model.nv:
            raise EngineError("engine 'mjx': the model has state beyond time, qpos and qvel "
                              "(activations, plugins), which this stepper does not carry")
        src, slots = mjx_source(model)
        self.cfg = (self.nq, slots)
        with x64(precision):
            try:
                self.m = mjx.put_model(src)
            except NotImplementedError as e:
                raise EngineError(f"engine 'mjx': MJX cannot run this model: {str(e).splitlines()[0]}") from None
            self.d0 = mjx.make_data(self.m)

    def sensors(self, state: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        """The sensors of one state under one ctrl row (MJX's forward pass)."""
        dt = self.dtype
        with x64(self.precision):
            args = (self.d0, np.asarray(state, dt), np.asarray(ctrl, dt))
            out = compiled("sensors", self.cfg, self.m, *args)(self.m, *args)
            return np.asarray(out, dtype=float)

    def __call__(self, model, data, state: np.ndarray, ctrl: np.ndarray, warm: np.ndarray, n: int):
        """n steps from ``state`` with one ``ctrl`` row per step: (states (n, nstate), sensors at each
        step's start (n, nsensordata), "" (MJX has no warnings to catch), the new warm start (1, nv),
        seconds spent stepping, a first call's compilation included)."""
        L, dt = self.length, self.dtype
        states = np.empty((n, 1 + self.nq + self.nv))
        sens = np.empty((n, self.ns))
        t0 = time.perf_counter()
        s = np.asarray(state, dt)
        w = np.asarray(warm, dt).reshape(self.nv)
        with x64(self.precision):
            f = None
            for k0 in range(0, n, L):
                k = min(L, n - k0)
                c = np.empty((L, self.nu), dt)
                c[:k] = ctrl[k0:k0 + k]
                c[k:] = ctrl[k0 + k - 1]
                args = (self.d0, s, c, w, np.int64(k) if self.precision == "float64" else np.int32(k))
                f = f or compiled("chunk", self.cfg, self.m, *args)
                rows, sd, w = f(self.m, *args)
                rows = np.asarray(rows, dtype=float)
                states[k0:k0 + k] = rows[:k]
                sens[k0:k0 + k] = np.asarray(sd, dtype=float)[:k]
                s = np.asarray(rows[k - 1], dt)
            w = np.asarray(w, dtype=float)[None]
        return states, sens, "", w, time.perf_counter() - t0

    def batch_steps(self, states: np.ndarray, ctrl: np.ndarray, warm: np.ndarray, n: int):
        """n steps of nworld worlds at once, as :meth:`__call__` of each (the vmapped chunk, ``length``
        steps per call): ``states`` (nworld, nstate), ``ctrl`` (nworld, n, nu), ``warm`` (nworld, nv)
        -> (states (nworld, n, nstate), sensors (nworld, n, ns), warm (nworld, nv))."""
        L, dt = self.length, self.dtype
        nw = len(states)
        out = np.empty((nw, n, 1 + self.nq + self.nv))
        sens = np.empty((nw, n, self.ns))
        s = np.asarray(states, dt)
        w = np.asarray(warm, dt).reshape(nw, self.nv)
        with x64(self.precision):
            f = None
            for k0 in range(0, n, L):
                k = min(L, n - k0)
                c = np.empty((nw, L, self.nu), dt)
                c[:, :k] = ctrl[:, k0:k0 + k]
                c[:, k:] = ctrl[:, k0 + k - 1:k0 + k]
                args = (self.d0, s, c, w, np.int64(k) if self.precision == "float64" else np.int32(k))
                f = f or compiled("batch", self.cfg, self.m, *args)
                rows, sd, w = f(self.m, *args)
                rows = np.asarray(rows, dtype=float)
                out[:, k0:k0 + k] = rows[:, :k]
                sens[:, k0:k0 + k] = np.asarray(sd, dtype=float)[:, :k]
                s = np.asarray(rows[:, k - 1], dt)
        return out, sens, np.asarray(w, dtype=float)

    def batch(self, states: np.ndarray, ctrl: np.ndarray):
        """nworld worlds at once (``jax.vmap`` of the chunk): ``states`` (nworld, nstate), ``ctrl``
        (nworld, n, nu) -> (states (nworld, n, nstate), sensors (nworld, n, nsensordata)), numpy
        arrays (the call blocks until JAX is done)."""
        dt = self.dtype
        w = np.zeros((len(states), self.nv), dt)
        with x64(self.precision):
            n = np.int64(ctrl.shape[1]) if self.precision == "float64" else np.int32(ctrl.shape[1])
            args = (self.d0, np.asarray(states, dt), np.asarray(ctrl, dt), w, n)
            rows, sd, _ = compiled("batch", self.cfg, self.m, *args)(self.m, *args)
            return np.asarray(rows, dtype=float), np.asarray(sd, dtype=float)


class OnMjx:
    """A ``mujoco`` engine stepper's steps and sensors in MJX: mixed in before the stepper's class
    (``class S(OnMjx, MujocoStepper)``), after whose ``__init__`` (which compiles the MjModel) it
    puts the model into MJX at the setting ``precision``, one compiled chunk of the stepper's steps
    per chunk."""

    def __init__(self, scenario, settings: dict, opts: dict):
        super().__init__(scenario, settings, opts)
        # in a batch (engines/batched.py) the batch's MJX model, else its own
        self.mjx = (MjxRollout(self.model, settings["precision"], length=self.per_chunk) if self.member is None
                    else self.member.shared(self))
        self.roll = self.mjx
        self._stats["precision"] = settings["precision"]

    def sensors(self, state, ctrl):
        return self.mjx.sensors(state, ctrl)
