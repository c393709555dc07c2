"""The bicycle's scenario schema: [params], [initial], [inputs], [events] (docs/scenarios.md).

Schema (SI; angles in rad, or in degrees with the ``_deg`` form of a key)::

    model = "whipple"
    [params]   w, c, lam, g, rR, mR, IRxx, ...   # any subset of Meijaard's Table 1; the rest the benchmark's
    [initial]  v, roll, steer, roll_rate, steer_rate, yaw, x, y   # missing: 0 (v: 5 m/s)
               # v is Meijaard's forward speed: the rear wheel rate is -v / rR; the pitch, the yaw,
               # pitch and front wheel rates follow from the constraints
    [inputs]   T_phi, T_delta, T_theta            # constant torques, N m (roll, steer, rear wheel)
    [events]   fall_angle_deg = 60.0              # the bicycle has fallen when |roll| reaches it
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ...modelspec import schema_error as _err
from ...modelspec import schema_number as _number
from ...modelspec import schema_table as _table
from .params import FIELDS, TABLE, Params, ParamsError  # noqa: F401 (Params: the spec reads it here)

__all__ = ["Initial", "Inputs", "Events", "TABLES", "FEATURES", "FEATURE_HELP", "parse", "defaults", "to_dict",
           "conservative", "features", "check_limits", "roundtrip_states", "LimitError", "DEFAULT_FALL_DEG",
           "RANGES"]

TABLES = ("params", "initial", "inputs", "events")
DEFAULT_FALL_DEG = 60.0
_ANGLES = ("roll", "steer", "yaw")
FEATURES = ("inputs.T_phi", "inputs.T_delta", "inputs.T_theta")
FEATURE_HELP = {
    "inputs.T_phi": "`[inputs] T_phi`: a roll torque on the rear frame from the ground (N m, Meijaard's f_phi)",
    "inputs.T_delta": "`[inputs] T_delta`: a steer torque between the rear and front frames (N m)",
    "inputs.T_theta": "`[inputs] T_theta`: a torque on the rear wheel from the rear frame about its axle "
                      "(N m; forward drive is negative)",
}
# validated ranges of the initial state and inputs (the parameters': params.TABLE): the speeds
# of Meijaard's Table 2 (0..10 m/s) and beyond to 12, leans and steers the nonlinear model has
# been run at (tests/models/whipple), a run of up to 100 s
RANGES = {
    "duration": (0.0, 100.0, "s"),
    "initial.v": (-12.0, 12.0, "m/s"),
    "initial.roll": (-math.radians(45.0), math.radians(45.0), "rad"),
    "initial.steer": (-math.radians(45.0), math.radians(45.0), "rad"),
    "initial.roll_rate": (-10.0, 10.0, "rad/s"),
    "initial.steer_rate": (-20.0, 20.0, "rad/s"),
    "initial.yaw": (-100.0, 100.0, "rad"),
    "initial.x": (-1e4, 1e4, "m"),
    "initial.y": (-1e4, 1e4, "m"),
    "inputs.T_phi": (-100.0, 100.0, "N m"),
    "inputs.T_delta": (-50.0, 50.0, "N m"),
    "inputs.T_theta": (-100.0, 100.0, "N m"),
}


class LimitError(ValueError):
    """A scenario outside the validated ranges (one line naming the field and the range)."""


@dataclass(frozen=True)
class Initial:
    """Meijaard's state at t = 0: forward speed v (m/s), roll, steer, yaw (rad), their rates
    (rad/s), the rear contact point (m); the pitch and the dependent rates follow."""

    v: float = 5.0
    roll: float = 0.0
    steer: float = 0.0
    roll_rate: float = 0.0
    steer_rate: float = 0.0
    yaw: float = 0.0
    x: float = 0.0
    y: float = 0.0


@dataclass(frozen=True)
class Inputs:
    """Constant torques, N m: roll (ground on rear frame), steer (rear on front frame), rear wheel."""

    T_phi: float = 0.0
    T_delta: float = 0.0
    T_theta: float = 0.0


@dataclass(frozen=True)
class Events:
    fall_angle_deg: float = DEFAULT_FALL_DEG


def parse(data: dict, ctx: str) -> dict:
    """The bicycle's parts of a scenario: params, initial, inputs, events."""
    pvals = {}
    for k, v in _table(data, "params", ctx).items():
        if k not in FIELDS:
            raise _err(f"{ctx}: params.{k}", f"unknown key; known: {', '.join(FIELDS)}")
        pvals[k] = _number(v, f"{ctx}: params.{k}")
    try:
        params = Params(**pvals)
    except ParamsError as e:
        raise _err(ctx, str(e)) from None

    itab = _table(data, "initial", ctx)
    names = [f.name for f in Initial.__dataclass_fields__.values()]
    known = names + [a + "_deg" for a in _ANGLES]
    ivals = {}
    for k, v in itab.items():
        if k not in known:
            raise _err(f"{ctx}: initial.{k}", f"unknown key; known: {', '.join(known)}")
        if k.endswith("_deg"):
            base = k[:-4]
            if base in itab:
                raise _err(f"{ctx}: initial.{k}", f"give {base} or {k}, not both")
            ivals[base] = math.radians(_number(v, f"{ctx}: initial.{k}"))
        else:
            ivals[k] = _number(v, f"{ctx}: initial.{k}")
    initial = Initial(**ivals)

    inputs = {}
    for k, v in _table(data, "inputs", ctx).items():
        if k not in Inputs.__dataclass_fields__:
            raise _err(f"{ctx}: inputs.{k}", f"unknown key; known: {', '.join(Inputs.__dataclass_fields__)} "
                                             "(constant torques, N m)")
        inputs[k] = _number(v, f"{ctx}: inputs.{k}")

    evals = {}
    for k, v in _table(data, "events", ctx).items():
        if k != "fall_angle_deg":
            raise _err(f"{ctx}: events.{k}", "unknown key; known: fall_angle_deg")
        fa = _number(v, f"{ctx}: events.{k}")
        if not 0.0 < fa < 90.0:
            raise _err(f"{ctx}: events.{k}", f"must lie in (0, 90) deg, got {fa!r}")
        evals[k] = fa
    events = Events(**evals)
    if abs(math.degrees(initial.roll)) >= events.fall_angle_deg:
        raise _err(f"{ctx}: initial.roll", f"|roll| {abs(math.degrees(initial.roll)):.6g} deg is already past the "
                                          f"fall angle {events.fall_angle_deg:g} deg (events.fall_angle_deg)")
    if not (abs(initial.steer) < 0.5 * math.pi):
        raise _err(f"{ctx}: initial.steer", f"|steer| must be below 90 deg, got {math.degrees(initial.steer):.6g} deg")
    # the pitch must exist: the front wheel must reach the ground at this roll and steer
    from .dynamics import pitch
    from .packed import pack

    th = pitch(initial.roll, initial.steer, 0.0, pack(params))
    if not math.isfinite(th) or abs(th) > 0.5 * math.pi:
        raise _err(f"{ctx}: initial", f"no pitch puts the front wheel on the ground at roll "
                                      f"{math.degrees(initial.roll):.4g} deg, steer {math.degrees(initial.steer):.4g} deg")
    return dict(params=params, initial=initial, inputs=Inputs(**inputs), events=events, friction=None,
                controller=None, steady_u2=False)


