"""``gyrowheel modes``: the reference linearised about a steady motion, swept over one scenario
key, and each engine's modes measured from small-perturbation runs about the same motion.

Reference (exact): :func:`gyrowheel.models.gyrover.linear.linearise` (the symbolic Jacobian) at the
operating point ``upright`` (q2 = 0, u1 = u2 = 0 at the scenario's u3 and tilt) or ``steady``
(the steady turn at the scenario's lean, as ``u2 = "steady"``); the eight eigenvalues, each
named (four ignorable zero modes, two steady-family zero modes, the nutation or fall pair);
stability boundaries where lambda^2 of the pair (``model.linear.pair_square``) changes sign,
located by Brent's method to 1e-12 relative in the swept value.

Engines (measured): the steady motion perturbed along the pair's own eigenvector (so that the
run does not drift onto a neighbouring steady motion, which would shift the frequency at first
order in the amplitude), run by ``engines.simulate``, and the pair fitted by the matrix pencil
method (:mod:`.spectra`) on q2, u1, u2, u3 together; each point at two amplitudes, the second
half the first, to show the result does not depend on it.

A model whose modes hook has ``measure`` (the bicycle: its monodromy, models/whipple/modes.py)
measures every engine its own way; each engine's eigenvalues are then compared mode by mode and its
stability boundaries located on its own measured branches (:func:`branch_summary`).

Output (:func:`write_modes`): modes.csv (tidy: engine, the swept key, amplitude, mode, kind,
re, im), modes.json (boundaries, per-engine summaries, provenance), modes.png.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from pathlib import Path

import numpy as np

from ..models.gyrover.linear import pair_square, reduced
from ..output import OutputDir, write_file
from ..provenance import provenance
from ..scenarios import Scenario, from_dict
from .drawing import plain
from .spectra import fit_pair

__all__ = ["parse_sweep", "scenario_at", "reference_at", "reference_rows", "reference_boundaries",
           "perturbed_scenario", "engine_task", "engine_tasks", "run_tasks", "engine_summary", "branch_summary",
           "refine_task", "refine_tasks",
           "run_modes", "write_modes", "modes_plot", "ABOUT"]

ABOUT = ("upright", "steady")
DEFAULT_AMPLITUDE_DEG = 0.2  # lean amplitude of the perturbation; the second run uses half
MAX_SWEEP_VALUES = 10_001  # swept values at most (each is an exact linearisation; 101 draw Meijaard's fig. 3)
CSV_FIELDS = ("engine", "amplitude_deg", "mode", "kind", "re", "im", "duration", "weight", "status")


# ---------------------------------------------------------------- the sweep and its scenarios

def parse_sweep(text: str) -> tuple[str, np.ndarray]:
    """``KEY=START:STOP:NUM`` (NUM values, both ends included) or ``KEY=V1,V2,...``."""
    if "=" not in text:
        raise ValueError(f"--sweep: expected KEY=START:STOP:NUM or KEY=V1,V2,..., got {text!r}")
    key, spec = (s.strip() for s in text.split("=", 1))
    if key.count(".") != 1 or key.split(".")[0] not in ("initial", "params"):
        raise ValueError(f"--sweep: the key must be initial.NAME or params.NAME (a numeric scenario key), got {key!r}")
    try:
        if ":" in spec:
            a, b, n = spec.split(":")
            n_i = int(n)
            if n_i < 1:
                raise ValueError
            if n_i > MAX_SWEEP_VALUES:  # refused before anything is allocated
                raise OverflowError
            values = np.linspace(float(a), float(b), n_i)
        else:
            values = np.array([float(v) for v in spec.split(",") if v.strip()])
    except OverflowError:
        raise ValueError(f"--sweep {key}: at most {MAX_SWEEP_VALUES} values, got {spec.split(':')[-1]}") from None
    except ValueError:
        raise ValueError(f"--sweep {key}: expected START:STOP:NUM (NUM >= 1) or a comma list of numbers, got {spec!r}") from None
    if len(values) == 0 or not np.all(np.isfinite(values)):
        raise ValueError(f"--sweep {key}: no finite values in {spec!r}")
    return key, values


def scenario_at(sc: Scenario, key: str, value: float) -> Scenario:
    """The scenario with ``key`` (``initial.NAME``, ``initial.qN_deg`` or ``params.NAME``) set
    to ``value``; validated like a file (ScenarioError names the key)."""
    d = sc.to_dict()
    table, name = key.split(".", 1)
    d[table] = dict(d[table])
    if table == "initial" and name.endswith("_deg"):
        d[table].pop(name[:-4], None)
    d[table][name] = float(value)
    if sc.steady_u2 and table == "initial":
        d[table]["u2"] = 0.0  # re-solved by the operating point
    return from_dict(d, source=sc.source or "sweep")


def _hook(sc: Scenario):
    """The scenario's model's modes module (ModelSpec.modes); ValueError when it has none."""
    import importlib

    name = sc.spec.modes
    if not name:
        raise ValueError(f"model {sc.model!r} declares no modes (ModelSpec.modes)")
    return importlib.import_module(name)


def reference_at(sc: Scenario, about: str):
    """(x0, A, B, modes) of the reference about the operating point (x0 None where none exists),
    from the model's modes hook."""
    return _hook(sc).reference_at(sc, about)


