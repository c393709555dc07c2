"""``python -m gyrowheel``: the same as the ``gyrowheel`` command."""

import sys

from . import _interrupts

_interrupts.install()  # Ctrl-C and SIGTERM handled before the command's modules load (_interrupts.py)

from .cli import main  # noqa: E402

sys.exit(main())
