"""Input time functions: the tilt rate T1eq(t) = q7dot (rad/s) and the drive torque T2(t) (N m).

Each signal knows its value f(t), its integral F(t) = int_0^t f (so q7(t) = q7(0) + F(t) is
exact) and its derivative f'(t) (so q7ddot is exact). The kinds, with their TOML form:

    T1eq = 0.1                                                    # constant
    T1eq = {type = "step", t0 = 1.0, before = 0.0, after = 0.2, rise = 0.05}
    T1eq = {type = "ramp", t0 = 1.0, t1 = 2.0, start = 0.0, end = 0.2}
    T1eq = {type = "sine", amplitude = 0.1, frequency = 0.5, phase = 0.0, offset = 0.0}

A step rises along the C2 quintic smoothstep 10x^3 - 15x^4 + 6x^5 over ``rise`` seconds
(``rise = 0`` is a true jump, allowed for T2 only: a jump in the tilt rate would need an
impulsive q7ddot). ``frequency`` is in Hz, ``phase`` in rad.

For compiled code a signal is packed as (kind code, 4 floats); :func:`signal_eval` is the
one numba implementation that the Kane right-hand side and the engine adapters share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

__all__ = ["Signal", "SignalError", "signal_eval", "KINDS"]

KINDS = {"constant": 0, "step": 1, "ramp": 2, "sine": 3}
_KEYS = {
    "constant": ("value",),
    "step": ("t0", "before", "after", "rise"),
    "ramp": ("t0", "t1", "start", "end"),
    "sine": ("offset", "amplitude", "frequency", "phase"),
}
_DEFAULTS = {
    "step": {"before": 0.0, "rise": 0.0},
    "ramp": {},
    "sine": {"offset": 0.0, "phase": 0.0},
    "constant": {},
}


class SignalError(ValueError):
    """A malformed input signal; the message names the key."""


@dataclass(frozen=True)
class Signal:
    """One input channel as a function of time (see module docstring)."""

    kind: str = "constant"
    values: dict = field(default_factory=lambda: {"value": 0.0})

    @classmethod
    def constant(cls, value: float) -> "Signal":
        return cls("constant", {"value": float(value)})

    @classmethod
    def from_spec(cls, spec, where: str) -> "Signal":
        """Build from a TOML value (a number or an inline table); ``where`` names the key."""
        if isinstance(spec, bool):
            raise SignalError(f"{where}: expected a number or a table, got {spec!r}")
        if isinstance(spec, (int, float)):
            spec = {"type": "constant", "value": spec}
        if not isinstance(spec, dict):
            raise SignalError(f"{where}: expected a number or a table, got {spec!r}")
        spec = dict(spec)
        kind = spec.pop("type", None)
        if kind not in _KEYS:
            raise SignalError(f"{where}.type: unknown signal type {kind!r}; known: {', '.join(_KEYS)}")
        values = dict(_DEFAULTS[kind])
        for key, val in spec.items():
            if key not in _KEYS[kind]:
                raise SignalError(
                    f"{where}.{key}: unknown key for a {kind} signal; known: {', '.join(_KEYS[kind])}"
                )
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
                raise SignalError(f"{where}.{key}: expected a finite number, got {val!r}")
            values[key] = float(val)
        missing = [k for k in _KEYS[kind] if k not in values]
        if missing:
            raise SignalError(f"{where}.{missing[0]}: missing for a {kind} signal")
        if kind == "step" and values["rise"] < 0:
            raise SignalError(f"{where}.rise: must not be negative")
        if kind in ("step", "ramp") and values["t0"] < 0:
            raise SignalError(f"{where}.t0: must not be negative")
        if kind == "ramp" and values["t1"] <= values["t0"]:
            raise SignalError(f"{where}.t1: must be later than t0")
        if kind == "sine" and values["frequency"] < 0:
            raise SignalError(f"{where}.frequency: must not be negative")
        return cls(kind, values)

    def to_spec(self):
        """The TOML/JSON form (inverse of :meth:`from_spec`)."""
        if self.kind == "constant":
            return self.values["value"]
        return {"type": self.kind, **self.values}

    @property
    def code(self) -> int:
        return KINDS[self.kind]

    def packed(self) -> np.ndarray:
        """The 4 floats that :func:`signal_eval` reads, in the order of the module table."""
        p = np.zeros(4)
        for i, k in enumerate(_KEYS[self.kind]):
            p[i] = self.values[k]
        return p

    @property
    def is_smooth(self) -> bool:
        """False for a step with rise = 0 (a jump)."""
        return not (self.kind == "step" and self.values["rise"] == 0.0)

    @property
    def is_zero(self) -> bool:
        return self.kind == "constant" and self.values["value"] == 0.0

    def __call__(self, t):
        """(f, F, f') at time t (s); vectorised over a numpy array."""
        t = np.asarray(t, dtype=float)
        p = self.packed()
        out = np.array([signal_eval(self.code, p, float(ti)) for ti in t.ravel()])
        out = out.reshape(t.shape + (3,))
        return out[..., 0], out[..., 1], out[..., 2]


@numba.njit(cache=True)
def signal_eval(kind, p, t):
    """Value f(t), integral F(t) = int_0^t f, and derivative f'(t) of a packed signal."""
    if kind == 0:
        return p[0], p[0] * t, 0.0
    if kind == 1:
        t0, a, b, rise = p[0], p[1], p[2], p[3]
        d = b - a
        if t <= t0:
            return a, a * t, 0.0
        if rise <= 0.0 or t >= t0 + rise:
            return b, a * t + d * (t - t0 - 0.5 * rise), 0.0
        x = (t - t0) / rise
        s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
        S = x * x * x * x * (2.5 - 3.0 * x + x * x)
        ds = 30.0 * x * x * (1.0 - x) * (1.0 - x) / rise
        return a + d * s, a * t + d * rise * S, d * ds
    if kind == 2:
        t0, t1, a, b = p[0], p[1], p[2], p[3]
        if t <= t0:
            return a, a * t, 0.0
        slope = (b - a) / (t1 - t0)
        if t >= t1:
            return b, a * t + 0.5 * (b - a) * (t1 - t0) + (b - a) * (t - t1), 0.0
        x = t - t0
        return a + slope * x, a * t + 0.5 * slope * x * x, slope
    # sine
    off, amp, freq, ph = p[0], p[1], p[2], p[3]
    w = 2.0 * math.pi * freq
    if w == 0.0:
        v = off + amp * math.sin(ph)
        return v, v * t, 0.0
    return (
        off + amp * math.sin(w * t + ph),
        off * t + amp / w * (math.cos(ph) - math.cos(w * t + ph)),
        amp * w * math.cos(w * t + ph),
    )