def reference_rows(sc: Scenario, about: str, key: str, values) -> list[dict]:
    """One row per eigenvalue per swept value (engine ``reference``)."""
    rows = []
    for v in values:
        _, _, _, modes = reference_at(scenario_at(sc, key, v), about)
        if not modes:
            rows.append({"engine": "reference", key: float(v), "amplitude_deg": "", "mode": "", "kind": "",
                         "re": math.nan, "im": math.nan, "status": "no steady motion"})
        for m in modes:
            rows.append({"engine": "reference", key: float(v), "amplitude_deg": "", "mode": m.name, "kind": m.kind,
                         "re": m.eig.real, "im": m.eig.imag, "status": "exact"})
    return rows


def reference_boundaries(sc: Scenario, about: str, key: str, values, xtol: float = 1e-12) -> list[dict]:
    """The model's stability boundaries along the swept key (its modes hook: for the robot where
    lambda^2 of the pair changes sign, by Brent's method to ``xtol``; for the bicycle the weave,
    capsize and bifurcation speeds)."""
    return _hook(sc).boundaries(sc, about, key, values, lambda v: scenario_at(sc, key, v))


# ---------------------------------------------------------------- engine runs

def _pair_vector(A: np.ndarray) -> tuple[np.ndarray, complex]:
    """The reduced (q2, u1, u2, u3) eigenvector of the pair (normalised to q2 = 1) and its
    eigenvalue: the unstable one for a real pair, +i omega for a nutation pair."""
    Ar = reduced(A)
    s = pair_square(A)
    c1 = float(np.trace(Ar))
    lam = 0.5 * c1 + (math.sqrt(s) if s >= 0 else 1j * math.sqrt(-s))
    _, _, Vh = np.linalg.svd(Ar - lam * np.eye(4))
    v = Vh[-1].conj()
    if abs(v[0]) < 1e-300:
        raise ValueError("the pair's eigenvector has no lean component")
    return v / v[0], complex(lam)


def perturbed_scenario(sc: Scenario, about: str, amplitude_deg: float, duration: float) -> Scenario | None:
    """The steady motion, perturbed by ``amplitude_deg`` of lean along the real part of the
    pair's eigenvector (u1, u2, u3 follow it); None where no steady motion exists."""
    x0, A, _, _ = reference_at(sc, about)
    if x0 is None:
        return None
    v, _ = _pair_vector(A)
    d = math.radians(amplitude_deg)
    dx = (d * v).real  # q2, u1, u2, u3
    dd = sc.to_dict()
    ini = dict(dd["initial"])
    ini.pop("q2_deg", None)
    ini.update(q2=float(x0[1] + dx[0]), u1=float(dx[1]), u2=float(x0[6] + dx[2]), u3=float(x0[7] + dx[3]))
    dd["initial"] = ini
    dd["duration"] = float(duration)
    dd["friction"] = {"model": "none"}
    dd["inputs"] = {"T1eq": 0.0, "T2": 0.0}
    return from_dict(dd, source=sc.source or "modes")


def _duration(lam: complex, t_min: float = 1.0, t_max: float = 4.0, periods: float = 12.0, growth: float = 10.0) -> float:
    """Enough simulated time to see the pair: a number of periods, or an amplitude growth."""
    if abs(lam.imag) > 0:
        return float(min(t_max, max(t_min, periods * 2 * math.pi / abs(lam.imag))))
    if lam.real > 0:
        return float(min(t_max, max(0.2, math.log(growth) / lam.real)))
    return t_max


