"""Comparison metrics, defined once (formulas in docs/metrics.md).

All metrics compare an engine's Trajectory with the reference's on the common time grid
t_k in [0, min(T_engine, T_ref)] (both are sampled on the same grid by the harness; an engine
sampled elsewhere is interpolated linearly onto the reference's times).

Errors are computed per state column (``err_<column>_max``, ``_rms``) and named by the model's
roles as well (``err_lean_max``, ``err_heading_max``, ``err_spin_max``, ``err_path_max``,
``ModelSpec.roles``), so that one tolerance file or figure reads any model; the column names
(``err_q2_max`` for the robot's lean) stay as aliases, so earlier files and cases still read.
"""

from __future__ import annotations

import math

import numpy as np

from .trajectory import Trajectory

__all__ = ["align", "trajectory_errors", "invariant_drift", "constraint_quality", "cost",
           "nutation_frequency", "turn_rate", "linearised_nutation", "all_metrics", "error_series",
           "input_power", "work_corrected_invariant", "invariant_names",
           "role_key", "get_metric", "with_aliases"]

# the roles whose errors are named by role (ModelSpec.roles); ``path`` is the ground distance
ERROR_ROLES = ("heading", "lean", "spin", "spin_rate")
GROWTH_ROLES = ("lean", "heading", "path")


def _spec(traj: Trajectory):
    """The trajectory's model (meta["model"]; earlier files: the default model)."""
    from . import models

    return models.get(traj.meta.get("model") or models.DEFAULT)


def invariant_names(traj: Trajectory | None = None) -> dict:
    """What each invariant column is, for labels (the model's ``invariant_names``)."""
    from . import models

    if traj is not None:
        return dict(_spec(traj).invariant_names)
    out = {}
    for m in models.names():
        out.update(models.get(m).invariant_names)
    return out


def role_key(key: str, model: str | None = None) -> str:
    """The column-named metric of a role-named one for a model (``err_lean_max`` -> the robot's
    ``err_q2_max``); other keys unchanged."""
    from . import models

    spec = models.get(model or models.DEFAULT)
    if key.startswith("err_"):
        for role in ERROR_ROLES:
            col = spec.role(role)
            pre = f"err_{role}_"
            if col and key.startswith(pre):
                return f"err_{col}_" + key[len(pre):]
    return key


def get_metric(m: dict, key: str, model: str | None = None, default=math.nan):
    """``m[key]``, or its alias: a role name (``err_lean_max``) found under the model's column
    name (``err_q2_max``, in results stored before the role names) or the other way round."""
    if key in m:
        return m[key]
    alt = role_key(key, model)
    if alt in m:
        return m[alt]
    from . import models

    spec = models.get(model or models.DEFAULT)
    for role in ERROR_ROLES:  # a column name asked of a record that has the role's name
        col = spec.role(role)
        pre = f"err_{col}_" if col else None
        if pre and key.startswith(pre) and f"err_{role}_" + key[len(pre):] in m:
            return m[f"err_{role}_" + key[len(pre):]]
    return default


def with_aliases(m: dict, model: str | None = None) -> dict:
    """``m`` with every error metric under both its role name and its column name
    (``err_lean_max`` and ``err_q2_max`` for the robot), so that records stored either way read alike."""
    from . import models

    spec = models.get(model or models.DEFAULT)
    out = dict(m)
    for role in ERROR_ROLES:
        col = spec.role(role)
        if not col or col == role:
            continue
        for suffix in ("max", "rms", "first_s", "last_s"):
            a, b = f"err_{role}_{suffix}", f"err_{col}_{suffix}"
            if a in out and b not in out:
                out[b] = out[a]
            elif b in out and a not in out:
                out[a] = out[b]
    return out


def _error_columns(spec) -> list:
    """The state columns whose errors are reported: all but the path's and the prescribed ones."""
    path = spec.role("path") or ()
    return [c for c in spec.coordinates if c not in path and c not in spec.prescribed] + list(spec.speeds)


