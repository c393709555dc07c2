"""Scoring a user's own results (`gyrowheel score`, gyrowheel.score) and choosing an engine for an
accuracy (`gyrowheel advise`), issue 19 items 2 and 3.

The stand-in for a user's program is another engine's run written as a plain table: its score
must equal the metrics compare computes for the same run (the same alignment, the same formulas:
to roundoff), a partial table must say which columns each missing metric needs, and a wrapped
heading must score as the unwrapped one."""

import json
import math

import numpy as np
import pytest

import gyrowheel as g
from gyrowheel import metrics as mx
from gyrowheel.cli import main
from gyrowheel.harness.score import ScoreError

from conftest import require_engine


@pytest.fixture(scope="module")
def run():
    require_engine("exudyn")
    sc = g.load_scenario("paper_disk", duration=3.0)
    return sc, g.simulate(sc, "exudyn"), g.reference(sc)


def test_a_full_table_scores_as_compare_measures_it(run, tmp_path):
    sc, tr, ref = run
    want = mx.all_metrics(tr, ref)
    cols = ["t"] + list(tr.coordinates) + list(tr.speeds)
    path = tmp_path / "mine.csv"
    np.savetxt(path, np.column_stack([tr[c] for c in cols]), delimiter=",", header=",".join(cols), comments="")
    s = g.score(path, sc)
    for k in ("err_lean_max", "err_heading_max", "err_path_max", "err_u3_max", "drift_max_rel"):
        np.testing.assert_allclose(s.metrics[k], want[k], rtol=1e-9, atol=1e-15)  # CSV repr round trip
    assert s.metrics["err_lean_max"] > 1e-6  # a real error was measured
    assert s.missing == {"slip_max": ["slip"]} and s.verdict.accurate == "yes" and s.verdict.unchanged == "no case"


def test_a_partial_renamed_wrapped_table_says_what_each_missing_metric_needs(run, tmp_path, capsys):
    sc, tr, ref = run
    heading = np.angle(np.exp(1j * tr["q1"]))  # wrapped to [-pi, pi], as many programs write it
    assert np.abs(tr["q1"]).max() > math.pi and np.ptp(heading) > 6.0  # the wrapped heading really jumps
    np.savez(tmp_path / "mine.npz", time=tr.t, lean=tr["q2"], heading=heading, x=tr["q4"], y=tr["q5"])
    rc = main(["score", str(tmp_path / "mine.npz"), "--scenario", "paper_disk", "--columns",
               "t=time,q2=lean,q1=heading,q4=x,q5=y", "--out", str(tmp_path / "o")])
    assert rc == 0
    doc = json.loads((tmp_path / "o" / "score.json").read_text())
    full = g.score(tr, sc)
    np.testing.assert_allclose(doc["metrics"]["err_heading_max"], full.metrics["err_heading_max"], rtol=1e-12)
    assert doc["missing"]["drift_max_rel"] == ["q3", "q7", "u1", "u2", "u3"] and doc["missing"]["err_u3_max"] == ["u3"]
    assert "not computed" in capsys.readouterr().out
    assert (tmp_path / "o" / "score.md").is_file() and list((tmp_path / "o").glob("score_*.png"))


@pytest.mark.parametrize("make, what", [
    (lambda p: p.write_text("a,b\n1,2\n3,4\n"), "no time column"),
    (lambda p: p.write_text("t,q2\n0,0.1\n0.1,x\n"), "line 3, column 'q2'"),
    (lambda p: p.write_text("t,q2\n0.5,0.1\n0.6,0.1\n"), "starts at 0.5 s"),
    (lambda p: p.write_text("t,zz\n0,0.1\n0.1,0.2\n"), "none of model 'gyrover'"),
    (lambda p: p.write_text("t,q2\n0,0.1\n0,0.2\n"), "increasing times"),
])
def test_a_bad_table_is_one_line_naming_the_file(tmp_path, capsys, make, what):
    p = tmp_path / "bad.csv"
    make(p)
    assert main(["score", str(p), "--scenario", "paper_disk", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert what in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o" / "score.json").exists()


def test_parquet_needs_its_packages_or_reads(run, tmp_path):
    sc, tr, _ = run
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame({"t": tr.t, "q2": tr["q2"]})
    p = tmp_path / "mine.parquet"
    try:
        df.to_parquet(p)
    except ImportError:  # no pyarrow here: the reader says what to install
        p.write_bytes(b"PAR1")
        with pytest.raises(ScoreError, match="pip install pandas pyarrow"):
            g.score(p, sc)
        return
    assert g.score(p, sc).metrics["err_lean_max"] > 0


def test_advise_finds_the_cheapest_setting_that_meets_the_targets():
    """On the repository's stored bench (bench/results/bench): at the default targets Pinocchio
    meets them at its loosest tolerance; at a 1e-6 rad lean target MuJoCo cannot at any tried dt."""
    from pathlib import Path

    bench = Path(__file__).resolve().parents[1] / "bench" / "results" / "bench"
    advice, tg = g.advise("paper_robot", {"err_lean_max": 1e-6}, ["mujoco", "pinocchio"], bench_dir=bench)
    by = {a.engine: a for a in advice}
    assert by["mujoco"].outcome == "cannot" and by["mujoco"].tried >= 10
    assert by["pinocchio"].outcome == "meets" and all(ok for *_, ok in by["pinocchio"].checks)
    # the cheapest that meets: no cheaper tried setting meets every target
    assert by["pinocchio"].config["knob_value"] == 1e-5
    assert main(["advise", "--scenario", "paper_robot", "--engines", "mujoco", "--bench", str(bench),
                 "--target", "err_lean_max=1e-6"]) == 1  # nobody meets it
