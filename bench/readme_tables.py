"""Regenerate README.md's "What it finds" block from a stored comparison (gyrowheel.harness.readme).

    .venv/bin/python bench/readme_tables.py [RESULTS]

RESULTS: a folder holding compare_paper_robot/ and compare_whipple_benchmark/ (a `make demo`
output, or two `gyrowheel compare` runs); their compare.json files are copied to
bench/results/demo/ first, so that the README and its test read files in the repository.
Without it, the stored ones are used as they are.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv) -> int:
    from gyrowheel.harness import readme
    from gyrowheel.harness.compare import load_doc

    path = ROOT / "README.md"
    text = path.read_text()
    for name, folder in readme.BLOCKS.items():
        dest = readme.source(ROOT, name)
        if argv:
            src = Path(argv[0]) / folder / "compare.json"
            load_doc(src)  # checked before it replaces the stored one
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dest)
        block = readme.findings(load_doc(dest), str(dest.relative_to(ROOT)), name)
        text = readme.replace_block(text, block, name)
        print(f"{path}: the {name} block regenerated from {dest.relative_to(ROOT)}")
    path.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
