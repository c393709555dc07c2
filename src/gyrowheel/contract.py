"""The engine contract: what an engine declares about itself and what its stepper does.

Every engine (the Kane reference included) is one package exposing ``ENGINE``, an
:class:`EngineSpec`: its name, the packages it needs, its settings, how to build a stepper
for a scenario, and everything the harness needs to know about it (bench sweep, plot style,
which settings to summarise, which invariant its runs keep, which scenario features it
supports, its model files). The registry (``gyrowheel.engines``) holds one line per engine;
the harness never names an engine. docs/engine_contract.md has the checklist for adding one.

A :class:`Stepper` advances the engine in time and reports the paper's state; the shared run
loop (:mod:`gyrowheel.runloop`) does everything else: the sample grid, stop events and their
messages, progress, resampling and controller ticks.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from .segment import Segment
from .settings import Setting, SettingsError

__all__ = ["EngineSpec", "Stepper", "Segment", "BodyPart", "roundtrip_states", "EngineError", "EngineUnavailable", "SettingsError",
           "Setting", "scenario_features"]


class EngineUnavailable(RuntimeError):
    """The engine's package is not installed; the message says what to install, in one line."""


class EngineError(RuntimeError):
    """The engine cannot run this scenario or these settings; the message says why, in one line."""


class Stepper(Protocol):
    """One run of an engine, built for a scenario (``EngineSpec.build``)."""

    settings: dict  # the effective settings
    dt: float | None  # fixed step (s), or None for an error-controlled integrator
    chunk: float | None  # simulated seconds per advance (None: one sample interval)

    def start(self) -> Segment:
        """The state at t = 0 (one row)."""

    def advance(self, t_target: float, t_want: np.ndarray) -> Segment:
        """Go from the last state reached to ``t_target`` (s); ``t_want`` are the sample times in
        (previous end, t_target] that the run loop wants (rows there avoid interpolation). The
        last row is at ``t_target`` (within 1e-9 dt), or earlier with ``failure`` set."""

    def set_inputs(self, t: float, *values: float) -> None:
        """Hold the model's inputs (``ModelSpec.inputs`` order; the robot: the tilt rate T1eq
        rad/s and the drive torque T2 N m) from time t on, in place of the scenario's signals (a
        controller's zero-order hold)."""

    def stats(self) -> dict:
        """Counters of the run so far (steps, function evaluations, time inside the engine)."""


@dataclass(frozen=True)
class BodyPart:
    """One body of an engine's model, read back from the engine: which of the model's bodies
    it carries (several when the engine welds them into one, none for a massless helper such
    as a prismatic stage or a gimbal), its mass (kg) and its inertia tensor about its own mass
    centre (kg m^2, 3x3, in the axes of the model body's frame). ``placeholder`` is an inertia
    (kg m^2, per axis) the engine needs where the model has none (MuJoCo rejects a zero inertia
    on a moving body), with ``why``."""

    name: str  # the engine's name for it
    carries: tuple  # the model's body names (ModelSpec.bodies)
    mass: float
    inertia: Any  # (3, 3)
    placeholder: float = 0.0
    why: str = ""


def _always(_settings) -> bool:
    return False


def _none_unused(_settings) -> frozenset:
    return frozenset()


