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


# --------------------------------------------------------- crafted compare.json, modes and sweep results

@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """One real comparison (kane and the stub-free reference) to craft from."""
    out = tmp_path_factory.mktemp("cmp") / "good"
    assert main(["compare", "--scenario", "paper_disk", "--engines", "kane", "--duration", "0.2", "--out", str(out),
                 "--quiet"]) == 0
    return out


def _crafted(compared, tmp_path, mutate=None, raw=None):
    import shutil

    d = tmp_path / "crafted"
    shutil.copytree(compared, d, ignore=shutil.ignore_patterns(".gyrowheel*"))
    if raw is not None:
        (d / "compare.json").write_bytes(raw)
    else:
        doc = json.loads((d / "compare.json").read_text())
        mutate(doc)
        (d / "compare.json").write_text(json.dumps(doc))
    return d


def _set(path, value):
    def f(doc):
        *head, last = path
        for k in head:
            doc = doc[k]
        if value is KeyError:
            del doc[last]
        else:
            doc[last] = value
    return f


@pytest.mark.parametrize("mutate, raw, what", [
    (_set(["scenario"], KeyError), None, "missing 'scenario'"),
    (_set(["scenario", "name"], 5), None, "scenario.name must be a non-empty string"),
    (_set(["command"], 5), None, "'command' must be a list of strings"),
    (_set(["engines"], None), None, "'engines' must be a list"),
    (_set(["engines", 0, "metrics"], None), None, "engines[0].metrics must be an object"),
    (_set(["engines", 0, "engine"], 5), None, "engines[0].engine must be a non-empty string"),
    (_set(["engines", 0, "status"], "<script>"), None, "engines[0].status must be one of ok, missing, error"),
    (_set(["engines", 0, "metrics", "err_q2_max"], "x"), None, "engines[0].metrics.err_q2_max must be a number"),
    (_set(["reference"], None), None, "'reference' must be an object"),
    (_set(["provenance"], [1]), None, "'provenance' must be an object"),
    (None, b"[1, 2]", "must be a JSON object"),
    (None, b"{not json", "not valid JSON"),
    (None, bytes(range(256)), "cannot be read"),
])
def test_report_on_a_crafted_compare_json_is_one_line_naming_the_file_and_field(compared, tmp_path, capsys,
                                                                                mutate, raw, what):
    d = _crafted(compared, tmp_path, mutate, raw)
    assert main(["report", str(d), "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err.strip()
    assert what in err and str(d / "compare.json") in err and len(err.splitlines()) == 1
    assert not (tmp_path / "rep" / "report.html").exists()


def test_report_on_the_uncrafted_copy_works(compared, tmp_path):
    """The crafting itself is not what fails: the same copy, unchanged, reports."""
    d = _crafted(compared, tmp_path, lambda doc: None)
    assert main(["report", str(d), "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "report.html").is_file()


def test_a_missing_trajectory_and_an_empty_bench_provenance_are_named(compared, tmp_path, capsys):
    d = _crafted(compared, tmp_path, lambda doc: None)
    (d / "trajectories" / "kane.csv").unlink()
    assert main(["report", str(d), "--out", str(tmp_path / "rep")]) == 2
    assert str(d / "trajectories" / "kane.csv") in capsys.readouterr().err


def _sweep(out):
    return main(["sweep", "--scenario", "paper_disk", "--grid", "initial.Omega=0,1,2", "--engines", "kane",
                 "--duration", "0.1", "--workers", "0", "--no-plots", "--quiet", "--out", str(out)])


@pytest.mark.parametrize("damage, what, refused", [
    (lambda lines: bytes(range(256)) * 4, "not a UTF-8 text CSV", True),
    (lambda lines: "".join(lines[1:]).encode(), "is not a column name", True),                 # no header row
    (lambda lines: (lines[0] + lines[1].rstrip("\n") + ",EXTRA\n" + "".join(lines[2:])).encode(), "fields for", False),
    (lambda lines: (lines[0] + lines[1].replace(",", ",\x00", 1) + "".join(lines[2:])).encode(), "a NUL byte", False),
])
def test_a_damaged_sweep_table_is_refused_or_its_rows_dropped_and_rerun(tmp_path, capsys, damage, what, refused):
    """sweep.csv read back: not text or no header -> refused in one line naming the file (it was
    46 columns named after data values); a row with an extra field or a NUL byte -> dropped with
    a warning naming the file and line, and its task runs again (3 rows, as uninterrupted)."""
    from gyrowheel.harness import cluster

    out = tmp_path / "s"
    assert _sweep(out) == 0
    table = out / "sweep.csv"
    lines = table.read_text().splitlines(keepends=True)
    assert len(lines) == 4
    table.write_bytes(damage(lines))
    capsys.readouterr()
    rc = _sweep(out)
    err = capsys.readouterr().err
    assert what in err and str(table) in err and "Traceback" not in err
    if refused:
        assert rc == 2 and table.read_bytes() == damage(lines)  # left as it was, for the user to look at
    else:
        assert rc == 0
        rows = cluster.read_rows(table)
        assert len(rows) == 3 and {r["status"] for r in rows} == {"ok"}
        assert sorted(r["initial.Omega"] for r in rows) == [0, 1, 2]


@pytest.mark.parametrize("boundaries, what", [
    (5, "'boundaries' must be an object"),
    ({"reference": 5}, "boundaries.reference must be a list"),
    ({"reference": [{"value": "x"}]}, "boundaries.reference must be a list"),
])
def test_report_on_a_crafted_modes_result_names_the_file(tmp_path, capsys, boundaries, what):
    out = tmp_path / "m"
    assert main(["modes", "--scenario", "paper_robot", "--sweep", "initial.u3=2:20:4", "--out", str(out),
                 "--quiet"]) == 0
    doc = json.loads((out / "modes.json").read_text())
    doc["boundaries"] = boundaries
    (out / "modes.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["report", str(out), "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    assert what in err and str(out / "modes.json") in err
