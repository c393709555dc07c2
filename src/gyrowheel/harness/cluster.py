"""Many independent runs on Dask distributed, written to a tidy CSV as they finish, resumable.

:func:`run_tasks` is the one place where the harness runs many tasks (``gyrowheel sweep``,
``gyrowheel modes``). By default it starts an embedded local cluster on 127.0.0.1, one worker
process per core, one thread each, and closes it afterwards; ``scheduler="tcp://HOST:PORT"``
runs the same tasks on an existing Dask cluster instead (its workers must import the same
gyrowheel); ``workers=0`` runs them in this process, without Dask, and so does ``workers=1`` (a
local cluster of one worker process would compute the same on one core, after its start-up).

- **Start-up** (the local cluster): the workers start in a background thread (:class:`LocalStart`)
  with Dask's profiler and GIL monitor off; each loads what the tasks need once (``warm``, a
  :class:`.cluster_warm.WarmPlugin`: numba caches, engine imports) before its first batch; with
  ``overlap`` (the sweep's) this process runs tasks itself meanwhile, one at a time, and hands
  the rest to the workers once they are up.

- **Batches**: consecutive tasks go to a worker together (a batch is one Dask task), so that the
  scheduler's cost per task (about a millisecond) stays small against the runs.
- **Resumable**: a task whose key is already in ``out_csv`` is not run again. Rows are appended
  (flushed and fsynced) as each batch finishes, so Ctrl-C keeps everything that finished; a
  torn last line (a kill mid-write) is dropped on the next start, and a task with fewer rows
  than it returned (column ``task_rows``) runs again.
- **Nothing lost, nothing twice**: a batch's rows are written only when the whole batch came
  back; a worker that dies mid-batch has that batch rescheduled by Dask on another worker (up
  to ``distributed.scheduler.allowed-failures`` times); the writer keeps the keys it has
  written and writes no key twice.
- **Failures**: a task whose function raises writes no row (so a rerun tries it again); the
  others go on, and :class:`TaskError` is raised at the end naming the first failure.

CSV cells: numbers as ``repr`` (exact round trip), dicts and lists as JSON, None as empty; the
rows returned are always the parsed CSV form, so a first run and a rerun return the same rows.
"""

from __future__ import annotations

import atexit
import csv
import io
import json
import math
import os
import re
import sys
import time
import traceback
import warnings
from pathlib import Path

from ..output import check_target, write_file

__all__ = ["run_tasks", "TaskError", "read_rows", "default_workers", "auto_batch", "EtaBar", "LocalStart",
           "wait_closed"]

MAX_BATCH = 64  # tasks per Dask task at most (load balance and progress granularity)
BATCHES_PER_WORKER = 8  # aim for at least this many batches per worker (load balance)
_INT = re.compile(r"[+-]?\d+")
# each row carries how many rows its task returned, so that a task cut short by a kill is seen
ROWS_COLUMN = "task_rows"


class TaskError(RuntimeError):
    """Some tasks raised; their keys have no rows (a rerun tries them again)."""


class ClusterError(OSError):
    """The cluster cannot run the tasks: no Dask scheduler answers at the address (within
    HANDSHAKE_S), or no worker has been left for NO_WORKER_S; the rows finished so far are kept."""


HANDSHAKE_S = 30.0  # connect and Dask handshake with --scheduler, s
NO_WORKER_S = 60.0  # how long the sweep waits with tasks left and no worker at all, s
POLL_S = 2.0  # how often the wait for results looks at the workers, s


def connect(scheduler: str, timeout: float | None = None):
    """A distributed.Client of the scheduler at ``scheduler``, or ClusterError within
    ``timeout`` + 5 s: something that listens there but does not speak Dask's protocol (an HTTP
    server) would otherwise hold the handshake for minutes, past the client's own time-out."""
    import threading

    from distributed import Client

    timeout = HANDSHAKE_S if timeout is None else timeout
    box = {}

    def attempt():
        try:
            box["client"] = Client(scheduler, timeout=timeout)
        except BaseException as e:  # noqa: BLE001 - handed to the caller's thread
            box["error"] = e

    th = threading.Thread(target=attempt, name="gyrowheel-connect", daemon=True)
    th.start()
    th.join(timeout + 5.0)
    if th.is_alive():
        raise ClusterError(f"no Dask scheduler answered within {timeout + 5.0:g} s (something there accepts the "
                           "connection but does not complete Dask's handshake: is it a Dask scheduler?)")
    if "error" in box:
        e = box["error"]
        if isinstance(e, (OSError, TimeoutError)):
            raise ClusterError(f"cannot connect: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}") from None
        raise e
    return box["client"]


