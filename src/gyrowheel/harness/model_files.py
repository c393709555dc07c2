"""The model files under models/, generated from one Params: collected from the engines' declarations.

Each engine lists its files in ``EngineSpec.model_files`` (a path relative to the repository
root -> the function that renders it from a :class:`~gyrowheel.models.gyrover.Params`). ``gyrowheel
models`` writes them; tests/test_trajectory.py fails when a committed file differs from what
the current parameters generate.
"""

from __future__ import annotations

from .. import engines
from ..contract import load_ref
from ..models.gyrover.params import PAPER, Params

__all__ = ["paths", "available", "render", "PAPER"]


def _entries() -> dict:
    out = {}
    for name in engines.ENGINES:
        out.update(engines.spec(name).model_files)
    return out


def paths() -> list[str]:
    return list(_entries())


def available() -> dict:
    """path -> render function, for every engine whose generator module imports."""
    out = {}
    for path, ref in _entries().items():
        try:
            out[path] = load_ref(ref)
        except (ModuleNotFoundError, AttributeError):
            continue
    return out


def render(path: str, params: Params = PAPER) -> str:
    return load_ref(_entries()[path])(params)