def align(traj: Trajectory, ref: Trajectory):
    """(t, engine columns, reference columns) on the reference's times up to the shorter end."""
    t_end = min(traj.t[-1], ref.t[-1])
    m = ref.t <= t_end + 1e-12
    t = ref.t[m]
    same = traj.t.shape[0] >= t.shape[0] and np.allclose(traj.t[: t.shape[0]], t, rtol=0, atol=1e-9)
    cols = {}
    for c in traj.coordinates + traj.speeds:
        x = traj[c]
        cols[c] = x[: t.shape[0]] if same else np.interp(t, traj.t, x)
    for c, x in traj.extra.items():
        cols[c] = x[: t.shape[0]] if same else np.interp(t, traj.t, x)
    refc = {c: ref[c][m] for c in ref.columns if c != "t"}
    return t, cols, refc


def error_series(traj: Trajectory, ref: Trajectory) -> dict:
    """Errors over time, per state column (the robot: lean, heading, wheel angle in rad, speeds
    in rad/s) and the path distance (m) where the model has a ``path`` role."""
    spec = _spec(ref)
    t, e, r = align(traj, ref)
    out = {"t": t}
    for c in _error_columns(spec):
        out[c] = e[c] - r[c]
    path = spec.role("path")
    if path:
        out["path"] = np.hypot(e[path[0]] - r[path[0]], e[path[1]] - r[path[1]])
    return out


def trajectory_errors(traj: Trajectory, ref: Trajectory) -> dict:
    """max and RMS of |x_e - x_r| for q1, q2, q3, u1..u3 and the path distance; error growth."""
    spec = _spec(ref)
    es = error_series(traj, ref)
    t = es["t"]
    out = {"horizon_s": float(t[-1]) if len(t) else 0.0}
    for c in [k for k in es if k != "t"]:
        a = np.abs(es[c])
        out[f"err_{c}_max"] = float(a.max()) if a.size else math.nan
        out[f"err_{c}_rms"] = float(np.sqrt(np.mean(a * a))) if a.size else math.nan
    # growth: max error in the first and in the last second
    growth = [spec.role(r) if r != "path" else "path" for r in GROWTH_ROLES]
    for c in [g for g in growth if g in es]:
        a = np.abs(es[c])
        if len(t) > 2 and t[-1] >= 2.0:
            out[f"err_{c}_first_s"] = float(a[t <= 1.0].max())
            out[f"err_{c}_last_s"] = float(a[t >= t[-1] - 1.0].max())
    # the same numbers named by role (err_lean_max, ...), for tolerance files that read any model
    for role in ERROR_ROLES + ("path",):
        col = spec.role(role) if role != "path" else ("path" if "path" in es else None)
        if col is None or col == role:
            continue
        for suffix in ("max", "rms", "first_s", "last_s"):
            k = f"err_{col}_{suffix}"
            if k in out:
                out[f"err_{role}_{suffix}"] = out[k]
    return out


def invariant_drift(traj: Trajectory, ref: Trajectory | None = None, invariant: str | None = None) -> dict:
    """Drift of the conserved quantity: the Jacobi integral h (rotor speed held) or T + V (free
    rotor: the run's meta["invariant"], declared by its engine). ``drift_max_rel`` = max |I(t) - I(0)| / |I(0)|,
    ``drift_per_s_rel`` = slope of a least-squares line through (I(t) - I(0)) / |I(0)|; with a
    reference also ``invariant_err_rel`` = max |I_e(t) - I_r(t)| / |I_r(0)|, meaningful when the
    scenario is not conservative (friction, inputs)."""
    if invariant is None:  # the engine declared which invariant its run keeps (engines.simulate)
        invariant = traj.meta.get("invariant") or next(iter(_spec(traj).invariant_names), "jacobi")
    _ensure_invariants(traj)
    if ref is not None:
        _ensure_invariants(ref)
    x = traj[invariant]
    x0 = x[0]
    scale = abs(x0) if x0 != 0 else 1.0
    d = (x - x0) / scale
    out = {"invariant": invariant, "drift_max_rel": float(np.max(np.abs(d)))}
    if len(traj.t) > 2 and traj.t[-1] > 0:
        A = np.column_stack([traj.t, np.ones_like(traj.t)])
        out["drift_per_s_rel"] = float(np.linalg.lstsq(A, d, rcond=None)[0][0])
    if ref is not None:
        t, e, r = align(traj, ref)
        rs = abs(r[invariant][0]) or 1.0
        out["invariant_err_rel"] = float(np.max(np.abs(e[invariant] - r[invariant])) / rs)
    return out


