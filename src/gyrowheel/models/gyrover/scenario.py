"""The one-wheel robot's scenario schema: [params], [initial], [inputs], [friction], [events],
[controller] (docs/scenarios.md). The generic keys (model, name, description, duration) are
gyrowheel.scenarios'; this module validates the rest and returns the scenario's parts.

Schema (all SI; angles in rad, or in degrees with the ``_deg`` form of a key)::

    [params]   g, Mw, Mp, Mg, Rw, Rg    # any subset; the rest are the paper's
    [initial]  q1, q2, q3, q4, q5, q7, u1, u2, u3, Omega   # missing = the paper's state
               # u2 = "steady": solved so that udot = 0 at t = 0 (with u1 = 0): a steady turn
    [inputs]   T1eq, T2                 # numbers or signal tables (gyrowheel.signals)
    [friction] model = "none" | "bearing" | "rolling" | "yaw_pitch", and its coefficients
    [events]   fall_angle_deg = 80.0    # the robot has fallen when |q2| reaches it (< 90)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...modelspec import ScenarioError
from ...modelspec import schema_error as _err
from ...modelspec import schema_number as _number
from ...modelspec import schema_table as _table
from ...signals import Signal, SignalError
from .friction import Friction, FrictionError
from .params import Params, ParamsError
from .steady import steady_turn_u2

__all__ = ["InitialState", "Inputs", "Events", "DEFAULT_INITIAL", "DEFAULT_FALL_DEG", "TABLES", "parse",
           "to_dict", "conservative", "features", "FEATURES"]

DEFAULT_INITIAL = dict(q1=0.0, q2=math.radians(20.0), q3=0.0, q4=0.0, q5=0.0, q7=0.0,
                     u1=0.0, u2=0.0, u3=15.0, Omega=1500.0)
# the default fall angle: at 80 deg the centre of the knife-edge wheel is Rw cos 80 = 0.03 m up;
# a real wheel's hub or shell would be on the ground, and the engines' finite-width rims no
# longer touch where the knife edge does, so the comparison ends there
DEFAULT_FALL_DEG = 80.0
# the model's tables in a scenario file
TABLES = ("params", "initial", "inputs", "friction", "events", "controller")
_ANGLES = ("q1", "q2", "q3", "q7")
# scenario features an engine may or may not support (EngineSpec.supports)
FEATURES = ("friction.bearing", "friction.rolling", "friction.yaw_pitch", "inputs.T1eq", "inputs.T2",
            "rotor.free")
# what each feature is in a scenario (docs/scenarios.md, docs/friction.md) or a setting
FEATURE_HELP = {
    "friction.bearing": "`[friction] model = \"bearing\"`: Coulomb torque mu (N m) in the drive bearing, "
                        "wheel against carrier (docs/friction.md)",
    "friction.rolling": "`[friction] model = \"rolling\"`: Coulomb rolling-resistance torque mu (N m) from "
                        "the ground about the axle",
    "friction.yaw_pitch": "`[friction] model = \"yaw_pitch\"`: viscous torques -mu_yaw q1dot about a_z and "
                          "-mu_pitch u3 about the axle (N m s, Xu and Ou 2005)",
    "inputs.T1eq": "`[inputs] T1eq`: a prescribed tilt rate of the gyro (rad/s; q7 moves)",
    "inputs.T2": "`[inputs] T2`: a drive torque on the wheel (N m, reaction on the carrier)",
    "rotor.free": "a setting that leaves the rotor's spin free (no motor holds Omega; T + V is the invariant)",
}


@dataclass(frozen=True)
class InitialState:
    """The paper's state at t = 0: angles rad, q4 q5 m, speeds rad/s (Omega = q8dot)."""

    q1: float = DEFAULT_INITIAL["q1"]
    q2: float = DEFAULT_INITIAL["q2"]
    q3: float = DEFAULT_INITIAL["q3"]
    q4: float = DEFAULT_INITIAL["q4"]
    q5: float = DEFAULT_INITIAL["q5"]
    q7: float = DEFAULT_INITIAL["q7"]
    u1: float = DEFAULT_INITIAL["u1"]
    u2: float = DEFAULT_INITIAL["u2"]
    u3: float = DEFAULT_INITIAL["u3"]
    Omega: float = DEFAULT_INITIAL["Omega"]

    @property
    def q(self) -> tuple:
        return (self.q1, self.q2, self.q3, self.q4, self.q5)

    @property
    def u(self) -> tuple:
        return (self.u1, self.u2, self.u3)


@dataclass(frozen=True)
class Inputs:
    """T1eq(t) = q7dot (rad/s), prescribed tilt rate; T2(t) (N m), drive torque about b3."""

    T1eq: Signal = field(default_factory=lambda: Signal.constant(0.0))
    T2: Signal = field(default_factory=lambda: Signal.constant(0.0))


@dataclass(frozen=True)
class Events:
    fall_angle_deg: float = DEFAULT_FALL_DEG