def engine_task(task: dict) -> list[dict]:
    """One engine run at one swept value and amplitude, and its fitted pair (two rows, or one
    row with a status where the run or the fit failed). Top-level and picklable (Dask)."""
    from .. import engines

    sc = from_dict(task["scenario"], source="modes")
    key, v = task["key"], task["value"]
    base = {"engine": task["engine"], key: v, "amplitude_deg": task["amplitude_deg"]}
    if hasattr(_hook(sc), "measure"):
        return _measured_task(task, sc, base)
    x0, A, _, _ = reference_at(sc, task["about"])
    if x0 is None:
        return [dict(base, mode="", kind="", re=math.nan, im=math.nan, duration=0.0, weight=math.nan,
                     status="no steady motion")]
    _, lam_ref = _pair_vector(A)
    sample = task.get("sample", 1e-3)
    dur = task.get("duration") or _duration(lam_ref)
    dur = math.ceil(dur / sample - 1e-9) * sample  # a whole number of samples
    ps = perturbed_scenario(sc, task["about"], task["amplitude_deg"], dur)
    t0 = time.perf_counter()
    try:
        tr = engines.simulate(task["engine"], ps, task.get("settings") or None, sample=sample)
    except Exception as e:  # an engine failure is a result here, not a crash of the sweep
        return [dict(base, mode="", kind="", re=math.nan, im=math.nan, duration=dur, weight=math.nan,
                     status=f"run failed: {type(e).__name__}: {e}".replace("\n", " ")[:300])]
    wall = time.perf_counter() - t0
    t = tr.t
    Y = np.vstack([tr["q2"], tr["u1"], tr["u2"], tr["u3"]])
    # the linear regime only: stop where the lean has moved 30 amplitudes from the steady lean
    dev = np.abs(tr["q2"] - x0[1])
    lim = 30 * math.radians(task["amplitude_deg"])
    n = int(np.argmax(dev > lim)) if np.any(dev > lim) else len(t)
    if n < 40:
        return [dict(base, mode="", kind="", re=math.nan, im=math.nan, duration=float(t[-1]) if len(t) else 0.0,
                     weight=math.nan, status=f"too short to fit ({n} samples; stop: {tr.stop.reason})")]
    try:
        fit = fit_pair(t[:n], Y[:, :n])
    except (ValueError, np.linalg.LinAlgError) as e:
        return [dict(base, mode="", kind="", re=math.nan, im=math.nan, duration=float(t[n - 1]), weight=math.nan,
                     status=f"fit failed: {e}")]
    names = ("nutation+", "nutation-") if fit.oscillatory else ("fall", "recovery")
    kind = "oscillatory" if fit.oscillatory else "real"
    return [dict(base, mode=nm, kind=kind, re=lam.real, im=lam.imag, duration=float(t[n - 1]), weight=fit.weight,
                 status="fitted", wall_s=wall) for nm, lam in zip(names, fit.lam)]


def _measured_task(task: dict, sc: Scenario, base: dict) -> list[dict]:
    """An engine's modes by the model's own measurement (its hook's ``measure``: the bicycle's
    monodromy), one row per named mode, or one row with the status where it failed."""
    from .. import engines

    sample = task.get("sample", 1e-3)
    t0 = time.perf_counter()
    try:
        m = _hook(sc).measure(sc, task["about"], math.radians(task["amplitude_deg"]),
                              lambda d: engines.simulate(task["engine"], from_dict(d, source="modes"),
                                                         task.get("settings") or None, sample=sample))
    except Exception as e:  # an engine failure is a result here, not a crash of the sweep
        return [dict(base, mode="", kind="", re=math.nan, im=math.nan, duration=0.0, weight=math.nan,
                     status=f"run failed: {type(e).__name__}: {e}".replace("\n", " ")[:300])]
    wall = time.perf_counter() - t0
    if m["status"] != "fitted":
        return [dict(base, mode="", kind="", re=math.nan, im=math.nan, duration=m["duration"], weight=math.nan,
                     status=m["status"])]
    return [dict(base, mode=md.name, kind=md.kind, re=md.eig.real, im=md.eig.imag, duration=m["duration"],
                 weight=math.nan, status="fitted", wall_s=wall) for md in m["modes"]]


def engine_tasks(sc: Scenario, about: str, key: str, values, engines_: list[str], amplitude_deg: float,
                 settings: dict | None = None, sample: float = 1e-3) -> list[dict]:
    """The runs: every engine x swept value x (amplitude, amplitude / 2)."""
    tasks = []
    for e in engines_:
        for v in values:
            sv = scenario_at(sc, key, v)
            for a in (amplitude_deg, amplitude_deg / 2):
                tasks.append({"engine": e, "scenario": sv.to_dict(), "about": about, "key": key, "value": float(v),
                              "amplitude_deg": float(a), "settings": (settings or {}).get(e, {}), "sample": sample,
                              "id": f"{e}|{key}={float(v)!r}|{float(a)!r}"})
    return tasks


def run_tasks(fn, tasks: list[dict], *, out_csv=None, key: str = "id", quiet: bool = True, scheduler=None,
              workers=None) -> list[dict]:
    """The one place that runs many tasks: ``gyrowheel.harness.cluster.run_tasks`` (Dask,
    resumable rows in ``out_csv``; ``workers=0`` runs them in this process)."""
    from .cluster import run_tasks as cluster_run

    return cluster_run(fn, tasks, out_csv=out_csv, key=key, scheduler=scheduler, workers=workers, quiet=quiet,
                       label="modes runs")


# ---------------------------------------------------------------- summaries

def _interp_zero(xs, ys) -> list[float]:
    """Zeros of sampled (x, y) between sign changes: the root of a quadratic through the four
    finite points around each change (two on each side; linear with fewer)."""
    pts = [(float(x), float(y)) for x, y in zip(xs, ys) if np.isfinite(y)]
    out = []
    for i in range(len(pts) - 1):
        (x0, y0), (x1, y1) = pts[i], pts[i + 1]
        if y0 == 0.0:
            out.append(x0)
            continue
        if y1 == 0.0 or np.sign(y0) == np.sign(y1):
            continue
        lin = x0 - y0 * (x1 - x0) / (y1 - y0)
        near = pts[max(0, i - 1):i + 3]
        root = lin
        if len(near) >= 3:
            c = np.polyfit([q[0] for q in near], [q[1] for q in near], 2)
            r = [z.real for z in np.roots(c) if abs(z.imag) < 1e-12 * (1 + abs(z.real)) and x0 <= z.real <= x1]
            if r:
                root = min(r, key=lambda z: abs(z - lin))
        out.append(float(root))
    return out


