"""Engine registry and the one place where every engine run is timed and given provenance.

>>> from gyrowheel import engines, scenarios
>>> traj = engines.simulate("kane", scenarios.load("paper_robot"), duration=1.0)

Engines are imported lazily, so a missing engine package never breaks the others: asking for
it raises :class:`EngineUnavailable` with a one-line message naming the package to install.
"""

from __future__ import annotations

import importlib
import math
import time
from typing import Callable

import numpy as np

from ..provenance import provenance
from ..trajectory import Trajectory
from .base import EngineError, EngineUnavailable, RunResult, SettingsError

__all__ = ["ENGINES", "get", "simulate", "sample_times", "EngineUnavailable", "EngineError",
           "SettingsError", "is_available"]

# name -> module (relative to this package)
ENGINES = {
    "kane": ".kane",
    "mujoco": ".mujoco_engine",
    "pybullet": ".pybullet_engine",
    "pinocchio": ".pinocchio_engine",
    "exudyn": ".exudyn_engine",
}


def get(name: str):
    """The engine module for ``name``; ValueError listing the known names otherwise."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
    try:
        return importlib.import_module(ENGINES[name], __name__)
    except ModuleNotFoundError as e:
        missing = e.name or "?"
        if missing.startswith("gyrowheel"):
            raise  # a broken gyrowheel module is a bug, not a missing package
        raise EngineUnavailable(
            f"engine {name!r} needs the Python package {missing!r}: pip install {missing}") from None


def is_available(name: str) -> tuple[bool, str]:
    """(True, versions) or (False, the one-line reason)."""
    try:
        mod = get(name)
        return True, str(mod.versions())
    except EngineUnavailable as e:
        return False, str(e)


def sample_times(duration: float, sample: float) -> np.ndarray:
    """0, sample, 2 sample, ... up to and including ``duration`` (appended if off the grid)."""
    if not (sample > 0 and math.isfinite(sample)):
        raise ValueError(f"sample interval must be positive, got {sample!r}")
    n = int(math.floor(duration / sample + 1e-9))
    t = np.arange(n + 1) * sample
    if duration - t[-1] > 1e-9 * max(1.0, duration):
        t = np.append(t, duration)
    else:
        t[-1] = duration
    return t


def simulate(name: str, scenario, settings: dict | None = None, *, duration: float | None = None,
             sample: float = 1e-3, progress: Callable[[float], None] | None = None) -> Trajectory:
    """Build ``name`` for ``scenario``, run it, and return the Trajectory with timing/provenance.

    ``settings`` are the engine's (see its SETTINGS); ``sample`` is the output interval (s).
    Set-up (model building, compilation) and simulation are timed separately, here, for all
    engines alike.
    """
    from ..kane.invariants import energies

    mod = get(name)
    versions = mod.versions()
    if duration is not None:
        scenario = scenario.with_duration(duration)
    t_samples = sample_times(scenario.duration, sample)
    t0 = time.perf_counter()
    sim = mod.build(scenario, **(settings or {}))
    t1 = time.perf_counter()
    res: RunResult = sim.run(t_samples, progress)
    t2 = time.perf_counter()
    extra = dict(res.extra)
    # a free rotor reports its spin rate (column q8dot); the energies then use it (a held rotor
    # is held at the scenario's Omega by definition of the Jacobi integral)
    free = str(sim.settings.get("rotor", "held")) == "free"
    E, H = energies(scenario, res.t, res.q, res.u, extra.get("q8dot") if free else None)
    extra.setdefault("energy", E)
    extra.setdefault("jacobi", H)
    sim_s = float(res.t[-1]) if len(res.t) else 0.0
    meta = {
        "engine": name,
        "engine_versions": versions,
        "settings": dict(sim.settings),
        "scenario": scenario.to_dict(),
        "sample": sample,
        "stop": res.stop.as_dict(),
        "timing": {
            "setup_s": t1 - t0,
            "run_s": t2 - t1,
            "simulated_s": sim_s,
            "wall_per_sim_s": (t2 - t1) / sim_s if sim_s > 0 else None,
        },
        "stats": res.stats,
        "provenance": provenance(tuple(getattr(mod, "PACKAGES", ()))),
    }
    return Trajectory(t=res.t, q=res.q, u=res.u, extra=extra, meta=meta)
