"""Engine registry and the one place where every engine run is timed and given provenance.

>>> from gyrowheel import engines, scenarios
>>> traj = engines.simulate("kane", scenarios.load("paper_robot"), duration=1.0)

Each engine is one package exposing ``ENGINE`` (a :class:`~gyrowheel.contract.EngineSpec`);
adding one is one line here (docs/engine_contract.md). Engines are imported lazily and their
third-party packages only when they run, so a missing package never breaks the others: asking
for it raises :class:`EngineUnavailable` with a one-line message naming the package to install.
"""

from __future__ import annotations

import contextlib
import contextvars
import importlib
import time
from typing import Callable

from ..contract import EngineError, EngineSpec, EngineUnavailable
from ..provenance import provenance
from ..runloop import MAX_SAMPLES, RunResult, run, sample_times
from ..settings import SettingsError
from ..trajectory import Trajectory

__all__ = ["ENGINES", "get", "spec", "simulate", "sample_times", "EngineUnavailable", "EngineError",
           "SettingsError", "is_available", "names", "budgets"]

# name -> the module that exposes ENGINE (one line per engine)
ENGINES = {
    "kane": "gyrowheel.kane.engine",
    "mujoco": "gyrowheel.engines.mujoco",
    "pybullet": "gyrowheel.engines.pybullet",
    "pinocchio": "gyrowheel.engines.pinocchio",
    "exudyn": "gyrowheel.engines.exudyn",
    "drake": "gyrowheel.engines.drake",
    "mujoco_warp": "gyrowheel.engines.mujoco.warp",
    "mjx": "gyrowheel.engines.mujoco.mjx",
    "dart": "gyrowheel.engines.dart",
    "newton": "gyrowheel.engines.newton",
}


# budgets for every simulate() inside a ``with budgets(...)`` block (the CLI's --max-wall,
# --max-steps, --max-samples reach compare and bench this way); an argument given to simulate wins
_BUDGETS: contextvars.ContextVar = contextvars.ContextVar("gyrowheel_budgets", default={})


@contextlib.contextmanager
def budgets(max_wall_s: float | None = None, max_steps: int | None = None, max_samples: int | None = None,
            notice: Callable[[str], None] | None = None):
    """Budgets (and a notice sink) for every :func:`simulate` in the block; None: unchanged."""
    cur = dict(_BUDGETS.get())
    cur.update({k: v for k, v in dict(max_wall_s=max_wall_s, max_steps=max_steps, max_samples=max_samples,
                                      notice=notice).items() if v is not None})
    tok = _BUDGETS.set(cur)
    try:
        yield cur
    finally:
        _BUDGETS.reset(tok)


def names() -> list[str]:
    return list(ENGINES)