def engine_summary(rows: list[dict], ref_rows: list[dict], key: str, boundaries: list[dict]) -> dict:
    """Per engine: the nutation frequency error against the reference where both are
    oscillatory, the growth rate the reference does not have, the amplitude dependence, and
    the boundaries from the fitted pair's lambda^2 (interpolated between swept values)."""
    ref = {}
    for r in ref_rows:
        if r["mode"] in ("nutation+", "fall"):
            ref[r[key]] = complex(r["re"], r["im"])
    out = {}
    for e in sorted({r["engine"] for r in rows}):
        er = [r for r in rows if r["engine"] == e and r.get("status") == "fitted" and r["mode"] in ("nutation+", "fall")]
        amps = sorted({r["amplitude_deg"] for r in er}, reverse=True)
        by = {(r[key], r["amplitude_deg"]): complex(r["re"], r["im"]) for r in er}
        pts = []
        for v in sorted(ref):
            lr = ref[v]
            row = {"value": v, "ref_re": lr.real, "ref_im": lr.imag}
            for i, a in enumerate(amps[:2]):
                le = by.get((v, a))
                row[f"re_{i}"] = le.real if le is not None else math.nan
                row[f"im_{i}"] = le.imag if le is not None else math.nan
            pts.append(row)
        freq_err, growth, amp_dep = [], [], []
        for p in pts:
            if p["ref_im"] > 0 and p.get("im_0", 0) and np.isfinite(p.get("im_0", math.nan)) and p["im_0"] > 0:
                freq_err.append((p["value"], p["im_0"] / p["ref_im"] - 1.0))
                growth.append((p["value"], p["re_0"]))
                if np.isfinite(p.get("im_1", math.nan)) and p["im_1"] > 0:
                    amp_dep.append((p["value"], p["im_1"] / p["im_0"] - 1.0, p["re_1"] - p["re_0"]))
        # the engine's lambda^2 of the pair: -omega^2 (oscillatory) or lambda^2 (real)
        s_eng = []
        for p in pts:
            re0, im0 = p.get("re_0", math.nan), p.get("im_0", math.nan)
            s_eng.append(-(im0 ** 2) if (np.isfinite(im0) and im0 > 0) else (re0 ** 2 if np.isfinite(re0) else math.nan))
        grid = [p["value"] for p in pts if np.isfinite(s_eng[pts.index(p)])]
        eb = _interp_zero([p["value"] for p in pts], s_eng)
        # the same interpolation applied to the exact reference on the same grid: what the
        # grid alone costs (the engine's own error is the difference)
        s_ref = [(p["ref_re"] ** 2 if p["ref_im"] == 0 else -(p["ref_im"] ** 2)) for p in pts if p["value"] in grid]
        rb = _interp_zero(grid, s_ref)
        pairs = []
        for b in boundaries:
            near = min(eb, key=lambda x: abs(x - b["value"])) if eb else math.nan
            rnear = min(rb, key=lambda x: abs(x - b["value"])) if rb else math.nan
            pairs.append({"reference": b["value"], "engine": near,
                          "rel_error": (near / b["value"] - 1.0) if b["value"] != 0 and np.isfinite(near) else math.nan,
                          "abs_error": near - b["value"] if np.isfinite(near) else math.nan,
                          "reference_interpolated": rnear,
                          "interpolation_rel_error": (rnear / b["value"] - 1.0) if b["value"] != 0 and np.isfinite(rnear)
                          else math.nan})
        fe = [abs(x) for _, x in freq_err]
        out[e] = {
            "amplitudes_deg": amps,
            "n_points": len(pts),
            "n_oscillatory_compared": len(freq_err),
            "freq_rel_error_max": max(fe) if fe else math.nan,
            "freq_rel_error_at_max": freq_err[int(np.argmax(fe))][0] if fe else math.nan,
            "freq_rel_error": [{"value": v, "rel_error": x} for v, x in freq_err],
            "growth_rate_per_s": [{"value": v, "sigma": s} for v, s in growth],
            "growth_rate_max_abs": max((abs(s) for _, s in growth), default=math.nan),
            "amplitude_dependence": [{"value": v, "freq_rel_change": df, "sigma_change": ds} for v, df, ds in amp_dep],
            "amplitude_freq_change_max": max((abs(df) for _, df, _ in amp_dep), default=math.nan),
            "boundaries_interpolated": eb,
            "boundaries": pairs,
        }
    return out


REFINE_XTOL = 1e-7  # m/s (the swept key's unit): Brent's tolerance on an engine's boundary


