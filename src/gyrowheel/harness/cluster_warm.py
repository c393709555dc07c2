"""The worker plugin of :mod:`.cluster`'s embedded local cluster that warms every worker once.

Apart from cluster.py so that importing cluster.py (every command that might run tasks) does not
import ``distributed`` (0.5-1 s); :class:`.cluster.LocalStart` imports this module when it starts
a cluster, and the workers import it when they unpickle the plugin.
"""

from __future__ import annotations

import os

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["WarmPlugin", "warm_call"]


def warm_call(warm):
    """On a worker: ``warm()``, whatever it raises kept to itself (the tasks report their own errors);
    returns the worker's pid."""
    try:
        warm()
    except Exception:  # noqa: BLE001
        pass
    return os.getpid()


class WarmPlugin(WorkerPlugin):
    """Runs ``warm()`` once in every worker process as it joins (numba caches loaded, engines
    imported), so that no batch pays it; a worker the nanny restarts warms again."""

    name = "gyrowheel-warm"

    def __init__(self, warm):
        self.warm = warm

    def setup(self, worker):
        warm_call(self.warm)
