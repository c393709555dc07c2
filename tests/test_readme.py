"""README.md's findings tables are generated from the stored comparisons they cite
(bench/results/demo/compare_*/compare.json, by `python bench/readme_tables.py`): they cannot
disagree with the report made from the same files, nor drift by hand."""

from pathlib import Path

from gyrowheel.harness import readme
from gyrowheel.harness.compare import load_doc

ROOT = Path(__file__).resolve().parents[1]


def test_readme_findings_are_generated_from_the_stored_comparisons():
    text = (ROOT / "README.md").read_text()
    for name in readme.BLOCKS:
        src = readme.source(ROOT, name)
        block = readme.findings(load_doc(src), str(src.relative_to(ROOT)), name)
        assert block in text, f"README's {name} block differs from {src}: run `python bench/readme_tables.py`"
        assert block.count("\n| ") >= 3  # a header and at least two engines' rows
    assert "the issue's goals" not in text
