"""run_tasks on Dask: resumable CSV, a 2-worker local cluster, an external scheduler, a killed worker.

Every cluster here listens on 127.0.0.1 only, on free ports; scheduler and worker subprocesses
are started in their own process groups and ended in the fixtures' finalizers (also on failure).
The runs are real sweep tasks (``harness.sweep.point_task``: the Kane reference, the engine, the
metrics), kept tiny: short durations and few grid points.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gyrowheel import scenarios
from gyrowheel.harness import cluster, sweep

from conftest import require_engine

VENV_BIN = Path(sys.executable).parent
# columns that are measured times (they differ run to run); every other column must be identical
TIME_COLUMNS = {"ref_wall_s", "sim_wall_s", "task_wall_s", "wall_per_sim_s_median", "wall_per_sim_s_min",
                "realtime_factor", "setup_s_median"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout} s")


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(10)


def _spawn(args, log: Path) -> subprocess.Popen:
    fh = open(log, "w")
    p = subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True, cwd=log.parent)
    fh.close()
    return p


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A `dask scheduler` and two `dask worker` subprocesses on 127.0.0.1 (free ports), shared by
    the tests below (starting a worker costs seconds); yields (address, {name: Popen})."""
    logs = tmp_path_factory.mktemp("dask")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = {}
    try:
        procs["scheduler"] = _spawn([str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                     "--no-dashboard"], logs / "scheduler.log")
        _wait_port(port)
        for name in ("survivor", "victim"):
            procs[name] = _spawn([str(VENV_BIN / "dask"), "worker", addr, "--nthreads", "1", "--no-nanny",
                                  "--no-dashboard", "--host", "127.0.0.1", "--name", name], logs / f"{name}.log")
        _wait_workers(addr, 2)
        yield addr, procs
    finally:
        for p in reversed(list(procs.values())):
            _stop(p)


def _wait_workers(addr: str, n: int) -> None:
    from distributed import Client

    with Client(addr, timeout=30) as c:
        c.wait_for_workers(n, timeout=60)


def _csv_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


# ---------------------------------------------------------------- without Dask: the CSV contract

def _square(task):
    return [{"y": task["x"] ** 2, "note": "a\nb"}, {"y": -0.1, "note": None}]


def _fails_on_3(task):
    if task["x"] == 3:
        raise ValueError("three")
    return [{"y": float(task["x"])}]


def test_csv_resume_torn_line_and_failures(tmp_path):
    out = tmp_path / "t.csv"
    tasks = [{"x": i, "tag": {"k": 1}} for i in range(5)]
    rows = cluster.run_tasks(_square, tasks, out_csv=out, key=("x", "tag"), workers=0, quiet=True)
    assert len(rows) == 10 and rows[0] == {"x": 0, "tag": {"k": 1}, "y": 0, "note": "a b"}
    assert rows[1]["note"] is None and rows[-2]["y"] == 16
    # a rerun runs nothing (a function that would fail proves it) and returns the same rows
    assert cluster.run_tasks(_fails_on_3, tasks, out_csv=out, key=("x", "tag"), workers=0, quiet=True) == rows
    # a torn last line (killed mid-write) is dropped and that task runs again
    text = out.read_text()
    out.write_text(text[:-7])
    again = cluster.run_tasks(_square, tasks, out_csv=out, key=("x", "tag"), workers=0, quiet=True)
    assert again == rows
    assert len(_csv_rows(out)) == 10
    # a failing task writes nothing, the others are kept, and the error names it
    out2 = tmp_path / "f.csv"
    with pytest.raises(cluster.TaskError, match=r"1 of 5 .*'x': '3'.*three"):
        cluster.run_tasks(_fails_on_3, tasks, out_csv=out2, key="x", workers=0, quiet=True)
    assert sorted(r["x"] for r in _csv_rows(out2)) == ["0", "1", "2", "4"]
    with pytest.raises(ValueError, match="same key"):
        cluster.run_tasks(_square, tasks + tasks[:1], out_csv=None, key="x", workers=0, quiet=True)


