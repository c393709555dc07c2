"""Engine settings: each :class:`Setting` parses its own string and checks its own value.

One grammar for every command: ``--set [ENGINE.]KEY=VALUE`` (:func:`parse_assignments`). A
value arrives as a string from the command line or as a Python value from the API; both go
through :meth:`Setting.parse`, which checks type, finiteness, bounds and choices and raises a
one-line :class:`SettingsError` naming the setting. Nothing else in the project casts or
guesses a setting's type.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

__all__ = ["Setting", "SettingsError", "resolve", "parse_assignments", "format_value"]

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


class SettingsError(ValueError):
    """An unknown or invalid setting; the message names it, in one short line."""

    def __init__(self, msg="", *args):
        from .modelspec import one_line

        super().__init__(one_line(msg), *args)


@dataclass(frozen=True)
class Setting:
    """One setting: its default, a one-line help, and how its value is parsed and checked.

    ``type``: float, int, bool or str. ``choices``: the allowed values. ``minimum`` and
    ``maximum`` bound a number (``positive=True`` is ``minimum=0`` exclusive). ``finite``:
    refuse inf (NaN is always refused). ``parse_fn``: a custom parser from the string (or
    value) to the effective value; it raises ValueError with the reason. ``none_ok``: the
    default None is allowed (the setting is then "not set").
    """

    default: Any
    help: str
    type: type = float
    choices: tuple | None = None
    positive: bool = False
    minimum: float | None = None
    maximum: float | None = None
    finite: bool = True
    parse_fn: Callable[[Any], Any] | None = None

    def parse(self, value, name: str, owner: str = "") -> Any:
        """The checked value of ``value`` (a string or a Python value) for setting ``name``."""
        where = f"{owner}: setting {name}={value!r}" if owner else f"setting {name}={value!r}"
        if value is None:
            if self.default is None:
                return None
            raise SettingsError(f"{where}: a value is required")
        try:
            v = self._convert(value)
        except (TypeError, ValueError) as e:
            raise SettingsError(f"{where}: {e}") from None
        if self.choices is not None and v not in self.choices:
            raise SettingsError(f"{where}: choose one of {', '.join(map(str, self.choices))}")
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if math.isnan(v):
                raise SettingsError(f"{where}: must be a number")
            if self.finite and math.isinf(v):
                raise SettingsError(f"{where}: must be finite")
            if self.positive and not v > 0:
                raise SettingsError(f"{where}: must be positive")
            if self.minimum is not None and v < self.minimum:
                raise SettingsError(f"{where}: must be >= {self.minimum:g}")
            if self.maximum is not None and v > self.maximum:
                raise SettingsError(f"{where}: must be <= {self.maximum:g}")
        return v

    def _convert(self, value):
        if self.parse_fn is not None:
            return self.parse_fn(value)
        t = self.type
        if t is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, (int, float)) and value in (0, 1):
                return bool(value)
            if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
                return value.strip().lower() in _TRUE
            raise ValueError("expected true or false")
        if t is int:
            if isinstance(value, bool):
                raise ValueError("expected an integer")
            if isinstance(value, int):
                return value
            if isinstance(value, float):
                if value.is_integer():
                    return int(value)
                raise ValueError("expected an integer")
            if isinstance(value, str):
                s = value.strip()
                try:
                    return int(s)
                except ValueError:
                    f = float(s)  # "1e3" is an integer, "1.5" is not
                    if math.isfinite(f) and f.is_integer():
                        return int(f)
                    raise ValueError("expected an integer") from None
            raise ValueError("expected an integer")
        if t is float:
            if isinstance(value, bool):
                raise ValueError("expected a number")
            if isinstance(value, (int, float)):
                return float(value)
            if isinstance(value, str):
                try:
                    return float(value.strip())
                except ValueError:
                    raise ValueError("expected a number") from None
            raise ValueError("expected a number")
        if t is str:
            if isinstance(value, str):
                return value.strip()
            raise ValueError("expected a string")
        return t(value)


def resolve(owner: str, schema: dict, given: dict | None) -> dict:
    """The effective settings: ``given`` (strings or values) checked, the rest at the defaults.

    ``owner`` names the engine in messages (``"engine 'mujoco'"``). Unknown names are refused
    with the list of known ones.
    """
    given = dict(given or {})
    for k in given:
        if k not in schema:
            raise SettingsError(f"{owner}: unknown setting {k!r}; known: {', '.join(schema)}")
    out = {}
    for k, s in schema.items():
        out[k] = s.parse(given[k], k, owner) if k in given else s.default
    return out


def parse_assignments(items, engines, schemas: dict) -> dict:
    """``--set [ENGINE.]KEY=VALUE`` items -> {engine: {key: value string}}.

    ``engines``: the engines of the command, in order; ``schemas``: {engine: {key: Setting}}.
    ``ENGINE.KEY`` applies to that engine, which must be one of the command's. A bare ``KEY``
    applies to every engine of the command that has that setting, and must belong to at
    least one. Values are checked by the engines' settings when they are resolved.
    """
    out: dict = {e: {} for e in engines}
    for item in items or ():
        if "=" not in item:
            raise SettingsError(f"--set {item!r}: expected [ENGINE.]KEY=VALUE")
        key, value = item.split("=", 1)
        key = key.strip()
        if not key:
            raise SettingsError(f"--set {item!r}: expected [ENGINE.]KEY=VALUE")
        head, dot, rest = key.partition(".")
        if dot and head in schemas:
            if head not in out:
                raise SettingsError(f"--set {item!r}: engine {head!r} is not among this command's engines "
                                    f"({', '.join(engines)})")
            if rest not in schemas[head]:
                raise SettingsError(f"--set {item!r}: engine {head!r} has no setting {rest!r}; known: "
                                    f"{', '.join(schemas[head])}")
            out[head][rest] = value
            continue
        if dot:
            raise SettingsError(f"--set {item!r}: unknown engine {head!r}; known: {', '.join(schemas)}")
        hit = [e for e in engines if key in schemas[e]]
        if not hit:
            raise SettingsError(f"--set {item!r}: no engine of this command ({', '.join(engines)}) has a "
                                f"setting {key!r}")
        for e in hit:
            out[e][key] = value
    return out


def format_value(v) -> str:
    """A setting's value as a user would type it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if float(f"{v:g}") != v else f"{v:g}"
    if isinstance(v, (tuple, list)):
        return ",".join(format_value(x) for x in v)
    return str(v)
