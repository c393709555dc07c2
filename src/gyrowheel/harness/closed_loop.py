"""Closed-loop metrics and plots, from stored trajectories only (nothing here simulates).

A closed-loop trajectory carries its controller in ``meta["controller"]`` (what was designed:
type, states, gains, the resolved path) and ``meta["scenario"]["controller"]`` (the table), and
the ticks in the columns ``ctrl_T1eq``, ``ctrl_T2`` (applied inputs, held), ``ctrl_*_cmd``
(commanded), ``saturated`` (bits: 1 T1eq, 2 T2, 4 q7) and ``ctrl_e``, ``ctrl_psi``.

Metrics (SI unless the name says deg; docs/control.md has each definition):

* ``settle_lean_s``: the first time after which |q2 - lean target| stays under 0.5 deg;
  ``max_lean_after_2s_deg``;
* ``settle_heading_s``: the first time after which |q1 - target| stays within 2 % of the
  commanded change; ``overshoot_pct`` past the target, in % of the change;
* ``xtrack_rms_m``, ``xtrack_max_m``: the contact point's distance from the path (signed
  cross-track error of model.control.Line/Circle), over the whole run;
* ``effort_T1eq_rms``, ``effort_T2_rms``: RMS of the applied inputs (rad/s, N m);
  ``saturated_s``: time with any input cut;
* against a reference trajectory (same scenario, the reference engine): ``d_lean_max_deg``,
  ``d_heading_max_deg``, ``d_path_max_m`` (contact-point distance), over ``horizon`` s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..models.gyrover.control import Circle, Line, travel_angle
from ..output import mkdirs, safe_stem, savefig
from .drawing import plain
from ..trajectory import Trajectory

__all__ = ["metrics", "versus", "path_of", "plot_closed_loop", "table_rows", "markdown", "compare_metrics",
           "compare_section", "report_blocks", "LEAN_BAND_DEG", "HEADING_BAND"]

LEAN_BAND_DEG = 0.5  # the balance goal's band
HEADING_BAND = 0.02  # 2 % of the heading change


def path_of(tr: Trajectory):
    """The resolved Line or Circle of a path run, else None."""
    p = (tr.meta.get("controller") or {}).get("path")
    if not p:
        return None
    if p["type"] == "circle":
        return Circle(tuple(p["centre"]), float(p["radius"]), p["turn"])
    return Line(tuple(p["p0"]), float(p["theta"]))


def _settle(t, err, band) -> float:
    """The first time after which |err| < band for good (NaN if it never settles)."""
    bad = np.nonzero(np.abs(err) >= band)[0]
    if bad.size == 0:
        return 0.0
    if bad[-1] == t.size - 1:
        return math.nan
    return float(t[bad[-1] + 1])


def metrics(tr: Trajectory) -> dict:
    """The closed-loop metrics of one trajectory (module docstring)."""
    ctl = tr.meta.get("controller") or {}
    table = (tr.meta.get("scenario") or {}).get("controller") or {}
    kind = ctl.get("type", table.get("type"))
    t = tr.t
    out: dict = {"type": kind, "stop": tr.stop.reason, "t_end": float(t[-1])}
    q2 = np.degrees(tr["q2"])
    if kind == "balance":
        target = float(table.get("lean_deg", 0.0))
        out["settle_lean_s"] = _settle(t, q2 - target, LEAN_BAND_DEG)
        late = t >= 2.0
        out["max_lean_after_2s_deg"] = float(np.max(np.abs(q2[late] - target))) if late.any() else math.nan
    if kind == "heading":
        target = float(table.get("heading_deg", 0.0))
        q1 = np.degrees(tr["q1"])
        change = target - q1[0]
        out["settle_heading_s"] = _settle(t, q1 - target, HEADING_BAND * abs(change))
        past = (q1 - target) * np.sign(change)
        out["overshoot_pct"] = float(max(0.0, np.max(past)) / abs(change) * 100.0) if change else 0.0
        out["max_lean_deg"] = float(np.max(np.abs(q2)))
    path = path_of(tr)
    if path is not None:
        u3 = float(table.get("u3", tr["u3"][0]))
        e, _ = path.errors(tr["q4"], tr["q5"], travel_angle(tr["q1"], u3))
        out["xtrack_rms_m"] = float(np.sqrt(np.mean(e ** 2)))
        out["xtrack_max_m"] = float(np.max(np.abs(e)))
    out["max_q7_deg"] = float(np.max(np.abs(np.degrees(tr["q7"]))))
    if "ctrl_T1eq" in tr.extra:
        dt = np.diff(t)
        for k, col in (("effort_T1eq_rms", "ctrl_T1eq"), ("effort_T2_rms", "ctrl_T2")):
            v = tr[col]
            out[k] = float(np.sqrt(np.sum(0.5 * (v[1:] ** 2 + v[:-1] ** 2) * dt) / max(t[-1] - t[0], 1e-300)))
        sat = tr["saturated"][:-1] != 0
        out["saturated_s"] = float(np.sum(dt[sat]))
    return out


def versus(tr: Trajectory, ref: Trajectory, horizon: float | None = None) -> dict:
    """Closed-loop difference of ``tr`` to ``ref`` on ref's samples within ``horizon`` (s)."""
    t_end = min(float(tr.t[-1]), float(ref.t[-1]))
    if horizon is not None:
        t_end = min(t_end, horizon)
    m = ref.t <= t_end + 1e-12
    t = ref.t[m]
    f = {k: np.interp(t, tr.t, tr[k]) for k in ("q1", "q2", "q4", "q5")}
    return {
        "horizon_s": float(t[-1]) if t.size else 0.0,
        "d_lean_max_deg": float(np.degrees(np.max(np.abs(f["q2"] - ref["q2"][m])))),
        "d_heading_max_deg": float(np.degrees(np.max(np.abs(f["q1"] - ref["q1"][m])))),
        "d_path_max_m": float(np.max(np.hypot(f["q4"] - ref["q4"][m], f["q5"] - ref["q5"][m]))),
    }