def _n_workers(client) -> int:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - the scheduler itself went away: no worker either
        return 0


def results(client, futures, *, no_worker_s: float | None = None, poll_s: float = POLL_S):
    """Yield the futures as they finish, like ``as_completed``, but raise ClusterError when
    tasks are left and the cluster has had no worker for ``no_worker_s`` (every worker died
    and none came back: Dask would wait for one forever)."""
    from distributed import wait

    no_worker_s = NO_WORKER_S if no_worker_s is None else no_worker_s
    pending = set(futures)
    since = None
    while pending:
        try:
            done, pending = wait(list(pending), timeout=poll_s, return_when="FIRST_COMPLETED")
        except TimeoutError:  # distributed.wait raises when nothing finished within the poll
            done = set()
        yield from done
        if done:
            since = None
            continue
        if _n_workers(client) > 0:
            since = None
        elif since is None:
            since = time.monotonic()
        elif time.monotonic() - since > no_worker_s:
            raise ClusterError(f"no Dask worker left for {no_worker_s:g} s with {len(pending)} batch(es) not run; "
                               "the finished rows are kept, start workers and run the same command again")


# ---------------------------------------------------------------- cells and the CSV file

def _cell(v) -> str:
    """One CSV cell: exact for floats, JSON for containers, one line always."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "True" if v else "False"
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True, default=_json_default)
    try:
        import numpy as np

        if isinstance(v, np.bool_):
            return "True" if bool(v) else "False"
        if isinstance(v, np.integer):
            return str(int(v))
        if isinstance(v, np.floating):
            return repr(float(v))
    except ImportError:  # pragma: no cover - numpy is a dependency
        pass
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, int):
        return str(v)
    return str(v).replace("\r", " ").replace("\n", " ")


def _json_default(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)


def _value(s: str):
    """A CSV cell back to a value: None, bool, JSON container, int, float or str."""
    if s is None or s == "":
        return None
    if s in ("True", "False"):
        return s == "True"
    if s[0] in "[{":
        try:
            return json.loads(s)
        except ValueError:
            return s
    if "." not in s and _INT.fullmatch(s):  # (a cell with a point is never an integer: no regex)
        return int(s)
    try:
        return float(s)
    except ValueError:
        return s


def _key_of(row_cells: dict, key: tuple) -> tuple:
    return tuple(row_cells.get(k, "") for k in key)


def _repair(path: Path) -> None:
    """Drop a torn last line (a kill in the middle of a write)."""
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size == 0:
            return
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return
        fh.seek(0)
        data = fh.read()
        cut = data.rfind(b"\n") + 1
        fh.truncate(cut)


_HEADER_CELL = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")


class RowsError(ValueError):
    """A row file (bench.csv, sweep.csv) that cannot be trusted as a whole: not text, or a header
    that does not name its columns; the message names the file."""


def _warn(msg: str) -> None:
    print(f"gyrowheel: warning: {msg}", file=sys.stderr)


def read_rows(path, parse: bool = True, key: tuple | None = None, warn=_warn, damaged: list | None = None
              ) -> list[dict]:
    """The rows of a CSV written by :func:`run_tasks` (values parsed, or the raw cells), checked:
    the file must be UTF-8 text whose header names its columns (identifiers, and every ``key``
    column), else RowsError naming the file; a row with another number of fields than the
    header, or with a NUL byte, is damaged: reported through ``warn`` (file and line) and
    dropped (its line number appended to ``damaged``), never half-trusted."""
    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        return []
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise RowsError(f"{path}: not a UTF-8 text CSV ({e.reason} at byte {e.start}); move it away to start afresh") from None
    lines = text.splitlines(keepends=True)
    torn = len(lines) > 1 and not lines[-1].endswith("\n")  # a kill in the middle of a write
    if torn:
        warn(f"{path}: line {len(lines)}: torn (no end of line); dropped (its task runs again)")
        if damaged is not None:
            damaged.append(len(lines))
        lines = lines[:-1]
    head = next(csv.reader(lines[:1]), [])
    bad = [h for h in head if not _HEADER_CELL.fullmatch(h)]
    if not head or bad or (key and any(k not in head for k in key)):
        why = (f"header cell {bad[0]!r} is not a column name" if bad else
               f"the header does not name {', '.join(k for k in (key or ()) if k not in head)}" if head else "no header")
        raise RowsError(f"{path}: not a gyrowheel row file ({why}; its first line must be the header); "
                        "move it away to start afresh")
    rows = []
    for n, fields in enumerate(csv.reader(lines[1:]), start=2):
        if not fields:
            continue
        if len(fields) != len(head) or any("\x00" in f for f in fields):
            what = "a NUL byte" if any("\x00" in f for f in fields) else f"{len(fields)} fields for {len(head)} columns"
            warn(f"{path}: line {n}: damaged ({what}); dropped (its task runs again)")
            if damaged is not None:
                damaged.append(n)
            continue
        rows.append(dict(zip(head, fields)))
    if not parse:
        return rows
    return [{k: _value(v) for k, v in r.items()} for r in rows]


class _RowFile:
    """Appends rows to a CSV, growing the header (an atomic rewrite) when a row brings a column."""

    def __init__(self, path: Path | None, key: tuple):
        self.path = path
        self.fields = list(key)
        if path is not None and path.is_file() and path.stat().st_size > 0:
            _repair(path)
            with open(path, newline="") as fh:
                head = next(csv.reader(fh), None)
            if head:
                self.fields = head + [k for k in key if k not in head]
                if len(self.fields) != len(head):
                    self._rewrite()

    def keep(self, cell_rows: list[dict]) -> None:
        """Rewrite the file with only these rows."""
        self._rewrite(cell_rows)

    def _rewrite(self, rows: list[dict] | None = None) -> None:
        old = read_rows(self.path, parse=False, warn=lambda _m: None) if rows is None else rows
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.fields, restval="")
        w.writeheader()
        w.writerows(old)
        write_file(self.path, buf.getvalue(), what="rows")  # atomic; a symlink or FIFO there is refused

    def append(self, cell_rows: list[dict]) -> None:
        if self.path is None or not cell_rows:
            return
        new = [k for r in cell_rows for k in r if k not in self.fields]
        fresh = not self.path.is_file() or self.path.stat().st_size == 0
        if new:
            self.fields += list(dict.fromkeys(new))
            if not fresh:
                self._rewrite()
        check_target(self.path, "rows")  # never appended through a symlink, into a FIFO or a device
        with open(self.path, "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=self.fields, restval="")
            if fresh:
                w.writeheader()
            w.writerows(cell_rows)
            fh.flush()
            os.fsync(fh.fileno())


# ---------------------------------------------------------------- progress

def _dur(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else (f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")


class EtaBar:
    """Progress with the estimated time left: a bar on a terminal, a line per 10 % in logs."""

    def __init__(self, label: str, total: int, enabled: bool = True, stream=None):
        self.label, self.total, self.enabled = label, int(total), enabled
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self._decile = -1

    def __call__(self, done: int, note: str = "") -> None:
        if not self.enabled or self.total <= 0:
            return
        el = time.perf_counter() - self.t0
        eta = el / done * (self.total - done) if done else math.inf
        frac = done / self.total
        txt = f"{self.label} {done}/{self.total}  {_dur(el)} elapsed, {_dur(eta)} left{note}"
        if self.tty:
            n = int(30 * frac)
            self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] " + txt[len(self.label) + 1:] + "   ")
            self.stream.flush()
        elif int(10 * frac) > self._decile:
            self._decile = int(10 * frac)
            self.stream.write(txt + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------- running

def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def auto_batch(n_tasks: int, n_workers: int) -> int:
    """Tasks per batch: at least BATCHES_PER_WORKER batches per worker, at most MAX_BATCH each."""
    return max(1, min(MAX_BATCH, math.ceil(n_tasks / max(1, BATCHES_PER_WORKER * n_workers))))


def _run_batch(fn, batch: list) -> list:
    """On a worker: [(index, True, rows) or (index, False, message)] for each (index, task).
    ``fn.many(tasks) -> [(ok, rows or message)]``, where ``fn`` has it, takes the whole batch at
    once (the sweep's batched engines step its grid points together)."""
    many = getattr(fn, "many", None)
    if many is not None and len(batch) > 1:
        return [(i, ok, payload) for (i, _), (ok, payload) in zip(batch, many([t for _, t in batch]))]
    out = []
    for i, task in batch:
        try:
            rows = fn(task)
            out.append((i, True, list(rows or [])))
        except Exception as e:  # a failing task is reported, the batch goes on
            tb = traceback.format_exception_only(type(e), e)[-1].strip()
            out.append((i, False, tb))
    return out


def _normalise_key(key) -> tuple:
    if isinstance(key, str):
        return (key,)
    key = tuple(key)
    if not key or not all(isinstance(k, str) for k in key):
        raise ValueError(f"key: expected a field name or a tuple of field names, got {key!r}")
    return key


def run_tasks(fn, tasks, *, out_csv, key, scheduler=None, workers=None, quiet=False,
              batch: int | None = None, label: str = "tasks", start: "LocalStart | None" = None,
              warm=None, overlap: bool = False, close_later: bool = False) -> list[dict]:
    """Run ``fn(task) -> [row, ...]`` for every task not yet in ``out_csv``; return every row.

    ``key``: the task field (or tuple of fields) that identifies a task; each row gets the key
    fields of its task where it lacks them. ``out_csv``: the CSV the rows are appended to (None:
    nothing is written and every task runs). ``scheduler``: ``tcp://HOST:PORT`` of a running
    Dask scheduler (default: an embedded local cluster of ``workers`` processes, default one per
    core; ``workers=0``: in this process). ``batch``: tasks per Dask task (default
    :func:`auto_batch`). ``warm``: a picklable callable run once in every worker before its
    first batch (a :class:`WarmPlugin` on the local cluster, ``Client.run`` on ``scheduler``'s
    workers): what every task would otherwise pay on a fresh worker (numba caches, imports).
    ``start``: a :class:`LocalStart` already under way (the caller built its tasks meanwhile; it is
    closed here). ``overlap``: on the local cluster, this process runs tasks itself, one at a
    time, until the workers are up (a small sweep may finish before they are; the sweep's tasks
    take milliseconds to seconds, so the hand-over waits at most one of them). ``close_later``:
    the local cluster of a run that finished closes in the background (:func:`wait_closed`
    joins it; so does the interpreter's exit). Returns the rows
    of ``tasks``, old and new, in task order, as parsed from the CSV form.
    """
    key = _normalise_key(key)
    tasks = list(tasks)
    if workers is not None and (not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers: expected a whole number >= 0, got {workers!r}")
    if batch is not None and (not isinstance(batch, int) or batch < 1):
        raise ValueError(f"batch: expected a whole number >= 1, got {batch!r}")
    task_keys = []
    for t in tasks:
        missing = [k for k in key if k not in t]
        if missing:
            raise ValueError(f"task {t!r:.120}: lacks the key field(s) {', '.join(missing)}")
        task_keys.append(tuple(_cell(t[k]) for k in key))
    if len(set(task_keys)) != len(task_keys):
        raise ValueError(f"tasks: two tasks have the same key ({', '.join(key)})")

    path = Path(out_csv) if out_csv is not None else None
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
    old: dict[tuple, list[dict]] = {}
    damaged: list = []
    if path is not None and path.is_file():
        for r in read_rows(path, parse=False, key=key, damaged=damaged):  # RowsError before anything runs
            old.setdefault(_key_of(r, key), []).append(r)
    rf = _RowFile(path, key)
    if path is not None:
        torn = [k for k, rs in old.items() if any(r.get(ROWS_COLUMN) != str(len(rs)) for r in rs)]
        if torn or damaged:  # a task whose rows were cut short by a kill or damaged runs again
            for k in torn:
                del old[k]
            rf.keep([r for rs in old.values() for r in rs])
    todo = [i for i, k in enumerate(task_keys) if k not in old]
    new: dict[int, list[dict]] = {}
    failures: list[tuple[int, str]] = []

    def take(i: int, ok: bool, payload) -> None:
        if not ok:
            failures.append((i, payload))
            return
        if task_keys[i] in old or i in new:  # never twice (a rescheduled batch that came back late)
            return
        cells = []
        rows = payload or [{}]  # a task without rows still records that it ran
        for r in rows:
            c = {k: _cell(tasks[i][k]) for k in key}
            c[ROWS_COLUMN] = str(len(rows))
            c.update({k: _cell(v) for k, v in r.items() if k not in c})  # the task's key wins
            cells.append(c)
        rf.append(cells)
        new[i] = cells

    if todo:
        _execute(fn, tasks, todo, take, scheduler=scheduler, workers=workers, quiet=quiet, batch=batch,
                 label=label, already=len(tasks) - len(todo), start=start, warm=warm, overlap=overlap,
                 close_later=close_later)
    else:
        if start is not None:
            start.close(wait=not close_later)
        if not quiet:
            print(f"{label}: all {len(tasks)} already in {path}; nothing to run", file=sys.stderr, flush=True)

    out = []
    for i, k in enumerate(task_keys):
        for c in old.get(k, new.get(i, [])):
            out.append({f: _value(v) for f, v in c.items() if f is not None and f != ROWS_COLUMN})
    if failures:
        i, msg = failures[0]
        raise TaskError(f"{label}: {len(failures)} of {len(todo)} task(s) failed (their rows are not written; "
                        f"a rerun tries them again); first, {dict(zip(key, task_keys[i]))}: {msg}")
    return out


def _execute(fn, tasks, todo, take, *, scheduler, workers, quiet, batch, label, already, start=None, warm=None,
             overlap=False, close_later=False) -> None:
    if scheduler is None and start is None and (workers == 0 or (workers or default_workers()) == 1):
        # a local cluster of one worker would only add its start-up and the transfers to this
        # process's own run of the same tasks (one compute process either way)
        bs = batch or 1
        bar = EtaBar(label, len(todo), enabled=not quiet)
        if not quiet:
            print(f"{label}: {len(todo)} to run ({already} done already), in this process"
                  + (" (one worker: this process is it)" if workers != 0 else ""), file=sys.stderr, flush=True)
        done = 0
        try:
            for j in range(0, len(todo), bs):
                for i, ok, payload in _run_batch(fn, [(i, tasks[i]) for i in todo[j:j + bs]]):
                    take(i, ok, payload)
                    done += 1
                bar(done)
        finally:
            bar.close()
        return

    own = None
    if scheduler is None:
        own = start if start is not None else LocalStart(workers or default_workers(), warm=warm)
        n = own.n
    bar = None
    futures = []
    client = None
    finished = False
    try:
        todo = list(todo)
        done = 0
        if own is not None and overlap and not own.ready.is_set():
            # while the local cluster starts (worker processes, imports, the warm-up) this
            # process runs tasks itself, one at a time, until the workers are up
            if not quiet:
                print(f"{label}: {len(todo)} to run ({already} done already); this process runs them while "
                      f"the local cluster of {n} worker process(es) starts", file=sys.stderr, flush=True)
            bar = EtaBar(label, len(todo), enabled=not quiet)
            while todo and not own.ready.is_set():
                i = todo.pop(0)
                for j, ok, payload in _run_batch(fn, [(i, tasks[i])]):
                    take(j, ok, payload)
                done += 1
                bar(done)
            if not todo:
                finished = True
                return
        if own is not None:
            client = own.get()
            where = f"a local cluster of {n} worker process(es)"
        else:
            client = connect(scheduler)
            n = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()))
            where = f"{scheduler} ({n} worker thread(s))"
            if warm is not None:  # the workers there load what the tasks need once, before the first batch
                try:
                    from .cluster_warm import warm_call

                    client.run(warm_call, warm)
                except Exception:  # noqa: BLE001 - a warm-up that fails costs only its time: the tasks say why
                    pass
        bs = batch or auto_batch(len(todo), n)
        chunks = [todo[j:j + bs] for j in range(0, len(todo), bs)]
        if not quiet:
            print(f"{label}: {len(todo)} to run ({already + done} done already), {len(chunks)} batch(es) of up to "
                  f"{bs} on {where}", file=sys.stderr, flush=True)
        if bar is None:
            bar = EtaBar(label, len(todo), enabled=not quiet)
        else:
            bar.total = done + len(todo)
        futures = [client.submit(_run_batch, fn, [(i, tasks[i]) for i in ch], pure=False) for ch in chunks]
        chunk_of = {f.key: ch for f, ch in zip(futures, chunks)}
        for fut in results(client, futures):
            try:
                res = fut.result()
            except Exception as e:  # the batch itself was lost (KilledWorker after the retries)
                msg = traceback.format_exception_only(type(e), e)[-1].strip()
                res = [(i, False, msg) for i in chunk_of[fut.key]]
            for i, ok, payload in res:
                take(i, ok, payload)
                done += 1
            bar(done)
            fut.release()
        finished = True
    except KeyboardInterrupt:
        for f in futures:
            f.cancel()
        raise
    finally:
        if bar is not None:
            bar.close()
        try:
            if client is not None and own is None:
                client.close(timeout=10)
        finally:
            if own is not None:
                own.close(wait=not (close_later and finished))


