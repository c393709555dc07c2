"""The engines' description files (MJCF, URDF, SDF) under models/<model>/, generated from the model's parameters.

Each engine lists its files in ``EngineSpec.description_files`` (a path relative to the
repository root, ``models/<model>/<format>/<file>`` -> the function that renders it from the
model's parameters object). ``gyrowheel models`` writes them with each model's default
parameters; tests/test_trajectory.py fails when a committed file differs from what the current
parameters generate.
"""

from __future__ import annotations

from pathlib import PurePosixPath

from .. import engines
from .. import models as _models
from ..contract import load_ref

__all__ = ["paths", "available", "render", "model_of", "default_params", "render_kwargs"]


def _entries() -> dict:
    out = {}
    for name in engines.ENGINES:
        out.update(engines.spec(name).description_files)
    return out


def paths(model: str | None = None) -> list[str]:
    """Every registered description file, or those of one model."""
    return [p for p in _entries() if model is None or model_of(p) == model]


def model_of(path: str) -> str:
    """The benchmark model a description file belongs to: ``models/<model>/...``."""
    parts = PurePosixPath(path).parts
    if len(parts) < 3 or parts[0] != "models" or parts[1] not in _models.MODELS:
        raise ValueError(f"description file {path!r}: not under models/<model>/ (known models: "
                         f"{', '.join(_models.MODELS)})")
    return parts[1]


def default_params(model: str):
    """The model's default parameters: those of its default scenario."""
    from ..scenarios import builtin

    return builtin(_models.get(model).default_scenario).params


def available() -> dict:
    """path -> render function, for every engine whose generator module imports."""
    out = {}
    for path, ref in _entries().items():
        try:
            out[path] = load_ref(ref)
        except (ModuleNotFoundError, AttributeError):
            continue
    return out


def render(path: str, params=None) -> str:
    """The text of one description file, for ``params`` (default: the model's defaults)."""
    return load_ref(_entries()[path])(default_params(model_of(path)) if params is None else params)


def render_kwargs(fn, sc, keyframe) -> dict:
    """The scenario-specific keywords a description function takes (the MJCF robot's keyframe:
    ``scenario`` and ``keyframe``), from its signature."""
    import inspect

    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return {}
    kw = {}
    if sc is not None and "scenario" in params:
        kw["scenario"] = sc
    if keyframe is not None and "keyframe" in params:
        kw["keyframe"] = keyframe
    return kw