def _interrupted_at_2(task):
    if task["x"] == 2:
        raise KeyboardInterrupt
    return [{"y": task["x"]}]


def test_ctrl_c_keeps_what_finished(tmp_path):
    out = tmp_path / "c.csv"
    tasks = [{"x": i} for i in range(4)]
    with pytest.raises(KeyboardInterrupt):
        cluster.run_tasks(_interrupted_at_2, tasks, out_csv=out, key="x", workers=0, quiet=True)
    assert [r["x"] for r in _csv_rows(out)] == ["0", "1"]
    rows = cluster.run_tasks(_square, tasks, out_csv=out, key="x", workers=0, quiet=True)
    assert [r["x"] for r in rows] == [0, 1, 2, 2, 3, 3]  # the finished ones kept, the rest run now


# ---------------------------------------------------------------- a 2-worker local cluster

def test_two_worker_local_cluster_gives_the_numbers_of_one_process(tmp_path):
    """Engines with process-global state (PyBullet's engine parameters, numba caches, MuJoCo's
    rollout threads) give bit-identical rows in worker processes, each running several engines
    and settings one after the other, and in this process."""
    for e in ("mujoco", "pybullet"):
        require_engine(e)
    sc = scenarios.load("paper_robot")
    axes = [sweep.parse_grid("initial.u3=10,15"), sweep.parse_grid("pybullet.dt=1e-4,2e-4")]
    tasks, _ = sweep.sweep_tasks(sc, axes, ["kane", "mujoco", "pybullet"], duration=0.3)
    assert len(tasks) == 2 * (1 + 1 + 2)
    one = cluster.run_tasks(sweep.point_task, tasks, out_csv=tmp_path / "one.csv", key=sweep.TASK_KEY,
                            workers=0, quiet=True)
    # overlap off: every task on the workers (with it, this process may run them all while the
    # workers start); the workers warmed up as a sweep's are
    two = cluster.run_tasks(sweep.point_task, tasks[::-1], out_csv=tmp_path / "two.csv", key=sweep.TASK_KEY,
                            workers=2, batch=1, quiet=True, overlap=False,
                            warm=sweep.Warm(sweep.warm_tasks(sc, ["kane", "mujoco", "pybullet"])))
    assert len(one) == len(two) == len(tasks)
    assert all(r["status"] == "ok" for r in one + two)
    def ident(r):
        return json.dumps([r["point"], r["engine"], r["settings"]], sort_keys=True)

    by = {ident(r): r for r in two}
    for r in one:
        s = by[ident(r)]
        diff = [k for k in r if k not in TIME_COLUMNS and not _same(r[k], s.get(k))]
        assert not diff, f"{r['engine']} {r['settings']}: {diff}"
    # something was compared: the contact engines differ from the reference, and not by round-off
    assert all(r["err_q2_max"] > 1e-7 for r in one if r["engine"] in ("mujoco", "pybullet"))


def _non_time(rows: list[dict]) -> dict:
    """{task identity: the row without its measured times}."""
    return {json.dumps([r["point"], r["engine"], r["settings"]]): {k: v for k, v in r.items() if k not in TIME_COLUMNS}
            for r in rows}


def _assert_same_rows(one: list[dict], other: list[dict]) -> None:
    a, b = _non_time(one), _non_time(other)
    assert a.keys() == b.keys()
    for k, r in a.items():
        diff = [c for c in set(r) | set(b[k]) if not _same(r.get(c), b[k].get(c))]
        assert not diff, f"{k}: {[(c, r.get(c), b[k].get(c)) for c in diff]}"


