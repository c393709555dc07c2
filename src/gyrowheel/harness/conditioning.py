"""How much the reference itself amplifies a small initial difference: the conditioning beside
each engine error in a sweep.

Two reference runs (Kane at rtol 1e-12) at a grid point: the point itself and the point with
its initial lean (the model's ``lean`` role; the robot's q2) raised by ``probe_rad`` (1e-7 rad
by default). The columns are named after the model's lean and heading columns (the robot's:
``gain_q2``, ``gain_q1``; :func:`columns`). bench/atlas_bench.py ``probe``
(bench/results/atlas_probe.csv) measured the gain against the probe's size from 1e-4 to 1e-9
rad: between 1e-7 and 1e-8 it changes by at most 2.7e-6 relative at a stable point, an unstable
one (gain 3.7e3 over 3 s) and a disk below its critical speed; larger probes leave the linear
regime in the unstable case (2.3e-4 from 1e-6 to 1e-7), smaller ones meet the reference's own
error (~1e-11 rad). Their differences over the horizon give the gains, per radian of initial
lean:

- ``gain_q2`` = max_t |dq2(t)| / probe, ``gain_q1`` (heading, rad/rad), ``gain_path`` (m/rad),
  each over the engine's horizon [0, min(T_engine, T_ref)];
- ``ftle_per_s`` = ln(max |dq2| over the last tenth of the horizon / probe) / horizon, the
  finite-time Lyapunov exponent of the lean (about 0 where the motion is stable, the growth rate
  of the fall mode where it is not).

For each engine, ``init_map_err`` is the size of its initial-state mapping error (its
``mapping_roundtrip``: the paper's state to the engine's and back; 0 for the reference engine),
and ``phys_err_q2_max`` = init_map_err * gain_q2 (likewise q1 and path) is what the exact
physics alone makes of it: an engine error far above it is the engine's, one near it is the
physics amplifying the initial difference. ``err_q2_equiv_init`` = err_q2_max / gain_q2 is the
initial lean error that the exact physics would turn into the engine's error: it compares
engines across stable and unstable regions on one scale.
"""

from __future__ import annotations

import importlib
import math

import numpy as np

from .. import engines as eng
from .. import metrics as mx
from ..kane.engine import REFERENCE_SETTINGS
from ..scenarios import Scenario, from_dict

__all__ = ["DEFAULT_PROBE_RAD", "probe", "gains", "mapping_error", "engine_conditioning", "COLUMNS", "columns"]

DEFAULT_PROBE_RAD = 1e-7


def _roles(sc) -> tuple:
    """(lean column, heading column or None, has a path) of the scenario's model."""
    spec = sc.spec
    return spec.role("lean"), spec.role("heading"), bool(spec.role("path"))


def columns(sc) -> tuple:
    """The conditioning columns of a sweep row for the scenario's model."""
    lean, heading, path = _roles(sc)
    parts = [c for c in (lean, heading) if c] + (["path"] if path else [])
    out = ["probe_rad"] + [f"gain_{c}" for c in parts] + ["ftle_per_s", "init_map_err"]
    out += [f"phys_err_{c}_max" for c in parts] + [f"err_{lean}_over_phys"]
    out += [f"err_{c}_equiv_init" for c in (lean, heading) if c]
    return tuple(out)


# the robot's (every stored sweep before the model axis)
COLUMNS = ("probe_rad", "gain_q2", "gain_q1", "gain_path", "ftle_per_s", "init_map_err", "phys_err_q2_max",
           "phys_err_q1_max", "phys_err_path_max", "err_q2_over_phys", "err_q2_equiv_init", "err_q1_equiv_init")


