"""Bad inputs get one line naming the file or field, exit 2, and no half-written output
(issue 17, items 12 and 14)."""

import json

import pytest

from gyrowheel.cli import main

MAGIC = "# gyrowheel-trajectory "
HEAD = "t,q1,q2,q3,q4,q5,q7,u1,u2,u3"


def _csv(tmp_path, meta, rows, head=HEAD, name="x.csv"):
    p = tmp_path / name
    p.write_text(MAGIC + (meta if isinstance(meta, str) else json.dumps(meta)) + "\n" + head + "\n"
                 + "".join(r + "\n" for r in rows))
    return p


ROW0 = "0,0,0.3,0,0,0,0,0,0,15"
ROW1 = "0.001,0,0.3,0,0,0,0,0,0,15"


@pytest.mark.parametrize("meta, rows, head, what", [
    ({}, [], HEAD, "row(s)"),                                   # header only
    ({}, [ROW0, "0.001,0,0.3"], HEAD, "3 values for 10 columns"),  # fewer values than names
    ("[1, 2]", [ROW0, ROW1], HEAD, "must be a JSON object"),     # meta a list
    ('"text"', [ROW0, ROW1], HEAD, "must be a JSON object"),     # meta a string
    ("{not json", [ROW0, ROW1], HEAD, "not valid JSON"),
    ({"stop": "end"}, [ROW0, ROW1], HEAD, "meta 'stop'"),
    ({"scenario": [1]}, [ROW0, ROW1], HEAD, "meta 'scenario'"),
    ({}, [ROW0, "0.001,0,inf,0,0,0,0,0,0,15"], HEAD, "column q2 is inf"),
    ({}, [ROW0, "0.001,0,1e308,0,0,0,0,0,0,15"], HEAD, "column q2 is 1e+308"),
    ({}, [ROW0, "0.001,0,x,0,0,0,0,0,0,15"], HEAD, "'x' is not a number"),
    ({}, [ROW1, ROW0], HEAD, "the time does not increase"),
])
@pytest.mark.parametrize("command", ["plot", "animate"])
def test_a_damaged_trajectory_is_one_line(tmp_path, capsys, meta, rows, head, what, command):
    p = _csv(tmp_path, meta, rows, head)
    out = tmp_path / "out"
    out.mkdir()
    args = [command, str(p), "--out", str(out / ("a.gif" if command == "animate" else "figs"))]
    rc = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and what in err[0], err
    assert not any(out.rglob("*.png")) and not any(out.rglob("*.gif"))  # nothing half-written


def test_sweep_applies_the_validated_and_hard_ranges(tmp_path, capsys):
    rc = main(["sweep", "--scenario", "paper_robot", "--grid", "initial.u3=150", "--engines", "kane",
               "--workers", "0", "--out", str(tmp_path / "s"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "outside the validated range" in err[-1] and "--force" in err[-1]
    assert not (tmp_path / "s").exists()
    rc = main(["sweep", "--scenario", "paper_robot", "--grid", "initial.u3=1e12", "--engines", "kane",
               "--workers", "0", "--force", "--out", str(tmp_path / "s"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "refused even with --force" in err[-1]
    # inside the hard ranges, with --force: warned about, and every run bounded by --max-wall (the
    # reference at Omega = 1e9 rad/s is stiff: its row says budget, no row claims a result)
    rc = main(["sweep", "--scenario", "paper_robot", "--grid", "initial.Omega=1e9", "--engines", "kane",
               "--workers", "0", "--force", "--max-wall", "2", "--duration", "0.5", "--no-plots",
               "--out", str(tmp_path / "s"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 0 and "running it anyway (--force)" in err
    rows = (tmp_path / "s" / "sweep.csv").read_text().splitlines()
    assert len(rows) == 2 and ",budget," in rows[1]


def test_modes_refuses_a_sweep_too_long_to_hold(tmp_path, capsys):
    for n in ("1000000", "100000000000"):
        rc = main(["modes", "--scenario", "paper_disk", "--about", "upright", "--sweep", f"initial.u3=0:20:{n}",
                   "--out", str(tmp_path / "m")])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "at most 10001 values" in err[0]
    assert not (tmp_path / "m").exists()
