"""Each model's figures of a stored trajectory (never simulates): ``figures/<model>.py`` where a
model has its own (the robot's: the paper's figures 2-7), else :func:`generic_figures`: every
coordinate and speed over time, the ground path where the model has one, and the invariant.

``model_figures(traj, out_dir, prefix, reference, label) -> [paths]`` is the one entry point
(report, ``gyrowheel plot``, the demo). Adding a model's own figures is adding its module here;
nothing else changes.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import matplotlib.pyplot as plt

from ...output import mkdirs
from ...trajectory import Trajectory
from ..drawing import (REFERENCE_STYLE, contact_path, engine_style, figure_legend, invariant_panel, path_figure, save,
                       time_cell, title)

__all__ = ["model_figures", "generic_figures", "figures_module"]


def _model(traj: Trajectory) -> str:
    from ... import models

    m = traj.meta.get("model") or (traj.meta.get("scenario") or {}).get("model") or models.DEFAULT
    return m


def figures_module(model: str):
    """The model's figure module, or None when it has none."""
    if not model.isidentifier():
        return None
    try:
        return importlib.import_module(f"{__name__}.{model}")
    except ModuleNotFoundError as e:
        if e.name != f"{__name__}.{model}":
            raise
        return None


def model_figures(traj: Trajectory, out_dir, prefix: str = "", reference: Trajectory | None = None,
                  label: str | None = None) -> list[Path]:
    """The figures of ``traj`` (with ``reference`` under it when given) for its model."""
    mod = figures_module(_model(traj))
    fn = mod.figures if mod is not None else generic_figures
    return fn(traj, out_dir, prefix=prefix, reference=reference, label=label)


def _unit(traj: Trajectory, col: str) -> str:
    from ... import models

    name = _model(traj)
    spec = models.get(name) if name in models.MODELS else None
    return spec.units.get(col, "") if spec is not None else ""


def generic_figures(traj: Trajectory, out_dir, prefix: str = "", reference: Trajectory | None = None,
                    label: str | None = None) -> list[Path]:
    """For a model without its own figures: its coordinates (fig. 1), speeds and invariant
    (fig. 2) over time, and its ground path when it has one (fig. 3)."""
    from ... import models

    out = Path(out_dir)
    mkdirs(out)
    name = traj.meta.get("engine", "engine")
    is_ref = reference is None or reference is traj
    est = dict(color="C0", lw=1.1, zorder=3) if is_ref else engine_style(name)
    est.setdefault("color", "C0")
    lab = label or (name if not is_ref else f"{name} (this run)")
    refs = [] if is_ref else [reference]
    model = _model(traj)
    paths = []

    def ser(col):
        s = [(r.t, r[col], dict(REFERENCE_STYLE), "reference (Kane, rtol 1e-12)") for r in refs]
        return s + [(traj.t, traj[col], est, lab)]

    entries = [("reference (Kane, rtol 1e-12)", dict(REFERENCE_STYLE)) for _ in refs] + [(lab, est)]
    for k, (cols, what) in enumerate(((traj.coordinates, "coordinates"), (traj.speeds, "speeds"))):
        n = len(cols) + (k == 1)
        nc = min(3, max(1, n))
        nr = math.ceil(n / nc)
        fig = plt.figure(figsize=(5.2 * nc, 3.9 * nr + 0.8), layout="constrained")
        gs = fig.add_gridspec(nr, nc)
        cells = []
        for j, c in enumerate(cols):
            cells.append(time_cell(fig, gs[j // nc, j % nc], ser(c), f"{c} [{_unit(traj, c)}]" if _unit(traj, c) else c))
        if k == 1:
            a = fig.add_subplot(gs[len(cols) // nc, len(cols) % nc])
            invariant_panel(a, [(r, dict(REFERENCE_STYLE), "reference") for r in refs] + [(traj, est, lab)])
            a.set_xlabel("time t [s]", fontsize=9)
        figure_legend(fig, entries, envelope=any(c.envelope for c in cells),
                      window=any(c.zoom is not None for c in cells), ncol=4)
        fig.suptitle(title(traj, f"Fig. {k + 1}: the {what} of the model {model!r}"))
        paths.append(save(fig, out / f"{prefix}fig{k + 1}_{what}.png"))
    spec = models.get(model) if model in models.MODELS else None
    path = spec.role("path") if spec is not None else None
    if path:
        fig, a, z, lg = path_figure()
        contact_path(a, [(r, dict(REFERENCE_STYLE), "reference (Kane, rtol 1e-12)") for r in refs] + [(traj, est, lab)],
                     cols=path, labels=(f"{path[0]} [m]", f"{path[1]} [m]"), zoom_ax=z, legend_ax=lg)
        a.set_title(title(traj, f"Fig. 3: the ground path ({path[0]}, {path[1]})"))
        paths.append(save(fig, out / f"{prefix}fig3_path.png"))
    return paths
