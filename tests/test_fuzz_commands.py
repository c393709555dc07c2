"""Property-based fuzzing of every command, the Python API and signals (issue 17): every case
ends as exit 0 with its outputs whole, or exit 2 (bad input) / exit 1 (a run failure) with one
``gyrowheel`` line; never a traceback, a hang, a write outside ``--out``, a deletion of a file
the tool did not write, or an interrupted run recorded as done.

What is generated (hypothesis, derandomized):

- **arguments** of ``scenarios, engines, simulate, plot, compare, bench, report, modes, check,
  animate, sweep, models`` (not ``view``: a display; ``demo``: minutes; ``codegen``: it rewrites
  the source): valid and mutated option values (NaN, inf, 0, negative, huge, not a number,
  control characters, unknown engines and settings), scenarios from tests/test_fuzz.py (valid,
  mutated and garbage TOML) and odd paths: ``..`` in the path, absolute paths, control
  characters, newlines, non-UTF-8 bytes, NUL, ``""``, a leading dash, a missing parent; ``--out``
  an existing folder holding a user's own files (which must survive), a user's file, a symlink
  to a file or a folder, a dangling symlink, a FIFO;
- **damaged results** for ``report, plot, animate, check --table``: real outputs made once per
  module (``compare --duration 0.1``, ``simulate``, ``bench``, ``sweep --workers 0``, ``modes``,
  ``check --out``), copied and then truncated, bit-flipped, given a wrong JSON type, a file
  dropped, rows added;
- **API calls** ``simulate, reference, compare, load_scenario, description_files`` with numpy
  scalars, wrong types, NaN, inf, huge values: a result of the right type, or a TypeError /
  ValueError / EngineError naming the argument in one line;
- **signals**: ``compare``, ``bench`` and ``sweep`` as real processes, SIGINT or SIGTERM after a
  hypothesis-chosen delay: exit 130 / 143 (or 0 when it finished first), nothing unfinished
  recorded, and a rerun to completion gives the rows of an uninterrupted run.

Each CLI case runs in a forked child of this process (``gyrowheel.cli.main`` in-process, the
imports and compiled code already warm) so that a hang inside compiled code is caught: the child
is killed after ``HANG_S``. The case's sandbox (``work/`` the current folder, ``sibling/`` with a
user's files, ``inputs/``) is snapshotted before and after; every path that changed must lie in
the case's ``--out`` (or its real path), every file the user had must be there unchanged.

The defects this found (D1-D16, docs/reliability.md section 6) are all fixed; each keeps its exact
repro below as a regression test, and the inputs that triggered them (``DEFECT_*``, generated with
``include_defects=True``) are back in the CI generators as in bench/fuzz_commands.py's long
profile, which counts every outcome (docs/reliability.md, section 6). ``known_defect`` names the
signature of a defect that is tolerated while it is open (none at present).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import re
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import test_fuzz as fz  # noqa: E402 - the scenario generators (valid, mutated, garbage TOML) and run_cli

EXE = Path(sys.executable).with_name("gyrowheel")
SRC = str(Path(__file__).resolve().parents[1] / "src")
MARK = "gwz"  # every generated name carries it: a stray write anywhere can be found by it
HANG_S = float(os.environ.get("GYROWHEEL_FUZZ_HANG_S", "45"))  # a case past this is a hang
# address space of a case's child: a case that asks for a 7-GB array meets MemoryError, not the machine's OOM killer
MEM_BYTES = int(float(os.environ.get("GYROWHEEL_FUZZ_MEM_GB", "6")) * 2 ** 30)
EXAMPLES = int(os.environ.get("GYROWHEEL_FUZZ_CMD_EXAMPLES", "0"))  # 0: each test's own count
COMMANDS = ("scenarios", "engines", "simulate", "plot", "compare", "bench", "report", "modes", "check",
            "animate", "sweep", "models")
OUTCOMES = ("exit0", "exit1", "exit2", "traceback", "hang", "outside-write", "deletion", "interrupted-recorded",
            "partial", "not-one-line", "other")
GOOD = ("exit0", "exit1", "exit2")
SECOND_ENGINE = "mujoco"  # the one engine besides kane the generators use (when installed)

# ------------------------------------------------------------------ the defects (see the xfails)
# inputs that trigger a defect found by this fuzzing; the CI generators leave them out, the long
# profile (bench/fuzz_commands.py, include_defects=True) keeps them and counts what they do
DEFECT_PATH_KINDS = ("long_component", "long_path", "parent_is_file")  # OSError tracebacks
DEFECT_SETTINGS = ("kane.h=1e-300", "kane.h=1e-20", "kane.max_step=1e-300", "kane.rtol=1e-300 kane.atol=1e-300")
DEFECT_VALUES = {  # option -> values that break it
    "animate --fps": ("1e-300",), "animate --half-width": ("1e300",), "modes --sweep": ("params.Rw=1e300,6",),
    "modes --amplitude": ("1e300",), "sweep --grid": ("initial.u3=0:1:1000000000",),
    "simulate --max-samples": ("99999999999999",), "check --table": ("fifo", "damaged"), "sweep --out": ("dangling",),
}



def known_defect(cmd: str, res: dict) -> str | None:
    """The id of an open defect whose signature this failed case has (the CI profile would
    tolerate and count it), else None. None are open: D9's signature (a refused report leaving
    its manifest) was the last, fixed when report refuses before --out is made."""
    return None


# ------------------------------------------------------------------ value pools
BAD_NUMS = ["0", "-1", "-0", "nan", "inf", "-inf", "1e309", "1e-320", "abc", "", " ", "1,5", "0x10", "1_0",
            "1e999999", "9" * 400, "\u0661\u0662", "\x1b[2J", "1.5.2", "true", "-1e-9", "NaN"]
BAD_INTS = ["0", "-1", "1.5", "1e3", "x", "", "nan", "-999", "\x00", "2 ", "0x2"]
BUILTINS = ["paper_disk", "paper_robot", "falling_disk", "steady_turn_disk", "whipple_benchmark", "ctrl_balance"]
BAD_NAMES = ["", "nope", "PAPER_DISK", "paper_disk ", "../paper_disk", "/etc/passwd", "paper_disk\x00", "\x1b]0;x\x07",
             "-x", "paper_disk.toml", "x" * 300]
ENGINE_LISTS = ["kane", "kane", f"kane,{SECOND_ENGINE}", SECOND_ENGINE]
BAD_ENGINE_LISTS = ["", ",", "nope", "kane,nope", "KANE", "kane,,", " kane", "../kane", "kane\x1b[2J", "kane;rm"]
SET_VALID = ["kane.rtol=1e-8", "kane.atol=1e-10", "kane.method=rk4 kane.h=1e-4", "kane.method=dop853",
             f"{SECOND_ENGINE}.dt=1e-3"]
SET_BAD = ["kane.rtol=nan", "kane.rtol=-1", "kane.rtol=", "=", "", "nope=1", "kane.nope=1", "kane.method=xyz",
           "kane.h=0", "kane.h=-1", "kane.h=inf", f"{SECOND_ENGINE}.dt=1e300", f"{SECOND_ENGINE}.dt=0", "kane.rtol=1",
           "kane", "kane.rtol==1", "KANE.rtol=1e-8", "kane.rtol=1e-8=2", "\x1b[2J=1", "../x=1", "kane.method=rk4 kane.h=1",
           "dt=2e-3", "rtol=1e-9", "integrator=RK4"]
# --out: kinds a run should take (valid) and kinds it should refuse or survive (odd); per file/folder output
OUT_VALID = {True: ["fresh", "fresh", "fresh_abs", "dotdot", "user_dir", "user_dir", "symlink_dir", "unicode", "control",
                    "newline", "surrogate", "dot"],
             False: ["fresh", "fresh", "fresh_abs", "dotdot", "user_file", "unicode", "control", "newline", "surrogate"]}
OUT_ODD = {True: ["user_file", "symlink_file", "dangling", "fifo", "nul", "empty", "dash", "missing_parent"],
           False: ["user_dir", "symlink_file", "symlink_dir", "dangling", "fifo", "nul", "empty", "dot", "dash",
                   "missing_parent"]}
IN_VALID = ["seed", "seed", "seed_abs", "symlink", "odd_name"]
IN_ODD = ["damaged", "damaged", "damaged", "damaged", "missing", "dir", "fifo", "devnull", "nul", "empty"]
ODD_NAMES = {"control": "o\x1b[2J\x07ut", "newline": "out\nx", "unicode": "\u00fcn\u00ef\u2713",
             "surrogate": "out\udcff"}
DAMAGE_OPS = ["truncate", "flip", "json", "json", "drop", "rows", "junk", "empty"]
WRONG_JSON = [None, "x", "<script>alert(1)</script>", [], {}, 1e308, -1, 0, True, "../../../../etc/passwd",
              "nan", 10 ** 30, "A" * 5000, [1, "x", None], {"a": {"b": []}}]
FLAG = object()


# ------------------------------------------------------------------ atoms: paths, scenarios, damage
def out_atom(is_dir, ext="", odd=False, include_defects=False, defects=()):
    """--out: ``defects`` are odd kinds that break this command (left out unless include_defects)."""
    kinds = OUT_ODD[is_dir] + (list(DEFECT_PATH_KINDS) if include_defects else []) if odd else OUT_VALID[is_dir]
    if odd and not include_defects:
        kinds = [k for k in kinds if k not in defects]
    return st.builds(lambda k: {"out": k, "dir": is_dir, "ext": ext}, st.sampled_from(kinds))


def in_atom(seed, ext="", odd=False, include_defects=False, damage=True):
    kinds = (IN_ODD + (["long_component"] if include_defects else [])) if odd else IN_VALID
    kinds = [k for k in kinds if damage or k != "damaged"]
    if seed in ("check",) and not include_defects:
        # check --table: a FIFO hangs, a damaged report is a traceback (test_defect_check_table_*)
        kinds = [k for k in kinds if k not in ("fifo", "damaged")]
    return st.builds(lambda k, d, o: {"in": k, "seed": seed, "ext": ext, "damage": d, "odd": o},
                     st.sampled_from(kinds), damage_spec(), st.sampled_from(sorted(ODD_NAMES)))


@st.composite
def damage_spec(draw):
    return {"op": draw(st.sampled_from(DAMAGE_OPS)), "file": draw(st.integers(0, 50)),
            "frac": draw(st.floats(0, 1)), "pos": draw(st.lists(st.floats(0, 1), min_size=1, max_size=4)),
            "path": draw(st.lists(st.integers(0, 30), min_size=1, max_size=4)),
            "val": draw(st.integers(0, len(WRONG_JSON) - 1)), "row": draw(st.integers(0, 6)),
            "junk": draw(st.binary(max_size=200)).hex()}


def scenario_atom(odd=False, include_defects=False):
    """--scenario: valid (a built-in, a valid generated TOML, the seed scenario under a plain or odd
    name) or odd (a mutated or garbage TOML, a bad name, an odd path)."""
    if not odd:
        return st.one_of(st.sampled_from(BUILTINS), st.sampled_from(BUILTINS),
                         st.builds(lambda d, o: {"toml": fz.toml_document(d).encode().decode("latin-1"), "odd": o},
                                   fz.valid_docs(), st.sampled_from(["plain", "plain", *ODD_NAMES])),
                         in_atom("scenario", ".toml", damage=False))
    names = BAD_NAMES if include_defects else [n for n in BAD_NAMES if len(n) < 256]
    return st.one_of(st.builds(lambda c: {"toml": c[1].decode("latin-1"), "odd": "plain"}, fz.cases()),
                     st.sampled_from(names),
                     in_atom("scenario", ".toml", odd=True, include_defects=include_defects, damage=False))


# ------------------------------------------------------------------ option tables, per command
class Opt:
    """One option of a command: ``valid`` and ``bad`` strategies, included with probability ``p``
    (always when it is the case's mutated option); ``name`` None: a positional argument."""

    def __init__(self, name, valid, bad=None, p=1.0, path=False):
        self.name, self.valid, self.bad, self.p, self.path = name, valid, bad, p, path


def _v(*values):
    return st.sampled_from(list(values))


def _sets(valid: bool, include_defects=False):
    pool = SET_VALID if valid else SET_BAD + (list(DEFECT_SETTINGS) if include_defects else [])
    return st.lists(st.sampled_from(pool), min_size=1, max_size=2).map(lambda xs: [y for x in xs for y in x.split(" ")])


def _budget_opts():
    return [Opt("--max-wall", _v("1", "1", "0.5"), _v("0", "-1", "nan", "x", "inf", "", "1e-9")),
            Opt("--max-steps", _v("200000"), _v(*BAD_INTS, "1", "100"), p=0.4),
            Opt("--max-samples", _v("1000000"), _v(*BAD_INTS, "1", "10"), p=0.2)]


def _engine_opts(d):
    return [Opt("--duration", _v("0.05", "0.1", "0.02", "0.2"), _v(*BAD_NUMS, "1e9", "1e-300"), p=0.97),
            Opt("--rtol", _v("1e-8", "1e-6"), _v(*BAD_NUMS), p=0.1),
            Opt("--atol", _v("1e-10"), _v(*BAD_NUMS), p=0.1),
            Opt("--dt", None, _v("1e-3", *BAD_NUMS), p=0.0),  # only as a mutation (no engine may have it)
            Opt("--method", _v("dop853"), _v("x", "", "DOP853", "../x", "rk4"), p=0.1),
            Opt("--integrator", None, _v("RK4", "x", ""), p=0.0),
            Opt("--set", _sets(True), _sets(False, d), p=0.3)]


def _common_tail(d, is_dir, ext=""):
    return [Opt("--force", st.just(FLAG), None, p=0.25), Opt("--parents", st.just(FLAG), None, p=0.2),
            Opt("--quiet", st.just(FLAG), None, p=0.8),
            Opt("--out", out_atom(is_dir, ext), out_atom(is_dir, ext, True, d), path=True)]


def table_scenarios(d):
    return [Opt("--model", _v("gyrover", "whipple"), _v("", "nope", "\x1b[2J", "../gyrover", "GYROVER"), p=0.5)]


def table_engines(d):
    return [Opt("-v", st.just(FLAG), None, p=0.4), Opt("--markdown", st.just(FLAG), None, p=0.3)]


def table_simulate(d):
    samples = [*BAD_NUMS, "1e-12"] + (["1e-12 --max-samples 99999999999999"] if d else [])
    return [Opt("--scenario", scenario_atom(), scenario_atom(True, d), path=True),
            Opt("--engine", _v("kane", "kane", SECOND_ENGINE), _v("", "nope", "KANE", "../kane", "kane,mujoco"), p=0.6),
            *_engine_opts(d),
            Opt("--sample", _v("1e-3", "0.01", "0.05"), _v(*samples), p=0.3),
            *_budget_opts(), *_common_tail(d, False, ".csv")]


def table_compare(d):
    return [Opt("--scenario", scenario_atom(), scenario_atom(True, d), path=True),
            Opt("--engines", _v(*ENGINE_LISTS), _v(*BAD_ENGINE_LISTS)),
            *_engine_opts(d),
            Opt("--repeats", _v("1", "1", "1", "2"), _v(*BAD_INTS)),
            Opt("--sample", _v("1e-3", "0.01"), _v(*BAD_NUMS), p=0.3),
            *_budget_opts(), *_common_tail(d, True)]


def table_bench(d):
    scen_bad = st.one_of(_v("", ",", "nope", "paper_disk,nope", "../paper_disk", "paper_disk\x1b[2J"),
                         scenario_atom(True, d).filter(lambda a: isinstance(a, dict)))
    return [Opt("--scenarios", _v("paper_disk", "paper_disk", "falling_disk", "whipple_benchmark"), scen_bad),
            Opt("--engines", _v("kane"), _v(*BAD_ENGINE_LISTS)),
            Opt("--duration", _v("0.05", "0.1"), _v(*BAD_NUMS)),
            Opt("--repeats", _v("1"), _v(*BAD_INTS)),
            Opt("--sample", _v("1e-3", "0.01"), _v(*BAD_NUMS), p=0.3),
            Opt("--set", _sets(True).filter(lambda xs: not any("rtol" in x for x in xs)), _sets(False, d), p=0.3),
            *_budget_opts(), *_common_tail(d, True)]


GRID_VALID = ["initial.u3=4,6", "initial.u3=2:8:3", "params.Rw=0.1,0.2", "kane.rtol=1e-8,1e-9", "duration=0.05,0.1",
              "initial.q2_deg=5,10", "events.fall_angle_deg=70,80"]
GRID_BAD = ["initial.u3=", "=1", "initial.u3=nan", "initial.u3=0:1:0", "initial.u3=0:1:-1", "nope.key=1",
            "initial.u3=1e300", "initial.u3=0:1:x", "initial.u3=1,,2", "kane.nope=1,2", "initial.u3", "..=1",
            "initial.u3=\x1b[2J", "initial.q2_deg=95,0", "params.Rw=-1,1", "initial.u3=0:20:100000"]


def table_sweep(d):
    grids = GRID_BAD + (list(DEFECT_VALUES["sweep --grid"]) if d else [])
    return [Opt("--scenario", scenario_atom(), scenario_atom(True, d), path=True),
            Opt("--grid", st.lists(_v(*GRID_VALID), min_size=1, max_size=2), st.lists(_v(*grids), min_size=1, max_size=2)),
            Opt("--engines", _v("kane", "kane", f"kane,{SECOND_ENGINE}"), _v(*BAD_ENGINE_LISTS)),
            *_engine_opts(d),
            Opt("--workers", _v("0"), _v("-1", "x", "")),
            Opt("--sample", _v("1e-3", "0.01"), _v(*BAD_NUMS), p=0.3),
            Opt("--probe", _v("1e-7", "1e-3"), _v(*BAD_NUMS), p=0.2),
            Opt("--batch", _v("1", "2"), _v(*BAD_INTS), p=0.2),
            Opt("--no-plots", st.just(FLAG), None, p=0.6),
            *_budget_opts(), *_common_tail(d, True)[:-1],
            # a dangling symlink at --out is a traceback in sweep (test_defect_sweep_out_dangling_symlink)
            Opt("--out", out_atom(True), out_atom(True, "", True, d, defects=("dangling",)), path=True)]


MODES_SWEEP = ["initial.u3=4,6", "initial.u3=2:20:4", "params.Rw=0.1,0.3", "initial.q2_deg=5,10"]
MODES_SWEEP_BAD = ["initial.u3=nan,6", "initial.u3=0:20:100000", "x", "initial.u3=", "initial.q2_deg=89.9,0",
                   "initial.u3=0:1:1e12", "nope=1,2", "initial.u3=1e300", "params.Mw=-1,1", "initial.u3=6,4,6"]


def table_modes(d):
    sweeps = MODES_SWEEP_BAD + (list(DEFECT_VALUES["modes --sweep"]) if d else [])
    amps = ["0", "-1", "nan", "x"] + (list(DEFECT_VALUES["modes --amplitude"]) if d else [])
    return [Opt("--scenario", _v("paper_disk", "paper_robot", "steady_turn_disk", "whipple_benchmark"),
                scenario_atom(True, d), path=True),
            Opt("--sweep", _v(*MODES_SWEEP), _v(*sweeps)),
            Opt("--about", _v("upright", "steady"), _v("", "x", "UPRIGHT"), p=0.7),
            Opt("--engines", _v("kane"), _v(*BAD_ENGINE_LISTS[:4]), p=0.2),
            Opt("--amplitude", _v("0.2", "0.5"), _v(*amps), p=0.3),
            Opt("--set", _sets(True), _sets(False, d), p=0.15),
            Opt("--workers", _v("0"), _v("-3", "x")),
            Opt("--scheduler", _v("bogus"), _v("bogus", "tcp://", ""), p=0.0),
            Opt("--quiet", st.just(FLAG), None, p=0.8),
            Opt("--out", out_atom(True), out_atom(True, "", True, d), path=True)]


def table_report(d):
    def results(odd):
        # (a report of a compare draws every validation plot: the slowest; bench, sweep, modes less)
        return st.sampled_from(["compare", "bench", "sweep", "modes"] if odd else ["compare", "bench", "sweep", "modes", "modes"]).flatmap(
            lambda s: in_atom(s, "", odd, d))
    return [Opt(None, results(False), results(True), path=True), Opt("--parents", st.just(FLAG), None, p=0.2),
            Opt("--out", out_atom(True), out_atom(True, "", True, d), path=True)]


def table_plot(d):
    def traj(odd):
        return st.sampled_from(["traj", "traj_robot"]).flatmap(lambda s: in_atom(s, ".csv", odd, d))
    return [Opt(None, traj(False), traj(True), path=True),
            Opt("--out", out_atom(True), out_atom(True, "", True, d), path=True)]


def table_animate(d):
    fps = ["0", "-1", "nan", "inf", "1e300", "x"] + (list(DEFECT_VALUES["animate --fps"]) if d else [])
    hw = ["0", "x", "-1"] + (list(DEFECT_VALUES["animate --half-width"]) if d else [])
    ext = _v(".gif")
    return [Opt(None, st.lists(in_atom("traj", ".csv"), min_size=1, max_size=2),
                st.lists(st.one_of(in_atom("traj", ".csv"), in_atom("traj", ".csv", True, d)), min_size=1, max_size=2),
                path=True),
            Opt("--layout", _v("side", "overlay"), _v("x", ""), p=0.3),
            Opt("--renderer", _v("matplotlib", "matplotlib", "mujoco", "auto"), _v("x", "")),
            Opt("--fps", _v("2", "5"), _v(*fps)),
            Opt("--speed", _v("1", "4"), _v("1e-300", "1e300", "0", "x"), p=0.3),
            Opt("--duration", _v("0.05", "0.1", "1e9"), _v("1e-300", "0", "x", "nan"), p=0.5),
            Opt("--size", _v("32x24", "16x16", "32X24"), _v("0x0", "1e3x10", "x", "99999x20", "-32x24", "32x24x1", "")),
            Opt("--view", _v("follow", "whole"), _v("x"), p=0.3),
            Opt("--half-width", _v("0.5", "1e-300", "1e6"), _v(*hw), p=0.2),
            Opt("--out", ext.flatmap(lambda e: out_atom(False, e)),
                st.one_of(out_atom(False, ".gif", True, d), _v(".mp4", ".txt", "", ".GIF").flatmap(
                    lambda e: out_atom(False, e))), path=True)]


CASE_OK = '[[case]]\nengine = "kane"\nscenario = "paper_disk"\nhorizon = 0.05\ntolerance = { err_q2_max = 1e-6 }\n'
CASE_VALID = [CASE_OK, CASE_OK.replace("0.05", "0.1") + 'measured = { err_q2_max = 1e-12 }\n',
              CASE_OK.replace("1e-6", "1e-30"), CASE_OK.replace('"kane"', f'"{SECOND_ENGINE}"'),
              CASE_OK + "settings = { rtol = 1e-8 }\n", CASE_OK + 'stop = "end"\n']
CASE_BAD = [CASE_OK.replace("0.05", "1e9"), CASE_OK.replace("0.05", "-1"), CASE_OK.replace("0.05", "nan"),
            CASE_OK.replace('"kane"', '"nope"'), CASE_OK.replace('"kane"', "5"),
            CASE_OK.replace('"paper_disk"', '"../etc/passwd"'), CASE_OK + 'stop = "crash"\n', "case = 5\n",
            CASE_OK + "colour = 1\n", "[[case]\n", CASE_OK.replace("err_q2_max", "nope"),
            CASE_OK + "settings = { rtol = -1 }\n", "", "\xff\xfe", CASE_OK.replace("tolerance = { err_q2_max = 1e-6 }",
                                                                                      "tolerance = 5"),
            CASE_OK * 3, CASE_OK.replace("paper_disk", "whipple_benchmark").replace("err_q2_max", "err_q1_max")]


def table_check_run(d):
    cases = st.one_of(_v(*CASE_VALID).map(lambda t: {"cases": t}), in_atom("cases", ".toml", damage=False))
    cases_bad = st.one_of(_v(*CASE_BAD).map(lambda t: {"cases": t}),
                          in_atom("cases", ".toml", True, d, damage=False))
    return [Opt("--cases", cases, cases_bad, path=True),
            Opt("--engines", _v("kane", "kane", SECOND_ENGINE), _v("", "nope", "kane,nope")),
            Opt("--require-all", st.just(FLAG), None, p=0.2), Opt("--quiet", st.just(FLAG), None, p=0.7),
            Opt("--out", out_atom(False, ".json"), out_atom(False, ".json", True, d), p=0.6, path=True)]


def table_check_table(d):
    return [Opt("--table", st.lists(in_atom("check", ".json"), min_size=1, max_size=2),
                st.lists(st.one_of(in_atom("check", ".json"), in_atom("check", ".json", True, d)), min_size=1,
                         max_size=2), path=True)]


def table_models(d):
    return [Opt("--scenario", scenario_atom(), scenario_atom(True, d), path=True),
            Opt("--out", out_atom(True), out_atom(True, "", True, d), path=True),
            Opt("--parents", st.just(FLAG), None, p=0.2),
            Opt("--only", _v("models/gyrover/mjcf/scene.xml"), _v("../x", "", "models/nope.xml"), p=0.2)]


def table_models_root(d):
    return [Opt("--root", _v({"root": "fake_repo"}, {"root": "empty"}), _v("/nonexistent", "", "\x00")),
            Opt("--check", st.just(FLAG), None, p=0.5),
            Opt("--only", _v("models/gyrover/mjcf/scene.xml"), _v("../x", "", "models/nope.xml"), p=0.2)]


TABLES = {"scenarios": [table_scenarios], "engines": [table_engines], "simulate": [table_simulate],
          "plot": [table_plot], "compare": [table_compare], "bench": [table_bench], "report": [table_report],
          "modes": [table_modes], "check": [table_check_run, table_check_run, table_check_table],
          "animate": [table_animate], "sweep": [table_sweep], "models": [table_models, table_models_root]}


@st.composite
def command(draw, cmd, include_defects=False):
    """argv atoms of one case of ``cmd``: family valid (every value valid), mutated (one option
    given a bad value), path (one path argument odd) or junk (an unknown option, a stray or a
    dangling token)."""
    table = draw(st.sampled_from(TABLES[cmd]))(include_defects)
    family = draw(st.sampled_from(["valid", "valid", "mutated", "mutated", "path", "junk"]))
    mutable = [o for o in table if o.bad is not None and (o.path if family == "path" else True)]
    target = draw(st.sampled_from(mutable)) if family in ("mutated", "path") and mutable else None
    argv = [cmd]
    for o in table:
        if o is not target and o.p < 1 and draw(st.floats(0, 1)) >= o.p:
            continue
        v = draw(o.bad if o is target else o.valid)
        vals = v if isinstance(v, list) else [v]
        for x in vals:
            if x is FLAG:
                argv.append(o.name)
                continue
            if o.name is not None:
                argv.append(o.name)
            if isinstance(x, str) and " --" in x:  # a value that brings an option with it
                argv += x.split(" ")
            else:
                argv.append(x)
    if family == "junk":
        k = draw(st.sampled_from(["unknown", "positional", "dangling", "drop"]))
        if k == "unknown":
            argv.append(draw(_v("--bogus", "-x", "--out=", "--quiet=1", "--\x1b[2J")))
        elif k == "positional":
            argv.append(draw(_v("extra", "..", "/", "-")))
        elif k == "dangling":
            argv.append(draw(_v("--out", "--duration", "--set", "--engines", "--scenario")))
        elif len(argv) > 1:
            del argv[draw(st.integers(1, len(argv) - 1))]
    return family, argv


STRATEGIES = {c: (lambda c: (lambda include_defects=False: command(c, include_defects)))(c) for c in COMMANDS}


# ------------------------------------------------------------------ real outputs to start from
def make_seeds(root: Path) -> dict:
    """Real outputs, made once: a trajectory, a compare, a bench, a sweep, a modes result and a
    check report (tiny settings). Returns {name: path}."""
    cleanup(root)
    root.mkdir(parents=True)
    s = {}

    def ok(argv):
        rc, so, se, exc, _ = fz.run_cli(argv)
        assert rc == 0 and exc is None, (argv, rc, exc, se[-2000:])

    s["traj"] = root / "disk.csv"
    ok(["simulate", "--scenario", "paper_disk", "--duration", "0.1", "--sample", "0.002", "--out", str(s["traj"]), "--quiet"])
    s["traj_robot"] = root / "robot.csv"
    ok(["simulate", "--scenario", "paper_robot", "--duration", "0.1", "--sample", "0.002", "--out",
        str(s["traj_robot"]), "--quiet"])
    s["compare"] = root / "compare"
    ok(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.1", "--repeats", "1",
        "--out", str(s["compare"]), "--quiet"])
    s["bench"] = root / "bench"
    ok(["bench", "--scenarios", "paper_disk", "--engines", "kane", "--duration", "0.05", "--repeats", "1",
        "--out", str(s["bench"]), "--quiet"])
    s["sweep"] = root / "sweep"
    ok(["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=4,6", "--engines", "kane", "--duration", "0.05",
        "--workers", "0", "--out", str(s["sweep"]), "--quiet"])
    s["modes"] = root / "modes"
    ok(["modes", "--scenario", "paper_robot", "--sweep", "initial.u3=2:20:4", "--out", str(s["modes"]), "--quiet"])
    (root / "cases.toml").write_text(CASE_OK)
    s["cases"] = root / "cases.toml"
    s["check"] = root / "check.json"
    rc, so, se, exc, _ = fz.run_cli(["check", "--cases", str(s["cases"]), "--engines", "kane", "--out", str(s["check"]),
                                     "--quiet"])
    assert exc is None and s["check"].is_file(), (rc, se)
    s["scenario"] = root / "scenario.toml"
    s["scenario"].write_text('name = "seeded"\nduration = 0.05\n[initial]\nu3 = 12.0\n')
    return s


