"""Shared test helpers.

Engine tests call :func:`require_engine`: without the engine's package the test is skipped
with the one-line reason, except when ``GYROWHEEL_REQUIRE_ENGINES=1`` (set by .ci/run), where
a missing engine of the ``engines`` extra is a failure, so that CI can never go green by skipping
(an engine installed only by its own extra, ``mjx``, still skips: :func:`require_engine`).
"""

import os

import pytest


def _in_engines_extra(spec) -> bool:
    """The engine's own package (its first) is a dependency of the project or of pyproject's
    ``engines`` extra (what `make test` installs)."""
    import re
    import tomllib
    from pathlib import Path

    doc = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    reqs = doc.get("dependencies", []) + doc["optional-dependencies"]["engines"]
    names = {re.split(r"[<>=!~ \[;]", r, maxsplit=1)[0].lower() for r in reqs}
    return not spec.packages or spec.packages[0][0].lower() in names


def require_engine(name: str):
    """The engine's EngineSpec, or skip (fail under GYROWHEEL_REQUIRE_ENGINES=1) if not installed.
    GYROWHEEL_REQUIRE_ENGINES=1 requires the engines of the ``engines`` extra; an engine with an
    extra of its own only (``mjx``: its cold JAX compile takes minutes per model, docs/engines/mjx.md)
    is skipped with its one-line reason when it is not installed."""
    from gyrowheel import engines

    try:
        spec = engines.spec(name)
        spec.versions()
        return spec
    except engines.EngineUnavailable as e:
        if os.environ.get("GYROWHEEL_REQUIRE_ENGINES") == "1" and _in_engines_extra(engines.spec(name)):
            pytest.fail(f"GYROWHEEL_REQUIRE_ENGINES=1 but {e}")
        pytest.skip(str(e))


@pytest.fixture(scope="session")
def reference():
    """Cached tight Kane reference trajectories: reference(scenario_name, duration, sample)."""
    from gyrowheel import engines, scenarios
    from gyrowheel.kane.engine import REFERENCE_SETTINGS

    cache = {}

    def get(name, duration, sample=1e-3):
        key = (name, duration, sample)
        if key not in cache:
            sc = scenarios.load(name)
            cache[key] = engines.simulate("kane", sc, REFERENCE_SETTINGS, duration=duration, sample=sample)
        return cache[key]

    return get