def refine_task(task: dict) -> list[dict]:
    """One engine's stability boundary, refined by Brent's method on the real part of its own
    measured mode (the hook's ``measure`` at each trial value) inside the grid's bracket
    [lo, hi]. Top-level and picklable (Dask)."""
    from scipy.optimize import brentq

    from .. import engines

    sc = from_dict(task["scenario"], source="modes")
    hook, key, nm = _hook(sc), task["key"], task["mode"]
    n = [0]

    def f(v):
        n[0] += 1
        m = hook.measure(scenario_at(sc, key, v), task["about"], math.radians(task["amplitude_deg"]),
                         lambda d: engines.simulate(task["engine"], from_dict(d, source="modes"),
                                                    task.get("settings") or None, sample=task.get("sample", 1e-3)))
        vals = [md.eig.real for md in m["modes"] if md.name == nm]
        if not vals:
            raise ValueError(f"no {nm} mode at {key} = {v:.9g} ({m['status']})")
        return vals[0]

    base = {"engine": task["engine"], "name": task["name"], "mode": nm, "lo": task["lo"], "hi": task["hi"]}
    t0 = time.perf_counter()
    try:
        x = brentq(f, task["lo"], task["hi"], xtol=task.get("xtol", REFINE_XTOL), rtol=4 * np.finfo(float).eps)
    except Exception as e:  # a failed run or no sign change: a result, not a crash
        return [dict(base, value=math.nan, evaluations=n[0], status=f"not refined: {type(e).__name__}: {e}"[:300])]
    return [dict(base, value=float(x), evaluations=n[0], status="refined", wall_s=time.perf_counter() - t0)]


def refine_tasks(sc: Scenario, about: str, key: str, rows: list[dict], boundaries: list[dict], boundary_modes: dict,
                 amplitude_deg: float, settings: dict | None = None, sample: float = 1e-3) -> list[dict]:
    """A refinement per engine and reference boundary whose mode changes sign between two
    neighbouring swept values of that engine's own measurements (first amplitude)."""
    tasks = []
    for e in sorted({r["engine"] for r in rows}):
        for b in boundaries:
            nm = boundary_modes.get(b.get("name"))
            pts = sorted((r[key], r["re"]) for r in rows if r["engine"] == e and r.get("status") == "fitted"
                         and r["mode"] == nm and r["amplitude_deg"] == amplitude_deg and np.isfinite(r["re"]))
            cands = [(a, c) for (a, ya), (c, yc) in zip(pts, pts[1:]) if ya != 0 and np.sign(ya) != np.sign(yc)]
            if not cands:
                continue
            lo, hi = min(cands, key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - b["value"]))
            tasks.append({"engine": e, "scenario": sc.to_dict(), "about": about, "key": key, "name": b["name"],
                          "mode": nm, "lo": float(lo), "hi": float(hi), "amplitude_deg": float(amplitude_deg),
                          "settings": (settings or {}).get(e, {}), "sample": sample,
                          "id": f"{e}|{b['name']}|{lo!r}:{hi!r}"})
    return tasks


def branch_summary(rows: list[dict], ref_rows: list[dict], key: str, boundaries: list[dict],
                   boundary_modes: dict) -> dict:
    """Per engine, for a model whose every mode is measured (the bicycle): each named mode's
    largest eigenvalue error against the reference (1/s, at the first amplitude), the change
    when the amplitude is halved, and each reference boundary located on the engine's own
    measured branch: the zero of the real part of ``boundary_modes[name]`` between swept values
    (``_interp_zero``), beside the same interpolation of the exact reference on the same grid
    (what the grid alone costs)."""
    ref = {(r[key], r["mode"]): complex(r["re"], r["im"]) for r in ref_rows if r["mode"]}
    out = {}
    for e in sorted({r["engine"] for r in rows}):
        er = [r for r in rows if r["engine"] == e and r.get("status") == "fitted"]
        amps = sorted({r["amplitude_deg"] for r in er}, reverse=True)
        by = {(r[key], r["amplitude_deg"], r["mode"]): complex(r["re"], r["im"]) for r in er}
        errs: dict = {}
        amp_dep = []
        for (v, a, nm), lam in by.items():
            if a != amps[0] or (v, nm) not in ref:
                continue
            errs.setdefault(nm, []).append((v, abs(lam - ref[(v, nm)])))
            if len(amps) > 1 and (v, amps[1], nm) in by:
                amp_dep.append(abs(by[(v, amps[1], nm)] - lam))
        pairs = []
        for b in boundaries:
            nm = boundary_modes.get(b.get("name"))
            if nm is None:
                continue
            grid = sorted({v for (v, a, m) in by if a == (amps[0] if amps else None) and m == nm})
            eng = [by[(v, amps[0], nm)].real for v in grid]
            rgrid = [v for v in grid if (v, nm) in ref]
            zs = _interp_zero(grid, eng)
            rz = _interp_zero(rgrid, [ref[(v, nm)].real for v in rgrid])
            near = min(zs, key=lambda x: abs(x - b["value"])) if zs else math.nan
            rnear = min(rz, key=lambda x: abs(x - b["value"])) if rz else math.nan
            pairs.append({"name": b["name"], "mode": nm, "reference": b["value"], "engine": near,
                          "abs_error": near - b["value"] if np.isfinite(near) else math.nan,
                          "rel_error": (near / b["value"] - 1.0) if b["value"] and np.isfinite(near) else math.nan,
                          "reference_interpolated": rnear,
                          "interpolation_abs_error": rnear - b["value"] if np.isfinite(rnear) else math.nan})
        worst = {nm: max(x for _, x in xs) for nm, xs in errs.items()}
        out[e] = {
            "amplitudes_deg": amps,
            "n_points": len({v for (v, a, m) in by if amps and a == amps[0]}),
            "eig_abs_error_max": worst,
            "eig_abs_error": {nm: [{"value": v, "abs_error": x} for v, x in xs] for nm, xs in errs.items()},
            "amplitude_eig_change_max": max(amp_dep, default=math.nan),
            "boundaries": pairs,
        }
    return out