def spec(name: str) -> EngineSpec:
    """The engine's declaration; ValueError listing the known names for an unknown one."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
    return importlib.import_module(ENGINES[name]).ENGINE


get = spec


def is_available(name: str) -> tuple[bool, str]:
    """(True, versions) or (False, the one-line reason)."""
    try:
        return True, str(spec(name).versions())
    except EngineUnavailable as e:
        return False, str(e)


def simulate(name: str, scenario, settings: dict | None = None, *, duration: float | None = None,
             sample: float = 1e-3, progress: Callable[[float], None] | None = None, controller=None,
             max_wall_s: float | None = None, max_steps: int | None = None,
             max_samples: int | None = None, notice: Callable[[str], None] | None = None) -> Trajectory:
    """Build ``name`` for ``scenario``, run it through the run loop, and return the Trajectory.

    ``settings`` are the engine's (strings or values, see its ``settings``); ``sample`` is the
    output interval (s). Set-up (model building, compilation) and simulation are timed
    separately, here, for all engines alike. Budgets (runloop.run): ``max_wall_s`` (s),
    ``max_steps`` (engine steps), ``max_samples`` (rows, checked before anything is built);
    not given: those of an enclosing :func:`budgets` block, else none (rows: MAX_SAMPLES).
    """
    sp = spec(name)
    versions = sp.versions()
    if duration is not None:
        scenario = scenario.with_duration(duration)
    bud = _BUDGETS.get()
    max_wall_s = max_wall_s if max_wall_s is not None else bud.get("max_wall_s")
    max_steps = max_steps if max_steps is not None else bud.get("max_steps")
    notice = notice if notice is not None else bud.get("notice")
    t_samples = sample_times(scenario.duration, sample,
                             max_samples if max_samples is not None else bud.get("max_samples", MAX_SAMPLES))
    if controller is None and getattr(scenario, "controller", None) is not None:
        controller = scenario.controller.build()  # the scenario's [controller] (models/gyrover/controller.py)
    if hasattr(controller, "reset"):
        controller.reset()  # one controller object: the same ticks from the same state in every engine
    t0 = time.perf_counter()
    with _interrupts() as guard:
        stepper = sp.make(scenario, settings)
        t1 = time.perf_counter()
        c1 = time.process_time()
        res: RunResult = run(stepper, scenario, t_samples, progress=progress, controller=controller,
                             max_wall_s=max_wall_s, max_steps=max_steps,
                             notice=None if notice is None else (lambda m: notice(f"{name}: {m}")),
                             interrupts=guard)
    _reraise(guard["hit"])  # the run stopped at the advance the signal came in; nothing of it is returned
    t2 = time.perf_counter()
    c2 = time.process_time()
    extra = dict(res.extra)
    # the model's invariant columns; a free rotor reports its spin rate (column q8dot) and the
    # energies then use it (a held rotor is held at the scenario's Omega by definition of the
    # Jacobi integral)
    model = scenario.spec
    free = sp.free_rotor(stepper.settings)
    if model.invariants is not None:
        for k, v in model.invariants(scenario, res.t, res.q, res.u, extra.get("q8dot") if free else None).items():
            extra.setdefault(k, v)
    if hasattr(controller, "columns_at"):  # what the controller applied, held between its ticks
        extra.update(controller.columns_at(res.t))
    sim_s = float(res.t[-1]) if len(res.t) else 0.0
    meta = {
        "model": model.name,
        "state": {"coordinates": list(model.coordinates), "speeds": list(model.speeds)},
        "engine": name,
        "engine_versions": versions,
        "settings": dict(stepper.settings),
        "scenario": scenario.to_dict(),
        "sample": sample,
        "stop": res.stop.as_dict(),
        "invariant": _invariant(model, free),
        "timing": {
            "setup_s": t1 - t0,
            "run_s": t2 - t1,
            "simulated_s": sim_s,
            "wall_per_sim_s": (t2 - t1) / sim_s if sim_s > 0 else None,
        },
        "stats": res.stats,
        "notices": list(res.notices),
        "budgets": {"max_wall_s": max_wall_s, "max_steps": max_steps},
        "provenance": provenance(tuple(d for d, _ in sp.packages)),
    }
    if hasattr(controller, "spec"):
        meta["controller"] = controller.spec.describe()
    # after the run: the invariant and controller columns and this metadata (bench/overhead.py
    # counts run_s + columns_s as the harness's wall)
    meta["timing"]["columns_s"] = time.perf_counter() - t2
    # the same two spans in this process's CPU time (all its threads): what a loaded machine's
    # other jobs change least
    meta["timing"]["run_cpu_s"] = c2 - c1
    meta["timing"]["columns_cpu_s"] = time.process_time() - c2
    return Trajectory(t=res.t, q=res.q, u=res.u, extra=extra, meta=meta, coordinates=model.coordinates,
                      speeds=model.speeds)


@contextlib.contextmanager
def _interrupts():
    """SIGINT and SIGTERM during a run: recorded, and while the engine advances (``deferred``,
    set by the run loop) not raised inside it (an engine's own loop could catch the exception,
    as Exudyn's solver did, or compiled code could not take it); the run loop then stops after
    that advance and :func:`_reraise` raises what the usual handler raises (Ctrl-C:
    KeyboardInterrupt). Outside an advance the usual handler acts at once. Main thread only."""
    import signal
    import threading

    guard: dict = {"hit": [], "deferred": False}
    if threading.current_thread() is not threading.main_thread():
        yield guard
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    from .._interrupts import in_finalizer

    def handler(signum, frame):
        guard["hit"].append((signum, old.get(signum)))
        # inside an advance, or inside a finalizer (where a raise is printed and lost): the run
        # loop stops after the advance, and simulate raises then (_reraise)
        if guard["deferred"] or in_finalizer(frame):
            return
        prev = old.get(signum)
        if callable(prev):
            prev(signum, frame)
        raise KeyboardInterrupt

    try:
        for s_ in old:
            signal.signal(s_, handler)
    except (ValueError, OSError):
        yield guard
        return
    try:
        yield guard
    finally:
        for s_, h in old.items():
            signal.signal(s_, h)


def _reraise(hit: list) -> None:
    """Raise what the first recorded signal's handler raises (KeyboardInterrupt for Ctrl-C)."""
    if not hit:
        return
    signum, prev = hit[0]
    if callable(prev):
        prev(signum, None)
    raise KeyboardInterrupt


def _invariant(model, free: bool) -> str | None:
    """The invariant column the run keeps: the model's first (its conserved quantity with the
    inputs held), or ``energy`` when the engine left the rotor free."""
    names = list(model.invariant_names)
    if free and "energy" in names:
        return "energy"
    return names[0] if names else None