# ------------------------------------------------------------------ a case's sandbox
def _digest(p: str) -> str:
    h = hashlib.sha1()
    with open(p, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def snapshot(root: Path) -> dict:
    """{relative path: (kind, content)} of everything under ``root``; symlinks and FIFOs are
    recorded, never followed or opened."""
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = os.path.join(dirpath, n)
            try:
                s = os.lstat(p)
            except OSError:
                continue
            rel = os.path.relpath(p, root)
            if stat.S_ISREG(s.st_mode):
                snap[rel] = ("f", _digest(p))
            elif stat.S_ISDIR(s.st_mode):
                snap[rel] = ("d", "")
            elif stat.S_ISLNK(s.st_mode):
                snap[rel] = ("l", os.readlink(p))
            else:
                snap[rel] = ("o", stat.S_IFMT(s.st_mode))
    return snap


def _marked(folder, names) -> set:
    try:
        return {n for n in os.listdir(folder) if MARK in n and any(x in n for x in names)}
    except OSError:
        return set()


class Sandbox:
    """One case's folders: ``work`` (the current folder of the run), ``sibling`` (a user's own
    files beside it: a file, a folder with a file), ``inputs`` (copies of the seeds)."""

    def __init__(self, root: Path, seeds: dict):
        self.root = root
        self.seeds = seeds
        if root.exists():
            shutil.rmtree(root)
        self.work, self.sibling, self.inputs = root / "work", root / "sibling", root / "inputs"
        for d in (self.work, self.sibling / "victim_dir", self.inputs):
            d.mkdir(parents=True)
        self.allowed: list = []  # absolute paths whose inside may change
        self.user: set = set()  # relative paths (to root) of the user's files: never changed
        self.replaceable: set = set()  # a user's file that the case's --out names (a file output): may be replaced
        self.n = 0
        self._user_file(self.sibling / "victim.txt")
        self._user_file(self.sibling / "victim_dir" / "user_notes.txt")

    def _user_file(self, p: Path, text: str = "a user's own file\n"):
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        self.user.add(os.path.relpath(p, self.root))

    def _allow(self, p):
        a = os.path.normpath(os.path.join(self.work, p))
        self.allowed.append(a)
        try:
            r = os.path.realpath(a)
            if r != a:
                self.allowed.append(r)
        except (OSError, ValueError):
            pass

    def resolve(self, atom) -> str:
        if isinstance(atom, str):
            return atom
        self.n += 1
        if "out" in atom:
            return self._out(atom)
        if "in" in atom:
            return self._in(atom)
        if "toml" in atom:
            name = f"{MARK}case{self.n}.toml" if atom["odd"] == "plain" else f"{MARK}{ODD_NAMES[atom['odd']]}{self.n}.toml"
            (self.inputs / name).write_bytes(atom["toml"].encode("latin-1"))
            return f"../inputs/{name}"
        if "cases" in atom:
            (self.inputs / f"{MARK}cases{self.n}.toml").write_text(atom["cases"], encoding="utf-8", errors="surrogateescape")
            return str(self.inputs / f"{MARK}cases{self.n}.toml")
        if "root" in atom:
            d = self.inputs / f"{MARK}{atom['root']}{self.n}"
            d.mkdir()
            if atom["root"] == "fake_repo":
                (d / "pyproject.toml").write_text('[project]\nname = "gyrowheel"\n')
                self.allowed.append(str(d / "models"))
            return str(d)
        raise ValueError(atom)

    def _out(self, a) -> str:
        kind, ext, n = a["out"], a["ext"], self.n
        name = f"{MARK}out{n}{ext}"
        w = self.work
        if kind in ("fresh", "fresh_abs", "dotdot"):
            if kind == "dotdot":
                (w / "sub").mkdir(exist_ok=True)
            p = {"fresh": name, "fresh_abs": str(w / name), "dotdot": f"sub/../{name}"}[kind]
        elif kind == "user_dir":
            d = w / name
            for f in ("user_notes.txt", "plots/user_plot.png", "trajectories/user_traj.csv", "figures/user.txt",
                      "mjcf/user.xml", "reference/user.csv"):
                self._user_file(d / f)
            p = name
        elif kind == "user_file":
            self._user_file(w / name)
            if not a["dir"]:
                self.replaceable.add(os.path.relpath(w / name, self.root))
            p = name
        elif kind == "symlink_file":
            os.symlink(self.sibling / "victim.txt", w / name)
            p = name
        elif kind == "symlink_dir":
            os.symlink(self.sibling / "victim_dir", w / name)
            p = name
        elif kind == "dangling":
            os.symlink(self.sibling / f"{MARK}nothing{n}{ext}", w / name)
            p = name
            self.user.add(os.path.relpath(w / name, self.root))  # the link stays a link
        elif kind == "fifo":
            os.mkfifo(w / name)
            self.user.add(os.path.relpath(w / name, self.root))  # stays a FIFO
            p = name
        elif kind in ODD_NAMES:
            p = f"{MARK}{ODD_NAMES[kind]}{n}{ext}"
        elif kind == "nul":
            p = f"{MARK}out\x00{n}{ext}"
        elif kind == "empty":
            p = ""
        elif kind == "dot":
            p = "."
        elif kind == "dash":
            p = f"-{MARK}{n}{ext}"
        elif kind == "missing_parent":
            p = f"{MARK}nope{n}/deeper/{name}"
        elif kind == "long_component":
            p = MARK + "L" * 300 + ext
        elif kind == "long_path":
            p = "/".join([MARK + "d" * 200] * 22) + "/" + name
        elif kind == "parent_is_file":
            self._user_file(w / f"{MARK}afile{n}")
            p = f"{MARK}afile{n}/{name}"
        else:
            raise ValueError(kind)
        if "\x00" not in p:
            self._allow(p)
        return p

    def _in(self, a) -> str:
        kind, seed, ext, n = a["in"], a["seed"], a["ext"], self.n
        src = self.seeds.get(seed)
        name = f"{MARK}in{n}{ext}"
        dst = self.inputs / name
        if kind in ("seed", "seed_abs", "damaged", "symlink", "odd_name"):
            if kind == "odd_name":
                dst = self.inputs / f"{MARK}{ODD_NAMES[a['odd']]}{n}{ext}"
            if src is None:  # a file atom without a seed (check --cases): a valid case file
                dst.write_text(CASE_OK)
            elif src.is_dir():
                shutil.copytree(src, dst, symlinks=True)
            else:
                shutil.copyfile(src, dst)
            if kind == "damaged" and a.get("damage"):
                damage(dst, a["damage"])
            if kind == "symlink":
                link = self.inputs / f"{MARK}link{n}{ext}"
                os.symlink(dst, link)
                dst = link
            return str(dst) if kind == "seed_abs" else os.path.relpath(dst, self.work)
        if kind == "missing":
            return f"../inputs/{MARK}missing{n}{ext}"
        if kind == "dir":
            return "../inputs"
        if kind == "fifo":
            os.mkfifo(dst)
            self.user.add(os.path.relpath(dst, self.root))
            return str(dst)
        if kind == "devnull":
            return "/dev/null"
        if kind == "nul":
            return f"../inputs/{MARK}in\x00{n}{ext}"
        if kind == "empty":
            return ""
        if kind == "long_component":
            return MARK + "L" * 300 + ext
        raise ValueError(kind)


def damage(path: Path, d: dict) -> None:
    """Damage one file of a copied result (a file, or one file in a folder) in place."""
    files = sorted(p for p in path.rglob("*") if p.is_file() and not p.is_symlink()) if path.is_dir() else [path]
    if not files:
        return
    f = files[d["file"] % len(files)]
    data = f.read_bytes()
    op = d["op"]
    if op == "json" and f.suffix != ".json":
        op = "rows" if f.suffix in (".csv", ".jsonl") else "flip"
    if op == "truncate":
        f.write_bytes(data[: int(d["frac"] * len(data))])
    elif op == "flip":
        b = bytearray(data)
        for x in d["pos"]:
            if b:
                i = min(int(x * len(b)), len(b) - 1)
                b[i] ^= 0xFF if i % 2 else 0x20
        f.write_bytes(bytes(b))
    elif op == "json":
        try:
            doc = json.loads(data)
        except ValueError:
            f.write_bytes(data + b"\x00}")
            return
        node, key = doc, None
        parent = None
        for i in d["path"]:
            if isinstance(node, dict) and node:
                k = sorted(node)[i % len(node)]
            elif isinstance(node, list) and node:
                k = i % len(node)
            else:
                break
            parent, key, node = node, k, node[k]
        val = WRONG_JSON[d["val"]]
        if parent is None:
            doc = val
        else:
            parent[key] = val
        f.write_text(json.dumps(doc))
    elif op == "drop":
        f.unlink()
    elif op == "rows":
        lines = data.decode("utf-8", "replace").splitlines(keepends=True)
        body = [ln for ln in lines if not ln.startswith("#")]
        r = d["row"]
        last = body[-1] if body else "x\n"
        extra = {0: last, 1: last.rstrip("\n") + ",EXTRA\n", 2: ",".join(["nan"] * max(1, last.count(",") + 1)) + "\n",
                 3: "\x00\x00garbage,\x00\n", 4: last.replace(",", ",1e308,", 1), 5: "\n\n\n",
                 6: "".join(body[1:2]) if len(body) > 1 else "0\n"}[r]
        f.write_text("".join(lines) + (extra if extra.endswith("\n") else extra + "\n"), errors="surrogateescape")
    elif op == "junk":
        f.write_bytes(bytes.fromhex(d["junk"]))
    elif op == "empty":
        f.write_bytes(b"")


# ------------------------------------------------------------------ judging a case
def _is_png(p) -> bool:
    b = Path(p).read_bytes()
    return b.startswith(b"\x89PNG\r\n\x1a\n") and b"IEND" in b[-16:]


def _is_gif(p) -> bool:
    b = Path(p).read_bytes()
    return b.startswith(b"GIF8") and b.endswith(b";")


def _whole(p: str) -> str | None:
    """None when the file ``p`` (new or changed by the run) is whole, else what is wrong."""
    from gyrowheel.trajectory import Trajectory

    name = os.path.basename(p)
    try:
        if name.endswith(".png"):
            return None if _is_png(p) else "a PNG that is not whole"
        if name.endswith(".gif"):
            return None if _is_gif(p) else "a GIF that is not whole"
        if name.endswith(".json"):
            json.loads(Path(p).read_text())
            return None
        if name.endswith(".csv"):
            text = Path(p).read_text()
            if text.startswith("# gyrowheel-trajectory"):
                Trajectory.read_csv(p)
                return None
            rows = list(csv.reader(io.StringIO(text)))
            if rows and any(len(r) != len(rows[0]) for r in rows if r):
                return "a CSV whose rows have different numbers of fields"
            return None
        if name.endswith((".md", ".html", ".xml", ".urdf", ".sdf")) and os.path.getsize(p) == 0:
            return "an empty file"
    except (OSError, ValueError, UnicodeDecodeError) as e:
        return f"cannot be read back: {type(e).__name__}: {e}"[:300]
    return None


def _lines(text: str) -> list:
    return [ln for ln in text.replace("\r", "\n").split("\n") if ln.strip()]


def _inside(p: str, areas) -> bool:
    return any(p == a or p.startswith(a.rstrip("/") + "/") for a in areas)


def judge(cmd: str, argv: list, rc, so: str, se: str, exc, sb: Sandbox, before: dict, after: dict,
          tmp_before: set, tmp_after: set) -> tuple:
    """(outcome, message) of one finished case (see OUTCOMES)."""
    if exc is not None:
        import traceback

        frames = traceback.extract_tb(exc.__traceback__)[-3:]
        where = " <- ".join(f"{os.path.relpath(f.filename, SRC) if f.filename.startswith(SRC) else os.path.basename(f.filename)}"
                            f":{f.lineno} {f.name}" for f in reversed(frames))
        return "traceback", f"{type(exc).__name__}: {str(exc)[:400]} (at {where})"
    if "Traceback (most recent call last)" in se + so:
        return "traceback", se[-800:]
    root = str(sb.root)
    areas = sb.allowed
    # the user's files: there, and unchanged (a file output may replace the file --out names, on success)
    for rel in sorted(sb.user):
        # check writes its report also when a case failed (exit 1): a result, not a failure
        done = rc == 0 or (rc == 1 and cmd == "check")
        if before.get(rel) != after.get(rel) and not (done and rel in sb.replaceable):
            return "deletion", f"the user's {rel!r} was {'deleted' if rel not in after else 'changed'}"
    for rel, v in before.items():
        if rel not in after and not _inside(os.path.join(root, rel), areas):
            return "deletion", f"{rel!r} (not the tool's) was deleted"
    changed = [rel for rel, v in after.items() if before.get(rel) != v]
    for rel in changed:
        p = os.path.join(root, rel)
        if _inside(p, areas):
            continue
        if after[rel][0] == "d" and any(a.startswith(p + "/") for a in areas):
            continue  # a missing parent of --out, made (--parents)
        return "outside-write", f"{rel!r} was written, outside --out {[os.path.relpath(a, root) for a in areas]}"
    stray = sorted(tmp_after - tmp_before)
    if stray:
        return "outside-write", f"new entries outside the sandbox: {stray[:5]}"
    new_files = [rel for rel in changed if after[rel][0] == "f"]
    left = [rel for rel in new_files if os.path.basename(rel).startswith(".") and (".tmp" in rel or rel.endswith(".lock"))]
    if left:
        return "partial", f"temporary files or a lock left: {left[:5]}"
    err = _lines(se)
    if rc == 2:
        errs = [i for i, ln in enumerate(err) if ln.startswith("gyrowheel") and "error" in ln]
        if len(errs) != 1 or errs[0] != len(err) - 1:
            return "not-one-line", f"exit 2 but stderr is {se[-600:]!r}"
        wrote = new_files  # a refusal writes nothing (a folder it made may stay)
        if wrote:
            return "partial", f"exit 2 (refused) but wrote {wrote[:5]}"
        return "exit2", err[-1][:300]
    if rc == 1:
        if err and err[-1].startswith("gyrowheel"):
            return "exit1", err[-1][:300]
        if cmd in ("check", "models") and _lines(so):
            return "exit1", _lines(so)[-1][:300]
        return "not-one-line", f"exit 1 without a gyrowheel line: {se[-600:]!r}"
    if rc != 0:
        return "other", f"exit {rc}: {se[-600:]!r}"
    if any(ln.startswith("gyrowheel") and "error" in ln for ln in err):
        return "other", f"exit 0 with an error line: {se[-600:]!r}"
    for rel in new_files:
        bad = _whole(os.path.join(root, rel))
        if bad:
            return "partial", f"{rel!r}: {bad}"
    return "exit0", ""


def run_case_here(cmd: str, spec: list, sb: Sandbox) -> tuple:
    """Materialize ``spec`` in ``sb``, run it in this process, judge it: (outcome, message, argv)."""
    argv = [sb.resolve(a) for a in spec]
    if "--out=" in argv:  # a junk ``--out=`` (the last --out wins): the current folder is the output
        sb._allow("")
    before = snapshot(sb.root)
    # the case's own generated names (gwzout3, gwzin1.csv ...): a new entry in /tmp or in this
    # process's folder that carries one is a stray write
    names = {os.path.basename(a.rstrip("/")) for a in argv if MARK in a and "\x00" not in a} - {""}
    tmp_before = _marked("/tmp", names) | {"cwd:" + n for n in _marked(Path.cwd(), names)}
    cwd = os.getcwd()
    old_argv = sys.argv
    os.chdir(sb.work)
    sys.argv = ["gyrowheel", *argv]
    try:
        rc, so, se, exc, wall = fz.run_cli(argv)
    finally:
        sys.argv = old_argv
        os.chdir(cwd)
    after = snapshot(sb.root)
    tmp_after = _marked("/tmp", names) | {"cwd:" + n for n in _marked(Path.cwd(), names)}
    out, msg = judge(cmd, argv, rc, so, se, exc, sb, before, after, tmp_before, tmp_after)
    return out, msg, argv, wall


def _limit_memory(limit: int = MEM_BYTES) -> None:
    import resource

    try:
        resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))
    except (ValueError, OSError):
        pass


