"""`gyrowheel models --scenario FILE --out DIR`: the model files each engine builds for a user's
scenario, written out, and the same text as the engine's own run of that scenario uses."""

import inspect
import math
import re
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


def _without_keyframe(text: str) -> str:
    """The file but its keyframe (the initial state: a viewer's starting pose, not the model)."""
    return re.sub(r"  <keyframe>.*?</keyframe>\n", "", text, flags=re.S)


def _scenario_text(path, sc, keyframe=None):
    """The text for ``sc``: its parameters, and its initial state where the file has a keyframe."""
    fn = load_ref(_ref(path))
    kw = {}
    if "scenario" in inspect.signature(fn).parameters:
        kw = {"scenario": sc, "keyframe": keyframe or sc.name}
    return fn(sc.params, **kw)


def test_every_model_file_is_written_for_the_scenarios_parameters(exported):
    case, out, stdout = exported
    sc = gyrowheel.load_scenario(case)
    expect = gyrowheel.description_files(sc)
    assert len(expect) >= 4  # MJCF robot and scene, two URDFs (and Drake's SDF)
    paper = gyrowheel.load_scenario("paper_robot").params
    differ = 0
    lines = stdout.splitlines()
    assert len(lines) == len(expect)  # one success line per file written
    for path, text in expect.items():
        f = out / Path(*Path(path).parts[2:])
        line = next(x for x in lines if x.startswith(f"wrote {f} ("))  # where, which engine's format, from what
        assert "model gyrover" in line and "scenario 'my_case'" in line
        assert f.read_text() == _scenario_text(path, sc)
        # the API's text (the scenario's parameters) is the same but for the keyframe
        assert _without_keyframe(f.read_text()) == _without_keyframe(text)
        differ += text != load_ref(_ref(path))(paper)
    # every robot file (all but MJCF's scene.xml, which holds options and the floor) is my_case's
    assert differ == len(expect) - 1
    assert "keyframe 'my_case' at its initial state" in next(x for x in lines if "gyrowheel.xml" in x)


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


# my_case is a robot scenario: the robot's files (the bicycle's are its own model's)
@pytest.mark.parametrize("path", sorted(p for n in engines.names() for p in engines.spec(n).description_files
                                        if p.startswith("models/gyrover/")))
def test_the_written_file_is_what_the_engine_runs(exported, path):
    case, out, _ = exported
    name = _owner(path)
    require_engine(name)
    sc = gyrowheel.load_scenario(case)
    # the engine compiles the same model; the keyframe (the scenario's initial state in the file,
    # the paper's in the compiled string) is not part of it: each run sets its own state
    written = (out / Path(*Path(path).parts[2:])).read_text()
    assert _without_keyframe(written) == _without_keyframe(_engine_text(name, sc, path))


def test_the_mjcf_pair_loads_from_disk_in_mujoco(exported):
    require_engine("mujoco")
    import mujoco

    _, out, _ = exported
    m = mujoco.MjModel.from_xml_path(str(out / "mjcf" / "scene.xml"))  # scene.xml includes gyrowheel.xml
    assert m.nbody >= 4 and abs(sum(m.body_mass) - (4.4 + 1.25 + 3.0)) < 1e-6  # Mp + Mw + Mg of my_case


def test_the_mjcf_keyframe_is_the_scenarios_initial_state(exported, tmp_path):
    """my_case leans 0.2 rad (11.46 deg), not the paper's 20 deg: the keyframe holds its own state
    (the one the engine starts from), named after it, or --keyframe NAME."""
    require_engine("mujoco")
    import mujoco
    import numpy as np

    from gyrowheel.engines.mujoco.gyrover import mapping

    case, out, _ = exported
    sc = gyrowheel.load_scenario(case)
    text = (out / "mjcf" / "gyrowheel.xml").read_text()
    assert "20 deg" not in text and "scenario 'my_case'" in text and "lean 11.4592 deg" in text
    m = mujoco.MjModel.from_xml_path(str(out / "mjcf" / "scene.xml"))
    assert m.nkey == 1 and mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, 0) == "my_case"
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    ini = sc.initial
    lay = mapping.layout(sc.params.has_rotor, "ball")
    qpos, qvel = mapping.to_engine(np.array([ini.q1, ini.q2, ini.q3, ini.q4, ini.q5, ini.q7]),
                                   np.array([ini.u1, ini.u2, ini.u3]), 0.0, ini.Omega, sc.params.Rw, lay)
    np.testing.assert_allclose(d.qpos, qpos, atol=1e-15)
    np.testing.assert_allclose(d.qvel, qvel, atol=1e-12)
    assert math.isclose(float(d.qpos[2]), sc.params.Rw * math.cos(0.2), rel_tol=1e-12)  # the centre's height
    # --keyframe NAME names it; only with --out, and a plain name
    r = _run("--scenario", str(case), "--out", str(tmp_path / "k"), "--keyframe", "start", "--only",
             "models/gyrover/mjcf/gyrowheel.xml")
    assert r.returncode == 0 and r.stdout.count("\n") == 1 and "keyframe 'start'" in r.stdout, r.stderr
    assert '<key name="start"' in (tmp_path / "k" / "mjcf" / "gyrowheel.xml").read_text()
    r = _run("--keyframe", "start", cwd=ROOT)
    assert r.returncode == 2 and "--keyframe: only with --out" in r.stderr and r.stderr.count("\n") == 1
    r = _run("--scenario", str(case), "--out", str(tmp_path / "k2"), "--keyframe", 'a"b')
    assert r.returncode == 2 and "--keyframe" in r.stderr and not (tmp_path / "k2").exists()


def test_the_repositorys_files_keep_the_papers_keyframe():
    """The committed models/ (each model's defaults) are unchanged: keyframe 'paper', the paper's state."""
    mjcf = ["models/gyrover/mjcf/gyrowheel.xml", "models/gyrover/mjcf/scene.xml"]
    r = _run("--check", *(x for p in mjcf for x in ("--only", p)), cwd=ROOT)
    assert r.returncode == 0 and "2 file(s)" in r.stdout and "match the generated models" in r.stdout, \
        r.stdout + r.stderr
    text = (ROOT / "models" / "gyrover" / "mjcf" / "gyrowheel.xml").read_text()
    assert '<key name="paper"' in text and "the paper's section 4 initial state (lean 20 deg" in text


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
