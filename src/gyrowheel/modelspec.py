"""The model contract: what a benchmark model declares about itself.

A model is one package ``gyrowheel.models.<name>`` exposing ``MODEL``, a :class:`ModelSpec`;
the registry (``gyrowheel.models``) holds one line per model. The run loop, the engine
contract, the Trajectory type, the metrics, the scenarios and the harness take from it every
size, name, role, event and rate they need, so that adding a model needs no edit in them
(docs/model_contract.md has the checklist).

State rows: every engine reports, and every Trajectory stores, the model's coordinates
(``coordinates``, including dependent and prescribed ones) followed by its speeds (``speeds``),
in SI units and radians, in the model's own frames and signs (the model's conventions doc).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

__all__ = ["ModelSpec", "Input", "Event", "Body", "diagonal_inertia", "one_line", "ROLES", "ScenarioError", "schema_error", "schema_number", "schema_table"]

# the roles the harness reads by name (metrics err_<role>_max, figures, events); a model maps
# each role it has to one of its columns (``path``: the two ground-plane coordinates of the
# contact point, or of a reference point on the ground)
ROLES = ("lean", "heading", "spin", "path", "lean_rate", "heading_rate", "spin_rate")


MAX_MESSAGE = 400  # characters of an error line; a huge value quoted in it is cut in the middle


def one_line(msg: str, limit: int = MAX_MESSAGE) -> str:
    """``msg`` on one line of at most ``limit`` characters (a 2-million-element array quoted in
    a message keeps its head, which names the field, and its tail)."""
    msg = " ".join(str(msg).split())
    if len(msg) <= limit:
        return msg
    tail, head = 80, limit - 80 - 40  # 40: room for the marker
    return f"{msg[:head]} ... [{len(msg) - head - tail} characters cut] ... {msg[-tail:]}"


class ScenarioError(ValueError):
    """A malformed or unknown scenario; the message names the file or scenario and the key
    (raised by gyrowheel.scenarios and by each model's scenario schema), on one short line."""

    __module__ = "gyrowheel.scenarios"  # where users import it from

    def __init__(self, msg="", *args):
        super().__init__(one_line(msg), *args)


def schema_error(where: str, msg: str) -> ScenarioError:
    """``ScenarioError("<where>: <msg>")``: the one form of a scenario schema's messages."""
    return ScenarioError(f"{where}: {msg}")


def schema_number(v, where: str) -> float:
    """A finite number from a scenario file, else ScenarioError naming ``where``."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise schema_error(where, f"expected a number, got {v!r}")
    if not math.isfinite(v):
        raise schema_error(where, f"must be finite, got {v!r}")
    return float(v)


def schema_table(data: dict, key: str, ctx: str) -> dict:
    """The table ``key`` of a scenario file (empty when absent), else ScenarioError."""
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise schema_error(f"{ctx}: {key}", f"expected a table, got {v!r}")
    return v


@dataclass(frozen=True)
class Input:
    """One input of the model: ``kind`` is ``torque`` (N m), ``rate`` (a prescribed rate, rad/s)
    or ``angle`` (a prescribed angle, rad)."""

    name: str
    kind: str
    unit: str
    doc: str = ""


@dataclass(frozen=True)
class Event:
    """A stop event on one column: the run stops where |column| reaches ``limit(scenario)`` (rad
    or the column's unit), located on the interpolant. ``reason`` is ``fall`` (the model's domain
    of interest ends: the robot or bicycle has fallen) or ``domain`` (the equations are singular
    beyond). ``message(value, t)`` is the one-line stop message."""

    reason: str
    column: str
    limit: Callable[[Any], float]
    message: Callable[[float, float], str]


@dataclass(frozen=True)
class Body:
    """One rigid body of a model, as every engine builder must build it (``ModelSpec.bodies``).

    ``inertia`` is the 3x3 tensor (kg m^2) about the body's mass centre in the axes of its
    ``frame`` (a frame of the model's conventions doc); ``centre`` is the mass centre (m) in that
    frame, or in the model's reference configuration when the frame says so. ``joint`` says
    how it moves relative to its parent and ``drive`` what moves that joint: "free", "torque"
    (an input torque), "prescribed" (an input angle or rate) or "motor" (held at a speed).
    """

    name: str
    frame: str
    mass: float  # kg
    inertia: tuple  # ((Ixx, Ixy, Ixz), (Ixy, Iyy, Iyz), (Ixz, Iyz, Izz)), kg m^2, about the mass centre
    centre: tuple = (0.0, 0.0, 0.0)  # m
    parent: str = ""
    joint: str = ""
    drive: str = "free"

    @property
    def diagonal(self) -> tuple:
        """(Ixx, Iyy, Izz), kg m^2: the principal moments when the frame's axes are principal."""
        return tuple(self.inertia[i][i] for i in range(3))


def diagonal_inertia(a: float, b: float, c: float) -> tuple:
    """The tensor diag(a, b, c) as ``Body.inertia`` holds it."""
    return ((a, 0.0, 0.0), (0.0, b, 0.0), (0.0, 0.0, c))


def _no_rates(x: np.ndarray, scenario) -> np.ndarray:
    return np.zeros_like(np.atleast_2d(x))


@dataclass(frozen=True)
class ModelSpec:
    """Everything a benchmark model declares (see the module docstring)."""

    name: str
    summary: str  # one line: what the model is
    coordinates: tuple  # names of the coordinates in the state rows (independent, dependent, prescribed)
    speeds: tuple  # names of the speeds in the state rows
    roles: dict  # role -> column name (or a tuple of two for ``path``)
    inputs: tuple = ()  # Input, in the order a controller and ``Stepper.set_inputs`` give them
    dependent: tuple = ()  # coordinates and speeds that follow from the constraints
    prescribed: tuple = ()  # coordinates that follow from an input (e.g. a prescribed tilt)
    units: dict = field(default_factory=dict)  # column -> unit ("rad", "m", "rad/s", "m/s")
    params: Any = None  # the parameters class (field_names(), as_dict(), units)
    events: tuple = ()  # Event
    # d/dt of the rows' coordinates from a state row (cubic Hermite between engine rows); rows
    # (n, n_state) -> (n, n_state) with the rates in the coordinate columns listed in ``hermite``
    coordinate_rates: Callable[[np.ndarray, Any], np.ndarray] = _no_rates
    hermite: tuple = ()  # indices of the coordinate columns interpolated by cubic Hermite (others linearly)
    # (scenario, t, q, u, spin) -> {column: (n,)}: the invariant columns (e.g. "energy", "jacobi")
    invariants: Callable[..., dict] | None = None
    invariant_names: dict = field(default_factory=dict)  # column -> what it is, for labels
    initial_row: Callable[[Any], np.ndarray] | None = None  # scenario -> the state row at t = 0
    rate_scale: Callable[[Any], float] | None = None  # scenario -> the fastest rate, rad/s (budget probes)
    features: Callable[[Any], list] | None = None  # scenario -> the features it uses (EngineSpec.supports)
    feature_names: tuple = ()  # every feature the model has
    feature_help: dict = field(default_factory=dict)  # feature -> what it is, one line
    # the scenario schema: a module with TABLES (its table names in a scenario file), parse(data, ctx)
    # -> {part: value} (params, initial, inputs, events, ... as the Scenario's fields), defaults(),
    # to_dict(scenario) -> {table: ...}, conservative(scenario) -> bool (the invariant is conserved)
    schema: Any = None
    # the model's package: its built-in scenarios are package/scenarios/*.toml, its tolerance suite
    # package/cases/cross_validation*.toml (shipped as package data), its docs resources
    package: str = ""
    reference: str = ""  # "module:function(scenario, settings) -> Stepper" (the engine "kane")
    # (trajectory, scenario) -> {"t", "loads", "tilt", "total"}: the power (W) the inputs and
    # friction feed into the invariant, from the trajectory alone (work-corrected drift)
    input_power: Callable[..., dict] | None = None
    # scenario -> the frequency (Hz) of the motion linearised about the initial state's steady motion
    linearised_frequency: Callable[[Any], float] | None = None
    # the modes hook (``gyrowheel modes``): a module with ABOUT (the operating points), PLOT,
    # reference_at(scenario, about) -> (x0, A, B, modes) and boundaries(scenario, about, key, values, at)
    modes: str = ""
    lean_frequency_min_hz: float = 1.0  # the lean oscillation's frequency is sought above this (metrics)
    conventions: str = ""  # the doc of the model's frames, coordinates and assumptions
    derivation: str = ""  # the derivation's doc, a resource of ``package`` (the report's appendix)
    default_scenario: str = ""
    # "module:function(params) -> tuple[Body]": the bodies every engine builds (masses, inertias,
    # frames, which joints are driven); one place per model, read by the builders and the tests
    bodies: str = ""
    # the module that prints the derivation into the compiled equations (``gyrowheel codegen``):
    # generate_source() -> str, write() -> Path, GENERATED_PATH
    codegen: str = ""

    @property
    def state(self) -> tuple:
        """The row names: coordinates then speeds."""
        return tuple(self.coordinates) + tuple(self.speeds)

    @property
    def nq(self) -> int:
        return len(self.coordinates)

    @property
    def n_state(self) -> int:
        return len(self.coordinates) + len(self.speeds)

    def index(self, column: str) -> int:
        """The row index of a state column; KeyError naming the model's columns."""
        try:
            return self.state.index(column)
        except ValueError:
            raise KeyError(f"model {self.name!r} has no state column {column!r}; "
                           f"known: {', '.join(self.state)}") from None

    def role(self, role: str):
        """The column (or columns) that plays ``role``, or None where the model has none."""
        return self.roles.get(role)

    def input_names(self) -> tuple:
        return tuple(i.name for i in self.inputs)

    def scenario_features(self, scenario) -> list:
        return list(self.features(scenario)) if self.features is not None else []

    def rates(self, x: np.ndarray, scenario) -> np.ndarray:
        return self.coordinate_rates(np.atleast_2d(np.asarray(x, dtype=float)), scenario)

    def fastest_rate(self, scenario, row: np.ndarray) -> float:
        """The fastest rate of the motion (rad/s) for a first, probing advance."""
        r = max(1.0, float(np.max(np.abs(row[self.nq:]))) if self.n_state > self.nq else 1.0)
        if self.rate_scale is not None:
            r = max(r, float(self.rate_scale(scenario)))
        return r if math.isfinite(r) else 1.0
