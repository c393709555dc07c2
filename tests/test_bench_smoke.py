"""bench/overhead.py on a short horizon: it runs for every installed engine and its raw loop
reaches the harness's final state (so the two columns of the benchmark time the same work).
No timing is asserted: speed is measured in bench/, never in tests."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import overhead  # noqa: E402


def test_overhead_bench_times_the_same_work_in_both_columns(tmp_path):
    from gyrowheel import engines

    names = [n for n in overhead.RAW if engines.is_available(n)[0]]
    assert "kane" in names
    out = tmp_path / "overhead.json"
    assert overhead.main(["--duration", "0.2", "--repeats", "1", "--engines", ",".join(names), "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    rows = {r["engine"]: r for r in doc["rows"]}
    assert set(rows) == set(names) and all(r["status"] == "ok" for r in rows.values())
    for name, r in rows.items():
        # the same final state: bit-identical for the deterministic loops (the harness's sampling
        # does not change the engine's steps); 1e-9 leaves room for a solver restart at a chunk edge
        assert r["final_state_max_diff"] <= 1e-9, (name, r["final_state_max_diff"])
        assert r["raw_s_min"] > 0 and r["harness_run_s_min"] > 0
    assert doc["provenance"]["machine"]
