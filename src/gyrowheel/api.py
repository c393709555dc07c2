"""The Python API: the few calls a user scripts with (docs/api.md, doctested).

``load_scenario`` reads a built-in or a TOML file, ``simulate`` runs one engine, ``reference``
runs the analytic Kane reference at the settings every comparison is judged against
(``REFERENCE_SETTINGS``: rtol = atol = 1e-12), ``compare`` runs engines against that
reference and returns their metrics, ``description_files`` renders the model files each engine
builds for a scenario (at its default settings). Every trajectory is a :class:`gyrowheel.trajectory.Trajectory` in the
paper's coordinates (``Trajectory.to_numpy`` / ``to_pandas``).

Nothing here imports an engine's package until that engine runs.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["load_scenario", "simulate", "reference", "compare", "description_files", "engine_names",
           "capabilities", "REFERENCE_SETTINGS"]

from .kane.engine import REFERENCE_SETTINGS  # the settings compare and the test suite judge by


def load_scenario(scenario, *, duration: float | None = None):
    """A :class:`~gyrowheel.scenarios.Scenario` from a built-in name (``"paper_robot"``), a TOML
    file path, a dict in the TOML layout, or a Scenario; ``duration`` (s) replaces its own.
    ScenarioError (a ValueError, one line naming the field) on bad input."""
    from . import scenarios

    if isinstance(scenario, scenarios.Scenario):
        sc = scenario
    elif isinstance(scenario, dict):
        sc = scenarios.from_dict(scenario, source="dict")
    elif isinstance(scenario, (str, Path)):
        sc = scenarios.load(scenario)
    else:
        raise scenarios.ScenarioError(f"scenario: expected a name, a .toml path, a dict or a Scenario, "
                                      f"got {type(scenario).__name__}")
    return sc.with_duration(duration) if duration is not None else sc


def simulate(scenario, engine: str = "kane", *, duration: float | None = None, sample: float = 1e-3,
             settings: dict | None = None, max_wall_s: float | None = None, controller=None,
             **engine_settings):
    """Run ``engine`` on ``scenario`` and return the Trajectory.

    ``settings`` and keyword arguments are the engine's settings (``gyrowheel engines -v`` lists
    them; values or strings), e.g. ``simulate("paper_robot", "mujoco", dt=5e-4)``. ``sample``
    is the output interval (s). The engine refuses a scenario feature it does not support
    (EngineError) and a missing package (EngineUnavailable) before anything runs.
    """
    from . import engines

    st = dict(settings or {})
    st.update(engine_settings)
    sc = load_scenario(scenario, duration=duration)
    return engines.simulate(engine, sc, st, sample=sample, max_wall_s=max_wall_s, controller=controller)


def reference(scenario, *, duration: float | None = None, sample: float = 1e-3):
    """The analytic reference: the Kane engine at ``REFERENCE_SETTINGS`` (error ~1e-11,
    docs/kane.md), the trajectory every engine is compared with."""
    return simulate(scenario, "kane", duration=duration, sample=sample, settings=REFERENCE_SETTINGS)


def compare(scenario, engines=None, *, duration: float | None = None, sample: float = 1e-3,
            settings: dict | None = None, repeats: int = 1, out=None, parents: bool = False, quiet: bool = True):
    """Run the reference and each engine on ``scenario``; a
    :class:`~gyrowheel.harness.compare.Comparison` (``.reference``, ``.results``: one
    ``EngineResult`` per engine with ``status``, ``metrics`` and ``traj``).

    ``engines``: names (default: every engine that supports the scenario's features; one not
    installed comes back with status ``"missing"``). ``settings``: ``{engine: {key: value}}``.
    A named engine that does not support the scenario is refused before any run (EngineError).
    ``out``: also write compare.md/.csv/.json, the trajectories and the plots there (its parent
    folder must exist unless ``parents``; gyrowheel.output says what else is refused).
    """
    from .harness import capabilities
    from .harness.compare import run_compare, write_compare

    sc = load_scenario(scenario, duration=duration)
    if engines is None:
        names = capabilities.supporting(sc)
    else:
        names = [engines] if isinstance(engines, str) else list(engines)
        capabilities.preflight(sc, names)
    cmp = run_compare(sc, names, sample=sample, settings=settings, repeats=repeats, quiet=quiet)
    if out is not None:
        write_compare(cmp, out, parents=parents)
    return cmp


def description_files(scenario, engine: str | None = None) -> dict:
    """``{file name: text}``: the description files (MJCF, URDF, SDF) the engines build for this
    scenario's model and parameters at their default settings (``gyrowheel models --scenario``)."""
    from . import engines
    from .contract import load_ref
    from .harness.descriptions import model_of

    sc = load_scenario(scenario)
    names = engines.names() if engine is None else [engines.spec(engine).name]
    return {path: load_ref(ref)(sc.params) for n in names for path, ref in engines.spec(n).description_files.items()
            if model_of(path) == sc.model}


model_files = description_files  # its name before the model axis (``model`` now means the benchmark model)


def engine_names() -> list:
    """Every registered engine, the reference ``kane`` first."""
    from . import engines

    return engines.names()


def capabilities() -> dict:
    """``{engine: {feature: bool}}`` over ``contract.FEATURES`` (docs/capabilities.md)."""
    from .harness import capabilities as cap

    return cap.table()
