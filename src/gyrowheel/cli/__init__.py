"""The ``gyrowheel`` command.

Exit codes: 0 success (also when the robot falls: the stop is reported and recorded),
2 bad input (unknown or malformed scenario, unknown engine or setting, bad option values; one
line naming the field), 3 an engine package is not installed, 1 an unexpected failure.
Nothing is left half-written.
"""

from __future__ import annotations

import sys

from . import harness, run
from .common import EXIT_BAD_INPUT, EXIT_UNAVAILABLE, CLIError, Parser

__all__ = ["main", "build_parser", "CLIError"]


def build_parser() -> Parser:
    ap = Parser(prog="gyrowheel", description="Cross-validation workbench for multibody engines on the "
                "Gyrover-type one-wheel robot (Kane reference).")
    from ..provenance import package_version  # `gyrowheel --version`: the installed distribution's
    ap.add_argument("--version", action="version", version=f"gyrowheel {package_version('gyrowheel') or '0+unknown'}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    run.add_commands(sub)
    harness.add_commands(sub)
    from . import modes; modes.add_commands(sub)  # noqa: E702 - `gyrowheel modes` (cli/modes.py)
    from . import check; check.add_commands(sub)  # noqa: E702 - `gyrowheel check` (cli/check.py)
    from . import animate; animate.add_commands(sub)  # noqa: E702 - `gyrowheel animate | view` (cli/animate.py)
    from . import sweep; sweep.add_commands(sub)  # noqa: E702 - `gyrowheel sweep` (cli/sweep.py)
    return ap


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C so that every run stops the same way."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    from ..contract import EngineError, EngineUnavailable
    from ..output import CleanStream, clean_text

    out0, err0 = sys.stdout, sys.stderr
    if not isinstance(out0, CleanStream):
        sys.stdout, sys.stderr = CleanStream(out0), CleanStream(err0)
    try:
        return _main(argv, EngineError, EngineUnavailable, clean_text)
    finally:
        sys.stdout, sys.stderr = out0, err0


def _main(argv, EngineError, EngineUnavailable, clean_text) -> int:
    import signal

    ap = build_parser()
    args = ap.parse_args(argv)
    old = None
    try:
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave it
        pass
    try:
        return int(args.func(args) or 0)
    except EngineUnavailable as e:
        print(f"gyrowheel: {clean_text(e)}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    except (CLIError, EngineError, ValueError) as e:  # ScenarioError, SettingsError, ... are ValueErrors
        print(f"gyrowheel: error: {clean_text(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated:
        print("gyrowheel: terminated (SIGTERM); nothing unfinished was recorded as done", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("gyrowheel: interrupted; nothing unfinished was recorded as done", file=sys.stderr)
        return 130
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


if __name__ == "__main__":
    sys.exit(main())