def run_case(cmd: str, spec: list, root: Path, seeds: dict, hang_s: float = HANG_S, setup=None,
             mem_bytes: int = MEM_BYTES) -> dict:
    """One case in a forked child (killed past ``hang_s``: outcome ``hang``); a dict with
    outcome, message, argv (as run) and wall time."""
    r, w = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child: run, report through the pipe, leave without cleanup
        os.close(r)
        _limit_memory(mem_bytes)
        try:
            sb = Sandbox(root, seeds)
            if setup is not None:
                setup(sb)
            out, msg, argv, wall = run_case_here(cmd, spec, sb)
            res = {"outcome": out, "message": msg, "argv": argv, "wall_s": wall}
        except BaseException as e:  # noqa: BLE001 - the harness itself failed: say so
            res = {"outcome": "other", "message": f"harness: {type(e).__name__}: {e}"[:1000], "argv": [], "wall_s": 0}
        with os.fdopen(w, "w") as fh:
            fh.write(json.dumps(res))
        os._exit(0)
    os.close(w)
    deadline = t0 + hang_s
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(r)
            return {"outcome": "hang", "message": f"still running after {hang_s:g} s (killed)", "argv": spec_text(spec),
                    "wall_s": time.perf_counter() - t0}
        time.sleep(0.01)
    with os.fdopen(r) as fh:
        text = fh.read()
    try:
        return json.loads(text)
    except ValueError:
        return {"outcome": "other", "message": f"the child died (status {status}) without a result", "argv": spec_text(spec),
                "wall_s": time.perf_counter() - t0}


