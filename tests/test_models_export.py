"""`gyrowheel models --scenario FILE --out DIR`: the model files each engine builds for a user's
scenario, written out, and the same text as the engine's own run of that scenario uses."""

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import require_engine

import gyrowheel
from gyrowheel import engines
from gyrowheel.contract import load_ref

EXE = Path(sys.executable).with_name("gyrowheel")
ROOT = Path(__file__).resolve().parents[1]

# a robot that is not the paper's: heavier rotor, bigger wheel (every file must show it)
MY_CASE = """name = "my_case"
duration = 0.5
[params]
Mg = 3.0
Rw = 0.2
Rg = 0.06
[initial]
q2 = 0.2
"""


def _run(*args, cwd=None):
    return subprocess.run([str(EXE), "models", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    case = d / "my_case.toml"
    case.write_text(MY_CASE)
    out = d / "out"
    r = _run("--scenario", str(case), "--out", str(out))
    assert r.returncode == 0, r.stderr
    return case, out, r.stdout


def test_every_model_file_is_written_for_the_scenarios_parameters(exported):
    case, out, stdout = exported
    sc = gyrowheel.load_scenario(case)
    expect = gyrowheel.description_files(sc)
    assert len(expect) >= 4  # MJCF robot and scene, two URDFs (and Drake's SDF)
    paper = gyrowheel.load_scenario("paper_robot").params
    differ = 0
    for path, text in expect.items():
        f = out / Path(*Path(path).parts[2:])
        assert str(f) in stdout
        assert f.read_text() == text
        differ += text != load_ref(_ref(path))(paper)
    # every robot file (all but MJCF's scene.xml, which holds options and the floor) is my_case's
    assert differ == len(expect) - 1


def _ref(path):
    return next(sp.description_files[path] for sp in map(engines.spec, engines.names()) if path in sp.description_files)


def _owner(path):
    return next(n for n in engines.names() if path in engines.spec(n).description_files)


def _engine_text(name, sc, path):
    """The text the engine's own stepper builds for ``sc`` at its default settings."""
    st = engines.spec(name).make(sc, {})
    if hasattr(st, "opts"):  # MuJoCo, Drake: the options the stepper compiled the model with
        return load_ref(_ref(path))(sc.params, **st.opts)
    for attr in ("urdf_text", "urdf"):  # PyBullet, Pinocchio: the URDF text it loaded
        if isinstance(getattr(st, attr, None), str):
            return getattr(st, attr)
    pytest.fail(f"{name}: no way to read the model its stepper built")


@pytest.mark.parametrize("path", sorted(p for n in engines.names() for p in engines.spec(n).description_files))
def test_the_written_file_is_what_the_engine_runs(exported, path):
    case, out, _ = exported
    name = _owner(path)
    require_engine(name)
    sc = gyrowheel.load_scenario(case)
    assert (out / Path(*Path(path).parts[2:])).read_text() == _engine_text(name, sc, path)


def test_the_mjcf_pair_loads_from_disk_in_mujoco(exported):
    require_engine("mujoco")
    import mujoco

    _, out, _ = exported
    m = mujoco.MjModel.from_xml_path(str(out / "mjcf" / "scene.xml"))  # scene.xml includes gyrowheel.xml
    assert m.nbody >= 4 and abs(sum(m.body_mass) - (4.4 + 1.25 + 3.0)) < 1e-6  # Mp + Mw + Mg of my_case


def test_out_is_required_outside_the_repository_and_with_a_scenario(tmp_path):
    r = _run(cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--out: required outside" in r.stderr
    assert not (tmp_path / "models").exists()
    r = _run("--scenario", "paper_disk", cwd=ROOT)
    assert r.returncode == 2 and "--out: required with --scenario" in r.stderr
    r = _run("--out", str(tmp_path / "m"), cwd=tmp_path)  # the paper's files, anywhere, with --out
    assert r.returncode == 0 and (tmp_path / "m" / "mjcf" / "scene.xml").is_file()


def test_a_bad_scenario_writes_nothing(tmp_path, capsys):
    from gyrowheel.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text(MY_CASE.replace("Mg = 3.0", "Mg = -3.0"))
    assert main(["models", "--scenario", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "Mg" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
