"""Ctrl-C and SIGTERM from the command's first line of Python on: never a traceback.

A signal that lands while a module is being imported during start-up (the CLI's own modules, and
what they import before the command runs) is deferred to the end of that import: raised inside it, it left a half-initialised module and an ImportError
traceback instead of an interruption (fuzzing defect D13, docs/reliability.md). The deferral
polls every 10 ms with SIGALRM until no import is on the stack, then raises what the usual
handler raises: KeyboardInterrupt for Ctrl-C, :class:`Terminated` for SIGTERM, which the command
turns into exit 130 or 143. A second signal inside the same import ends the process at once
with that exit code (the user insists; nothing is written while modules load). Outside an import the exception is raised at once, as Python's own handler does, except inside a finalizer
(a ``__del__``: there it would be printed and lost): such a signal is delivered again 10 ms later,
when the finalizer has returned (:func:`deliver_later`).

Installed by ``gyrowheel/__init__.py`` when the process is the ``gyrowheel`` script, by
``gyrowheel/__main__.py`` for ``python -m gyrowheel``, both before anything else of the package is
imported, and by ``gyrowheel.cli.main()`` for the duration of an in-process call. A process
started with SIGINT ignored (a background job of a non-interactive shell) keeps ignoring it.
What this cannot cover: a signal before the interpreter runs that first line (its start-up and
the site packages' ``.pth`` files: about 40-60 ms on the measurement machine, 38 ms of it the
cmeel ``.pth`` that the pinocchio wheel installs) gets Python's own handler: killed by the
signal, or a KeyboardInterrupt traceback from the import system, with nothing written.
"""

from __future__ import annotations

import signal

__all__ = ["Terminated", "install", "deliver_later", "in_finalizer"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C so that every run stops the same way."""


_pending: list = []  # the exception class of a deferred signal
_late: list = []  # a signal that landed inside a finalizer, to deliver again when it has returned
_state = {"defer": True}  # deferral is for the start-up imports only (stop_deferring when the command runs)


def _in_import(frame) -> bool:
    """Whether the interrupted code runs inside an import (importlib's frames on the stack)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def in_finalizer(frame) -> bool:
    """Whether the interrupted code runs inside a finalizer (a ``__del__`` or a weakref
    finalizer on the stack): an exception raised there is printed as "Exception ignored" and
    lost, so the run would go on as if no signal had come (fuzzing: a Ctrl-C inside llvmlite's
    ObjectRef.__del__ during a compare, exit 0 and a traceback on stderr)."""
    while frame is not None:
        code = frame.f_code
        if code.co_name == "__del__" or (code.co_name == "__call__" and code.co_filename.endswith("weakref.py")):
            return True
        frame = frame.f_back
    return False


def deliver_later(signum: int) -> None:
    """Deliver ``signum`` again 10 ms from now, when no finalizer runs (SIGALRM, then
    ``signal.raise_signal``: the handler in place then decides, e.g. a run's own)."""
    _late[:] = [signum]
    signal.setitimer(signal.ITIMER_REAL, 0.01)


def _exception(signum: int):
    return Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def _on_signal(signum, frame):
    exc = _exception(signum)
    if in_finalizer(frame):
        deliver_later(signum)
        return
    importing = _state["defer"] and _in_import(frame)
    if not importing:  # at once, as Python's own handler
        _pending.clear()
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        raise exc()
    if _pending:  # a second signal inside the same import: the user insists; nothing is being written
        import os
        import sys

        sys.stderr.write("gyrowheel: interrupted while starting; nothing ran\n")
        sys.stderr.flush()
        os._exit(143 if exc is Terminated else 130)
    _pending.append(exc)
    signal.setitimer(signal.ITIMER_REAL, 0.01)


def _on_alarm(signum, frame):
    if _late:
        if in_finalizer(frame):
            signal.setitimer(signal.ITIMER_REAL, 0.01)
            return
        late = _late.pop()
        _late.clear()
        signal.raise_signal(late)
        return
    if not _pending:
        return
    if _in_import(frame):
        signal.setitimer(signal.ITIMER_REAL, 0.01)
        return
    exc = _pending.pop()
    _pending.clear()
    raise exc()


def stop_deferring() -> None:
    """The command starts its work: from here on a signal is raised at once, as Python's own
    handler does (a deferral inside the command's own imports left a timer armed across an engine
    handler's raise, and could fire during shutdown); a signal still pending from the start-up
    imports is raised now."""
    _state["defer"] = False
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.0 if not _late else 0.01)
    except (ValueError, OSError):
        pass
    if _pending:
        exc = _pending.pop()
        _pending.clear()
        raise exc()


def install():
    """Install the handlers (main thread only); returns a function that puts the previous ones
    back (a no-op where nothing was installed)."""
    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)
    try:
        old = {s: signal.getsignal(s) for s in sigs}
        if old[signal.SIGINT] is _on_signal:  # already installed (the command)
            return lambda: None
        for s in (signal.SIGINT, signal.SIGTERM):
            if old[s] is not signal.SIG_IGN:  # ignored by whoever started us (a background job): stays so
                signal.signal(s, _on_signal)
        signal.signal(signal.SIGALRM, _on_alarm)
    except (ValueError, OSError):  # not the main thread (signal.signal refuses): leave them
        return lambda: None

    _state["defer"] = True

    def restore():
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        _pending.clear()
        _late.clear()
        _state["defer"] = True
        for s, h in old.items():
            if h is not None:
                signal.signal(s, h)

    return restore
