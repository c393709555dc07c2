"""Damaged and truncated results are never half-trusted (issue 17, items 8-10)."""

import json
from pathlib import Path

import pytest

from gyrowheel.cli import main
from gyrowheel.harness import bench as bn


def _bench(out, *extra):
    return main(["bench", "--scenarios", "paper_disk", "--engines", "kane", "--duration", "0.2", "--repeats", "1",
                 "--out", str(out), "--quiet", *extra])


def test_a_torn_bench_table_is_repaired_by_the_next_run(tmp_path, capsys):
    out = tmp_path / "b"
    assert _bench(out) == 0
    table = out / "bench.csv"
    whole = table.read_text()
    n_keys = len(bn.complete_keys(bn.load_rows(table)))
    assert n_keys >= 5  # kane's declared sweep ran
    # a torn last line (a kill in the middle of a write)
    table.write_text(whole[: len(whole) - 25])
    capsys.readouterr()
    assert _bench(out) == 0
    err = capsys.readouterr().err
    assert "damaged row(s) dropped" in err and str(table) in err
    rows = bn.load_rows(table)
    assert len(bn.complete_keys(rows)) == n_keys  # the cut configuration ran again, whole
    # cut at a line boundary inside a configuration: not done, so it runs again (no 8-of-11 record)
    lines = table.read_text().splitlines(keepends=True)
    last_key = bn.load_rows(table)[-1]["run_key"]
    keep = [ln for ln in lines if not (ln.startswith('"' + last_key.replace('"', '""')) and "stop_t" in ln)]
    table.write_text("".join(keep))
    assert last_key not in bn.complete_keys(bn.load_rows(table))
    assert _bench(out) == 0
    recs = bn.wide(bn.load_rows(table))
    assert len(recs) == n_keys and all("err_lean_max" in r and "stop_t" in r for r in recs)
    # NUL bytes in a row: dropped, never kept as valid
    table.write_text(table.read_text() + "\0\0garbage,\0\n")
    assert len(bn.complete_keys(bn.load_rows(table, warn=lambda m: None))) == n_keys
    assert main(["report", str(out), "--out", str(tmp_path / "rep")]) == 0


def test_a_budget_truncated_reference_is_refused(tmp_path, capsys):
    """compare and bench with a wall budget the reference cannot meet: one line, exit 2, and no
    result claims to cover the horizon (item 9)."""
    rc = main(["compare", "--scenario", "paper_robot", "--engines", "kane", "--duration", "1", "--repeats", "1",
               "--max-wall", "0.0001", "--out", str(tmp_path / "c"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "the reference stopped early" in err[0]
    assert not (tmp_path / "c" / "compare.json").exists()
    assert _bench(tmp_path / "b", "--max-wall", "0.0001") == 2
    table = tmp_path / "b" / "bench.csv"
    assert not table.exists() or not bn.complete_keys(bn.load_rows(table))


def test_a_name_that_would_break_mathtext_is_drawn_as_text(tmp_path, capsys):
    """A scenario name with one ``$`` (matplotlib's mathtext would fail): compare writes every plot (item 10)."""
    sc = tmp_path / "s.toml"
    sc.write_text('name = "cost $5 and 50% off_{x}"\nduration = 0.05\n')
    out = tmp_path / "c"
    assert main(["compare", "--scenario", str(sc), "--engines", "kane", "--repeats", "1", "--out", str(out),
                 "--quiet"]) == 0
    assert len(list((out / "plots").glob("*.png"))) >= 3 and (out / "compare.json").is_file()
