"""What every subcommand shares: the parser that errs in one line, engine options, --set."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

__all__ = ["CLIError", "Parser", "positive", "count", "add_engine_options", "engine_settings",
           "engine_list", "EXIT_BAD_INPUT", "EXIT_UNAVAILABLE", "add_budget_options", "budgets",
           "load_scenario", "out_file", "out_dir", "DEFAULT_MAX_WALL_S", "DEFAULT_MAX_STEPS"]

EXIT_BAD_INPUT = 2
EXIT_UNAVAILABLE = 3
# shorthand options, each the same as `--set KEY=VALUE` for every engine of the command that has KEY
SHORTHAND = ("rtol", "atol", "dt", "h", "method", "integrator")
# the budgets of every run a command starts (docs/reliability.md): an hour of wall time, and
# 5e7 engine steps (the paper's robot takes ~1e4 steps per simulated second at the defaults)
DEFAULT_MAX_WALL_S = 3600.0
DEFAULT_MAX_STEPS = 50_000_000


class CLIError(Exception):
    """Bad input on the command line; the message names the option."""


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit 2), like every other bad input."""

    def error(self, message):  # noqa: D401 - argparse's API
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        sys.exit(EXIT_BAD_INPUT)


def positive(name):
    """argparse type: a positive finite number."""
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {s!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name}: must be a positive finite number, got {s!r}")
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


def add_engine_options(p, scenario_required: bool = True) -> None:
    """--scenario, --duration, the shorthand settings and --set."""
    if scenario_required:
        p.add_argument("--scenario", required=True, help="built-in name (see `gyrowheel scenarios`) or a .toml file")
    p.add_argument("--duration", type=positive("--duration"), help="override the scenario's duration, s")
    p.add_argument("--rtol", help="relative tolerance (kane, pinocchio); = --set rtol=VALUE")
    p.add_argument("--atol", help="absolute tolerance (kane, pinocchio); = --set atol=VALUE")
    p.add_argument("--dt", help="time step, s (mujoco, pybullet, exudyn); = --set dt=VALUE")
    p.add_argument("--h", help="fixed step for kane's fixed-step methods, s; = --set h=VALUE")
    p.add_argument("--method", help="integrator of kane or pinocchio; = --set method=VALUE")
    p.add_argument("--integrator", help="integrator of mujoco or exudyn; = --set integrator=VALUE")
    p.add_argument("--set", action="append", metavar="[ENGINE.]KEY=VALUE",
                   help="an engine setting (repeatable): ENGINE.KEY for one engine, KEY for every engine of "
                   "the command that has it; `gyrowheel engines -v` lists them")


def engine_list(text: str | None, default) -> list:
    """``--engines a,b`` -> names, each checked against the registry."""
    from .. import engines as eng

    if not text:
        return list(default)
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
    from ..runloop import MAX_SAMPLES

    p.add_argument("--max-wall", type=positive("--max-wall"), default=DEFAULT_MAX_WALL_S,
                   help=f"wall-time budget per run, s (default {DEFAULT_MAX_WALL_S:g}): the run stops "
                   "cleanly (reason budget) with the rows so far when it is spent")
    p.add_argument("--max-steps", type=count("--max-steps"), default=DEFAULT_MAX_STEPS,
                   help=f"engine-step budget per run (default {DEFAULT_MAX_STEPS:g}): a clean stop, reason budget")
    p.add_argument("--max-samples", type=count("--max-samples"), default=MAX_SAMPLES,
                   help=f"most output rows per run (default {MAX_SAMPLES:g}, about 1 GB of CSV): a longer "
                   "grid is refused before anything runs")
    if force:
        p.add_argument("--force", action="store_true", help="run a scenario outside the validated ranges "
                       "(docs/scenarios.md) with a warning line per value, instead of refusing it")
    if parents:
        p.add_argument("--parents", action="store_true", help="create the output's missing parent folders")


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