def test_batched_sweep_rows_are_the_one_by_one_rows(tmp_path, monkeypatch):
    """The batched, overlapped path of a sweep (the local cluster started before the tasks are
    built, warmed workers, batches of several points, this process running tasks while the
    workers start) writes the rows that one task at a time in this process writes: every
    column but the measured times identical, bit for bit (the same code computes them from the
    same inputs: no tolerance is needed, and none is allowed), in sweep.csv as in the rows
    returned. A resume of the batched sweep runs nothing."""
    sc = scenarios.load("paper_robot")
    axes = [sweep.parse_grid("initial.u3=6:18:4"), sweep.parse_grid("initial.Omega=800,1400")]
    monkeypatch.setattr(sweep, "EARLY_START_POINTS", 1)  # the early start, at this small grid
    one = sweep.run_sweep(sc, axes, ["kane"], tmp_path / "one", duration=0.4, workers=0, batch=1, quiet=True)
    two = sweep.run_sweep(sc, axes, ["kane"], tmp_path / "two", duration=0.4, workers=2, batch=3, quiet=True)
    assert len(one["rows"]) == len(two["rows"]) == 8 and {r["status"] for r in two["rows"]} == {"ok"}
    _assert_same_rows(one["rows"], two["rows"])
    _assert_same_rows(cluster.read_rows(tmp_path / "one" / "sweep.csv"), cluster.read_rows(tmp_path / "two" / "sweep.csv"))
    before = (tmp_path / "two" / "sweep.csv").read_text()
    again = sweep.run_sweep(sc, axes, ["kane"], tmp_path / "two", duration=0.4, workers=2, quiet=True)
    assert (tmp_path / "two" / "sweep.csv").read_text() == before and len(again["rows"]) == 8


def test_all_on_the_workers_with_batches_gives_the_one_by_one_rows(tmp_path):
    """Batches of several points on warmed workers, none in this process (overlap off): the
    same rows as one by one in this process (the reference shared by the engines of a point
    within a batch, the kane engine's own row against it)."""
    sc = scenarios.load("paper_robot")
    axes = [sweep.parse_grid("initial.u3=5:20:5")]
    tasks, _ = sweep.sweep_tasks(sc, axes, ["kane"], settings={"kane": {}}, duration=0.5)
    tasks += sweep.sweep_tasks(sc, axes, ["kane"], settings={"kane": {"rtol": "1e-8"}}, duration=0.5)[0]
    one = cluster.run_tasks(sweep.point_task, tasks, out_csv=tmp_path / "one.csv", key=sweep.TASK_KEY, workers=0,
                            batch=1, quiet=True)
    two = cluster.run_tasks(sweep.point_task, tasks, out_csv=tmp_path / "two.csv", key=sweep.TASK_KEY, workers=2,
                            batch=4, quiet=True, overlap=False, warm=sweep.Warm(sweep.warm_tasks(sc, ["kane"])))
    assert len(one) == len(two) == 10
    _assert_same_rows(one, two)


def test_one_worker_runs_in_this_process(tmp_path, capsys):
    """--workers 1 on the local cluster: this process runs the tasks (one compute process either
    way; a cluster of one adds only its start-up), the same rows as --workers 0."""
    sc = scenarios.load("paper_robot")
    tasks, _ = sweep.sweep_tasks(sc, [sweep.parse_grid("initial.u3=10,15")], ["kane"], duration=0.3)
    a = cluster.run_tasks(sweep.point_task, tasks, out_csv=None, key=sweep.TASK_KEY, workers=1)
    assert "in this process" in capsys.readouterr().err
    b = cluster.run_tasks(sweep.point_task, tasks, out_csv=None, key=sweep.TASK_KEY, workers=0, quiet=True)
    _assert_same_rows(a, b)


# ---------------------------------------------------------------- an existing Dask cluster

