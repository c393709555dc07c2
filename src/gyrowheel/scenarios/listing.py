"""The built-in scenarios as their TOML files say them (name, model, duration, description),
without building any: no model's spec, signal or controller is imported or designed, so that
``gyrowheel scenarios`` lists in a fraction of a second (the full load of every built-in
designs every controller: seconds).

The folder of each model's built-ins is ``<its package>/scenarios/`` (``ModelSpec.package``);
a model's spec module sits in its package (gyrowheel.models: "each model package exposes MODEL
from its spec module"), so the folder is found from the registry's module path without
importing that package. A file that does not read as TOML with a numeric duration is loaded in
full, so that its error is the scenario loader's own.
"""

from __future__ import annotations

import importlib.machinery
import sys
import tomllib
from pathlib import Path

from .. import models

__all__ = ["summaries", "scenario_dir"]


def _package_dir(pkg: str) -> Path | None:
    """The folder of package ``pkg``, found without importing it (only its imported ancestors)."""
    parts = pkg.split(".")
    for i in range(len(parts), 0, -1):
        mod = sys.modules.get(".".join(parts[:i]))
        paths = getattr(mod, "__path__", None) if mod is not None else None
        if paths:
            paths = list(paths)
            break
    else:
        return None
    for j in range(i, len(parts)):
        spec = importlib.machinery.PathFinder.find_spec(".".join(parts[:j + 1]), paths)
        if spec is None or not spec.submodule_search_locations:
            return None
        paths = list(spec.submodule_search_locations)
    return Path(paths[0])


def scenario_dir(model: str) -> Path | None:
    """The folder of ``model``'s built-in scenarios, or None when it has none."""
    mod = models.MODELS[model]
    loaded = sys.modules.get(mod)
    if loaded is not None and getattr(loaded, "MODEL", None) is not None:
        pkg = loaded.MODEL.package
    else:
        pkg = mod.rpartition(".")[0] or mod
    d = _package_dir(pkg)
    if d is None:  # not on the file system: through the model's spec, as scenarios.builtin does
        from importlib import resources

        d = resources.files(models.get(model).package).joinpath("scenarios")
        return d if d.is_dir() else None
    d = d / "scenarios"
    return d if d.is_dir() else None


def summaries(model: str | None = None) -> list[dict]:
    """``{name, model, duration, description}`` of every built-in (of one model), sorted by
    name as :func:`scenarios.builtin_models` sorts them."""
    found = {}
    for m in models.names():
        if model is not None and m != model:
            continue
        d = scenario_dir(m)
        if d is None:
            continue
        for p in d.iterdir():
            if p.name.endswith(".toml"):
                found[p.name[:-5]] = (m, p)
    out = []
    for name, (m, p) in sorted(found.items()):
        try:
            data = tomllib.loads(p.read_text())
            duration = data["duration"]
            description = data.get("description", "")
            if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not isinstance(description, str):
                raise ValueError
        except (tomllib.TOMLDecodeError, UnicodeDecodeError, KeyError, ValueError):
            from .scenario import builtin

            sc = builtin(name)  # a damaged file: the loader's own error (or its values)
            duration, description = sc.duration, sc.description
        out.append({"name": name, "model": m, "duration": float(duration), "description": description})
    return out