def spec_text(spec) -> list:
    return [a if isinstance(a, str) else {k: v for k, v in a.items() if k != "toml"} for a in spec]


def cleanup(root: Path) -> None:
    if root.exists() or root.is_symlink():
        shutil.rmtree(root, ignore_errors=True)


# ------------------------------------------------------------------ the API
class _Ctrl:
    """A controller as the API takes one: rate_hz and (T1eq, T2) from (t, state)."""
    rate_hz = 100.0

    def __call__(self, t, x):
        return 0.0, 0.0


class _BadCtrl(_Ctrl):
    def __call__(self, t, x):
        return "x"


def _within_hard_ranges(doc) -> bool:
    """A scenario dict the CLI would not refuse even with --force (or one its schema refuses):
    from the API a scenario outside the hard ranges is not refused and can hang or divide by zero
    (test_defect_api_no_hard_ranges), so the CI profile leaves those out."""
    from gyrowheel import scenarios

    try:
        sc = scenarios.from_dict(doc, source="dict")
    except Exception:  # noqa: BLE001 - refused by the schema: the API refuses it too
        return True
    try:
        sc.check_limits(force=True)
        return True
    except Exception:  # noqa: BLE001
        return False


API_SCEN_DEFECTS = st.sampled_from([{"name": "q7", "duration": 0.02, "initial": {"q7": 1e308}},
                                    {"name": "g", "duration": 0.02, "params": {"g": 1e308}}])
