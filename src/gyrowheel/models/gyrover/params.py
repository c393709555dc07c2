"""Physical parameters of the one-wheel robot (SI units), the single source of truth.

Every model in the project (the Kane reference, the MJCF and URDF files, the Pinocchio and
Exudyn builds) is derived from one :class:`Params`. Conventions: docs/conventions.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

__all__ = ["Params", "DEFAULTS", "ParamsError"]


class ParamsError(ValueError):
    """A physical parameter is out of its domain; the message names the field."""


@dataclass(frozen=True)
class Params:
    """Masses in kg, lengths in m, g in m/s^2; defaults are the paper's section 4 values.

    Derived (docs/conventions.md): thin wheel disk ``I_C = Mw Rw^2 / 4`` about a diameter (``2 I_C``
    about the axle); thin rotor ``I_G = Mg Rg^2 / 4`` about a diameter (``2 I_G`` about its
    spin axis f3); ``M = Mp + Mw + Mg``, all mass centres at the wheel centre C*.
    ``Rg = 0`` keeps the rotor as a point mass with ``I_G = 0``: the paper's bare disk.
    """

    g: float = 9.81
    Mw: float = 1.25
    Mp: float = 4.4
    Mg: float = 2.4
    Rw: float = 0.17
    Rg: float = 0.05

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParamsError(f"params.{f.name}: expected a number, got {v!r}")
            if not math.isfinite(v):
                raise ParamsError(f"params.{f.name}: must be finite, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("Mw", "Mp", "Mg", "Rg"):
            if getattr(self, name) < 0.0:
                raise ParamsError(f"params.{name}: must not be negative, got {getattr(self, name)!r}")
        if self.Rw <= 0.0:
            raise ParamsError(f"params.Rw: the wheel radius must be positive, got {self.Rw!r}")
        if self.Mw <= 0.0:
            raise ParamsError(f"params.Mw: the wheel mass must be positive, got {self.Mw!r}")
        if self.g < 0.0:
            raise ParamsError(f"params.g: must not be negative, got {self.g!r}")

    @property
    def I_C(self) -> float:
        """Wheel inertia about a diameter through C*, kg m^2 (about the axle: 2 I_C)."""
        return self.Mw * self.Rw**2 / 4.0

    @property
    def I_G(self) -> float:
        """Rotor inertia about a diameter through C*, kg m^2 (about its spin axis f3: 2 I_G)."""
        return self.Mg * self.Rg**2 / 4.0

    @property
    def has_rotor(self) -> bool:
        """False for the bare disk (I_G = 0): the rotor is a point mass at the centre."""
        return self.I_G > 0.0

    @property
    def M(self) -> float:
        """Total mass, kg."""
        return self.Mp + self.Mw + self.Mg

    def replace(self, **changes: float) -> "Params":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """The six primary fields, for files and provenance."""
        return dataclasses.asdict(self)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))


DEFAULTS = Params()  # the seed paper's robot (its Table of parameters); the model's defaults
