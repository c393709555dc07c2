"""The pendulum's scenario tables: [params] m, l, g; [initial] theta (or theta_deg), omega;
[inputs] tau; [events] max_angle_deg."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from gyrowheel.modelspec import ScenarioError

TABLES = ("params", "initial", "inputs", "events")


@dataclass(frozen=True)
class Params:
    m: float = 1.0  # kg
    l: float = 0.5  # m
    g: float = 9.81  # m/s^2

    @classmethod
    def field_names(cls):
        return tuple(f.name for f in fields(cls))

    def as_dict(self):
        return asdict(self)


@dataclass(frozen=True)
class Initial:
    theta: float = 0.5
    omega: float = 0.0


@dataclass(frozen=True)
class Inputs:
    tau: float = 0.0


@dataclass(frozen=True)
class Events:
    max_angle_deg: float = 170.0


def _tab(data, key, ctx, known):
    t = data.get(key, {})
    if not isinstance(t, dict):
        raise ScenarioError(f"{ctx}: {key}: expected a table")
    out = {}
    for k, v in t.items():
        if k not in known:
            raise ScenarioError(f"{ctx}: {key}.{k}: unknown key; known: {', '.join(known)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(f"{ctx}: {key}.{k}: expected a finite number, got {v!r}")
        out[k] = float(v)
    return out


def parse(data, ctx):
    p = Params(**_tab(data, "params", ctx, Params.field_names()))
    if p.m <= 0 or p.l <= 0:
        raise ScenarioError(f"{ctx}: params: m and l must be positive")
    ini = _tab(data, "initial", ctx, ("theta", "theta_deg", "omega"))
    if "theta_deg" in ini:
        ini["theta"] = math.radians(ini.pop("theta_deg"))
    return dict(params=p, initial=Initial(**ini), inputs=Inputs(**_tab(data, "inputs", ctx, ("tau",))),
                events=Events(**_tab(data, "events", ctx, ("max_angle_deg",))))


def defaults():
    return dict(params=Params(), initial=Initial(), inputs=Inputs(), events=Events())


def to_dict(sc):
    return {"params": sc.params.as_dict(), "initial": asdict(sc.initial), "inputs": asdict(sc.inputs),
            "events": asdict(sc.events)}


def conservative(sc):
    return sc.inputs.tau == 0.0


def check_limits(sc, force=False):
    return []


def roundtrip_states(sc):
    return np.array([[sc.initial.theta], [0.3]]), np.array([[sc.initial.omega], [-1.2]])
