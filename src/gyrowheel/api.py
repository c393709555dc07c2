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
           "capabilities", "REFERENCE_SETTINGS", "verdicts", "score", "advise", "check", "report", "modes", "sweep"]

from .kane.engine import REFERENCE_SETTINGS  # the settings compare and the test suite judge by


# ---------------------------------------------------------------- the boundary: argument checks
# Every argument is checked here, before any work: a wrong type is a TypeError and a bad value a
# ValueError, each naming the argument; numpy scalars (np.float32, np.int64, ...) are taken
# wherever Python numbers are, and become Python numbers before they go further.

def _plain(v):
    """numpy scalars and arrays (recursively, in dicts, lists and tuples) as Python values."""
    import numpy as np

    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v)
    return v


def _real(v, name: str, *, optional: bool = False, positive: bool = True):
    """A finite real number (numpy scalars included), or None when ``optional``."""
    import math
    import numbers

    import numpy as np

    if v is None and optional:
        return None
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name}: expected a number{' or None' if optional else ''}, got {type(v).__name__}")
    try:
        v = float(v)
    except OverflowError:  # an int beyond any float (10**400)
        raise ValueError(f"{name}: {str(v)[:20]}... is too large for a floating-point number") from None
    if not math.isfinite(v) or (positive and not v > 0):
        raise ValueError(f"{name}: must be a finite{' positive' if positive else ''} number, got {v!r}")
    return v


def _whole(v, name: str, minimum: int = 1) -> int:
    import numbers

    import numpy as np

    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
        raise TypeError(f"{name}: expected a whole number, got {type(v).__name__} {v!r}")
    if int(v) < minimum:
        raise ValueError(f"{name}: must be at least {minimum}, got {int(v)}")
    return int(v)


def _flag(v, name: str) -> bool:
    import numpy as np

    if not isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{name}: expected True or False, got {type(v).__name__}")
    return bool(v)


def _name(v, name: str) -> str:
    if not isinstance(v, str):
        raise TypeError(f"{name}: expected an engine name (a string), got {type(v).__name__}")
    return v


def _mapping(v, name: str, what: str) -> dict:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise TypeError(f"{name}: expected a dict of {what}, got {type(v).__name__}")
    return _plain(v)


def _out(v, name: str = "out"):
    import os

    if v is None or isinstance(v, (str, os.PathLike)):
        return v
    raise TypeError(f"{name}: expected a folder path (str or os.PathLike) or None, got {type(v).__name__}")


def _controller(v):
    """None, or an object with ``rate_hz`` (ticks per second) and ``__call__(t, state)``."""
    if v is None:
        return None
    if not callable(v) or not hasattr(v, "rate_hz"):
        raise TypeError(f"controller: expected a controller (an object with rate_hz and __call__(t, x), as "
                        f"gyrowheel.models.gyrover.control builds), got {type(v).__name__}")
    _real(v.rate_hz, "controller.rate_hz")
    return v


def load_scenario(scenario, *, duration: float | None = None):
    """A :class:`~gyrowheel.scenarios.Scenario` from a built-in name (``"paper_robot"``), a TOML
    file path, a dict in the TOML layout, or a Scenario; ``duration`` (s) replaces its own.
    ScenarioError (a ValueError, one line naming the field) on bad input."""
    from . import scenarios

    duration = _real(duration, "duration", optional=True)
    return scenarios.coerce(_plain(scenario) if isinstance(scenario, dict) else scenario, duration)


def _limits(sc, force) -> None:
    """The scenario's values against its model's validated ranges, as the CLI checks them: a
    LimitError (a ValueError naming the value) outside them, or with ``force`` a warning per
    value; the hard ranges (physically impossible values) hold either way."""
    import warnings

    for line in sc.check_limits(force=_flag(force, "force")):
        warnings.warn(line, stacklevel=3)


def simulate(scenario, engine: str = "kane", *, duration: float | None = None, sample: float = 1e-3,
             settings: dict | None = None, max_wall_s: float | None = None, controller=None,
             force: bool = False, **engine_settings):
    """Run ``engine`` on ``scenario`` and return the Trajectory.

    ``settings`` and keyword arguments are the engine's settings (``gyrowheel engines -v`` lists
    them; values or strings), e.g. ``simulate("paper_robot", "mujoco", dt=5e-4)``. ``sample``
    is the output interval (s). The engine refuses a scenario feature it does not support
    (EngineError) and a missing package (EngineUnavailable) before anything runs. Values outside
    the model's validated ranges are refused as on the command line (``force=True``: warned about;
    the hard ranges hold either way).
    """
    from . import engines

    st = _mapping(settings, "settings", "setting -> value")
    st.update(_plain(engine_settings))
    engine = _name(engine, "engine")
    sample = _real(sample, "sample")
    max_wall_s = _real(max_wall_s, "max_wall_s", optional=True)
    controller = _controller(controller)
    sc = load_scenario(scenario, duration=duration)
    _limits(sc, force)
    return engines.simulate(engine, sc, st, sample=sample, max_wall_s=max_wall_s, controller=controller)