def perturbed(sc: Scenario, probe_rad: float) -> Scenario:
    """The scenario with its initial lean raised by ``probe_rad`` (everything else as is); the
    other way when that would reach the model's stop event on the lean."""
    spec = sc.spec
    lean = spec.role("lean")
    d = sc.to_dict()
    ini = dict(d["initial"])
    ini.pop(lean + "_deg", None)
    x = ini[lean] + probe_rad
    limits = [ev.limit(sc) for ev in spec.events if ev.column == lean]
    if limits and abs(x) >= min(limits):  # at the event already: probe the other way
        x = ini[lean] - probe_rad
    ini[lean] = x
    d["initial"] = ini
    return from_dict(d, source=sc.source or "conditioning")


def probe(sc: Scenario, ref, probe_rad: float = DEFAULT_PROBE_RAD, sample: float = 1e-3,
          max_wall_s: float | None = None) -> dict:
    """The difference series of the probe run against ``ref``: {t, <lean>, <heading>, path, probe_rad}."""
    lean, heading, path = _roles(sc)
    tp = eng.simulate("kane", perturbed(sc, probe_rad), REFERENCE_SETTINGS, sample=sample, max_wall_s=max_wall_s)
    es = mx.error_series(tp, ref)
    out = {"t": es["t"], "probe_rad": float(probe_rad), "lean": lean, "heading": heading}
    for c in (lean, heading):
        if c:
            out[c] = np.abs(es[c])
    if path:
        out["path"] = es["path"]
    return out


def _parts(pr: dict) -> list:
    return [c for c in (pr.get("lean", "q2"), pr.get("heading", "q1")) if c] + (["path"] if "path" in pr else [])


def gains(pr: dict, horizon: float | None = None) -> dict:
    """gain_<lean>, gain_<heading>, gain_path and ftle_per_s over [0, horizon] (default: the
    whole probe); the robot's: gain_q2, gain_q1, gain_path."""
    t = pr["t"]
    lean = pr.get("lean", "q2")
    parts = _parts(pr)
    m = t <= (horizon if horizon is not None else t[-1]) + 1e-12
    if m.sum() < 2:
        return {**{f"gain_{c}": math.nan for c in parts}, "ftle_per_s": math.nan}
    eps = pr["probe_rad"]
    tt = t[m]
    T = float(tt[-1])
    last = tt >= 0.9 * T
    end = float(np.max(pr[lean][m][last]))
    out = {f"gain_{c}": float(np.max(pr[c][m]) / eps) for c in parts}
    out["ftle_per_s"] = float(math.log(max(end, 1e-300) / eps) / T) if T > 0 else math.nan
    return out


def mapping_error(engine: str, sc: Scenario) -> float:
    """The engine's initial-state mapping error (its declared ``mapping_roundtrip``); 0 where the
    engine integrates the paper's coordinates themselves (no mapping)."""
    ref = eng.spec(engine).mapping_roundtrip.get(sc.model)
    if not ref:
        return 0.0
    mod, _, fn = ref.partition(":")
    return float(getattr(importlib.import_module(mod), fn)(sc))


def engine_conditioning(engine: str, sc: Scenario, traj, ref, pr: dict, metrics: dict) -> dict:
    """The conditioning columns of one engine's row (COLUMNS)."""
    horizon = min(float(traj.t[-1]), float(ref.t[-1]))
    g = gains(pr, horizon)
    try:
        d0 = mapping_error(engine, sc)
    except Exception:  # noqa: BLE001 - a mapping that cannot be checked leaves the columns empty
        d0 = math.nan
    out = {"probe_rad": pr["probe_rad"], **g, "init_map_err": d0}
    for c in _parts(pr):
        out[f"phys_err_{c}_max"] = d0 * g[f"gain_{c}"]
    lean, heading = pr.get("lean", "q2"), pr.get("heading", "q1")
    e = metrics.get(f"err_{lean}_max", math.nan)
    phys = out[f"phys_err_{lean}_max"]
    out[f"err_{lean}_over_phys"] = e / phys if phys > 0 else math.nan
    for c in (lean, heading):
        if c:
            gc = g[f"gain_{c}"]
            out[f"err_{c}_equiv_init"] = metrics.get(f"err_{c}_max", math.nan) / gc if gc > 0 else math.nan
    return out