@dataclass(frozen=True)
class EngineSpec:
    """Everything an engine declares about itself (see the module docstring)."""

    name: str
    summary: str  # one line: how it models rolling
    # where its error against the reference comes from, one or two sentences: the verdicts'
    # cause column and the README's reading of the numbers both quote it
    error_source: str = ""
    packages: tuple = ()  # ((pip distribution, import module), ...)
    knob: str = "dt"  # the accuracy setting (bench sweeps it)
    settings: dict = field(default_factory=dict)  # {name: Setting}: the engine's own knobs (step, solver, ...)
    # {model: {name: Setting}}: how the engine builds each model (joints, rim geometry, motors,
    # rotor); the settings of a run are the engine's knobs and its model's (``schema(model)``)
    model_settings: dict = field(default_factory=dict)
    build: Callable[..., Stepper] | None = None  # build(scenario, settings) -> Stepper
    doc: str = ""  # docs/engines/<name>.md
    style: dict = field(default_factory=dict)  # matplotlib: color, linestyle, marker
    sweep: tuple = ()  # bench: ((variant label, fixed settings, knob, knob values), ...)
    shown: tuple = ()  # settings shown in the compare table besides the knob
    # settings -> the names these settings make inert (Drake's discrete plant uses no integrator):
    # left out of the tables' settings cells, kept in compare.json
    unused: Callable[[dict], frozenset] = _none_unused
    free_rotor: Callable[[dict], bool] = _always  # the run leaves the rotor free (T + V is the invariant)
    supports: frozenset = frozenset()  # the models' scenario features (ModelSpec.feature_names) this engine runs
    models: tuple = ("gyrover",)  # the benchmark models this engine builds (gyrowheel.models)
    description_files: dict = field(default_factory=dict)  # repo path -> "module:function(params) -> str"
    # {model: "module:function(scenario) -> max error"}: the model's state to the engine's and back
    mapping_roundtrip: dict = field(default_factory=dict)
    # {model: "module:function(stepper) -> [BodyPart]"}: the masses and inertias as the engine
    # holds them after building, read back from the engine (tests/test_bodies.py compares them
    # with the model's body table, ModelSpec.bodies)
    bodies: dict = field(default_factory=dict)
    reference: bool = False  # the analytic reference
    # the arithmetic the engine steps in: float64, or float32 (MuJoCo Warp, MJX on an accelerator);
    # the contract's read-back compares to that precision's rounding
    precision: str = "float64"
    # in the default engine set of compare, bench, sweep and `--engines all` when installed; False:
    # only when named (an engine whose one-by-one runs cost minutes here, e.g. on Warp's CPU device;
    # `gyrowheel engines` says so)
    in_default_set: bool = True
    # "module:function(n_worlds, settings, **options) -> Batcher": the engine steps many scenarios
    # at once (engines/batched.py); None: one by one. ``batch_worlds``: how many grid points a sweep
    # sends to one batched call (its batches of tasks hold that many points of this engine). 64:
    # where a MuJoCo Warp step on the CPU still costs about one world's (70.9 ms at 1 world, 78.6 ms
    # at 64, 174 ms at 512: docs/engines/mujoco_warp.md "Cost"; 31x the one-by-one points per
    # second at 64, docs/bench.md "Batched runs")
    batch: str | None = None
    batch_worlds: int = 64
    # fills the settings a user did not give (name -> string or value) before they are checked:
    # a preset such as "PyBullet's own defaults"; None: the declared defaults
    preset: Callable[[dict], dict] | None = None
    # imports the engine's module (e.g. one that silences a package's import banner)
    importer: Callable[[str], Any] = importlib.import_module

    def versions(self) -> dict:
        """{distribution: version}; EngineUnavailable (one line, the pip name) when missing."""
        from .provenance import package_version

        out = {}
        for dist, module in self.packages:
            try:
                self.importer(module)
            except ModuleNotFoundError as e:
                if e.name and e.name.split(".")[0] != module.split(".")[0]:
                    raise  # a missing dependency of the package: let its own name show
                raise EngineUnavailable(f"engine {self.name!r} needs the Python package {dist!r}"
                                        + (f" (module {module})" if module != dist else "")
                                        + f": pip install {dist}") from None
            out[dist] = package_version(dist)
        return out

    def schema(self, model: str | None = None) -> dict:
        """{name: Setting} of a run on ``model``: the engine's knobs and that model's build knobs;
        without a model, those of every model it builds (for parsing and listing)."""
        out = dict(self.settings)
        for m, knobs in self.model_settings.items():
            if model is None or m == model:
                out.update(knobs)
        return out

    def resolve(self, settings: dict | None, model: str | None = None) -> dict:
        """The effective settings: the given ones (strings or values) checked, the preset (if any)
        filling those not given, the declared defaults the rest; with ``model``, the engine's knobs
        and that model's build knobs (another model's knob is refused as unknown)."""
        from .settings import resolve

        given = dict(settings or {})
        schema = self.schema(model)
        owner = f"engine {self.name!r}"
        if self.preset is not None:
            resolve(owner, schema, given)  # unknown names and bad values first
            given = self.preset(given)
        return resolve(owner, schema, given)

    def make(self, scenario, settings: dict | None = None) -> Stepper:
        """Check the package, the settings and the scenario's features, then build a stepper."""
        self.versions()
        st = self.resolve(settings, getattr(scenario, "model", None))
        self.check_supported(scenario, st)
        return self.build(scenario, st)

    def builds(self, model: str) -> bool:
        """Whether this engine builds the benchmark ``model``: the reference builds every
        registered model that declares a reference stepper, the others those in ``models``."""
        from . import models as registry

        if self.reference:
            return model in registry.MODELS and bool(registry.get(model).reference)
        return model in self.models

    def model_names(self) -> list:
        """The registered models this engine builds."""
        from . import models as registry

        return [m for m in registry.names() if self.builds(m)]

    def check_supported(self, scenario, settings: dict | None = None) -> None:
        """EngineError (one line) when the engine does not build the scenario's model, or the
        scenario needs a feature this engine lacks."""
        model = getattr(scenario, "model", None)
        if model is not None and not self.builds(model):
            raise EngineError(f"engine {self.name!r} does not build model {model!r} (scenario {scenario.name!r}); "
                              f"it builds: {', '.join(self.model_names())}")
        # the reference runs every feature its model's own reference stepper declares
        missing = [] if self.reference else [f for f in scenario_features(scenario) if f not in self.supports]
        if missing:
            raise EngineError(f"engine {self.name!r} does not support {', '.join(missing)} "
                              f"(scenario {scenario.name!r}); see `gyrowheel engines -v`")


def roundtrip_states(scenario):
    """(q (3, nq'), u (3, nu)): the states every mapping round trip checks (``mapping_roundtrip``):
    the scenario's initial state and two asymmetric ones (every coordinate and speed nonzero,
    the lean of both signs), from the model's schema (``roundtrip_states``)."""
    return scenario.spec.schema.roundtrip_states(scenario)


def scenario_features(scenario) -> list:
    """The model's features a scenario uses (``ModelSpec.features``)."""
    return scenario.spec.scenario_features(scenario)


def load_ref(spec: str) -> Any:
    """``"module:attribute"`` -> the attribute."""
    mod, _, attr = spec.partition(":")
    return getattr(importlib.import_module(mod), attr)
