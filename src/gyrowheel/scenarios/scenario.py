"""A scenario = a model + its parameters, initial state, inputs, events + a duration.

Built-ins are TOML files in each model's package (``gyrowheel/models/<model>/scenarios/``);
users write their own with the same schema (docs/scenarios.md). Unknown keys are errors, so
typos are caught. Every error is a :class:`ScenarioError` whose message starts with the
scenario and the key it is about.

The generic keys are read here; the model's own tables by the model's schema
(``ModelSpec.schema``; the robot's: gyrowheel/models/gyrover/scenario.py)::

    model = "gyrover"                   # optional; the default model (gyrowheel.models.DEFAULT)
    name = "my_case"
    description = "..."                 # optional
    duration = 10.0                     # s, > 0
    [params] [initial] [inputs] ...     # the model's tables
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from .. import models
from ..modelspec import ScenarioError
from ..modelspec import schema_error as _err
from ..modelspec import schema_number as _number

__all__ = ["Scenario", "ScenarioError", "load", "load_file", "from_dict", "builtin_names", "builtin", "coerce",
           "builtin_models"]

_GENERIC_KEYS = ("model", "name", "description", "duration")


@dataclass(frozen=True)
class Scenario:
    """One scenario of one model. ``params``, ``initial``, ``inputs``, ``events`` (and, where the
    model has them, ``friction`` and ``controller``) are the model's own types."""

    name: str
    duration: float
    params: Any = None
    initial: Any = None
    inputs: Any = None
    friction: Any = None
    events: Any = None
    description: str = ""
    source: str = ""  # "builtin" or the file it was read from
    steady_u2: bool = False  # the model solved part of the initial state (gyrover: u2 = "steady")
    controller: object = None  # the model's [controller] spec, or None
    model: str = models.DEFAULT

    def __post_init__(self):
        # a scenario built in code with only some parts given: the model's defaults for the rest
        if any(getattr(self, k) is None for k in ("params", "initial", "inputs", "events")):
            for k, v in self.spec.schema.defaults().items():
                if getattr(self, k) is None and v is not None:
                    object.__setattr__(self, k, v)

    @property
    def spec(self):
        """The model's :class:`~gyrowheel.modelspec.ModelSpec`."""
        return models.get(self.model)

    def with_duration(self, duration: float) -> "Scenario":
        _check_duration(duration, self.name, "duration")
        return replace(self, duration=float(duration))

    def check_limits(self, force: bool = False) -> list[str]:
        """Against the model's validated ranges: LimitError (one line) outside them, or with
        ``force`` the warning lines."""
        return self.spec.schema.check_limits(self, force)

    @property
    def conservative(self) -> bool:
        """No inputs doing work and no friction: the model's invariant is conserved."""
        return bool(self.spec.schema.conservative(self))

    def to_dict(self) -> dict:
        """The TOML/JSON form, enough to rebuild the scenario."""
        return {
            "model": self.model,
            "name": self.name,
            "description": self.description,
            "duration": self.duration,
            **self.spec.schema.to_dict(self),
        }


def _check_duration(d, ctx: str, key: str) -> float:
    d = _number(d, f"{ctx}: {key}")
    if d <= 0:
        raise _err(f"{ctx}: {key}", f"must be positive, got {d!r}")
    return d


def from_dict(data: dict, source: str = "") -> Scenario:
    """Validate a parsed TOML document and build the scenario."""
    ctx = f"scenario {source}" if source else "scenario"
    if not isinstance(data, dict):
        raise _err(ctx, "expected a table")
    model = data.get("model", models.DEFAULT)
    if not isinstance(model, str) or model not in models.MODELS:
        raise _err(f"{ctx}: model", f"unknown model {model!r}; known: {', '.join(models.names())}")
    spec = models.get(model)
    top = _GENERIC_KEYS + tuple(spec.schema.TABLES)
    for k in data:
        if k not in top:
            raise _err(f"{ctx}: {k}", f"unknown key; known for model {model!r}: {', '.join(top)}")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _err(f"{ctx}: name", "missing or empty (a string is required)")
    ctx = f"scenario {name!r}" + (f" ({source})" if source and source != "builtin" else "")
    if "duration" not in data:
        raise _err(f"{ctx}: duration", "missing (seconds, > 0)")
    duration = _check_duration(data["duration"], ctx, "duration")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _err(f"{ctx}: description", "expected a string")
    parts = spec.schema.parse(data, ctx)
    return Scenario(name=name, duration=duration, description=description, source=source, model=model,
                    **parts)


def load_file(path) -> Scenario:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file {str(path)!r}: not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"scenario file {str(path)!r}: bad TOML: {e}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario file {str(path)!r}: not a text file") from None
    except RecursionError:
        raise ScenarioError(f"scenario file {str(path)!r}: bad TOML: arrays or tables nested too deeply") from None
    return from_dict(data, source=str(path))


def _builtin_dir(model: str):
    return resources.files(models.get(model).package).joinpath("scenarios")


def builtin_models() -> dict:
    """{scenario name: model name} of every model's built-in scenarios."""
    out = {}
    for m in models.names():
        d = _builtin_dir(m)
        if not d.is_dir():
            continue
        for p in d.iterdir():
            if p.name.endswith(".toml"):
                out[p.name[:-5]] = m
    return dict(sorted(out.items()))


def builtin_names(model: str | None = None) -> list[str]:
    """The built-in scenarios (of one model, or of all)."""
    return [n for n, m in builtin_models().items() if model is None or m == model]


def builtin(name: str) -> Scenario:
    owners = builtin_models()
    if name not in owners:
        raise ScenarioError(f"unknown scenario {name!r}; built-ins: {', '.join(owners)} (or a .toml file)")
    text = _builtin_dir(owners[name]).joinpath(name + ".toml").read_text()
    return from_dict(tomllib.loads(text), source="builtin")


def coerce(scenario, duration: float | None = None) -> Scenario:
    """A Scenario from a built-in name, a TOML path, a dict in the TOML layout or a Scenario;
    ``duration`` (s) replaces its own. ScenarioError (one line naming the field) on bad input."""
    from pathlib import Path

    if isinstance(scenario, Scenario):
        sc = scenario
    elif isinstance(scenario, dict):
        sc = from_dict(scenario, source="dict")
    elif isinstance(scenario, (str, Path)):
        sc = load(scenario)
    else:
        raise ScenarioError(f"scenario: expected a name, a .toml path, a dict or a Scenario, "
                            f"got {type(scenario).__name__}")
    return sc.with_duration(duration) if duration is not None else sc


def load(name_or_path) -> Scenario:
    """A built-in by name, or a TOML file by path (anything ending in .toml or naming a file)."""
    s = str(name_or_path)
    if s.endswith(".toml") or _is_file(s) or "/" in s:
        return load_file(s)
    return builtin(s)


def _is_file(s: str) -> bool:
    """Whether ``s`` names a regular file; False where the system refuses the name (over 255
    bytes: ENAMETOOLONG, which pathlib's is_file raises), so that it is judged as a name."""
    try:
        return Path(s).is_file()
    except (OSError, ValueError):  # ValueError: an embedded NUL
        return False
