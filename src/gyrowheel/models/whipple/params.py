"""The Whipple bicycle's parameters, named and ordered as Meijaard et al. (2007) Table 1 (SI units).

Defaults are the benchmark bicycle of Table 1 (the values also in moorepants/DynamicistToolKit
``dtk/bicycle.py: benchmark_parameters`` and hazelnusse/OBD ``whipple/bikeparameters/benchmark.txt``).
Positions are in the reference configuration (upright, straight, rear contact at the origin),
ground axes x forward, y right, z down, so the mass centres above the ground have z < 0. The
inertia tensors are about each body's mass centre in those axes (tensor entries: the product of
inertia I_xz is minus the integral of x z dm, as Appendix A uses it). The wheels are axisymmetric
about their axles: I_zz = I_xx.

Each field has a unit, a *validated* range (the box in which tests/models/whipple compare the
derivation with Meijaard's Appendix A formulas at random parameter sets: where the model is
trusted and tested) and a *hard* range (physically impossible beyond: negative masses,
non-positive radii, a steer axis tilted to the horizontal). The inertia tensors are also
checked as a whole: principal moments non-negative, each at most the sum of the other two.
A hard violation raises :class:`ParamsError`, whose message names the field;
:meth:`Params.outside_validated` lists the fields outside their validated ranges.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

__all__ = ["Params", "ParamsError", "FIELDS", "TABLE", "FieldInfo", "BENCHMARK"]


class ParamsError(ValueError):
    """A parameter is outside its hard range; the message names the field."""


@dataclass(frozen=True)
class FieldInfo:
    unit: str
    description: str
    validated: tuple[float, float]  # closed
    hard: tuple[float, float]  # the open interval (lo, hi) unless listed in closed_lo
    closed_lo: bool = False  # hard lower bound itself allowed (e.g. a zero mass)


_INF = math.inf
# name -> FieldInfo, in Table 1's order
TABLE: dict[str, FieldInfo] = {
    "w": FieldInfo("m", "wheel base", (0.5, 2.0), (0.0, _INF)),
    "c": FieldInfo("m", "trail", (-0.1, 0.3), (-_INF, _INF)),
    "lam": FieldInfo("rad", "steer axis tilt (pi/2 - head angle)", (-0.2, 0.6), (-math.pi / 2, math.pi / 2)),
    "g": FieldInfo("m/s^2", "gravity", (0.0, 25.0), (0.0, _INF), closed_lo=True),
    "rR": FieldInfo("m", "rear wheel radius", (0.1, 0.8), (0.0, _INF)),
    "mR": FieldInfo("kg", "rear wheel mass", (0.1, 10.0), (0.0, _INF), closed_lo=True),
    "IRxx": FieldInfo("kg m^2", "rear wheel inertia about a diameter (= IRzz)", (0.001, 1.0), (0.0, _INF), closed_lo=True),
    "IRyy": FieldInfo("kg m^2", "rear wheel inertia about its axle", (0.002, 2.0), (0.0, _INF), closed_lo=True),
    "xB": FieldInfo("m", "rear frame mass centre, x", (-0.5, 1.5), (-_INF, _INF)),
    "zB": FieldInfo("m", "rear frame mass centre, z (down)", (-2.0, 0.0), (-_INF, _INF)),
    "mB": FieldInfo("kg", "rear frame and rider mass", (5.0, 150.0), (0.0, _INF), closed_lo=True),
    "IBxx": FieldInfo("kg m^2", "rear frame inertia xx", (0.1, 30.0), (0.0, _INF), closed_lo=True),
    "IByy": FieldInfo("kg m^2", "rear frame inertia yy", (0.1, 40.0), (0.0, _INF), closed_lo=True),
    "IBzz": FieldInfo("kg m^2", "rear frame inertia zz", (0.1, 20.0), (0.0, _INF), closed_lo=True),
    "IBxz": FieldInfo("kg m^2", "rear frame inertia xz (tensor entry)", (-10.0, 10.0), (-_INF, _INF)),
    "xH": FieldInfo("m", "front frame mass centre, x", (0.0, 2.0), (-_INF, _INF)),
    "zH": FieldInfo("m", "front frame mass centre, z (down)", (-2.0, 0.0), (-_INF, _INF)),
    "mH": FieldInfo("kg", "front frame (fork, handlebar) mass", (0.1, 20.0), (0.0, _INF), closed_lo=True),
    "IHxx": FieldInfo("kg m^2", "front frame inertia xx", (1e-4, 1.0), (0.0, _INF), closed_lo=True),
    "IHyy": FieldInfo("kg m^2", "front frame inertia yy", (1e-4, 1.0), (0.0, _INF), closed_lo=True),
    "IHzz": FieldInfo("kg m^2", "front frame inertia zz", (1e-4, 1.0), (0.0, _INF), closed_lo=True),
    "IHxz": FieldInfo("kg m^2", "front frame inertia xz (tensor entry)", (-0.5, 0.5), (-_INF, _INF)),
    "rF": FieldInfo("m", "front wheel radius", (0.1, 0.8), (0.0, _INF)),
    "mF": FieldInfo("kg", "front wheel mass", (0.1, 10.0), (0.0, _INF), closed_lo=True),
    "IFxx": FieldInfo("kg m^2", "front wheel inertia about a diameter (= IFzz)", (0.001, 1.0), (0.0, _INF), closed_lo=True),
    "IFyy": FieldInfo("kg m^2", "front wheel inertia about its axle", (0.002, 2.0), (0.0, _INF), closed_lo=True),
}
FIELDS: tuple[str, ...] = tuple(TABLE)


@dataclass(frozen=True)
class Params:
    """Meijaard et al. (2007) Table 1; defaults: the benchmark bicycle."""

    w: float = 1.02
    c: float = 0.08
    lam: float = math.pi / 10
    g: float = 9.81
    rR: float = 0.3
    mR: float = 2.0
    IRxx: float = 0.0603
    IRyy: float = 0.12
    xB: float = 0.3
    zB: float = -0.9
    mB: float = 85.0
    IBxx: float = 9.2
    IByy: float = 11.0
    IBzz: float = 2.8
    IBxz: float = 2.4
    xH: float = 0.9
    zH: float = -0.7
    mH: float = 4.0
    IHxx: float = 0.05892
    IHyy: float = 0.06
    IHzz: float = 0.00708
    IHxz: float = -0.00756
    rF: float = 0.35
    mF: float = 3.0
    IFxx: float = 0.1405
    IFyy: float = 0.28

    def __post_init__(self) -> None:
        for name in FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParamsError(f"params.{name}: expected a number, got {v!r}")
            if not math.isfinite(v):
                raise ParamsError(f"params.{name}: must be finite, got {v!r}")
            object.__setattr__(self, name, float(v))
            info = TABLE[name]
            lo, hi = info.hard
            below = v < lo if info.closed_lo else v <= lo
            if below or v >= hi:
                left = "[" if info.closed_lo else "("
                raise ParamsError(f"params.{name}: {v!r} {info.unit} is outside the physical range "
                                  f"{left}{lo:g}, {hi:g}) ({info.description})")
        _check_wheel(self, "IRxx", "IRyy", "rear wheel")
        _check_wheel(self, "IFxx", "IFyy", "front wheel")
        _check_frame(self, "IBxx", "IByy", "IBzz", "IBxz", "rear frame")
        _check_frame(self, "IHxx", "IHyy", "IHzz", "IHxz", "front frame")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The 26 fields in Table 1's order."""
        return FIELDS

    def as_dict(self) -> dict[str, float]:
        """The fields by name, in Table 1's order."""
        return {name: getattr(self, name) for name in FIELDS}

    def replace(self, **changes: float) -> "Params":
        """A copy with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)

    def outside_validated(self) -> list[str]:
        """The fields outside their validated ranges (empty for the benchmark)."""
        out = []
        for name in FIELDS:
            lo, hi = TABLE[name].validated
            if not lo <= getattr(self, name) <= hi:
                out.append(name)
        return out

    @staticmethod
    def units() -> dict[str, str]:
        return {name: info.unit for name, info in TABLE.items()}


def _check_wheel(p: Params, xx: str, yy: str, what: str) -> None:
    # axisymmetric: principal moments (Ixx, Iyy, Ixx); Iyy <= Ixx + Izz = 2 Ixx (Ixx <= Ixx + Iyy holds)
    Ixx, Iyy = getattr(p, xx), getattr(p, yy)
    if Iyy > 2.0 * Ixx * (1.0 + 1e-12):
        raise ParamsError(f"params.{yy}: the {what}'s inertia about its axle ({Iyy!r}) exceeds the sum of the "
                          f"other two principal moments (2 {xx} = {2 * Ixx!r}): no such body")


def principal_xz(Ixx: float, Izz: float, Ixz: float) -> tuple[float, float]:
    """The principal moments of the xz block [[Ixx, Ixz], [Ixz, Izz]] (larger first)."""
    mean = 0.5 * (Ixx + Izz)
    rad = math.hypot(0.5 * (Ixx - Izz), Ixz)
    return mean + rad, mean - rad


def _check_frame(p: Params, xx: str, yy: str, zz: str, xz: str, what: str) -> None:
    Ixx, Iyy, Izz, Ixz = (getattr(p, n) for n in (xx, yy, zz, xz))
    I1, I2 = principal_xz(Ixx, Izz, Ixz)
    tol = 1e-12 * max(Ixx, Iyy, Izz, abs(Ixz), 1e-300)
    if I2 < -tol:
        raise ParamsError(f"params.{xz}: the {what}'s inertia tensor is not positive semi-definite "
                          f"({xz}^2 = {Ixz * Ixz!r} > {xx} {zz} = {Ixx * Izz!r})")
    # triangle inequalities on the principal moments (I1, I2, Iyy): I1 - I2 <= Iyy <= I1 + I2
    if Iyy > I1 + I2 + tol:
        raise ParamsError(f"params.{yy}: the {what}'s {yy} = {Iyy!r} exceeds the sum of the other two principal "
                          f"moments ({I1 + I2!r}): no such body")
    if Iyy < I1 - I2 - tol:
        raise ParamsError(f"params.{yy}: the {what}'s {yy} = {Iyy!r} is less than the difference of the other two "
                          f"principal moments ({I1 - I2!r}): no such body")


BENCHMARK = Params()
