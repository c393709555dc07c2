"""The validated ranges: where every scenario value has been run and checked, as one table.

Outside a range a value is still physical (the schema's own checks, scenario.py, refuse what
is not), but no engine's model, default setting or tolerance was validated there: the Kane
reference becomes stiff (Omega = 1e9 rad/s steps at ~1e-9 s), MuJoCo and PyBullet lose their
contact (a wheel below the 1 mm collision margin), the compare tolerances no longer hold.
The CLI refuses such a scenario in one line naming the field and the range, unless ``--force``
is given: then it prints one warning line per value and runs (docs/scenarios.md).

The ranges are about an order of magnitude around the paper's robot (section 4: Mw 1.25 kg,
Mp 4.4 kg, Mg 2.4 kg, Rw 0.17 m, Rg 0.05 m, Omega 1500 rad/s, u3 15 rad/s) and cover every
built-in scenario and every case of the cross-validation suite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["RANGES", "HARD", "Range", "violations", "check", "LimitError"]


@dataclass(frozen=True)
class Range:
    lo: float
    hi: float
    unit: str
    why: str = ""
    zero: bool = False  # 0 is allowed besides [lo, hi] (a mass or radius that is absent)

    def holds(self, v: float) -> bool:
        return (self.zero and v == 0.0) or self.lo <= v <= self.hi

    def text(self) -> str:
        return ("0 or " if self.zero else "") + f"[{self.lo:g}, {self.hi:g}] {self.unit}".rstrip()


# field -> validated range (closed). Signals: every level of the channel (a constant's value, a
# step's before/after, a ramp's start/end, a sine's offset and amplitude) against the channel's
# range, and their times and frequencies against inputs.time / inputs.frequency / inputs.rise.
RANGES: dict[str, Range] = {
    "duration": Range(0.0, 100.0, "s", "the longest run validated (the built-ins run 10 s)"),
    "params.g": Range(0.0, 30.0, "m/s^2"),
    "params.Mw": Range(0.05, 50.0, "kg"),
    "params.Mp": Range(1e-3, 100.0, "kg", zero=True),
    "params.Mg": Range(1e-3, 50.0, "kg", zero=True),
    "params.Rw": Range(0.02, 2.0, "m", "PyBullet's 1 mm collision margin; MuJoCo's minimum inertia"),
    "params.Rg": Range(1e-3, 1.0, "m", "0: the bare disk", zero=True),
    "initial.q1": Range(-100.0, 100.0, "rad"),
    "initial.q3": Range(-100.0, 100.0, "rad"),
    "initial.q7": Range(-math.pi, math.pi, "rad"),
    "initial.q4": Range(-1000.0, 1000.0, "m"),
    "initial.q5": Range(-1000.0, 1000.0, "m"),
    "initial.u1": Range(-50.0, 50.0, "rad/s"),
    "initial.u2": Range(-50.0, 50.0, "rad/s"),
    "initial.u3": Range(-100.0, 100.0, "rad/s"),
    "initial.Omega": Range(-1e4, 1e4, "rad/s", "the rotor speed; the paper's is 1500 rad/s"),
    "inputs.T1eq": Range(-10.0, 10.0, "rad/s"),
    "inputs.T2": Range(-50.0, 50.0, "N m"),
    "inputs.time": Range(0.0, 100.0, "s"),
    "inputs.frequency": Range(0.0, 100.0, "Hz"),
    "inputs.rise": Range(1e-4, 100.0, "s"),
    "friction.mu": Range(0.0, 10.0, "N m"),
    "friction.v_eps": Range(1e-4, 1.0, "rad/s"),
    "friction.mu_yaw": Range(0.0, 10.0, "N m s"),
    "friction.mu_pitch": Range(0.0, 10.0, "N m s"),
    "events.fall_angle_deg": Range(10.0, 85.0, "deg"),
}

# field -> the hard range, refused even with --force: past it the numbers no longer mean a
# robot in double precision (a radius whose square underflows, a rate that turns faster than
# the run loop's 1e-10 s time resolution follows, a compiled set-up that cannot be bounded)
HARD: dict[str, Range] = {
    "duration": Range(0.0, 1e7, "s"),
    "params.g": Range(0.0, 1e6, "m/s^2"),
    "params.Mw": Range(1e-9, 1e9, "kg"),
    "params.Mp": Range(1e-9, 1e9, "kg", zero=True),
    "params.Mg": Range(1e-9, 1e9, "kg", zero=True),
    "params.Rw": Range(1e-9, 1e6, "m"),
    "params.Rg": Range(1e-9, 1e6, "m", zero=True),
    "initial.q1": Range(-1e9, 1e9, "rad"),
    "initial.q3": Range(-1e9, 1e9, "rad"),
    "initial.q7": Range(-1e9, 1e9, "rad"),
    "initial.q4": Range(-1e9, 1e9, "m"),
    "initial.q5": Range(-1e9, 1e9, "m"),
    "initial.u1": Range(-1e6, 1e6, "rad/s"),
    "initial.u2": Range(-1e6, 1e6, "rad/s"),
    "initial.u3": Range(-1e6, 1e6, "rad/s"),
    "initial.Omega": Range(-1e10, 1e10, "rad/s"),
    "inputs.T1eq": Range(-1e6, 1e6, "rad/s"),
    "inputs.T2": Range(-1e9, 1e9, "N m"),
    "inputs.time": Range(0.0, 1e9, "s"),
    "inputs.frequency": Range(0.0, 1e6, "Hz"),
    "inputs.rise": Range(1e-9, 1e9, "s"),
    "friction.mu": Range(0.0, 1e9, "N m"),
    "friction.v_eps": Range(1e-9, 1e6, "rad/s"),
    "friction.mu_yaw": Range(0.0, 1e9, "N m s"),
    "friction.mu_pitch": Range(0.0, 1e9, "N m s"),
    "events.fall_angle_deg": Range(0.0, 90.0, "deg"),
}

_LEVELS = ("value", "before", "after", "start", "end", "offset", "amplitude")
_TIMES = ("t0", "t1")


class LimitError(ValueError):
    """A scenario value outside its validated range (without --force); one line naming it."""


def _values(scenario):
    """(field as the user wrote it, table key, value) for every checked value of ``scenario``."""
    yield "duration", "duration", scenario.duration
    for k, v in scenario.params.as_dict().items():
        yield f"params.{k}", f"params.{k}", v
    ini = scenario.initial
    for k in ("q1", "q3", "q7", "q4", "q5", "u1", "u2", "u3", "Omega"):
        yield f"initial.{k}", f"initial.{k}", getattr(ini, k)
    for ch in ("T1eq", "T2"):
        sig = getattr(scenario.inputs, ch)
        for k, v in sig.values.items():
            where = f"inputs.{ch}" if sig.kind == "constant" else f"inputs.{ch}.{k}"
            if k in _LEVELS:
                yield where, f"inputs.{ch}", v
            elif k in _TIMES:
                yield where, "inputs.time", v
            elif k == "frequency":
                yield where, "inputs.frequency", v
            elif k == "rise" and v != 0.0:  # rise = 0 is a true jump (T2 only), not a time scale
                yield where, "inputs.rise", v
    fr = scenario.friction
    if fr.active:
        for k, v in fr.to_spec().items():
            if k != "model":
                yield f"friction.{k}", f"friction.{k}", v
    yield "events.fall_angle_deg", "events.fall_angle_deg", scenario.events.fall_angle_deg


def violations(scenario) -> list[tuple[str, float, Range]]:
    """(field, value, range) for every value of ``scenario`` outside its validated range."""
    return [(where, float(v), RANGES[key]) for where, key, v in _values(scenario)
            if not RANGES[key].holds(float(v))]


def _line(scenario, where: str, v: float, r: Range) -> str:
    return (f"scenario {scenario.name!r}: {where} = {v:g} {r.unit} is outside the validated range "
            f"{r.text()} (docs/scenarios.md)")


def check(scenario, force: bool = False) -> list[str]:
    """Refuse (LimitError, one line, the first value) a scenario outside the validated ranges;
    with ``force``: the warning lines, one per value, and no refusal. Outside the hard ranges
    (HARD) it is refused even with ``force``."""
    for where, key, v in _values(scenario):
        h = HARD[key]
        if not h.holds(float(v)):
            raise LimitError(f"scenario {scenario.name!r}: {where} = {float(v):g} {h.unit} is outside the range "
                             f"{h.text()} that the models can represent in double precision (refused even "
                             f"with --force; docs/scenarios.md)")
    bad = violations(scenario)
    if bad and not force:
        where, v, r = bad[0]
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        raise LimitError(_line(scenario, where, v, r) + more + "; give --force to run it anyway")
    return [_line(scenario, where, v, r) + "; running it anyway (--force)" for where, v, r in bad]
