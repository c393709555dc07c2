"""Stale numba caches removed: one stamp over every compiled source of the package.

numba's ``cache=True`` checks only the source file of the cached function itself. A compiled
function that calls (or inlines) one from another file keeps its cached machine code when that
other file changes: edit ``integrate/dop853_loop.py`` or ``models/gyrover/equations.py`` and the
models' cached ``solve`` and ``rhs`` would run the old code. So the
sources of every module that compiles with numba are hashed together (~2 ms; on the first import of
gyrowheel.models, which every compiled module lies under or imports first); when the hash
differs from the stamp beside the caches, every ``*.nbi``/``*.nbc`` of the package is removed
(the next run compiles afresh, seconds) and the stamp rewritten. A read-only installation, whose
caches cannot be written either, is left alone. NUMBA_CACHE_DIR elsewhere is not covered.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent
STAMP = ROOT / "__pycache__" / "numba-sources.sha256"


def _compiled_sources() -> list[Path]:
    out = []
    for p in sorted(ROOT.rglob("*.py")):
        try:
            if b"numba" in p.read_bytes():
                out.append(p)
        except OSError:
            continue
    return out


def digest() -> str:
    h = hashlib.sha256()
    for p in _compiled_sources():
        h.update(str(p.relative_to(ROOT)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def guard() -> bool:
    """Remove the package's numba caches if any compiled source changed; True when it did."""
    try:
        d = digest()
        if STAMP.is_file() and STAMP.read_text() == d:
            return False
        for f in list(ROOT.rglob("*.nbi")) + list(ROOT.rglob("*.nbc")):
            f.unlink(missing_ok=True)
        STAMP.parent.mkdir(exist_ok=True)
        STAMP.write_text(d)
        return True
    except OSError:  # a read-only install
        return False
