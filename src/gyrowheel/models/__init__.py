"""The benchmark models: one package per model, one registry line each (docs/model_contract.md).

Each model package exposes ``MODEL`` (a :class:`~gyrowheel.modelspec.ModelSpec`) from its
``spec`` module: the names of its coordinates and speeds, the roles the harness reads, its
inputs, parameters, events, invariants, scenario schema and built-in scenarios, and the
reference stepper. Models know nothing of each other or of the engines (import-linter).
"""

from __future__ import annotations

import importlib

from .._numba_cache import guard as _guard

_guard()  # numba's caches of a changed compiled source removed (gyrowheel/_numba_cache.py), before any loads

__all__ = ["MODELS", "DEFAULT", "get", "names"]

# name -> the module that exposes MODEL (one line per model)
MODELS = {
    "gyrover": "gyrowheel.models.gyrover.spec",
    "whipple": "gyrowheel.models.whipple.spec",
}
# the model of a scenario that names none (every scenario written before the model axis)
DEFAULT = "gyrover"


def names() -> list[str]:
    return list(MODELS)


def get(name: str):
    """The model's :class:`~gyrowheel.modelspec.ModelSpec`; ValueError listing the known names."""
    if not isinstance(name, str) or name not in MODELS:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODELS)}")
    return importlib.import_module(MODELS[name]).MODEL
