"""Silencing an engine's C code where it prints to the process's stdout and stderr at fixed calls
(PyBullet's build banner, Warp's start-up line about a missing CUDA driver, DART's warning for each zero mass): only around those
calls, never around loading or stepping."""

from __future__ import annotations

import os
import sys

__all__ = ["quiet"]


def quiet(fn, *args, **kwargs):
    """Call ``fn`` with the process's stdout and stderr (fds 1, 2) sent to /dev/null: an engine's C
    code prints there (PyBullet's build time on import, two lines when its constraint solver is
    switched; Warp's CUDA-driver line at start-up). Used only around those calls."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError, AttributeError):  # no real stdout/stderr
        return fn(*args, **kwargs)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            try:
                return fn(*args, **kwargs)
            finally:
                _c_fflush()  # C's stdio buffers, before the fds are restored
    finally:
        for fd, sv in zip((1, 2), saved):
            os.dup2(sv, fd)
            os.close(sv)


def _c_fflush():
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