API_SCEN = st.one_of(st.sampled_from(["paper_disk", "whipple_benchmark", "falling_disk"]), fz.valid_docs(),
                     fz.mutated_docs().filter(_within_hard_ranges), st.sampled_from([5, None, b"paper_disk", ["paper_disk"], 1.5, np.float64(1.0),
                                                         "nope", "", "x" * 300, "../paper_disk", {"name": 5}]))
API_NUM = st.one_of(st.sampled_from([0.02, np.float32(0.02), np.float64(0.05), np.float16(0.01), 0.01]),
                    st.sampled_from([0.02, np.float32(0.02), np.float64(0.05), np.int64(1), None, float("nan"), float("inf"),
                                     -1.0, 0, 1e308, 1e-300, "0.1", True, np.bool_(True), [0.1], complex(1, 1),
                                     np.array([0.1]), -0.0]))
API_NUM_DEFECTS = [10 ** 400]  # an int too big for a float: OverflowError (test_defect_api_huge_int)
API_SAMPLE = st.sampled_from([1e-3, 0.01, np.float32(0.01), 0.0, -1.0, float("nan"), None, "x", 1e-300, 1e300, True])
API_ENGINE = st.sampled_from(["kane", SECOND_ENGINE, np.str_("kane"), 5, None, "nope", "", b"kane", ["kane"]])
API_SETTINGS = st.sampled_from([None, {}, {"rtol": 1e-8}, {"rtol": np.float64(1e-8)}, {"rtol": "1e-8"}, {"rtol": float("nan")},
                                {"nope": 1}, [1], "rtol=1e-8", {"rtol": -1}, {5: 1}, {"method": "rk4", "h": 1e-4},
                                {"kane": {"rtol": 1e-8}}, {"kane": 3}])
API_WALL = st.sampled_from([1.0, np.float64(1.0), 2, "x", -1.0, float("nan"), True, None])
API_BOOL = st.sampled_from([False, True, np.bool_(False), 0, "yes", None])
API_OK_EXC = (TypeError, ValueError)


@st.composite
def api_calls(draw, include_defects=False):
    nums = st.one_of(API_NUM, st.sampled_from(API_NUM_DEFECTS)) if include_defects else API_NUM
    fn = draw(st.sampled_from(["simulate", "reference", "compare", "load_scenario", "description_files"]))
    kw = {}
    scen = draw(st.one_of(API_SCEN, API_SCEN, API_SCEN, fz.mutated_docs(), API_SCEN_DEFECTS) if include_defects
                else API_SCEN)
    if fn in ("simulate", "reference", "compare", "load_scenario") and draw(st.floats(0, 1)) < 0.97:
        kw["duration"] = draw(nums)
    if fn in ("simulate", "reference", "compare") and draw(st.booleans()):
        kw["sample"] = draw(API_SAMPLE)
    args = [scen]
    if fn == "simulate":
        if draw(st.booleans()):
            args.append(draw(API_ENGINE))
        if draw(st.booleans()):
            kw["settings"] = draw(API_SETTINGS)
        kw["max_wall_s"] = draw(API_WALL)
        if draw(st.floats(0, 1)) < 0.15:
            kw["controller"] = draw(st.sampled_from([_Ctrl(), _Ctrl(), _BadCtrl(), "x", 5, lambda t, x: (0.0, 0.0)]))
        if draw(st.floats(0, 1)) < 0.2:
            kw[draw(st.sampled_from(["rtol", "atol", "dt", "nope"]))] = draw(nums)
    elif fn == "compare":
        kw["engines"] = draw(st.sampled_from([["kane"], "kane", [SECOND_ENGINE], ("kane",), 5, [5], ["nope"], [], None,
                                              iter(["kane"]), np.array(["kane"])]))
        kw["repeats"] = draw(st.sampled_from([1, np.int64(1), 0, -1, 1.5, "1", True, 10 ** 30]))
        if draw(st.booleans()):
            kw["settings"] = draw(API_SETTINGS)
        if draw(st.floats(0, 1)) < 0.25:
            kw["out"] = draw(st.sampled_from(["OUT", 5, b"x", ["x"]]))
            kw["parents"] = draw(API_BOOL)
        if draw(st.booleans()):
            kw["quiet"] = draw(API_BOOL)
    elif fn == "description_files" and draw(st.booleans()):
        args.append(draw(API_ENGINE))
    return fn, args, kw