def defaults() -> dict:
    return dict(params=Params(), initial=Initial(), inputs=Inputs(), events=Events(), friction=None,
                controller=None, steady_u2=False)


def to_dict(sc) -> dict:
    return {"params": sc.params.as_dict(), "initial": asdict(sc.initial), "inputs": asdict(sc.inputs),
            "events": asdict(sc.events)}


def conservative(sc) -> bool:
    """No torque: the energy T + V is conserved (the rolling constraints do no work)."""
    i = sc.inputs
    return i.T_phi == 0.0 and i.T_delta == 0.0 and i.T_theta == 0.0


def features(sc) -> list:
    return [f"inputs.{k}" for k, v in asdict(sc.inputs).items() if v != 0.0]


def _values(sc):
    yield "duration", "duration", sc.duration
    for k, v in asdict(sc.initial).items():
        yield f"initial.{k}", f"initial.{k}", v
    for k, v in asdict(sc.inputs).items():
        yield f"inputs.{k}", f"inputs.{k}", v


def check_limits(sc, force: bool = False) -> list:
    """LimitError (one line, the first value) outside the validated ranges (RANGES and
    params.TABLE); with ``force`` the warning lines."""
    bad = []
    for where, key, v in _values(sc):
        lo, hi, unit = RANGES[key]
        if not lo <= float(v) <= hi:
            bad.append(f"scenario {sc.name!r}: {where} = {float(v):g} {unit} is outside the validated range "
                       f"[{lo:g}, {hi:g}] {unit} (docs/scenarios.md)")
    for name in sc.params.outside_validated():
        lo, hi = TABLE[name].validated
        bad.append(f"scenario {sc.name!r}: params.{name} = {getattr(sc.params, name):g} {TABLE[name].unit} is "
                   f"outside the validated range [{lo:g}, {hi:g}] (models/whipple/params.py)")
    if bad and not force:
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        raise LimitError(bad[0] + more + "; give --force to run it anyway")
    return [b + "; running it anyway (--force)" for b in bad]


def roundtrip_states(sc):
    """(q (3, 8), u (3, 3)): the initial state and two asymmetric ones, for mapping round trips
    (the pitch in each solved from the contact constraint)."""
    from .dynamics import pitch
    from .packed import pack

    p = pack(sc.params)
    i = sc.initial
    rows = [(i.x, i.y, i.yaw, i.roll, i.steer, i.roll_rate, -i.v / sc.params.rR, i.steer_rate),
            (0.3, -0.2, 0.4, 0.15, 0.1, 0.6, -20.0, -0.4),
            (-1.1, 0.7, -2.0, -0.25, -0.2, -0.8, -12.0, 0.9)]
    q, u = [], []
    for x, y, yaw, roll, steer, wr, wrr, sr in rows:
        q.append([x, y, yaw, roll, pitch(roll, steer, 0.0, p), steer, 0.3, -0.5])
        u.append([wr, wrr, sr])
    return np.array(q), np.array(u)