def reference(scenario, *, duration: float | None = None, sample: float = 1e-3):
    """The analytic reference: the Kane engine at ``REFERENCE_SETTINGS`` (error ~1e-11,
    docs/kane.md), the trajectory every engine is compared with."""
    return simulate(scenario, "kane", duration=duration, sample=sample, settings=REFERENCE_SETTINGS)


def compare(scenario, engines=None, *, duration: float | None = None, sample: float = 1e-3,
            settings: dict | None = None, repeats: int = 3, out=None, parents: bool = False, quiet: bool = True,
            targets: dict | None = None, force: bool = False):
    """Run the reference and each engine on ``scenario``; a
    :class:`~gyrowheel.harness.compare.Comparison` (``.reference``, ``.results``: one
    ``EngineResult`` per engine with ``status``, ``metrics`` and ``traj``).

    ``engines``: names (default: every installed engine that builds the scenario's model and
    supports its features, as the CLI; a named one not installed comes back with status
    ``"missing"``). ``repeats``: timed repeats per engine (3, as the CLI). ``settings``: ``{engine: {key: value}}``.
    A named engine that does not support the scenario is refused before any run (EngineError).
    ``targets``: accuracy targets (metric -> value) over the model's, for ``.verdicts()``.
    ``out``: also write compare.md/.csv/.json, the trajectories and the plots there (its parent
    folder must exist unless ``parents``; gyrowheel.output says what else is refused).
    """
    from .harness import capabilities
    from .harness.compare import run_compare, write_compare

    sample = _real(sample, "sample")
    repeats = _whole(repeats, "repeats")
    out = _out(out)
    parents, quiet = _flag(parents, "parents"), _flag(quiet, "quiet")
    settings = _mapping(settings, "settings", "engine -> {setting: value}")
    for k, v in settings.items():
        if not isinstance(k, str) or not isinstance(v, dict):
            raise TypeError(f"settings[{k!r}]: expected engine name -> dict of settings, got {type(v).__name__}")
    if engines is not None and not isinstance(engines, str):
        try:
            engines = list(engines)
        except TypeError:
            raise TypeError(f"engines: expected an engine name or a list of them, got {type(engines).__name__}") from None
        for i, e in enumerate(engines):
            _name(e, f"engines[{i}]")
    sc = load_scenario(scenario, duration=duration)
    _limits(sc, force)
    if engines is None:  # as the CLI: every installed engine that runs the scenario
        from . import engines as _engines

        names = [n for n in capabilities.supporting(sc)
                 if _engines.spec(n).in_default_set and _engines.is_available(n)[0]]
    else:
        names = [engines] if isinstance(engines, str) else engines
        capabilities.preflight(sc, names)
    cmp = run_compare(sc, names, sample=sample, settings=settings, repeats=repeats, quiet=quiet)
    cmp.targets = _targets(targets)
    if out is not None:
        write_compare(cmp, out, parents=parents)
    return cmp


def description_files(scenario, engine: str | None = None) -> dict:
    """``{file name: text}``: the description files (MJCF, URDF, SDF) the engines build for this
    scenario's model and parameters at their default settings (``gyrowheel models --scenario``)."""
    from . import engines
    from .contract import load_ref
    from .harness.descriptions import model_of, render_kwargs

    sc = load_scenario(scenario)
    names = engines.names() if engine is None else [engines.spec(_name(engine, "engine")).name]
    out = {}
    for n in names:
        for path, ref in engines.spec(n).description_files.items():
            if model_of(path) == sc.model:
                fn = load_ref(ref)
                out[path] = fn(sc.params, **render_kwargs(fn, sc, None))  # the scenario's own keyframe too
    return out


model_files = description_files  # its name before the model axis (``model`` now means the benchmark model)


def engine_names() -> list:
    """Every registered engine, the reference ``kane`` first."""
    from . import engines

    return engines.names()


def capabilities() -> dict:
    """``{engine: {feature: bool}}`` over ``contract.FEATURES`` (docs/capabilities.md)."""
    from .harness import capabilities as cap

    return cap.table()


def _targets(targets) -> dict:
    """{metric: value} checked (numpy scalars taken); ValueError naming the target."""
    from .harness.targets import parse_target

    t = _mapping(targets, "targets", "metric -> value")
    return dict(parse_target(f"{k}={_real(v, f'targets[{k!r}]', positive=False)!r}") for k, v in t.items())


def verdicts(result, targets: dict | None = None) -> list:
    """Both verdicts per engine (docs/verdicts.md) of a comparison: a ``compare()`` result, a
    compare.json path or its dict. Each Verdict has ``accurate`` (against the model's accuracy
    targets, ``targets`` over them) and ``unchanged`` (against the tolerance suite)."""
    from .harness import verdict
    from .harness.compare import Comparison, check_doc, load_doc

    if isinstance(result, Comparison):
        return result.verdicts(_targets(targets))
    if isinstance(result, dict):
        doc = check_doc(_plain(result), "result")
    elif isinstance(result, (str, Path)):
        p = Path(result)
        doc = load_doc(p / "compare.json" if p.is_dir() else p)
    else:
        raise TypeError(f"result: expected a compare() result, a compare.json path or dict, got {type(result).__name__}")
    return verdict.of_comparison(doc, {**doc.get("targets", {}), **_targets(targets)})