def _ensure_invariants(traj: Trajectory) -> None:
    """A trajectory built by hand (Trajectory.from_numpy) lacks the invariant columns the
    engines' runs carry: computed here from its state with the model's formula, when it carries
    its scenario; KeyError naming what is missing otherwise."""
    spec = _spec(traj)
    need = [k for k in spec.invariant_names if k not in traj.extra]
    if not need or spec.invariants is None:
        return
    sc = _scenario_of(traj)
    if sc is None:
        raise KeyError(f"no column {need[0]!r}: the trajectory carries neither its invariants nor its scenario "
                       "(give scenario= to Trajectory.from_numpy)")
    for k, v in spec.invariants(sc, traj.t, traj.q, traj.u, None).items():
        traj.extra.setdefault(k, np.asarray(v, dtype=float))


def _scenario_of(traj: Trajectory):
    from .scenarios.scenario import from_dict

    sc = traj.meta.get("scenario")
    return from_dict(sc) if isinstance(sc, dict) else None


def input_power(traj: Trajectory, scenario=None) -> dict:
    """The power (W) that the inputs and friction feed into the run's invariant, per sample,
    computed from the trajectory alone by the model (``ModelSpec.input_power``; the robot's
    formulas: docs/metrics.md): ``{"t", "loads", "tilt", "total"}``."""
    scenario = scenario if scenario is not None else _scenario_of(traj)
    if scenario is None:
        raise ValueError("trajectory: no scenario in its meta, the input power cannot be computed")
    fn = scenario.spec.input_power
    if fn is None:
        raise ValueError(f"model {scenario.model!r} declares no input power")
    return fn(traj, scenario)


def _cumulative_integral(t, y):
    """int_0^t y dt at the samples: a cubic spline's antiderivative (O(dt^4); the trapezoid's
    O(dt^2) would leave ~1e-8 of the 19 Hz nutation's power in a 1 ms record)."""
    if len(t) < 4:
        return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])
    from scipy.interpolate import CubicSpline

    return CubicSpline(t, y).antiderivative()(t)


def work_corrected_invariant(traj: Trajectory, scenario=None) -> dict:
    """The invariant's error after subtracting the work W(t) = int_0^t P dt of the inputs and
    friction (``input_power``): ``work_corrected_drift_max_rel`` = max |I(t) - I(0) - W(t)| / |I(0)|,
    zero for an exact solution whatever the scenario; ``input_work_max_rel`` = max |W(t)| / |I(0)|,
    how far the invariant is moved on purpose (0 for a conservative run, where the two drifts agree).
    The series (``t``, ``corrected``: (I - I(0) - W) / |I(0)|, ``work``: W / |I(0)|) come with it."""
    invariant = traj.meta.get("invariant", "jacobi")
    x = traj[invariant]
    scale = abs(x[0]) or 1.0
    P = input_power(traj, scenario)
    if not np.all(np.isfinite(P["total"])):
        nan = np.full(len(traj.t), math.nan)
        return {"invariant": invariant, "work_corrected_drift_max_rel": math.nan, "input_work_max_rel": math.nan,
                "t": traj.t, "corrected": nan, "work": nan}
    W = _cumulative_integral(traj.t, P["total"])
    corr = (x - x[0] - W) / scale
    return {"invariant": invariant, "work_corrected_drift_max_rel": float(np.max(np.abs(corr))),
            "input_work_max_rel": float(np.max(np.abs(W)) / scale),
            "t": traj.t, "corrected": corr, "work": W / scale}


def constraint_quality(traj: Trajectory) -> dict:
    """Slip speed of the contact point (m/s), penetration / height error of the centre (m), and
    the engine's constraint residual, where the engine reports them."""
    out = {}
    if "slip" in traj.extra:
        s = np.abs(traj["slip"])
        out["slip_max"] = float(s.max())
        out["slip_rms"] = float(np.sqrt(np.mean(s * s)))
    if "penetration" in traj.extra:
        p = traj["penetration"]
        out["penetration_max"] = float(np.max(np.abs(p)))
        out["penetration_mean"] = float(np.mean(p))
    if "constraint_residual" in traj.extra:
        out["residual_max"] = float(np.max(np.abs(traj["constraint_residual"])))
    return out


