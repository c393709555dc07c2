"""The ``gyrowheel`` command.

Exit codes: 0 success (also when the robot falls: the stop is reported and recorded),
2 bad input (unknown or malformed scenario, unknown engine or setting, bad option values; one
line naming the field), 3 an engine package is not installed, 1 an unexpected failure.
Nothing is left half-written.

Building the parser imports nothing numerical (no numpy, numba or engine): ``gyrowheel --help``
and ``--version`` stay fast. Each command imports what it needs inside its function, and a help
text that needs the engines' declarations is a ``common.LazyHelp`` (docs/cli.md).
"""

from __future__ import annotations

import argparse
import sys

from .. import _interrupts as interrupts  # the command's handlers are installed by gyrowheel/__init__
from . import harness, run
from .common import EXIT_BAD_INPUT, EXIT_UNAVAILABLE, CLIError, Parser

__all__ = ["main", "build_parser", "CLIError"]


def build_parser() -> Parser:
    ap = Parser(prog="gyrowheel", description="Cross-validation workbench for multibody engines on the "
                "Gyrover-type one-wheel robot (Kane reference).")
    ap.add_argument("--version", action=_Version, help="print the installed version and exit")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    run.add_commands(sub)
    harness.add_commands(sub)
    from . import modes; modes.add_commands(sub)  # noqa: E702 - `gyrowheel modes` (cli/modes.py)
    from . import check; check.add_commands(sub)  # noqa: E702 - `gyrowheel check` (cli/check.py)
    from . import animate; animate.add_commands(sub)  # noqa: E702 - `gyrowheel animate | view` (cli/animate.py)
    from . import sweep; sweep.add_commands(sub)  # noqa: E702 - `gyrowheel sweep` (cli/sweep.py)
    from . import score; score.add_commands(sub)  # noqa: E702 - `gyrowheel score | advise` (cli/score.py)
    return ap


class _Version(argparse.Action):
    """``gyrowheel --version``: the installed distribution's version, read only when asked."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        sys.stdout.write(f"gyrowheel {installed_version()}\n")
        parser.exit()


def installed_version(dist: str = "gyrowheel") -> str:
    """The installed distribution's version: the ``Version:`` of the first ``DIST-*.dist-info``
    on sys.path (where importlib.metadata finds it, without importing that module: ~40 ms),
    else importlib.metadata's answer, else ``0+unknown`` (a source tree never installed)."""
    import os

    want = dist.lower().replace("-", "_")
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for n in names:
            # NAME-VERSION.dist-info, NAME normalised with underscores (PEP 427 / 491)
            if not n.endswith(".dist-info") or n[:-len(".dist-info")].partition("-")[0].lower() != want:
                continue
            try:
                with open(os.path.join(entry or ".", n, "METADATA"), encoding="utf-8") as fh:
                    for line in fh:
                        if line.startswith("Version:"):
                            return line.split(":", 1)[1].strip()
                        if not line.strip():
                            break
            except OSError:
                pass
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "0+unknown"


import errno as _errno

_PATH_ERRNOS = {_errno.ENAMETOOLONG, _errno.ENOTDIR, _errno.ENOENT, _errno.EACCES, _errno.EPERM, _errno.ELOOP,
                _errno.EISDIR, _errno.EEXIST, _errno.EROFS}


from .._interrupts import Terminated  # noqa: E402 - SIGTERM as an exception


def _nothing() -> None:
    pass


def main(argv=None) -> int:
    restore = _nothing
    try:
        # in-process calls; the command has them from its first import. Inside the try: a signal
        # deferred from the start-up imports may be raised by the deferral's timer while this runs
        restore = interrupts.install()
        return _start(argv)
    except Terminated:  # between the parser and the command (the command catches its own)
        print("gyrowheel: terminated (SIGTERM); nothing unfinished was recorded as done", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("gyrowheel: interrupted; nothing unfinished was recorded as done", file=sys.stderr)
        return 130
    finally:
        restore()


def _start(argv) -> int:
    # --help, --version and usage errors end here, before anything numerical (or the output
    # layer) is imported; the parser cleans what it prints itself (common.Parser)
    try:
        args = build_parser().parse_args(argv)
    except Terminated:
        print("gyrowheel: terminated (SIGTERM); nothing ran", file=sys.stderr)
        return 143
    except KeyboardInterrupt:  # Ctrl-C while the parser is built: nothing ran
        print("gyrowheel: interrupted; nothing ran", file=sys.stderr)
        return 130
    from ..output import CleanStream, clean_text

    out0, err0 = sys.stdout, sys.stderr
    if not isinstance(out0, CleanStream):
        sys.stdout, sys.stderr = CleanStream(out0), CleanStream(err0)
    try:
        return _main(args, clean_text)
    finally:
        sys.stdout, sys.stderr = out0, err0


def _main(args, clean_text) -> int:
    from .common import engine_log

    try:
        interrupts.stop_deferring()  # the command runs: signals at once, as Python's own handler
        with engine_log(bool(getattr(args, "quiet", False))):
            return int(args.func(args) or 0)
    except Exception as e:  # noqa: BLE001 - sorted below; anything else is re-raised
        # the engines' error classes: an instance of one exists only once gyrowheel.contract is
        # imported, so a command that never imported it (gyrowheel scenarios) never pays for numpy
        contract = sys.modules.get("gyrowheel.contract")
        if contract is not None and isinstance(e, contract.EngineUnavailable):
            print(f"gyrowheel: {clean_text(e)}", file=sys.stderr)
            return EXIT_UNAVAILABLE
        if isinstance(e, (CLIError, ValueError)) or (contract is not None and isinstance(e, contract.EngineError)):
            # ScenarioError, SettingsError, ... are ValueErrors
            print(f"gyrowheel: error: {clean_text(e)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(e, OSError) and e.errno in _PATH_ERRNOS:
            # a path the user gave that the system refuses: too long a name, a file where a folder
            # must be, a dangling link, no permission (every output path is checked first by
            # gyrowheel.output; this is what the system says for the rest)
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            print(f"gyrowheel: error: {clean_text(where + (e.strerror or str(e)))}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(e, (MemoryError, OverflowError)):
            what = "not enough memory" if isinstance(e, MemoryError) else "a number too large to compute with"
            print(f"gyrowheel: error: {what} ({type(e).__name__}: {clean_text(str(e))[:200]}); the inputs ask for more "
                  "than this machine or floating point holds", file=sys.stderr)
            return EXIT_BAD_INPUT
        raise
    except Terminated:
        print("gyrowheel: terminated (SIGTERM); nothing unfinished was recorded as done", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("gyrowheel: interrupted; nothing unfinished was recorded as done", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
