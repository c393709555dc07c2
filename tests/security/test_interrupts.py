"""Interrupts: SIGINT and SIGTERM end a run with exit 130 / 143 and never record it as done, in
every engine, even one whose own solver catches the exception (Exudyn's did: issue 17, item 7)."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gyrowheel import engines

EXE = Path(sys.executable).with_name("gyrowheel")


def _run_and_signal(args, sig, wait_for: str, timeout: float = 120.0, delay: float = 0.5):
    """Start the command, send ``sig`` once its progress shows it is running, return (rc, err)."""
    p = subprocess.Popen([str(EXE), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    seen = ""
    try:
        while time.monotonic() - t0 < timeout:
            line = p.stderr.readline()
            if not line:
                break
            seen += line
            if wait_for in line:
                time.sleep(delay)
                p.send_signal(sig)
                break
        out, err = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, seen + err


@pytest.mark.parametrize("engine", ["exudyn", "kane"])
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_simulate_interrupted_exits_nonzero_and_writes_nothing(tmp_path, engine, sig, code):
    if not engines.is_available(engine)[0]:
        pytest.skip(f"{engine} is not installed")
    out = tmp_path / "run.csv"
    # a long run (Exudyn: ~0.13 s of wall per simulated second, kane at a tight fixed step)
    extra = ["--set", "kane.method=rk4", "--set", "kane.h=1e-6"] if engine == "kane" else []
    rc, err = _run_and_signal(["simulate", "--engine", engine, "--scenario", "paper_robot", "--duration", "100",
                               "--max-wall", "300", *extra, "--out", str(out)], sig, "s wall)")
    assert rc == code, err[-2000:]
    assert not out.exists()  # an interrupted run is never written as if it were done
    assert "interrupted" in err or "terminated" in err


def test_bench_interrupted_keeps_no_row_of_the_unfinished_configuration(tmp_path):
    if not engines.is_available("exudyn")[0]:
        pytest.skip("exudyn is not installed")
    out = tmp_path / "bench"
    rc, err = _run_and_signal(["bench", "--scenarios", "paper_robot", "--engines", "exudyn", "--duration", "60",
                               "--repeats", "1", "--out", str(out)], signal.SIGINT, "bench [1/",
                              delay=4.0)
    assert rc == 130, err[-2000:]
    table = out / "bench.csv"
    rows = table.read_text().splitlines()[1:] if table.exists() else []
    assert not any("stopped: error" in r for r in rows)  # the interrupted run is not a finished row
