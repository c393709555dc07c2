"""What Drake itself logs during a run: kept in the run's meta, never printed by the engine.

pydrake sends Drake's C++ log (spdlog) to the Python logger ``drake``; with no handler
configured it calls ``logging.basicConfig()`` and so prints, on every build of the robot,
``WARNING:drake:Rigid (non-deformable) half spaces are not currently supported for deformable
contact ...`` (harmless here: no deformable body) on stderr, even under ``--quiet``.

:func:`capture` takes those records while Drake builds and runs: each is kept as a line
``"<level>: <message>"`` (the stepper returns them as ``stats()["engine_log"]``, which
``engines.simulate`` stores in the trajectory's meta), and passed on to the logger
``gyrowheel.engines.drake``, which has a NullHandler: the ``gyrowheel`` command prints its
records as ``gyrowheel: drake: warning: ...`` unless ``--quiet`` (docs/cli.md); a program
using the API sees them through its own logging configuration, if it has one. The root
handler pydrake's ``basicConfig`` would install is removed again.
"""

from __future__ import annotations

import contextlib
import logging

__all__ = ["capture", "LOGGER"]

LOGGER = "gyrowheel.engines.drake"
logging.getLogger(LOGGER).addHandler(logging.NullHandler())


class _Keep(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.records: list = []

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = record.getMessage()
        except Exception:  # noqa: BLE001 - a malformed record must not stop the run
            msg = str(record.msg)
        self.records.append((record.levelno, record.levelname.lower(), msg))


@contextlib.contextmanager
def capture(lines: list):
    """Drake's log records in the block appended to ``lines`` (and passed to ``gyrowheel.engines.drake``),
    not propagated to the root logger; a root handler added in the block is removed."""
    drake = logging.getLogger("drake")
    root = logging.getLogger()
    before = list(root.handlers)
    h = _Keep()
    old = drake.propagate
    drake.addHandler(h)
    drake.propagate = False
    try:
        yield lines
    finally:
        drake.removeHandler(h)
        drake.propagate = old
        for extra in [x for x in root.handlers if x not in before]:
            root.removeHandler(extra)
        out = logging.getLogger(LOGGER)
        for level, name, msg in h.records:  # passed on once the root logger is as it was
            lines.append(f"{name}: {msg}")
            out.log(level, msg)