def cost(run_walls: list[float], simulated_s: float, setup_walls: list[float] | None = None) -> dict:
    """Wall time per simulated second (median and min of repeats) and the real-time factor."""
    w = np.asarray(run_walls, dtype=float)
    out = {"repeats": int(w.size)}
    if simulated_s > 0 and w.size:
        out["wall_per_sim_s_median"] = float(np.median(w) / simulated_s)
        out["wall_per_sim_s_min"] = float(np.min(w) / simulated_s)
        out["realtime_factor"] = float(simulated_s / np.median(w))
    if setup_walls:
        out["setup_s_median"] = float(np.median(setup_walls))
    return out


def nutation_frequency(t: np.ndarray, q2: np.ndarray, f_min: float = 1.0) -> float:
    """Dominant frequency (Hz) above ``f_min`` of the detrended lean: the peak of a Hann-windowed,
    8x zero-padded FFT, refined by parabolic interpolation. NaN when the oscillation is below
    1e-9 rad, or when the record holds fewer than 3 periods of the peak."""
    t = np.asarray(t, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    if t.size < 64:
        return math.nan
    dt = np.median(np.diff(t))
    tu = np.arange(t[0], t[-1], dt)
    x = np.interp(tu, t, q2)
    x = x - np.polyval(np.polyfit(tu, x, 1), tu)
    if np.max(np.abs(x)) < 1e-9:
        return math.nan
    n = 8 * x.size
    X = np.abs(np.fft.rfft(x * np.hanning(x.size), n))
    f = np.fft.rfftfreq(n, dt)
    X[f < f_min] = 0.0
    k = int(np.argmax(X))
    shift = 0.0
    if 0 < k < X.size - 1:
        a, b, c = np.log(X[k - 1] + 1e-300), np.log(X[k] + 1e-300), np.log(X[k + 1] + 1e-300)
        den = a - 2 * b + c
        shift = 0.5 * (a - c) / den if den != 0 else 0.0
    fr = float((k + shift) * (f[1] - f[0]))
    return fr if fr * (tu[-1] - tu[0]) >= 3.0 else math.nan


def turn_rate(t: np.ndarray, q1: np.ndarray) -> float:
    """Mean heading rate (rad/s): slope of a least-squares line through q1(t)."""
    if len(t) < 2:
        return math.nan
    return float(np.polyfit(t, q1, 1)[0])


def linearised_nutation(scenario) -> float:
    """Nutation frequency (Hz) of the model linearised about its steady motion at the scenario's
    initial state (``ModelSpec.linearised_frequency``; NaN where the model declares none)."""
    fn = scenario.spec.linearised_frequency
    return float(fn(scenario)) if fn is not None else math.nan


def all_metrics(traj: Trajectory, ref: Trajectory, run_walls: list[float] | None = None,
                setup_walls: list[float] | None = None) -> dict:
    """Everything the comparison table shows, for one engine run against the reference."""
    m = {}
    m.update(trajectory_errors(traj, ref))
    m.update(invariant_drift(traj, ref))
    try:
        wc = work_corrected_invariant(traj)
        m["work_corrected_drift_max_rel"] = wc["work_corrected_drift_max_rel"]
        m["input_work_max_rel"] = wc["input_work_max_rel"]
    except (ValueError, KeyError):  # a stored trajectory without its scenario
        pass
    m.update(constraint_quality(traj))
    sim = float(traj.t[-1])
    walls = run_walls if run_walls is not None else [traj.meta.get("timing", {}).get("run_s", math.nan)]
    m.update(cost(walls, sim, setup_walls))
    spec = _spec(ref)
    lean, heading = spec.role("lean"), spec.role("heading")
    keep = ref.t <= sim + 1e-12
    if lean:
        fmin = spec.lean_frequency_min_hz
        m["nutation_hz"] = nutation_frequency(traj.t, traj[lean], fmin)
        m["nutation_hz_ref"] = nutation_frequency(ref.t[keep], ref[lean][keep], fmin)
    if heading:
        m["turn_rate"] = turn_rate(traj.t, traj[heading])
        m["turn_rate_ref"] = turn_rate(ref.t[keep], ref[heading][keep])
    m["stop"] = traj.stop.reason
    m["stop_t"] = traj.stop.t
    # when the reference stops at an event (a fall), how far off the engine's stop time is
    same = traj.stop.reason == ref.stop.reason
    m["stop_t_err"] = abs(traj.stop.t - ref.stop.t) if same else math.inf
    return m
