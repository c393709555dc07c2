"""The Python API (docs/api.md, doctested here), the version, and the capability table."""

import doctest
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from conftest import require_engine

import gyrowheel
from gyrowheel import engines
from gyrowheel.contract import EngineError, SettingsError
from gyrowheel.harness.capabilities import FEATURES
from gyrowheel.harness import capabilities
from gyrowheel.kane.engine import REFERENCE_SETTINGS

ROOT = Path(__file__).resolve().parents[1]
EXE = Path(sys.executable).with_name("gyrowheel")


def test_docs_api_examples_run():
    # every example of docs/api.md, as a user would type it (MuJoCo, Exudyn, PyBullet, Pinocchio run there)
    for name in ("mujoco", "exudyn", "pybullet", "pinocchio"):
        require_engine(name)
    r = doctest.testfile(str(ROOT / "docs" / "api.md"), module_relative=False,
                         optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert r.attempted >= 30  # the page's examples were found and run
    assert r.failed == 0


def test_readme_python_examples_run():
    """README's Python block is doctested: its calls cannot drift from the API (the headline
    example had the arguments of simulate swapped)."""
    require_engine("mujoco")
    r = doctest.testfile(str(ROOT / "README.md"), module_relative=False,
                         optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert r.attempted >= 5 and r.failed == 0


def test_import_is_lazy_and_the_version_is_the_installed_one():
    code = ("import sys, gyrowheel; v = gyrowheel.__version__; "
            "print(v); print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numpy', 'mujoco', 'pybullet', 'pinocchio', 'exudyn', 'pydrake', 'numba', 'scipy') "
            "or m.startswith('gyrowheel.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == metadata.version("gyrowheel")
    assert out[1] == "[]"  # nothing numerical, no engine, no submodule of gyrowheel
    r = subprocess.run([str(EXE), "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"gyrowheel {metadata.version('gyrowheel')}"


def test_the_api_reference_is_the_suites_reference():
    assert gyrowheel.REFERENCE_SETTINGS is REFERENCE_SETTINGS
    ref = gyrowheel.reference("paper_disk", duration=0.2, sample=0.01)
    assert ref.meta["settings"]["rtol"] == 1e-12 and ref.meta["settings"]["atol"] == 1e-12
    assert len(ref) == 21 and ref.stop.reason == "end"
    # the same numbers as the engine call the suite makes
    direct = engines.simulate("kane", gyrowheel.load_scenario("paper_disk"), REFERENCE_SETTINGS, duration=0.2,
                              sample=0.01)
    assert np.array_equal(ref.to_numpy(), direct.to_numpy())


def test_simulate_takes_settings_as_keywords_and_as_a_dict():
    a = gyrowheel.simulate("paper_robot", "kane", duration=0.1, rtol=1e-6)
    b = gyrowheel.simulate("paper_robot", "kane", duration=0.1, settings={"rtol": "1e-6"})
    assert a.meta["settings"]["rtol"] == b.meta["settings"]["rtol"] == 1e-6
    assert np.array_equal(a.to_numpy(), b.to_numpy())
    with pytest.raises(SettingsError, match="no_such_setting"):
        gyrowheel.simulate("paper_robot", "kane", duration=0.1, no_such_setting=1)


def test_to_numpy_and_to_pandas_hold_the_same_numbers():
    import pandas as pd  # the test extra

    tr = gyrowheel.simulate("paper_robot", duration=0.05, sample=0.01)
    x = tr.to_numpy()
    assert x.shape == (6, len(tr.columns)) and np.array_equal(x[:, 2], tr["q2"])
    assert np.array_equal(tr.to_numpy(["u3", "t"]), np.column_stack([tr["u3"], tr.t]))
    df = tr.to_pandas()
    assert isinstance(df, pd.DataFrame) and tuple(df.columns) == tr.columns
    assert np.array_equal(df.to_numpy(), x) and df.attrs["meta"]["engine"] == "kane"
    with pytest.raises(KeyError, match="no column 'q6'"):
        tr.to_numpy(["q6"])


def test_load_scenario_reads_names_files_dicts_and_refuses_the_rest(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nduration = 0.4\n[initial]\nq2 = 0.1\n')
    assert gyrowheel.load_scenario(f).initial.q2 == 0.1
    assert gyrowheel.load_scenario(str(f), duration=0.2).duration == 0.2
    assert gyrowheel.load_scenario({"name": "d", "duration": 1.0}).name == "d"
    sc = gyrowheel.load_scenario("paper_disk")
    assert gyrowheel.load_scenario(sc) is sc
    with pytest.raises(ValueError, match="scenario: expected a name"):
        gyrowheel.load_scenario(3.0)


# ---------------------------------------------------------------- capabilities

def test_docs_capabilities_is_generated_from_the_declarations():
    # regenerate with `gyrowheel engines --markdown > docs/capabilities.md`
    assert (ROOT / "docs" / "capabilities.md").read_text() == capabilities.markdown()


def test_the_table_is_each_engines_supports():
    tab = gyrowheel.capabilities()
    assert list(tab) == engines.names()
    for name, row in tab.items():
        assert set(row) == set(FEATURES)
        assert {f for f, ok in row.items() if ok} == set(engines.spec(name).supports)
    # something is unsupported somewhere (the table tells engines apart)
    assert any(not ok for row in tab.values() for ok in row.values())
    text = capabilities.text_table()
    assert all(f in text for f in FEATURES) and all(n in text.splitlines()[0] for n in engines.names())


def test_preflight_refuses_before_anything_runs(monkeypatch):
    sc = gyrowheel.load_scenario("paper_robot_friction")
    lacking = [n for n in engines.names() if capabilities.unsupported(sc, n)]
    assert lacking, "some engine lacks friction.bearing (the built-in's feature)"
    ran = []
    monkeypatch.setattr(engines, "simulate", lambda *a, **k: ran.append(a) or pytest.fail("ran"))
    with pytest.raises(EngineError, match=f"{lacking[0]} \\(friction.bearing\\)") as e:
        gyrowheel.compare(sc, ["kane", lacking[0]], duration=0.1)
    assert "\n" not in str(e.value) and not ran
    assert lacking[0] not in capabilities.supporting(sc) and "kane" in capabilities.supporting(sc)


def test_engines_command_prints_the_table_and_the_markdown(capsys):
    from gyrowheel.cli import main

    assert main(["engines"]) == 0 and capabilities.text_table() in capsys.readouterr().out
    assert main(["engines", "--markdown"]) == 0 and capsys.readouterr().out == capabilities.markdown()


def test_simulate_command_refuses_an_unsupported_scenario_in_one_line(tmp_path):
    sc = gyrowheel.load_scenario("paper_robot_friction")
    name = next(n for n in engines.names() if capabilities.unsupported(sc, n))
    out = tmp_path / "x.csv"
    r = subprocess.run([str(EXE), "simulate", "--engine", name, "--scenario", "paper_robot_friction",
                        "--duration", "0.1", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and not out.exists()
    assert r.stderr.count("\n") == 1 and "friction.bearing" in r.stderr


def test_readme_shows_the_generated_capability_table():
    lines = capabilities.markdown().splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("| feature | kane"))
    j = i
    while j < len(lines) and lines[j].startswith("|"):
        j += 1
    assert "\n".join(lines[i:j]) in (ROOT / "README.md").read_text()


def test_a_scenario_name_the_system_refuses_is_a_value_error():
    """Found by the long fuzz profile after the stop's fixes (bench/results/fuzz_commands_2026-12-20.json):
    load_scenario('x' * 300) was an OSError (ENAMETOOLONG from pathlib's is_file), not a
    ValueError naming the scenario; a name with a NUL byte likewise."""
    for bad in ("x" * 300, "a\x00b"):
        with pytest.raises(ValueError, match="scenario"):
            gyrowheel.load_scenario(bad)