# ---------------------------------------------------------------- the command

def run_modes(sc: Scenario, about: str, key: str, values, engines_: list[str] | None = None,
              amplitude_deg: float | None = None, settings: dict | None = None,
              out_csv=None, quiet: bool = True, engine_values=None, scheduler=None, workers=None,
              refine: bool = True) -> dict:
    """Everything ``gyrowheel modes`` writes, as a dict (rows, boundaries, summaries). The
    engines run at ``engine_values`` (default: the same values as the reference). ``refine``:
    where the model measures its engines' modes itself (the bicycle), each engine's boundaries
    are then refined by Brent's method on its own measurements (:func:`refine_task`, to
    REFINE_XTOL)."""
    if amplitude_deg is None:  # the model's own default (the bicycle's monodromy wants a smaller one)
        amplitude_deg = getattr(_hook(sc), "DEFAULT_AMPLITUDE_DEG", DEFAULT_AMPLITUDE_DEG)
    about_ok = getattr(_hook(sc), "ABOUT", ABOUT)
    if about not in about_ok:
        raise ValueError(f"--about: the operating points of model {sc.model!r} are {', '.join(about_ok)}; got {about!r}")
    if engines_ and sc.model != "gyrover" and not hasattr(_hook(sc), "measure"):
        raise ValueError(f"--engines: model {sc.model!r} declares no way to measure an engine's modes (its modes "
                         f"hook has no measure()); it gets the reference's eigenvalues and boundaries (leave out --engines)")
    values = [float(v) for v in values]
    if engine_values is not None and engines_:
        values = sorted(set(values) | {float(v) for v in engine_values})
    scenario_at(sc, key, values[0])  # validate the key now (ScenarioError names it)
    t0 = time.perf_counter()
    ref_rows = reference_rows(sc, about, key, values)
    bounds = reference_boundaries(sc, about, key, values)
    t_ref = time.perf_counter() - t0
    eng_rows = []
    if engines_:
        ev = [float(v) for v in (engine_values if engine_values is not None else values)]
        tasks = engine_tasks(sc, about, key, ev, engines_, amplitude_deg, settings)
        eng_rows = run_tasks(engine_task, tasks, out_csv=out_csv, quiet=quiet, scheduler=scheduler, workers=workers)
    if not eng_rows:
        summary = {}
    elif hasattr(_hook(sc), "measure"):
        bmodes = _hook(sc).BOUNDARY_MODES
        summary = branch_summary(eng_rows, ref_rows, key, bounds, bmodes)
        if refine:  # each engine's boundaries by root finding on its own measured real parts
            rt = refine_tasks(sc, about, key, eng_rows, bounds, bmodes, amplitude_deg, settings)
            refined = run_tasks(refine_task, rt, quiet=quiet, scheduler=scheduler, workers=workers) if rt else []
            for r in refined:
                for b in summary.get(r["engine"], {}).get("boundaries", []):
                    if b["name"] == r["name"]:
                        b.update(refined=r["value"], refined_abs_error=r["value"] - b["reference"],
                                 refine_evaluations=r["evaluations"], refine_status=r["status"])
    else:
        summary = engine_summary(eng_rows, ref_rows, key, bounds)
    return {"scenario": sc.to_dict(), "about": about, "key": key, "values": values, "reference_rows": ref_rows,
            "engine_rows": eng_rows, "boundaries": bounds, "engines": summary, "amplitude_deg": amplitude_deg,
            "reference_wall_s": t_ref}


def _json_safe(x):
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _packages(names) -> tuple:
    from .. import engines

    out = []
    for n in names:
        try:
            out += [d for d, _ in engines.spec(n).packages]
        except (ValueError, ImportError):
            pass
    return tuple(dict.fromkeys(out))


def write_modes(res: dict, out_dir, command: list[str] | None = None, parents: bool = True) -> Path:
    """modes.csv, modes.json and modes.png in ``out_dir`` (through gyrowheel.output.OutputDir)."""
    with OutputDir(out_dir, parents=parents) as od:
        return _write_modes(res, od.root, command)