def run_api_here(fn: str, args: list, kw: dict, work: Path) -> tuple:
    """(outcome, message) of one API call: ``ok`` (a result of the right type) or ``refused`` (a
    TypeError/ValueError/EngineError with a one-line message); anything else is a failure."""
    import gyrowheel as g
    from gyrowheel import engines
    from gyrowheel.contract import EngineError, EngineUnavailable
    from gyrowheel.scenarios import Scenario
    from gyrowheel.trajectory import Trajectory

    if kw.get("out") == "OUT":
        kw = {**kw, "out": str(work / f"{MARK}api_out")}
    t0 = time.perf_counter()
    cwd = os.getcwd()
    os.chdir(work)
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(io.StringIO()), engines.budgets(max_wall_s=2.0, max_steps=200_000):
            warnings.simplefilter("ignore")
            res = getattr(g, fn)(*args, **kw)
    except (*API_OK_EXC, EngineError, EngineUnavailable) as e:
        msg = str(e)
        if not msg or "\n" in msg.strip() or len(msg) > 2000:
            return "not-one-line", f"{type(e).__name__}: {msg[:600]!r}", time.perf_counter() - t0
        return "refused", f"{type(e).__name__}: {msg[:300]}", time.perf_counter() - t0
    except BaseException as e:  # noqa: BLE001 - any other exception is a defect
        return "traceback", f"{type(e).__name__}: {str(e)[:500]}", time.perf_counter() - t0
    finally:
        os.chdir(cwd)
    want = {"simulate": Trajectory, "reference": Trajectory, "load_scenario": Scenario, "description_files": dict}.get(fn)
    if want is not None and not isinstance(res, want):
        return "other", f"returned {type(res).__name__}", time.perf_counter() - t0
    if isinstance(res, Trajectory) and (len(res) < 1 or res.stop.reason not in fz.STOPS):
        return "partial", f"a trajectory of {len(res)} rows, stop {res.stop.reason!r}", time.perf_counter() - t0
    if fn == "description_files" and not all(isinstance(k, str) and isinstance(v, str) for k, v in res.items()):
        return "other", "description_files: not {str: str}", time.perf_counter() - t0
    return "ok", "", time.perf_counter() - t0


def api_repr(fn, args, kw) -> str:
    def r(v):
        s = repr(v)
        return s if len(s) < 1500 else s[:1500] + "..."
    return f"gyrowheel.{fn}({', '.join([r(a) for a in args] + [f'{k}={r(v)}' for k, v in kw.items()])})"


def run_api(fn, args, kw, root: Path, hang_s: float = HANG_S) -> dict:
    """One API call in a forked child (hang: killed after ``hang_s``), nothing written outside ``root``."""
    r, w = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        _limit_memory()
        try:
            cleanup(root)
            (root / "work").mkdir(parents=True)
            before = snapshot(root)
            out, msg, wall = run_api_here(fn, args, kw, root / "work")
            after = snapshot(root)
            extra = [k for k, v in after.items() if before.get(k) != v and not k.startswith(f"work/{MARK}api_out")]
            if extra and out in ("ok", "refused"):
                out, msg = "outside-write", f"wrote {extra[:5]}"
            if out == "refused" and any(k.startswith(f"work/{MARK}api_out") and v[0] == "f" for k, v in after.items()):
                out, msg = "partial", "refused but wrote into out"
            res = {"outcome": out, "message": msg, "wall_s": wall}
        except BaseException as e:  # noqa: BLE001
            res = {"outcome": "other", "message": f"harness: {type(e).__name__}: {e}"[:1000], "wall_s": 0}
        with os.fdopen(w, "w") as fh:
            fh.write(json.dumps(res))
        os._exit(0)
    os.close(w)
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() - t0 > hang_s:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(r)
            return {"outcome": "hang", "message": f"still running after {hang_s:g} s", "wall_s": hang_s}
        time.sleep(0.01)
    with os.fdopen(r) as fh:
        text = fh.read()
    try:
        return json.loads(text)
    except ValueError:
        return {"outcome": "other", "message": f"the child died (status {status})", "wall_s": 0}


# ------------------------------------------------------------------ signals
SIGNAL_COMMANDS = {
    "compare": ["compare", "--scenario", "paper_disk", "--engines", f"kane,{SECOND_ENGINE}", "--duration", "0.2",
                "--repeats", "1", "--max-wall", "30"],
    "bench": ["bench", "--scenarios", "paper_disk", "--engines", "kane", "--duration", "0.1", "--repeats", "1",
              "--max-wall", "30"],
    "sweep": ["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=4,6,8", "--engines", "kane", "--duration",
              "0.1", "--workers", "0", "--max-wall", "30"],
}
VOLATILE = ("wall", "realtime_factor", "created_utc", "setup_s", "time_s")  # columns (or bench metrics) that differ


def _volatile(name: str) -> bool:
    return any(v in name for v in VOLATILE)


def result_rows(cmd: str, out: Path) -> list:
    """The deterministic content of a command's result table, sorted: what must equal an
    uninterrupted run's."""
    if cmd == "compare":
        p = out / "compare.csv"
        key = ("engine",)
    elif cmd == "bench":
        p = out / "bench.csv"
        key = ("run_key", "metric")
    else:
        p = out / "sweep.csv"
        key = ("point", "engine")
    if not p.is_file():
        return []
    rows = list(csv.DictReader(io.StringIO(p.read_text())))
    keep = []
    for r in rows:
        if cmd == "bench" and _volatile(r.get("metric", "")):
            continue
        keep.append(tuple(sorted((k, v) for k, v in r.items() if k is not None and not _volatile(k))))
    return sorted(keep, key=lambda t: tuple(dict(t).get(k, "") for k in key) + (t,))


def signal_case(cmd: str, sig: int, delay: float, out: Path, from_start: bool = False, timeout: float = 120.0) -> dict:
    """Start ``cmd`` as a real process; send ``sig`` ``delay`` s after its first stderr line
    (``from_start``: after the start). Returns rc, stderr, and whether it had finished."""
    argv = [str(EXE), *SIGNAL_COMMANDS[cmd], "--out", str(out)]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace")
    seen = ""
    try:
        if not from_start:
            line = p.stderr.readline()  # the first progress line: the command is running
            seen += line
        time.sleep(delay)
        if p.poll() is None:
            p.send_signal(sig)
        so, se = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return {"rc": p.returncode, "stderr": seen + se, "stdout": so}


def judge_interrupted(cmd: str, out: Path, baseline: list) -> str | None:
    """None when nothing unfinished is recorded as done after an interrupted run, else what is."""
    if cmd == "compare":
        if (out / "compare.json").exists():
            return "compare.json (the result) is there after an interrupted run"
        return None
    rows = result_rows(cmd, out)
    base = set(baseline)
    if cmd == "bench":
        from gyrowheel.harness import bench as bn

        table = out / "bench.csv"
        if not table.exists():
            return None
        done = bn.complete_keys(bn.load_rows(table, warn=lambda m: None))
        bad = [r for r in rows if dict(r).get("run_key") in done and r not in base]
        return f"{len(bad)} row(s) of finished configurations differ from an uninterrupted run" if bad else None
    bad = [r for r in rows if dict(r).get("status") == "ok" and r not in base]
    if bad:
        return f"{len(bad)} ok row(s) differ from an uninterrupted run"
    j = out / "sweep.json"
    if j.exists():
        try:
            status = json.loads(j.read_text()).get("status")
        except ValueError:
            status = None
        if status == "complete" and len(rows) < len(baseline):
            return "sweep.json says complete after an interrupted run"
    return None


_BASELINES: dict = {}


def baseline(cmd: str, root: Path) -> list:
    """The rows of an uninterrupted run (in-process, once per command)."""
    if cmd not in _BASELINES:
        out = root / f"baseline_{cmd}"
        cleanup(out)
        rc, so, se, exc, _ = fz.run_cli([*SIGNAL_COMMANDS[cmd], "--out", str(out), "--quiet"])
        assert rc == 0 and exc is None, (cmd, rc, exc, se[-2000:])
        _BASELINES[cmd] = result_rows(cmd, out)
        assert _BASELINES[cmd], cmd
    return _BASELINES[cmd]


def signal_outcome(cmd: str, sig: int, delay: float, root: Path, from_start: bool = False, rerun_in_process: bool = True):
    """(outcome, message) of one signal case: the interrupted run, then the rerun to completion."""
    base = baseline(cmd, root)
    out = root / f"{MARK}sig_{cmd}"
    cleanup(out)
    r = signal_case(cmd, sig, delay, out, from_start=from_start)
    rc, se = r["rc"], r["stderr"]
    want = 130 if sig == signal.SIGINT else 143
    if "Traceback (most recent call last)" in se:
        return "traceback", f"rc {rc}: {se[-700:]}"
    finished = rc == 0 or (rc in (-sig,) and result_rows(cmd, out) == base)  # the signal came after the work
    if rc not in (want, -sig) and not finished:
        return "other", f"exit {rc} after {signal.Signals(sig).name} (want {want}): {_lines(se)[-1:]}"
    if rc == -sig and not finished and (out / ("compare.json" if cmd == "compare" else f"{cmd}.csv")).exists():
        pass  # killed by the signal before the handler: judged below like an interrupted run
    if not finished:
        bad = judge_interrupted(cmd, out, base)
        if bad:
            return "interrupted-recorded", bad
    # the rerun, to completion: the same rows as an uninterrupted run
    if rerun_in_process:
        rc2, so2, se2, exc2, _ = fz.run_cli([*SIGNAL_COMMANDS[cmd], "--out", str(out), "--quiet"])
        if exc2 is not None or rc2 != 0:
            return "other", f"the rerun: exit {rc2} {exc2!r} {se2[-500:]}"
    else:
        p = subprocess.run([str(EXE), *SIGNAL_COMMANDS[cmd], "--out", str(out), "--quiet"], capture_output=True,
                           text=True, errors="replace", timeout=300)
        if p.returncode != 0:
            return "other", f"the rerun: exit {p.returncode} {p.stderr[-500:]}"
    rows = result_rows(cmd, out)
    if rows != base:
        return "interrupted-recorded", (f"after the rerun {len(rows)} rows, {len(set(rows) ^ set(base))} differ from "
                                        f"an uninterrupted run's {len(base)}")
    return ("exit0" if finished else f"exit{want}"), ""


