"""PyBullet's console: its C code prints a build-time banner on import and two lines when the
constraint solver is switched; these helpers silence exactly those calls."""

from __future__ import annotations

import importlib
import sys

from ..console import quiet

__all__ = ["quiet", "quiet_import"]


def quiet_import(module: str):
    """Import ``module`` with PyBullet's build-time banner silenced (EngineSpec.importer)."""
    if sys.modules.get(module) is not None:
        return sys.modules[module]
    if module in sys.modules:  # None: marked as not importable
        return importlib.import_module(module)
    return quiet(importlib.import_module, module)