def _write_modes(res: dict, out: Path, command) -> Path:
    key = res["key"]
    fields = ["engine", key] + [f for f in CSV_FIELDS if f != "engine"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    w.writeheader()
    for r in res["reference_rows"] + res["engine_rows"]:
        w.writerow({k: ("" if (isinstance(r.get(k), float) and not math.isfinite(r[k])) else r.get(k, ""))
                    for k in fields})
    write_file(out / "modes.csv", buf.getvalue())
    doc = {
        "about": res["about"],
        "sweep": {"key": key, "values": res["values"]},
        "boundaries": {"reference": res["boundaries"],
                       "method": (_hook_doc(res) or "the model's modes hook")},
        "engines": res["engines"],
        "amplitude_deg": res["amplitude_deg"],
        "perturbation": ("each of roll, steer, roll rate, steer rate by +-amplitude (rad, rad/s) from the upright run; "
                         "a second set at half of it") if _measured(res) else
                        "lean amplitude along the real part of the pair's eigenvector; a second run at half of it",
        "fit": (f"monodromy over {_measured(res).MONODROMY_T:g} s by central differences, lambda = log(mu) / T "
                "(the model's modes hook, measure)") if _measured(res) else
               "matrix pencil (Hua and Sarkar 1990) on q2, u1, u2, u3, order 3 (constant + pair)",
        "scenario": res["scenario"],
        "command": command or [],
        "provenance": provenance(_packages(sorted({r["engine"] for r in res["engine_rows"]}))),
    }
    write_file(out / "modes.json", json.dumps(_json_safe(doc), indent=1))
    modes_plot(res, out / "modes.png")
    return out


def _measured(res: dict):
    """The model's modes module when it measures the engines itself (has ``measure``), else None."""
    import importlib

    from .. import models

    name = (res.get("scenario") or {}).get("model") or models.DEFAULT
    try:
        mod = importlib.import_module(models.get(name).modes)
    except (ValueError, ImportError):
        return None
    return mod if hasattr(mod, "measure") else None


def _hook_doc(res: dict) -> str:
    """The first paragraph of the model's modes module's docstring: how its boundaries are found."""
    import importlib

    from .. import models

    name = (res.get("scenario") or {}).get("model") or models.DEFAULT
    try:
        doc = importlib.import_module(models.get(name).modes).__doc__ or ""
    except (ValueError, ImportError):
        return ""
    return " ".join(doc.strip().split("\n\n")[1].split()) if "\n\n" in doc.strip() else " ".join(doc.split())


def _plot_style(res: dict) -> str:
    import importlib

    from .. import models

    name = (res.get("scenario") or {}).get("model") or models.DEFAULT
    try:
        return getattr(importlib.import_module(models.get(name).modes), "PLOT", "pair")
    except (ValueError, ImportError):
        return "pair"


def _boundary_lines(ax, res: dict, key: str, unit: str) -> None:
    """The reference's stability boundaries as vertical lines, each named in the legend and
    above the axes (outside the data) at its value."""
    for b in res["boundaries"]:
        nm = b.get("name") or "stability boundary"
        side = b.get("unstable_side")
        what = f"{nm} (reference): {key} = {b['value']:.4g}" + (f" {unit}" if unit else "")
        if side in ("below", "above"):
            what += f", unstable {side}"
        ax.axvline(b["value"], color="0.3", lw=1.0, ls=":", label=what, zorder=2)
        ax.annotate(f"{nm}\n{b['value']:.4g}" + (f" {unit}" if unit else ""), xy=(b["value"], 1.0),
                    xycoords=("data", "axes fraction"), xytext=(0, 3), textcoords="offset points",
                    va="bottom", ha="center", fontsize=7, color="0.2", annotation_clip=False)


def _engine_markers(ax, res: dict, key: str) -> None:
    """Each engine's measured eigenvalues (first amplitude) as markers over the branches: real
    parts hollow, |imaginary parts| filled; one marker per engine, in the engine's colour."""
    from .plots import _engine_style

    markers = "osD^v<>"
    for i, e in enumerate(sorted({r["engine"] for r in res["engine_rows"]})):
        er = [r for r in res["engine_rows"] if r["engine"] == e and r.get("status") == "fitted"]
        if not er:
            continue
        a0 = max(r["amplitude_deg"] for r in er)
        er = [r for r in er if r["amplitude_deg"] == a0]
        color = _engine_style(e).get("color", f"C{i}")
        x = np.array([r[key] for r in er])
        ax.plot(x, [r["re"] for r in er], ls="none", marker=markers[i % len(markers)], mfc="none", color=color,
                ms=5, label=f"{e}: real parts")
        im = [abs(r["im"]) if r["kind"] == "oscillatory" and r["im"] > 0 else math.nan for r in er]
        if np.isfinite(im).any():
            ax.plot(x, im, ls="none", marker=markers[i % len(markers)], color=color, ms=3.5, alpha=0.8,
                    label=f"{e}: |imaginary part|")


def _modes_plot_branches(res: dict, path, plt) -> Path:
    """Every named mode as its own branch: real part solid, imaginary part dashed (|Im|, for the
    oscillatory ones), the boundaries as labelled vertical lines: Meijaard et al. (2007), fig. 3."""
    from .drawing import key_label, key_unit
    from .drawing import save as _save

    key = res["key"]
    vals = np.array(res["values"])
    names = list(dict.fromkeys(r["mode"] for r in res["reference_rows"] if r["mode"]))
    fig, ax = plt.subplots(figsize=(10.5, 5.6), layout="constrained")
    for i, nm in enumerate(names):
        re = np.full(len(vals), np.nan)
        im = np.full(len(vals), np.nan)
        for r in res["reference_rows"]:
            if r["mode"] == nm:
                j = int(np.argmin(np.abs(vals - r[key])))
                re[j], im[j] = r["re"], abs(r["im"]) if r["kind"] == "oscillatory" else np.nan
        color = f"C{i}"
        ax.plot(vals, re, "-", color=color, lw=1.6, label=f"{nm}: real part")
        if np.isfinite(im).any() and not nm.endswith("-"):
            ax.plot(vals, im, "--", color=color, lw=1.2, label=f"{nm.rstrip('+')}: imaginary part")
    ax.axhline(0.0, color="0.5", lw=0.8)
    _boundary_lines(ax, res, key, key_unit(key))
    _engine_markers(ax, res, key)
    ax.set_xlabel(key_label(key))
    ax.set_ylabel("eigenvalue: real part [1/s], imaginary part [rad/s]")
    ax.set_title(f"eigenvalues about the {res['about']} motion: {plain(res['scenario'].get('name', ''))}",
                 pad=30 if res["boundaries"] else 6)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)
    return _save(fig, Path(path), dpi=130)