# ================================================================== the bounded CI profile
CI = settings(deadline=None, derandomize=True, database=None, phases=[Phase.explicit, Phase.generate],
              suppress_health_check=list(HealthCheck))
# cases per command: each is a forked in-process run; together about a minute on 2 cores
N_CASES = {"scenarios": 6, "engines": 5, "simulate": 12, "plot": 5, "compare": 6, "bench": 4, "report": 4,
           "modes": 8, "check": 10, "animate": 8, "sweep": 8, "models": 8}


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return make_seeds(tmp_path_factory.mktemp("seeds"))


@pytest.mark.parametrize("cmd", COMMANDS)
def test_command_fuzz(cmd, seeds, tmp_path):
    seen: dict = {}
    bad: list = []

    @settings(CI, max_examples=EXAMPLES or N_CASES[cmd])
    @given(case=STRATEGIES[cmd](include_defects=True))
    def one(case):
        family, spec = case
        res = run_case(cmd, spec, tmp_path / "case", seeds)
        seen[res["outcome"]] = seen.get(res["outcome"], 0) + 1
        if res["outcome"] not in GOOD and not known_defect(cmd, res):
            bad.append({"family": family, **res})
        cleanup(tmp_path / "case")

    one()
    assert not bad, json.dumps(bad[:3], indent=1, default=str)[:6000]
    assert sum(seen.values()) >= 1


def test_api_fuzz(tmp_path):
    seen: dict = {}
    bad: list = []

    @settings(CI, max_examples=EXAMPLES or 30)
    @given(call=api_calls(include_defects=True))
    def one(call):
        fn, args, kw = call
        res = run_api(fn, args, kw, tmp_path / "api")
        seen[res["outcome"]] = seen.get(res["outcome"], 0) + 1
        if res["outcome"] not in ("ok", "refused"):
            bad.append((api_repr(fn, args, kw), res))

    one()
    assert not bad, bad[:3]
    assert seen.get("ok", 0) > 0 and seen.get("refused", 0) > 0, seen


def test_numpy_scalars_and_wrong_types_at_the_api_boundary(tmp_path):
    """The fixed points of the API generator, each once: numpy scalars run, wrong types and
    values are one TypeError/ValueError naming the argument."""
    import gyrowheel as g

    sc = g.load_scenario("paper_disk", duration=np.float32(0.02))
    assert sc.duration == pytest.approx(0.02)
    assert len(g.simulate("paper_disk", np.str_("kane"), duration=np.float64(0.02), sample=np.float32(0.01),
                          max_wall_s=np.int64(5))) >= 2
    for call, exc, what in [
        (lambda: g.load_scenario("paper_disk", duration=np.array([0.1])), TypeError, "duration"),
        (lambda: g.description_files("paper_disk", 5), TypeError, "engine"),
        (lambda: g.compare("paper_disk", ["kane"], duration=0.02, repeats=np.int64(0)), ValueError, "repeats"),
    ]:
        with pytest.raises(exc, match=what):
            call()


@pytest.mark.parametrize("cmd, sig", [("compare", signal.SIGINT), ("compare", signal.SIGTERM),
                                      ("bench", signal.SIGINT), ("bench", signal.SIGTERM), ("sweep", signal.SIGINT),
                                      ("sweep", signal.SIGTERM)])
def test_signals(cmd, sig, tmp_path_factory):
    """A real process, SIGINT or SIGTERM a hypothesis-chosen time after its first progress line:
    exit 130/143 (or 0: it had finished), nothing unfinished recorded, and the rerun gives the
    rows of an uninterrupted run. At least one case must have been interrupted (a run that
    always finished first would test nothing)."""
    root = tmp_path_factory.mktemp(f"sig_{cmd}")
    seen: list = []
    hi = {"compare": 2.5, "bench": 1.5, "sweep": 1.0}[cmd]

    @settings(CI, max_examples=EXAMPLES or 1)
    @given(delay=st.floats(0.0, hi))
    def one(delay):
        out, msg = signal_outcome(cmd, sig, delay, root)
        seen.append((delay, out, msg))
        assert out in ("exit0", "exit130", "exit143"), (cmd, signal.Signals(sig).name, delay, out, msg)

    one()
    assert seen
    assert any(o != "exit0" for _, o, _ in seen), f"every case finished before its signal: {seen}"


# ================================================================== the defects found
# each an exact repro; strict: when one is fixed, its xfail fails, and the generator can take it back


def _one_case(tmp_path, argv, files=None, hang_s=20.0):
    """Run argv (strings) in a fresh sandbox in-process, judged like a generated case."""
    def setup(sb):
        for rel, content in (files or {}).items():
            p = sb.work / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            if content == "fifo":
                os.mkfifo(p)
            else:
                p.write_text(content)
            sb.user.add(os.path.relpath(p, sb.root))
        i = argv.index("--out") if "--out" in argv else None
        if i is not None and i + 1 < len(argv):
            sb._allow(argv[i + 1])

    return run_case(argv[0], list(argv), tmp_path / "case", {}, hang_s=hang_s, setup=setup)


LONG = MARK + "L" * 300  # one name component longer than NAME_MAX (255 bytes)


# fixed: defect D1 (was an xfail; now a regression test)
@pytest.mark.parametrize("argv", [
    ["simulate", "--scenario", "paper_disk", "--duration", "0.05", "--out", LONG + ".csv", "--quiet"],
    ["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.05", "--repeats", "1", "--out", LONG, "--quiet"],
    ["simulate", "--scenario", LONG + ".toml", "--out", "x.csv", "--quiet"],
    ["plot", LONG + ".csv", "--out", "p"],
    ["report", LONG, "--out", "r"],
    ["animate", LONG + ".csv", "--out", "a.gif"],
    ["modes", "--scenario", "paper_disk", "--about", "upright", "--sweep", "initial.u3=4,6", "--out", LONG, "--quiet"],
    ["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=4,6", "--workers", "0", "--duration", "0.05",
     "--out", LONG, "--quiet"],
    ["models", "--scenario", "paper_disk", "--out", LONG],
], ids=["simulate", "compare", "scenario", "plot", "report", "animate", "modes", "sweep", "models"])
def test_defect_name_too_long(tmp_path, argv):
    res = _one_case(tmp_path, argv)
    assert res["outcome"] in GOOD, res


# fixed: defect D2 (was an xfail; now a regression test)
@pytest.mark.parametrize("argv", [
    ["simulate", "--scenario", "paper_disk", "--duration", "0.05", "--out", "afile/x.csv", "--quiet"],
    ["simulate", "--scenario", "paper_disk", "--duration", "0.05", "--out", "afile/x.csv", "--quiet", "--parents"],
    ["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.05", "--repeats", "1",
     "--out", "afile/x", "--quiet", "--parents"],
], ids=["simulate", "simulate-parents", "compare-parents"])
def test_defect_out_below_a_file(tmp_path, argv):
    res = _one_case(tmp_path, argv, {"afile": "a user's file\n"})
    assert res["outcome"] in GOOD, res


# fixed: defect D3 (was an xfail; now a regression test)
def test_defect_check_table_fifo_hangs(tmp_path):
    res = _one_case(tmp_path, ["check", "--table", "pipe.json"], {"pipe.json": "fifo"}, hang_s=3.0)
    assert res["outcome"] in GOOD, res


# fixed: defect D4 (was an xfail; now a regression test)
@pytest.mark.parametrize("change", ["cases-strings", "values-int"])
def test_defect_check_table_damaged_report(tmp_path, seeds, change):
    doc = json.loads(seeds["check"].read_text())
    if change == "cases-strings":
        doc["cases"] = ["x"]
    else:
        doc["cases"][0]["values"] = 5
    bad = tmp_path / "report.json"
    bad.write_text(json.dumps(doc))
    res = _one_case(tmp_path, ["check", "--table", str(bad)])
    assert res["outcome"] in GOOD, res


# fixed: defect D5 (was an xfail; now a regression test)
def test_defect_sweep_out_dangling_symlink(tmp_path):
    def setup(sb):
        os.symlink(sb.root / "nothing_there", sb.work / "dl")
        sb._allow("dl")
    res = run_case("sweep", ["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=4,6", "--engines", "kane",
                             "--duration", "0.02", "--workers", "0", "--out", "dl", "--quiet"], tmp_path / "case", {},
                   hang_s=30, setup=setup)
    assert res["outcome"] in GOOD, res


@pytest.mark.parametrize("extra", [
    ["--fps", "1e-300"],
    ["--half-width", "1e300", "--renderer", "mujoco"]],  # fixed: defect D6 (--half-width at most 1e3 m)
    ids=["fps-overflow", "half-width-xml"])
def test_defect_animate_extreme_values(tmp_path, seeds, extra):
    if "mujoco" in extra:  # MuJoCo's offscreen renderer: a real process (a forked child may have no GL context)
        p = subprocess.run([str(EXE), "animate", str(seeds["traj"]), "--out", str(tmp_path / "a.gif"), "--size", "32x24",
                            *extra], capture_output=True, text=True, timeout=120)
        if p.returncode == 2 and "renderer" in p.stderr and "mujoco" in p.stderr.lower() and "XML" not in p.stderr:
            pytest.skip(f"no MuJoCo offscreen renderer here: {p.stderr.strip()[:200]}")
        assert p.returncode in (0, 2) and len(_lines(p.stderr)) <= 1, (p.returncode, p.stderr)
        return
    argv = ["animate", str(seeds["traj"]), "--out", "a.gif", "--size", "32x24", *extra]
    res = _one_case(tmp_path, argv)
    assert res["outcome"] in GOOD, res


@pytest.mark.parametrize("argv", [
    ["modes", "--scenario", "paper_disk", "--about", "upright", "--sweep", "params.Rw=1e300,6", "--out", "m", "--quiet"],
    ["modes", "--scenario", "paper_disk", "--about", "upright", "--sweep", "initial.u3=4,6", "--amplitude",
     "1e300", "--engines", "kane", "--workers", "0", "--out", "m", "--quiet"],  # fixed: defect D7 (--amplitude <= 10 deg)
], ids=["Rw-overflow", "amplitude-taskerror"])
def test_defect_modes_unchecked_values(tmp_path, argv):
    res = _one_case(tmp_path, argv)
    assert res["outcome"] in GOOD, res


# fixed: defect D14 (was an xfail; now a regression test)
@pytest.mark.parametrize("fn", ["simulate", "load_scenario"])
def test_defect_api_huge_int(tmp_path, fn):
    res = run_api(fn, ["paper_disk"], {"duration": 10 ** 400}, tmp_path / "api", hang_s=30)
    assert res["outcome"] in ("ok", "refused"), res


