"""The one small interface every engine implements (brax habit: one module per back-end).

An engine module provides:

``NAME``            the name users type (``--engine NAME``)
``PACKAGES``        the pip packages it needs, e.g. ``("mujoco",)``
``KNOB``            the name of its accuracy knob (``"dt"`` or ``"rtol"``)
``SETTINGS``        ``{name: Setting}``: every setting with its default and help text
``versions()``      ``{package: version}``; raises :class:`EngineUnavailable` when missing
``build(scenario, **settings) -> Simulation``
                    set-up (model generation, compilation, initial state mapping)

A :class:`Simulation` has ``settings`` (the effective values) and
``run(t_samples, progress=None) -> RunResult``: the paper's coordinates on the sample times
(the last row may be an early stop). Timing and provenance are added by
``gyrowheel.engines.simulate``, so all engines are timed alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from ..trajectory import Stop

__all__ = ["EngineUnavailable", "EngineError", "Setting", "RunResult", "Simulation", "SettingsError",
           "check_settings"]


class EngineUnavailable(RuntimeError):
    """The engine's package is not installed; the message says what to install, in one line."""


class EngineError(RuntimeError):
    """The engine cannot run this scenario (e.g. an unsupported friction model)."""


class SettingsError(ValueError):
    """An unknown or invalid engine setting; the message names it."""


@dataclass(frozen=True)
class Setting:
    default: Any
    help: str
    type: type = float
    choices: tuple | None = None
    positive: bool = False


@dataclass
class RunResult:
    t: np.ndarray
    q: np.ndarray  # (N, 6) q1..q5, q7
    u: np.ndarray  # (N, 3)
    stop: Stop
    extra: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)  # steps, function evaluations, ...


class Simulation(Protocol):
    settings: dict

    def run(self, t_samples: np.ndarray, progress: Callable[[float], None] | None = None) -> RunResult:
        ...


def _to_bool(v) -> bool:
    """True/False, 1/0, or the strings true/false/yes/no/on/off (bool("false") would be True)."""
    if isinstance(v, bool):
        return v
    if isinstance(v, (int, float)) and v in (0, 1):
        return bool(v)
    if isinstance(v, str) and v.strip().lower() in ("true", "yes", "on", "1", "false", "no", "off", "0"):
        return v.strip().lower() in ("true", "yes", "on", "1")
    raise ValueError(v)


def check_settings(engine: str, schema: dict, given: dict) -> dict:
    """Fill defaults, reject unknown names and bad values; returns the effective settings."""
    out = {}
    for k in given:
        if k not in schema:
            raise SettingsError(f"engine {engine!r}: unknown setting {k!r}; known: {', '.join(schema)}")
    for k, s in schema.items():
        v = given.get(k, s.default)
        if v is None:
            out[k] = None
            continue
        try:
            v = _to_bool(v) if s.type is bool else s.type(v)
        except (TypeError, ValueError):
            raise SettingsError(f"engine {engine!r}: setting {k}={v!r}: expected {s.type.__name__}") from None
        if s.choices is not None and v not in s.choices:
            raise SettingsError(f"engine {engine!r}: setting {k}={v!r}: choose one of {', '.join(map(str, s.choices))}")
        if isinstance(v, float) and np.isnan(v):
            raise SettingsError(f"engine {engine!r}: setting {k}={v!r}: must be a number")
        if s.positive and not v > 0:
            raise SettingsError(f"engine {engine!r}: setting {k}={v!r}: must be positive")
        out[k] = v
    return out