def score(data, scenario, *, columns: dict | None = None, targets: dict | None = None, out=None,
          parents: bool = False):
    """Score a trajectory from any program against the reference (gyrowheel.harness.score):
    ``data`` a .csv/.npz/.parquet path, a DataFrame, a dict of arrays or a Trajectory;
    ``columns`` maps the model's names to the table's. A :class:`~gyrowheel.harness.score.Score`
    (``.metrics``, ``.missing``, ``.verdict``); ``out``: also write score.json and score.md."""
    from .harness.score import score as _score
    from .harness.score import write_score

    cols = _mapping(columns, "columns", "model name -> table column")
    s = _score(data, scenario, columns=cols, targets=_targets(targets))
    if _out(out) is not None:
        write_score(s, out, parents=_flag(parents, "parents"))
    return s


def advise(scenario, targets: dict | None = None, engines=None, *, bench_dir="out/bench", run: bool = False):
    """Per engine, the cheapest bench settings meeting every accuracy target, or the closest
    (gyrowheel.harness.advise): ``([Advice], Targets)``."""
    from .harness.advise import advise as _advise

    if engines is not None:
        engines = [engines] if isinstance(engines, str) else [_name(e, "engines[]") for e in engines]
    return _advise(scenario, _targets(targets), engines, bench_dir=_out(bench_dir, "bench_dir"),
                   run=_flag(run, "run"))


def check(cases=None, engines=None, *, targets: dict | None = None, progress=None) -> dict:
    """The tolerance suite (``gyrowheel check``): every case of ``cases`` (files or folders;
    default every model's) on the installed ``engines``; the report dict (cases with both
    verdicts, counts, versions, provenance)."""
    from .harness import check as _check

    files = _check.case_files([str(c) for c in ([cases] if isinstance(cases, (str, Path)) else cases)]
                              if cases is not None else None)
    if engines is not None:
        engines = [engines] if isinstance(engines, str) else [_name(e, "engines[]") for e in engines]
    return _check.run_check(files, engines, progress=progress, targets=_targets(targets))


def report(results, out, *, parents: bool = False, targets: dict | None = None) -> Path:
    """report.md and report.html from stored results (``gyrowheel report``); report.md's path."""
    from .harness.report import write_report

    if _out(results, "results") is None:
        raise TypeError("results: expected the folder of stored results")
    return write_report(results, _out(out), parents=_flag(parents, "parents"), targets=_targets(targets))


def modes(scenario, key: str, values, *, about: str = "upright", engines=None, out=None, parents: bool = False,
          quiet: bool = True) -> dict:
    """The reference's eigenvalues about a steady motion, swept over ``key`` (``gyrowheel
    modes``): the result dict (rows, boundaries); ``engines``: also fit their modes; ``out``:
    also write modes.csv/json/png."""
    import numpy as np

    from .harness.modes import run_modes, write_modes

    sc = load_scenario(scenario)
    vals = [float(_real(v, "values[]", positive=False)) for v in np.atleast_1d(_plain(values))]
    if engines is not None:
        engines = [engines] if isinstance(engines, str) else [_name(e, "engines[]") for e in engines]
    res = run_modes(sc, about, _name(key, "key"), vals, engines, quiet=_flag(quiet, "quiet"))
    if _out(out) is not None:
        write_modes(res, out, parents=_flag(parents, "parents"))
    return res


def sweep(scenario, grid: dict, engines=("kane",), out=None, *, duration: float | None = None,
          workers: int | None = None, scheduler: str | None = None, parents: bool = False, quiet: bool = True) -> dict:
    """Every engine at every grid point on Dask (``gyrowheel sweep``): ``grid`` maps a scenario
    key to its values (``{"initial.u3": [5, 10, 15]}``); rows into ``out``/sweep.csv (resumable)."""
    from .harness.sweep import run_sweep

    if not isinstance(grid, dict) or not grid:
        raise TypeError("grid: expected a dict of scenario key -> list of values")
    axes = [(_name(k, "grid key"), [v if isinstance(v, str) else _real(v, f"grid[{k!r}][]", positive=False)
                                     for v in _plain(list(vals))]) for k, vals in grid.items()]
    names = [engines] if isinstance(engines, str) else [_name(e, "engines[]") for e in engines]
    if _out(out) is None:
        raise TypeError("out: the sweep's folder is required (its sweep.csv makes it resumable)")
    sc = load_scenario(scenario)
    return run_sweep(sc, axes, names, out, duration=_real(duration, "duration", optional=True),
                     workers=None if workers is None else _whole(workers, "workers", 0), scheduler=scheduler,
                     parents=_flag(parents, "parents"), quiet=_flag(quiet, "quiet"))
