"""Trajectory CSV round trip, atomic writes, and the model files' sync with the parameters."""

from pathlib import Path

import numpy as np
import pytest

from gyrowheel.harness import descriptions as models
from gyrowheel.models.gyrover import MODEL_FILE_HEADER, DEFAULTS
from gyrowheel.trajectory import Trajectory, write_atomic

ROOT = Path(__file__).resolve().parents[1]


def test_csv_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    tr = Trajectory(t=np.linspace(0, 1, 7), q=rng.normal(size=(7, 6)), u=rng.normal(size=(7, 3)),
                    extra={"slip": rng.normal(size=7)}, meta={"engine": "x", "stop": {"reason": "fall", "t": 1.0},
                                                              "nan": float("nan")})
    p = tr.write_csv(tmp_path / "a.csv")
    back = Trajectory.read_csv(p)
    np.testing.assert_array_equal(back.q, tr.q)  # %.17g is exact for doubles
    np.testing.assert_array_equal(back["slip"], tr["slip"])
    assert back.stop.reason == "fall" and back.meta["engine"] == "x"


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "f.txt"
    with pytest.raises(TypeError):
        write_atomic(target, 12345)  # not a string
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_every_committed_model_file_is_declared_by_an_engine():
    committed = sorted(str(f.relative_to(ROOT)) for f in (ROOT / "models").rglob("*") if f.is_file()
                       and f.suffix in (".xml", ".urdf", ".sdf", ".obj"))
    assert committed and committed == sorted(models.paths())


@pytest.mark.parametrize("path", sorted(models.paths()))
def test_model_files_in_sync_with_parameters(path):
    """Each committed model file equals what gyrowheel.models.gyrover.params generates (regenerate with
    `gyrowheel models`); the generated text carries the do-not-edit header."""
    gens = models.available()
    assert path in gens, f"no generator for {path} in this build"
    committed = (ROOT / path).read_text()
    fresh = gens[path](models.default_params(models.model_of(path)))  # each model's own defaults
    header = MODEL_FILE_HEADER.replace("gyrover", models.model_of(path))
    assert header in "\n".join(fresh.splitlines()[:3])
    assert committed == fresh, f"{path} drifted from the parameters: run `gyrowheel models`"


# the scene (ground, light, solver options) carries no robot parameter; the robot files do
ROBOT_FILES = sorted(p for p in models.paths() if not p.endswith("scene.xml"))


@pytest.mark.parametrize("path", ROBOT_FILES)
def test_model_files_follow_parameter_changes(path):
    """A changed parameter changes the generated file (the generator really reads Params)."""
    gens = models.available()
    assert path in gens
    p = models.default_params(models.model_of(path))
    change = {"gyrover": dict(Mw=1.2345, Rw=0.1789), "whipple": dict(mB=80.5, rR=0.3123)}[models.model_of(path)]
    assert gens[path](p) != gens[path](p.replace(**change))
