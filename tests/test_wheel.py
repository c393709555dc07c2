"""The package as a user installs it: a wheel built from this tree into a fresh venv, outside
the checkout. Its tolerance suite, accuracy targets and scenarios are package data, so `check`
finds them (it looked in the checkout's tests/ folder: installed, every run showed "no case").
The wheel is installed without dependencies; they come from this environment on PYTHONPATH."""

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(ROOT)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.fail(f"pip wheel failed: {r.stderr[-2000:]}")
    wheel = next((tmp / "dist").glob("gyrowheel-*.whl"))
    subprocess.run([sys.executable, "-m", "venv", str(tmp / "venv")], check=True)
    py = tmp / "venv" / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)], check=True)
    env = dict(os.environ, PYTHONPATH=sysconfig.get_paths()["purelib"] + os.pathsep + sysconfig.get_paths()["platlib"])
    return py, env, tmp


def _run(installed, *args):
    py, env, tmp = installed
    return subprocess.run([str(py), *args], capture_output=True, text=True, env=env, cwd=tmp, timeout=600)


def test_the_installed_package_is_not_the_checkout(installed):
    r = _run(installed, "-c", "import gyrowheel; print(gyrowheel.__file__)")
    assert r.returncode == 0, r.stderr
    assert "site-packages" in r.stdout and str(ROOT) not in r.stdout


def test_check_finds_the_installed_suite_and_targets(installed):
    code = ("from gyrowheel.harness import verdict, targets; fs = verdict.suite_files(); "
            "print(len(fs), all('site-packages' in str(f) for f in fs)); "
            "print(targets.targets_for('gyrover', 'paper_robot').values['err_lean_max'])")
    r = _run(installed, "-c", code)
    assert r.returncode == 0, r.stderr
    n, inside = r.stdout.split()[:2]
    assert int(n) >= 3 and inside == "True"
    assert float(r.stdout.split()[2]) == 8.7e-4
    case = [str(p) for p in (installed[2] / "venv").rglob("cross_validation_closed_loop.toml")][0]
    py, env, tmp = installed
    r = subprocess.run([str(py), "-m", "gyrowheel", "check", "--engines", "kane", "--cases", case, "--quiet"],
                       capture_output=True, text=True, env=env, cwd=tmp, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 failed" in r.stdout and "self-check" in r.stdout