def modes_plot(res: dict, path) -> Path:
    """Real and imaginary parts of the eigenvalues against the swept value, in the style of the
    bicycle benchmark's eigenvalue-vs-speed figure (Meijaard et al. 2007, fig. 3): reference
    branches as lines (solid: real part, dashed: imaginary part), engine estimates as markers,
    reference boundaries as vertical lines named in the legend; the legend beside the axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .drawing import key_label, key_unit
    from .drawing import save as _save
    from .plots import _engine_style

    key = res["key"]
    vals = np.array(res["values"])
    if _plot_style(res) == "modes":
        return _modes_plot_branches(res, path, plt)
    ref = [r for r in res["reference_rows"] if r["mode"] in ("nutation+", "nutation-", "fall", "recovery")]
    fig, ax = plt.subplots(figsize=(10.0, 5.2), layout="constrained")
    # the pair as two branches: the larger real part / the positive imaginary part
    re_hi = np.full(len(vals), np.nan)
    re_lo = np.full(len(vals), np.nan)
    im_hi = np.full(len(vals), np.nan)
    for i, v in enumerate(vals):
        rs = [r for r in ref if r[key] == v]
        if rs:
            re_hi[i] = max(r["re"] for r in rs)
            re_lo[i] = min(r["re"] for r in rs)
            im_hi[i] = max(abs(r["im"]) for r in rs)
    ax.plot(vals, re_hi, "k-", lw=1.8, label="reference: real part")
    ax.plot(vals, re_lo, "k-", lw=1.8)
    ax.plot(vals, im_hi, "k--", lw=1.4, label="reference: imaginary part")
    ax.axhline(0.0, color="0.6", lw=0.8)
    _boundary_lines(ax, res, key, key_unit(key))
    markers = "osD^v<>"
    for i, e in enumerate(sorted({r["engine"] for r in res["engine_rows"]})):
        st = _engine_style(e)
        color = st.get("color", f"C{i}")
        a0 = max((r["amplitude_deg"] for r in res["engine_rows"] if r["engine"] == e and r.get("status") == "fitted"),
                 default=None)
        er = [r for r in res["engine_rows"] if r["engine"] == e and r.get("status") == "fitted" and r["amplitude_deg"] == a0]
        if not er:
            continue
        x = np.array([r[key] for r in er])
        ax.plot(x, [r["re"] for r in er], ls="none", marker=markers[i % len(markers)], mfc="none", color=color,
                ms=5, label=f"{e}: real part")
        ax.plot(x, [r["im"] if r["im"] > 0 else math.nan for r in er], ls="none", marker=markers[i % len(markers)], color=color, ms=3.5,
                alpha=0.8, label=f"{e}: imaginary part")
    ax.set_xlabel(key_label(key))
    ax.set_ylabel("eigenvalue: real part [1/s], imaginary part [rad/s]")
    ax.set_title(f"modes about the {res['about']} motion: {plain(res['scenario'].get('name', ''))}",
                 pad=30 if res["boundaries"] else 6)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)
    return _save(fig, Path(path), dpi=130)
