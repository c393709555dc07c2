"""What every subcommand shares: the parser that errs in one line, engine options, --set, the
shared options (docs/cli.md: which subcommand takes which, and their defaults).

Nothing numerical is imported here or while the parser is built (``gyrowheel --help`` and
``--version`` import no numpy, numba or engine): the help texts that need the engines'
declarations are :class:`LazyHelp`, rendered only when that help is printed, and every
command imports what it needs inside its function.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import sys
from pathlib import Path

from .._interrupts import Terminated  # noqa: F401 - SIGTERM as an exception (gyrowheel/_interrupts.py)

__all__ = ["CLIError", "Parser", "positive", "count", "add_engine_options", "engine_settings",
           "engine_list", "EXIT_BAD_INPUT", "EXIT_UNAVAILABLE", "add_budget_options", "budgets",
           "load_scenario", "out_file", "out_dir", "DEFAULT_MAX_WALL_S", "DEFAULT_MAX_STEPS", "LazyHelp",
           "add_quiet", "add_parents", "add_force", "add_engines", "default_engines", "scenario_list",
           "engine_log", "DEFAULT_REPEATS", "ENGINES_HELP"]

EXIT_BAD_INPUT = 2
EXIT_UNAVAILABLE = 3
# shorthand options, each the same as `--set KEY=VALUE` for every engine of the command that has KEY
SHORTHAND = ("rtol", "atol", "dt", "h", "method", "integrator")
# the budgets of every run a command starts (docs/reliability.md): an hour of wall time, and
# 5e7 engine steps (the paper's robot takes ~1e4 steps per simulated second at the defaults)
DEFAULT_MAX_WALL_S = 3600.0
DEFAULT_MAX_STEPS = 50_000_000
# timed repeats per engine run of compare, bench and demo (one default; docs/cli.md)
DEFAULT_REPEATS = 3
# the default engine set of compare, sweep, bench (and modes' --engines all), in one sentence
ENGINES_HELP = ("every installed engine that builds the scenario's model and runs every feature it uses "
                "(docs/capabilities.md); the others are named once on stderr")


class CLIError(Exception):
    """Bad input on the command line; the message names the option."""


class LazyHelp(str):
    """A help text rendered when the help is printed (it may import the engines' declarations),
    not when the parser is built. ``str(self)`` is a placeholder; :class:`HelpFormatter` renders it."""

    def __new__(cls, render):
        obj = super().__new__(cls, "(rendered on demand)")
        obj.render = render
        return obj


class HelpFormatter(argparse.HelpFormatter):
    def _get_help_string(self, action):
        h = action.help
        return h.render().replace("%", "%%") if isinstance(h, LazyHelp) else h


# control characters but tab, newline and carriage return, as gyrowheel.output.CleanStream shows
# them (the parser runs before the CLI's streams are wrapped, and must not import that module)
_STREAM_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def _clean(text: str) -> str:
    return _STREAM_CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", str(text))


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit 2), like every other bad input; what it
    prints (help, usage, errors echoing the command line) shows control characters as \\xNN."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def _check_help(self, action):  # argparse >= 3.14 expands each help text when it is added
        if not isinstance(action.help, LazyHelp):  # a LazyHelp is rendered when printed, not now
            super()._check_help(action)

    def _print_message(self, message, file=None):
        if message:
            (file or sys.stderr).write(_clean(message))

    def error(self, message):  # noqa: D401 - argparse's API
        sys.stderr.write(_clean(f"{self.prog}: error: {message} (see --help)").replace("\n", " ") + "\n")
        sys.exit(EXIT_BAD_INPUT)




def positive(name, maximum: float | None = None, why: str = ""):
    """argparse type: a positive finite number (at most ``maximum``, ``why`` says why)."""
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {s!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name}: must be a positive finite number, got {s!r}")
        if maximum is not None and v > maximum:
            raise argparse.ArgumentTypeError(f"{name}: at most {maximum:g}{' (' + why + ')' if why else ''}, got {s!r}")
        return v
    return conv


def count(name):
    """argparse type: an integer >= 1."""
    def conv(s):
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a whole number, got {s!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name}: must be at least 1, got {s!r}")
        return v
    return conv


# what each shorthand option sets; the engines that have the key come from their declarations
_SHORTHAND_HELP = {
    "rtol": "relative tolerance",
    "atol": "absolute tolerance",
    "dt": "time step, s",
    "h": "fixed step of the fixed-step methods, s",
    "method": "integrator",
    "integrator": "integrator",
}


def engines_with(key: str) -> list:
    """The engines whose settings (or a model's build knobs) have ``key``, from their
    declarations (``gyrowheel.engines.spec(name).schema()``); imports the engine registry."""
    from .. import engines as eng

    out = []
    for n in eng.ENGINES:
        try:
            if key in eng.spec(n).schema():
                out.append(n)
        except Exception:  # noqa: BLE001 - a broken declaration must not break --help
            continue
    return out


def _shorthand_help(key: str) -> LazyHelp:
    return LazyHelp(lambda: f"{_SHORTHAND_HELP[key]} ({', '.join(engines_with(key)) or 'no engine'}); "
                    f"= --set {key}=VALUE")


def add_scenario(p, required: bool = True, help: str | None = None) -> None:
    p.add_argument("--scenario", required=required,
                   help=help or "built-in name (see `gyrowheel scenarios`) or a .toml file")


def add_engine_options(p, scenario_required: bool = True) -> None:
    """--scenario, --duration, the shorthand settings and --set."""
    if scenario_required:
        add_scenario(p)
    p.add_argument("--duration", type=positive("--duration"), help="override the scenario's duration, s")
    for k in SHORTHAND:
        p.add_argument(f"--{k}", help=_shorthand_help(k))
    p.add_argument("--set", action="append", metavar="[ENGINE.]KEY=VALUE",
                   help="an engine setting (repeatable): ENGINE.KEY for one engine, KEY for every engine of "
                   "the command that has it; `gyrowheel engines -v` lists them")


def add_engines(p, default: str | None = None) -> None:
    """--engines: comma-separated names, or ``all`` (the default set, :func:`default_engines`)."""
    p.add_argument("--engines", metavar="NAMES", help="comma-separated engine names, or all: "
                   + (default or f"{ENGINES_HELP} (the default)"))


def add_quiet(p, what: str = "") -> None:
    p.add_argument("--quiet", action="store_true", help="no progress lines, notices or engine warnings on "
                   "stderr (what an engine logged is kept in each run's meta, stats.engine_log); result "
                   "lines and errors still print" + (f"; {what}" if what else ""))


def add_parents(p, what: str = "the output's") -> None:
    p.add_argument("--parents", action="store_true", help=f"create {what} missing parent folders")


def add_force(p) -> None:
    p.add_argument("--force", action="store_true", help="run a scenario outside the validated ranges "
                   "(docs/scenarios.md) with a warning line per value, instead of refusing it")


def scenario_list(values, default) -> list:
    """``--scenario a --scenario b,c`` -> ["a", "b", "c"] (repeatable and/or comma-separated)."""
    if not values:
        return list(default)
    names = [x.strip() for v in values for x in str(v).split(",") if x.strip()]
    if not names:
        raise CLIError("--scenario: give at least one scenario name")
    return list(dict.fromkeys(names))


def default_engines(sc, quiet: bool = False) -> list:
    """The default engine set of compare, sweep and bench (and ``--engines all``): every
    installed engine that builds ``sc``'s model and runs every feature it uses, in registry
    order, less those declared ``in_default_set=False`` (they run when named; `gyrowheel engines`
    says which); the engines left out for their model, features or a missing package are named
    once on stderr (unless ``quiet``)."""
    from .. import engines as eng
    from ..harness import capabilities

    runs = capabilities.supporting(sc)
    lacking = [n for n in eng.ENGINES if n not in runs]
    named = [n for n in runs if not eng.spec(n).in_default_set]  # run only when named (EngineSpec)
    runs = [n for n in runs if n not in named]
    missing = [n for n in runs if not eng.is_available(n)[0]]
    if not quiet:
        if lacking:
            print(f"not run on {sc.name} (they do not build its model or lack a feature it uses; "
                  f"docs/capabilities.md): {', '.join(lacking)}", file=sys.stderr)
        if missing:
            print(f"not run on {sc.name} (not installed; `gyrowheel engines`): {', '.join(missing)}", file=sys.stderr)
    return [n for n in runs if n not in missing]


def engine_list(text: str | None, default) -> list:
    """``--engines a,b`` -> names, each checked against the registry."""
    from .. import engines as eng

    if not text:
        return list(default)
    if text.strip() == "all" and default is not None:  # the command's default set
        return list(default() if callable(default) else default)
    names = [x.strip() for x in text.split(",") if x.strip()]
    if not names:
        raise CLIError("--engines: give at least one engine name")
    for n in names:
        if n not in eng.ENGINES:
            raise CLIError(f"--engines: unknown engine {n!r}; known: {', '.join(eng.ENGINES)}")
    return names


def engine_settings(args, names) -> dict:
    """{engine: {key: value string}} from the shorthand options and every --set (one grammar)."""
    from .. import engines as eng
    from ..settings import parse_assignments

    items = [f"{k}={getattr(args, k)}" for k in SHORTHAND if getattr(args, k, None) is not None]
    items += list(getattr(args, "set", None) or [])
    schemas = {n: eng.spec(n).schema() for n in eng.ENGINES}  # engine knobs and every model's build knobs
    # every given value is checked now, before anything runs
    out = parse_assignments(items, names, schemas)
    for n, st in out.items():
        eng.spec(n).resolve(st)
    return out


def add_budget_options(p, force: bool = True, parents: bool = True) -> None:
    """--max-wall, --max-steps, --max-samples (budgets of each run), --force, --parents."""
    p.add_argument("--max-wall", type=positive("--max-wall"), default=DEFAULT_MAX_WALL_S,
                   help=f"wall-time budget per run, s (default {DEFAULT_MAX_WALL_S:g}): the run stops "
                   "cleanly (reason budget) with the rows so far when it is spent")
    p.add_argument("--max-steps", type=count("--max-steps"), default=DEFAULT_MAX_STEPS,
                   help=f"engine-step budget per run (default {DEFAULT_MAX_STEPS:g}): a clean stop, reason budget")
    # default None: the run loop's MAX_SAMPLES (not imported to build the parser)
    p.add_argument("--max-samples", type=count("--max-samples"), default=None,
                   help=LazyHelp(lambda: f"most output rows per run (default {_max_samples():g}, about 1 GB of "
                                 "CSV): a longer grid is refused before anything runs"))
    if force:
        add_force(p)
    if parents:
        add_parents(p)


def _max_samples() -> int:
    from ..runloop import MAX_SAMPLES

    return MAX_SAMPLES


class _EngineLines:
    """A logging handler: each engine's record as one line ``gyrowheel: ENGINE: LEVEL: message``."""

    def __new__(cls):
        import logging

        class H(logging.Handler):
            def emit(self, record):
                parts = record.name.split(".")
                who = parts[2] if len(parts) > 2 else "engine"
                try:
                    msg = record.getMessage()
                except Exception:  # noqa: BLE001
                    msg = str(record.msg)
                print(f"gyrowheel: {who}: {record.levelname.lower()}: {msg}", file=sys.stderr, flush=True)

        return H(logging.WARNING)


@contextlib.contextmanager
def engine_log(quiet: bool):
    """What the engines log (logger ``gyrowheel.engines``; Drake's own warnings, engines/drake/log.py)
    during the block: one stderr line each, or with ``quiet`` nothing (each run's meta keeps them
    in ``stats.engine_log``)."""
    import logging

    lg = logging.getLogger("gyrowheel.engines")
    h = logging.NullHandler() if quiet else _EngineLines()
    old = lg.propagate
    lg.addHandler(h)
    lg.propagate = False
    try:
        yield
    finally:
        lg.removeHandler(h)
        lg.propagate = old


def _warn(msg: str) -> None:
    print(f"gyrowheel: warning: {msg}", file=sys.stderr, flush=True)


def _notice(msg: str) -> None:
    print(f"gyrowheel: notice: {msg}", file=sys.stderr, flush=True)


def budgets(args):
    """The block every run of the command goes in: the budgets of --max-wall/--max-steps/
    --max-samples, notices to stderr."""
    from .. import engines as eng

    return eng.budgets(max_wall_s=getattr(args, "max_wall", None), max_steps=getattr(args, "max_steps", None),
                       max_samples=getattr(args, "max_samples", None), notice=_notice)


def load_scenario(args, name=None):
    """The scenario of --scenario (or ``name``), with --duration: its sample grid against
    --max-samples, then its values against the validated ranges: refused (one line) outside
    them, or with --force warned about."""
    from .. import scenarios

    from ..runloop import MAX_SAMPLES, check_samples

    sc = scenarios.load(args.scenario if name is None else name)
    if getattr(args, "duration", None):
        sc = sc.with_duration(args.duration)
    if getattr(args, "sample", None):  # the output's size first: it holds with or without --force
        check_samples(sc.duration, args.sample, getattr(args, "max_samples", None) or MAX_SAMPLES)
    for line in sc.check_limits(force=bool(getattr(args, "force", False))):
        _warn(line)
    return sc


def out_file(path, args, option: str = "--out") -> Path:
    """An output file: not a folder, and its folder exists (or --parents)."""
    from ..output import OutputPathError, check_target

    out = Path(path)
    if out.is_dir() and not out.is_symlink():
        raise CLIError(f"{option} {str(out)!r} is a directory; give a file name")
    try:
        check_target(out, option)  # a symlink, FIFO or device there is refused, never replaced
    except OutputPathError as e:
        raise CLIError(str(e)) from None
    if not out.parent.is_dir() and not getattr(args, "parents", False):
        raise CLIError(f"{option} {str(out)!r}: the folder {str(out.parent)!r} does not exist "
                       "(create it, or give --parents)")
    return out


def out_dir(path, args, option: str = "--out") -> Path:
    """The command's own output folder: made if missing, but its parent must exist (or --parents)."""
    out = Path(path)
    if (out.exists() or out.is_symlink()) and not out.is_dir():
        raise CLIError(f"{option} {str(out)!r} is a file; give a folder")
    if not out.parent.is_dir() and not getattr(args, "parents", False):
        raise CLIError(f"{option} {str(out)!r}: its parent folder {str(out.parent)!r} does not exist "
                       "(create it, or give --parents)")
    return out


# ------------------------------------------------------------------ accuracy targets (--target)

def add_target_option(p) -> None:
    """``--target METRIC=VALUE`` (repeatable): an accuracy target over the model's targets.toml."""
    p.add_argument("--target", action="append", default=[], metavar="METRIC=VALUE",
                   help="an accuracy target for the 'accurate' verdict, over the model's targets.toml "
                        "(e.g. err_lean_max=8.7e-4 rad; repeatable; docs/verdicts.md)")


def targets(args) -> dict:
    """The --target options as {metric: value}; CLIError naming the option on a bad one."""
    from ..harness.targets import parse_target

    out = {}
    for t in getattr(args, "target", None) or []:
        try:
            k, v = parse_target(t)
        except ValueError as e:
            raise CLIError(str(e)) from None
        out[k] = v
    return out