# fixed: defect D11 (was an xfail; now a regression test)
def test_defect_sweep_grid_unbounded(tmp_path):
    res = run_case("sweep", ["sweep", "--scenario", "paper_disk", "--grid", "initial.u3=0:1:1000000000", "--engines",
                             "kane", "--duration", "0.02", "--workers", "0", "--out", "s", "--quiet"], tmp_path / "case",
                   {}, hang_s=30, setup=lambda sb: sb._allow("s"), mem_bytes=2 * 2 ** 30)
    assert res["outcome"] in GOOD, res


# fixed: defect D16 (was an xfail; now a regression test)
@pytest.mark.parametrize("doc", [{"name": "q7", "duration": 0.02, "initial": {"q7": 1e308}},
                                 {"name": "g", "duration": 0.02, "params": {"g": 1e308}}], ids=["q7-hang", "g-zerodivision"])
def test_defect_api_no_hard_ranges(tmp_path, doc):
    res = run_api("simulate", [doc], {"max_wall_s": 1.0}, tmp_path / "api", hang_s=6)
    assert res["outcome"] in ("ok", "refused"), res


# fixed: defect D8 (was an xfail; now a regression test)
def test_defect_sample_grid_memory(tmp_path):
    res = _one_case(tmp_path, ["simulate", "--scenario", "paper_disk", "--duration", "0.05", "--sample", "1e-12",
                               "--max-samples", "99999999999999", "--max-wall", "1", "--out", "x.csv", "--quiet"])
    assert res["outcome"] in GOOD, res


# fixed: defect D9 (was an xfail; now a regression test)
def test_defect_report_refused_leaves_out(tmp_path):
    res = _one_case(tmp_path, ["report", "/dev/null", "--out", "rep"])
    assert res["outcome"] in GOOD, res


# fixed: defect D10 (was an xfail; now a regression test)
@pytest.mark.parametrize("sets", [["kane.method=rk4", "kane.h=1e-20"], ["kane.max_step=1e-300"],
                                  ["kane.rtol=1e-300", "kane.atol=1e-300"]], ids=["h", "max_step", "tolerances"])
def test_defect_kane_tiny_step_hangs(tmp_path, sets):
    argv = [str(EXE), "simulate", "--scenario", "paper_disk", "--duration", "0.05", "--max-wall", "1",
            "--max-steps", "1000", "--out", str(tmp_path / "x.csv"), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        p.wait(timeout=5)  # set-up ~1 s, then the 1 s budget: generous
        ended = True
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGTERM)  # the user's next try: it is deferred too
        try:
            p.wait(timeout=1)
            ended = True
        except subprocess.TimeoutExpired:
            ended = False
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert ended


# fixed: defect D12 (was an xfail; now a regression test). The old repro waited for a progress line
# "sweep 2/" that the bar never prints, so it signalled a sweep that had already finished: its strict
# xfail held for the wrong reason. SIGTERM exits 143 since the Terminated path in cli/sweep.py.
def test_defect_sweep_sigterm_exit_code(tmp_path):
    out = tmp_path / "sw"
    argv = [str(EXE), "sweep", "--scenario", "paper_disk", "--grid", "initial.u3=1:20:400", "--engines", "kane",
            "--duration", "0.5", "--workers", "0", "--no-plots", "--out", str(out)]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60:
            line = p.stderr.readline()
            if not line or re.match(r"sweep \d+/400 ", line):  # the first task done: the tasks are running
                break
        running = p.poll() is None
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert running, "the sweep ended before the signal: the test did not test anything"
    assert p.returncode == 143, err[-500:]
    assert "terminated (SIGTERM)" in err
    done = sum(1 for _ in open(out / "sweep.csv")) - 1
    assert 0 < done < 400  # some rows finished and kept, not all


# a signal raised inside an import (numpy's, numba's, the command's own modules): the process
# signals itself from a meta-path finder at the import of MODULE, so the signal lands inside the
# import machinery every time (the old repro slept 0.04-0.2 s and hit it by chance)
_SIGNAL_AT_IMPORT = r"""
import importlib.abc, os, signal, sys
mod, sig = os.environ["GW_SIGNAL_AT"].split(":")
hit = []
class Trigger(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == mod and not hit:
            hit.append(name)
            os.kill(os.getpid(), getattr(signal, sig))
        return None
sys.meta_path.insert(0, Trigger())
sys.argv = ["gyrowheel", *sys.argv[1:]]
import atexit
atexit.register(lambda: sys.stderr.write("signalled at import of " + ",".join(hit) + "\n"))
from gyrowheel.cli import main
sys.exit(main())
"""


# fixed: defect D13 (was a non-strict xfail; now a regression test)
@pytest.mark.parametrize("module, sig, argv", [
    ("numpy._core.multiarray", "SIGINT", ["bench", "--scenarios", "paper_disk", "--engines", "kane"]),
    ("numpy._core.multiarray", "SIGTERM", ["bench", "--scenarios", "paper_disk", "--engines", "kane"]),
    ("numba", "SIGINT", ["bench", "--scenarios", "paper_disk", "--engines", "kane"]),
    ("gyrowheel.cli.harness", "SIGINT", ["scenarios"]),
], ids=["numpy-sigint", "numpy-sigterm", "numba-sigint", "cli-sigint"])
def test_defect_signal_during_an_import_is_not_a_traceback(tmp_path, module, sig, argv):
    out = tmp_path / "b"
    extra = ["--duration", "0.05", "--repeats", "1", "--out", str(out)] if argv[0] == "bench" else []
    p = subprocess.run([sys.executable, "-c", _SIGNAL_AT_IMPORT, *argv, *extra], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "GW_SIGNAL_AT": f"{module}:{sig}"})
    assert f"signalled at import of {module}" in p.stderr  # the signal really came inside that import
    assert "Traceback" not in p.stderr, p.stderr[-1500:]
    assert p.returncode == (143 if sig == "SIGTERM" else 130), p.stderr[-500:]
    if argv[0] == "bench":  # nothing recorded as done
        from gyrowheel.harness import bench as bn

        table = out / "bench.csv"
        assert not table.exists() or not bn.complete_keys(bn.load_rows(table, warn=lambda m: None))


# a signal that lands inside a finalizer (a CI run: a Ctrl-C inside llvmlite's ObjectRef.__del__
# during `compare`, printed as "Exception ignored ... KeyboardInterrupt", and the run went on to exit 0):
# an object whose __del__ signals the process and stays in __del__ a while, so the handler runs there
_SIGNAL_IN_FINALIZER = r"""
import os, signal, sys, time
from gyrowheel import _interrupts
_interrupts.install()
_interrupts.stop_deferring()

class Finalized:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGINT)
        t = time.perf_counter()
        while time.perf_counter() - t < 0.05:  # the handler runs here, inside __del__
            pass

x = Finalized()
try:
    del x
    t = time.perf_counter()
    while time.perf_counter() - t < 2.0:
        time.sleep(0.001)
    print("not interrupted")
except KeyboardInterrupt:
    print("interrupted after the finalizer")
"""


def test_defect_signal_inside_a_finalizer_is_delivered_after_it():
    p = subprocess.run([sys.executable, "-c", _SIGNAL_IN_FINALIZER], capture_output=True, text=True, timeout=60)
    assert "Exception ignored" not in p.stderr and "Traceback" not in p.stderr, p.stderr[-1500:]
    assert p.stdout.strip() == "interrupted after the finalizer", (p.stdout, p.stderr[-500:])


def test_defect_signal_inside_a_finalizer_during_a_run_stops_the_run():
    """Inside engines.simulate (its own handler): a finalizer that signals the process from the
    run loop's controller tick (between two advances) stops the run at the next advance, and
    simulate raises KeyboardInterrupt; nothing is raised inside __del__ (before: the handler
    raised there too, an "Exception ignored" on stderr, though the recorded signal stopped the run)."""
    from gyrowheel import engines, scenarios

    class Finalized:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            t = time.perf_counter()
            while time.perf_counter() - t < 0.05:
                pass

    class Controller:
        rate_hz = 100.0
        calls = 0

        def __call__(self, t, x):
            Controller.calls += 1
            if Controller.calls == 3:
                obj = Finalized()
                del obj  # the handler runs inside __del__
            return 0.0, 0.0

    import threading

    assert threading.current_thread() is threading.main_thread()
    lost, hook = [], sys.unraisablehook
    sys.unraisablehook = lost.append  # what Python prints as "Exception ignored in ..."
    try:
        with pytest.raises(KeyboardInterrupt):
            engines.simulate("kane", scenarios.load("paper_robot"), duration=1.0, controller=Controller())
    finally:
        sys.unraisablehook = hook
    assert not lost, [(u.exc_type, u.object) for u in lost]
    assert Controller.calls < 10  # it stopped at the tick after the signal, not at the end (100 ticks)


# fixed: defect D15 (was an xfail; now a regression test): the manifest records each file's SHA-256,
# and only a file whose content is still what the tool wrote is ever deleted
@pytest.mark.parametrize("case", ["forged-digest", "old-list-form", "stale-unchanged", "stale-edited"])
def test_defect_forged_manifest_deletes_user_files(tmp_path, seeds, case):
    out = tmp_path / "c"
    shutil.copytree(seeds["compare"], out)
    f = out / "plots" / "user_plot.png"
    f.write_bytes(b"the tool's earlier plot\n")
    m = out / ".gyrowheel-manifest.json"
    doc = json.loads(m.read_text())
    assert isinstance(doc["files"], dict) and doc["files"]  # rel -> SHA-256 of what the tool wrote
    true = hashlib.sha256(f.read_bytes()).hexdigest()
    if case == "forged-digest":  # a name the tool never wrote, with a made-up digest
        doc["files"]["plots/user_plot.png"] = hashlib.sha256(b"something else").hexdigest()
    elif case == "old-list-form":  # the manifest's older form: names only, trusted for nothing
        doc["files"] = sorted(doc["files"]) + ["plots/user_plot.png"]
    else:  # an earlier run's own file, not rewritten by this run: stale
        doc["files"]["plots/user_plot.png"] = true
        if case == "stale-edited":  # ... that the user has since edited: theirs now
            f.write_bytes(b"the user's edited plot\n")
    m.write_text(json.dumps(doc))
    rc, so, se, exc, _ = fz.run_cli(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.1",
                                     "--repeats", "1", "--out", str(out), "--quiet"])
    assert rc == 0 and exc is None, se
    if case == "stale-unchanged":
        assert not f.exists()  # the tool's own stale output is still cleaned up
    else:
        assert f.exists()
    after = json.loads(m.read_text())["files"]
    assert "plots/user_plot.png" not in after and after  # the new manifest lists only the run's files