# ---------------------------------------------------------------- the embedded local cluster

# Dask's own instruments in the worker processes of the embedded cluster, off: the statistical
# profiler samples the task thread's stack every 10 ms and the GIL monitor every 1 ms, both
# taking the GIL from the task (a few per cent of a compute-bound sweep)
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                       "distributed.admin.system-monitor.gil.enabled": False}


class LocalStart:
    """The embedded local cluster, started in a background thread (so that the caller can build
    its tasks, or run some, meanwhile): ``ready`` is set once the workers are up and warm;
    :meth:`get` waits for it and returns the Client (or raises what the start raised);
    :meth:`close` closes both (waiting for a start still under way)."""

    def __init__(self, n: int, warm=None):
        import threading

        # imported here, in the caller's thread: an import in the start thread racing this
        # thread's first task (numba loading its caches, engines imported) stalled both (39 s once)
        import distributed  # noqa: F401
        import distributed.deploy.local  # noqa: F401

        from . import cluster_warm  # noqa: F401

        self.n = int(n)
        self.warm = warm
        self.ready = threading.Event()
        self.client = self.cluster = self.error = None
        self._closed = False
        self._thread = threading.Thread(target=self._start, name="gyrowheel-local-cluster", daemon=True)
        self._thread.start()

    def _start(self) -> None:
        try:
            import dask
            from distributed import Client, LocalCluster

            with warnings.catch_warnings(), dask.config.set(LOCAL_WORKER_CONFIG):
                # the scheduler's HTTP endpoint (health, metrics; the dashboard is off) takes
                # another free port on 127.0.0.1 when 8787 is taken, and says so
                warnings.filterwarnings("ignore", message=r"Port \d+ is already in use", category=UserWarning)
                self.cluster = LocalCluster(n_workers=self.n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                            dashboard_address=None, worker_dashboard_address=None, silence_logs=40)
            self.client = Client(self.cluster)
            if self.warm is not None:
                from .cluster_warm import WarmPlugin

                self.client.register_plugin(WarmPlugin(self.warm))
        except BaseException as e:  # noqa: BLE001 - handed to the caller's thread by get()
            self.error = e
        finally:
            self.ready.set()

    def get(self):
        self._thread.join()
        if self.error is not None:
            raise self.error
        return self.client

    def close(self, wait: bool = True) -> None:
        """Close the client and the cluster (waiting for a start under way); ``wait=False``:
        in a background thread, that :func:`wait_closed` joins (the worker processes take about
        a second to end: the caller draws its plots meanwhile)."""
        if self._closed:
            return
        self._closed = True
        if not wait:
            import threading

            th = threading.Thread(target=self._close, name="gyrowheel-local-cluster-close", daemon=True)
            _CLOSING.append(th)
            th.start()
            return
        self._close()

    def _close(self) -> None:
        self._thread.join()
        try:
            if self.client is not None:
                self.client.close(timeout=10)
        finally:
            if self.cluster is not None:
                self.cluster.close(timeout=10)


_CLOSING: list = []  # the background closes of LocalStart.close(wait=False)


def wait_closed() -> None:
    """Wait for every local cluster closing in the background (and at exit, in any case)."""
    while _CLOSING:
        _CLOSING.pop().join()


atexit.register(wait_closed)