def test_sweep_through_scheduler_subprocesses(dask_cluster, tmp_path):
    addr, _ = dask_cluster
    out = tmp_path / "sw"
    cmd = [str(VENV_BIN / "gyrowheel"), "sweep", "--scenario", "paper_robot", "--grid", "initial.u3=10,15",
           "--grid", "initial.Omega=1000,1500", "--engines", "kane", "--duration", "0.5", "--scheduler", addr,
           "--out", str(out), "--no-plots"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert addr in r.stderr  # it ran on that cluster, not on a local one
    rows = _csv_rows(out / "sweep.csv")
    assert len(rows) == 4 and {x["status"] for x in rows} == {"ok"}
    assert {(x["initial.u3"], x["initial.Omega"]) for x in rows} == {(a, b) for a in ("10.0", "15.0")
                                                                     for b in ("1000.0", "1500.0")}
    assert all(float(x["err_q2_max"]) < 1e-9 for x in rows)  # kane at its defaults against the reference
    before = (out / "sweep.csv").read_text()
    r2 = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r2.returncode == 0 and "nothing to run" in r2.stderr
    assert (out / "sweep.csv").read_text() == before


def test_killed_worker_loses_nothing_and_duplicates_nothing(dask_cluster, tmp_path):
    addr, procs = dask_cluster
    victim = procs["victim"]
    assert victim.poll() is None
    sc = scenarios.load("paper_robot")
    tasks, _ = sweep.sweep_tasks(sc, [sweep.parse_grid("initial.u3=4:20:12")], ["kane"], duration=1.0)
    out = tmp_path / "k.csv"
    seen = {}

    def killer():
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:
            n = len(_csv_rows(out)) if out.is_file() and out.stat().st_size else 0
            if n >= 2:
                seen["rows_at_kill"] = n
                os.killpg(victim.pid, signal.SIGKILL)
                return
            time.sleep(0.02)

    th = threading.Thread(target=killer, daemon=True)
    th.start()
    rows = cluster.run_tasks(sweep.point_task, tasks, out_csv=out, key=sweep.TASK_KEY, scheduler=addr, batch=1,
                             quiet=True)
    th.join(5)
    assert victim.wait(10) is not None and "rows_at_kill" in seen
    assert seen["rows_at_kill"] < len(tasks)  # the kill came mid-sweep
    stored = _csv_rows(out)
    keys = [tuple(r[k] for k in sweep.TASK_KEY) for r in stored]
    assert len(stored) == len(tasks) == len(set(keys)) == len(rows)
    assert {x["status"] for x in stored} == {"ok"}


def test_a_scheduler_address_that_does_not_speak_dask_fails_in_one_line(tmp_path, monkeypatch, capsys):
    """An HTTP server at --scheduler accepts the connection and never completes Dask's handshake;
    the sweep said nothing for 420 s. Now: ClusterError within HANDSHAKE_S + 5 s (2 s here),
    one line naming --scheduler, exit 1, no rows."""
    import http.server

    from gyrowheel.cli import main

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    monkeypatch.setattr(cluster, "HANDSHAKE_S", 2.0)
    try:
        t0 = time.monotonic()
        rc = main(["sweep", "--scenario", "paper_disk", "--grid", "initial.Omega=0,1", "--engines", "kane", "--duration", "0.1",
                   "--scheduler", f"tcp://127.0.0.1:{srv.server_address[1]}", "--out", str(tmp_path / "o"),
                   "--no-plots", "--quiet"])
        took = time.monotonic() - t0
    finally:
        srv.shutdown()
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and took < 60.0
    assert any("--scheduler" in line and "handshake" in line for line in err), err
    assert not (tmp_path / "o" / "sweep.csv").is_file() or len(_csv_rows(tmp_path / "o" / "sweep.csv")) == 0


def test_a_cluster_with_no_worker_left_stops_with_a_message(tmp_path, monkeypatch):
    """A scheduler without any worker (they all died): Dask waits for one forever. run_tasks
    raises ClusterError once none has been there for NO_WORKER_S (3 s here), and writes no row."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    p = _spawn([str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
               tmp_path / "scheduler.log")
    monkeypatch.setattr(cluster, "NO_WORKER_S", 3.0)
    try:
        _wait_port(port)
        sc = scenarios.load("paper_disk").with_duration(0.1)
        tasks, _ = sweep.sweep_tasks(sc, [sweep.parse_grid("initial.Omega=0,1")], ["kane"], duration=0.1)
        out = tmp_path / "rows.csv"
        t0 = time.monotonic()
        with pytest.raises(cluster.ClusterError, match="no Dask worker left for 3 s"):
            cluster.run_tasks(sweep.point_task, tasks, out_csv=out, key=sweep.TASK_KEY, scheduler=addr, batch=1,
                              quiet=True)
        assert time.monotonic() - t0 < 60.0
        assert not out.is_file() or not _csv_rows(out)
    finally:
        _stop(p)