def parse(data: dict, ctx: str) -> dict:
    """The model's parts of a scenario from its parsed TOML: params, initial, inputs, friction,
    events, controller, steady_u2. ScenarioError (message starting with ``ctx`` and the key)."""
    # params
    ptab = _table(data, "params", ctx)
    pvals = {}
    for k, v in ptab.items():
        if k not in Params.field_names():
            raise _err(f"{ctx}: params.{k}", f"unknown key; known: {', '.join(Params.field_names())}")
        pvals[k] = _number(v, f"{ctx}: params.{k}")
    try:
        params = Params(**pvals)
    except ParamsError as e:
        raise _err(ctx, str(e)) from None

    # initial state
    itab = _table(data, "initial", ctx)
    ivals = dict(DEFAULT_INITIAL)
    known = list(DEFAULT_INITIAL) + [a + "_deg" for a in _ANGLES]
    steady = False
    for k, v in itab.items():
        if k not in known:
            raise _err(f"{ctx}: initial.{k}", f"unknown key; known: {', '.join(known)}")
        if k.endswith("_deg"):
            base = k[:-4]
            if base in itab:
                raise _err(f"{ctx}: initial.{k}", f"give {base} or {k}, not both")
            ivals[base] = math.radians(_number(v, f"{ctx}: initial.{k}"))
        elif k == "u2" and v == "steady":
            steady = True
        else:
            ivals[k] = _number(v, f"{ctx}: initial.{k}")
    if abs(ivals["q2"]) >= 0.5 * math.pi:
        key = "q2_deg" if "q2_deg" in itab else "q2"
        raise _err(f"{ctx}: initial.{key}",
                   f"|lean| must be below 90 deg, got {math.degrees(ivals['q2']):.6g} deg")

    # inputs
    intab = _table(data, "inputs", ctx)
    sig = {}
    for k, v in intab.items():
        if k not in ("T1eq", "T2"):
            raise _err(f"{ctx}: inputs.{k}", "unknown key; known: T1eq, T2")
        try:
            sig[k] = Signal.from_spec(v, f"{ctx}: inputs.{k}")
        except SignalError as e:
            raise ScenarioError(str(e)) from None
    inputs = Inputs(**sig)
    if not inputs.T1eq.is_smooth:
        raise _err(f"{ctx}: inputs.T1eq.rise",
                   "must be positive: a jump in the tilt rate needs an impulsive q7ddot")

    try:
        friction = Friction.from_spec(_table(data, "friction", ctx), f"{ctx}: friction")
    except FrictionError as e:
        raise ScenarioError(str(e)) from None

    etab = _table(data, "events", ctx)
    evals = {}
    for k, v in etab.items():
        if k != "fall_angle_deg":
            raise _err(f"{ctx}: events.{k}", "unknown key; known: fall_angle_deg")
        fa = _number(v, f"{ctx}: events.{k}")
        if not 0.0 < fa < 90.0:
            raise _err(f"{ctx}: events.{k}", f"must lie in (0, 90) deg, got {fa!r}")
        evals[k] = fa
    events = Events(**evals)
    if abs(math.degrees(ivals["q2"])) >= events.fall_angle_deg:
        raise _err(f"{ctx}: initial.q2",
                   f"|lean| {abs(math.degrees(ivals['q2'])):.6g} deg is already past the fall angle "
                   f"{events.fall_angle_deg:g} deg (events.fall_angle_deg)")

    if steady:
        try:
            ivals["u2"] = steady_turn_u2(params, ivals["q2"], ivals["q7"], ivals["u3"], ivals["Omega"])
        except (ValueError, ArithmeticError) as e:  # no real root, or out of float range
            raise _err(f"{ctx}: initial.u2", f"'steady': {e}") from None
        if ivals["u1"] != 0.0:
            raise _err(f"{ctx}: initial.u1", "must be 0 with u2 = 'steady'")

    initial = InitialState(**ivals)
    controller = None
    if "controller" in data:  # validated and designed at load time (models/gyrover/controller.py)
        from .controller import parse as parse_controller

        try:
            controller = parse_controller(data["controller"], ctx, params, initial)
        except ValueError as e:
            raise ScenarioError(str(e)) from None
    return dict(params=params, initial=initial, inputs=inputs, friction=friction, events=events,
                controller=controller, steady_u2=steady)


def defaults() -> dict:
    """The parts of a scenario that gives none of the model's tables (the paper's robot)."""
    return dict(params=Params(), initial=InitialState(), inputs=Inputs(), friction=Friction(), events=Events(),
                controller=None, steady_u2=False)


def to_dict(sc) -> dict:
    """The model's tables of a scenario (TOML/JSON form; u2 is the solved value)."""
    return {
        "params": sc.params.as_dict(),
        "initial": {k: getattr(sc.initial, k) for k in DEFAULT_INITIAL},
        "inputs": {"T1eq": sc.inputs.T1eq.to_spec(), "T2": sc.inputs.T2.to_spec()},
        "friction": sc.friction.to_spec(),
        "events": {"fall_angle_deg": sc.events.fall_angle_deg},
        **({"controller": sc.controller.to_dict()} if sc.controller is not None else {}),
    }


def conservative(sc) -> bool:
    """No friction, T2 = 0, q7 constant: the Jacobi integral is conserved."""
    return (not sc.friction.active) and sc.inputs.T2.is_zero and sc.inputs.T1eq.is_zero


def features(sc) -> list:
    """The FEATURES a scenario uses."""
    out = []
    if sc.friction.active:
        out.append(f"friction.{sc.friction.model}")
    if not sc.inputs.T1eq.is_zero:
        out.append("inputs.T1eq")
    if not sc.inputs.T2.is_zero:
        out.append("inputs.T2")
    return out


def check_limits(sc, force: bool = False) -> list:
    """Against the validated ranges (limits.py): LimitError (one line) outside them, or with
    ``force`` the warning lines."""
    from .limits import check

    return check(sc, force)


def roundtrip_states(sc):
    """(q (3, 6), u (3, 3)): the scenario's initial state and two asymmetric ones (every
    coordinate and speed nonzero, q2 of both signs) for the engines' mapping round trips."""
    import numpy as np

    ini = sc.initial
    q = np.array([[ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7],
                  [0.7, 0.35, 1.1, -0.3, 0.2, 0.4],
                  [-2.1, -0.6, 4.0, 1.5, -0.8, -0.25]])
    u = np.array([[ini.u1, ini.u2, ini.u3], [1.3, -2.2, 14.0], [-0.9, 3.1, -8.0]])
    return q, u