def plot_closed_loop(trajs: dict, out_dir, name: str) -> list[Path]:
    """Lean, heading, tilt q7 and the inputs over time, and the path on the floor, one line per
    engine; PNG files in ``out_dir`` (returns their paths). Reads trajectories only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    mkdirs(out_dir)
    files = []
    fig, ax = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    for eng, tr in trajs.items():
        ax[0].plot(tr.t, np.degrees(tr["q2"]), label=eng)
        ax[1].plot(tr.t, np.degrees(tr["q1"]), label=eng)
        ax[2].plot(tr.t, np.degrees(tr["q7"]), label=eng)
        if "ctrl_T1eq" in tr.extra:
            ax[3].step(tr.t, tr["ctrl_T1eq"], where="post", label=eng)
            ax[4].step(tr.t, tr["ctrl_T2"], where="post", label=eng)
    for a, lab in zip(ax, ("lean q2 [deg]", "heading q1 [deg]", "tilt q7 [deg]", "T1eq [rad/s]", "T2 [N m]")):
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(f"{plain(name)}: closed loop")
    fig.tight_layout()
    p = out_dir / f"{safe_stem(name)}_closed_loop.png"
    savefig(fig, p, dpi=110)
    plt.close(fig)
    files.append(p)
    fig, a = plt.subplots(figsize=(6, 6))
    path = None
    for eng, tr in trajs.items():
        a.plot(tr["q4"], tr["q5"], label=eng)
        path = path or path_of(tr)
    if isinstance(path, Circle):
        th = np.linspace(0, 2 * math.pi, 400)
        a.plot(path.centre[0] + path.radius * np.cos(th), path.centre[1] + path.radius * np.sin(th), "k--",
               lw=0.8, label="path")
    elif isinstance(path, Line):
        s = np.linspace(-1, 40, 2)
        a.plot(path.p0[0] + s * math.cos(path.theta), path.p0[1] + s * math.sin(path.theta), "k--", lw=0.8,
               label="path")
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("q4 [m]")
    a.set_ylabel("q5 [m]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    a.set_title(f"{plain(name)}: contact path")
    fig.tight_layout()
    p = out_dir / f"{safe_stem(name)}_floor.png"
    savefig(fig, p, dpi=110)
    plt.close(fig)
    files.append(p)
    return files


def table_rows(trajs: dict, ref_name: str | None = "kane", horizon: float | None = 10.0) -> list[dict]:
    """One row per engine: metrics(tr) and, where the reference is among them, versus(tr, ref)."""
    ref = trajs.get(ref_name) if ref_name else None
    rows = []
    for eng, tr in trajs.items():
        r = {"engine": eng, **metrics(tr)}
        if ref is not None and eng != ref_name:
            r.update(versus(tr, ref, horizon))
        rows.append(r)
    return rows


_COLS = ("engine", "stop", "settle_lean_s", "max_lean_after_2s_deg", "settle_heading_s", "overshoot_pct",
         "xtrack_rms_m", "xtrack_max_m", "effort_T1eq_rms", "effort_T2_rms", "saturated_s", "d_lean_max_deg",
         "d_heading_max_deg", "d_path_max_m")


def markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table (columns that some row has)."""
    cols = [c for c in _COLS if any(c in r for r in rows)]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare_metrics(traj: Trajectory, ref: Trajectory, horizon: float | None = 10.0) -> dict:
    """For compare: the closed-loop metrics of ``traj`` and its difference to the reference's
    closed-loop run, keys prefixed ``cl_``; {} for an open-loop run."""
    if not traj.meta.get("controller"):
        return {}
    m = {k: v for k, v in metrics(traj).items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if ref is not None and ref.meta.get("controller"):
        m.update(versus(traj, ref, horizon))
    return {f"cl_{k}": v for k, v in m.items()}


def compare_section(ref: Trajectory, trajs: dict, plots_dir, name: str) -> str:
    """compare.md's closed-loop section (table and plots, reference first); '' for open loop."""
    if not ref.meta.get("controller"):
        return ""
    allt = {"reference": ref, **trajs}
    rows = table_rows(allt, ref_name="reference")
    files = plot_closed_loop(allt, plots_dir, name)
    parts = ["", "## Closed loop", "",
             "The scenario's controller (docs/control.md), the same object and ticks in every engine; "
             "differences to the reference's closed-loop run over the first 10 s.", "", markdown(rows), ""]
    parts += [f"![{p.stem}](plots/{p.name})" for p in files]
    return "\n".join(parts) + "\n"


def report_blocks(ref: Trajectory, trajs: dict, fig_dir, out_dir) -> list:
    """The report's closed-loop blocks for one comparison ([] for open loop): the metrics table
    and the lean/heading/tilt/inputs and floor plots."""
    import os

    if not ref.meta.get("controller"):
        return []
    allt = {"reference": ref, **trajs}
    blocks = [("h", 3, "Closed loop: metrics per engine"),
              ("p", "Settling, overshoot, cross-track error, control effort and saturation per engine, and the "
                    "difference to the reference's closed-loop run over the first 10 s (docs/control.md)."),
              ("md", markdown(table_rows(allt, ref_name="reference")))]
    name = (ref.meta.get("scenario") or {}).get("name", "closed_loop")
    for p in plot_closed_loop(allt, fig_dir, name):
        blocks.append(("img", os.path.relpath(p, out_dir), p.stem))
    return blocks
