"""Stale numba caches removed: one stamp over every compiled source of the package.

numba's ``cache=True`` checks only the source file of the cached function itself. A compiled
function that calls (or inlines) one from another file keeps its cached machine code when that
other file changes: edit ``integrate/dop853_loop.py`` or ``models/gyrover/equations.py`` and the
models' cached ``solve`` and ``rhs`` would run the old code. So the
sources of every module that compiles with numba are hashed together (~2 ms; on the first import of
gyrowheel.models, which every compiled module lies under or imports first); when the hash
differs from the stamp beside the caches, every ``*.nbi``/``*.nbc`` of the package is removed
(the next run compiles afresh, seconds) and the stamp rewritten.

Where the caches are (numba's own rule, docs/kane.md "The reference's speed"): with the
environment variable ``NUMBA_CACHE_DIR`` set, under that directory, one folder per source folder
(``<folder name>_<sha1 of its absolute path>``), with this package's stamp
``gyrowheel-numba-sources-<sha1 of the package path, 12 digits>.sha256`` at its top; without it,
in the ``__pycache__`` folder beside each source (the stamp in the package's own
``__pycache__``). Both are guarded: in a shared ``NUMBA_CACHE_DIR`` only this package's folders
are touched. A read-only installation, whose caches cannot be written either, is left alone
(numba then falls back to its user-wide cache directory, which is not guarded: set
``NUMBA_CACHE_DIR`` there).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent
STAMP = ROOT / "__pycache__" / "numba-sources.sha256"
ENV = "NUMBA_CACHE_DIR"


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


def cache_dir() -> Path | None:
    """``NUMBA_CACHE_DIR`` as numba reads it (absolute), or None when unset (caches in-tree)."""
    d = os.environ.get(ENV, "")
    return Path(os.path.abspath(d)) if d else None


def user_cache_folder(base: Path, source_folder: Path) -> Path:
    """The folder under ``base`` (NUMBA_CACHE_DIR) where numba caches the functions of the
    sources in ``source_folder`` (numba.core.caching._CacheLocator.get_suitable_cache_subpath)."""
    sub = os.path.abspath(source_folder)
    return base / ("_".join([os.path.split(sub)[-1], hashlib.sha1(sub.encode()).hexdigest()]))


def locations() -> tuple[Path, list[Path]]:
    """(stamp file, folders holding this package's caches) for the current environment."""
    base = cache_dir()
    if base is None:
        return STAMP, [ROOT]
    tag = hashlib.sha1(str(ROOT).encode()).hexdigest()[:12]
    folders = sorted({user_cache_folder(base, p.parent) for p in _compiled_sources()})
    return base / f"gyrowheel-numba-sources-{tag}.sha256", folders


def guard() -> bool:
    """Remove the package's numba caches if any compiled source changed; True when it did."""
    try:
        d = digest()
        stamp, folders = locations()
        if stamp.is_file() and stamp.read_text() == d:
            return False
        for folder in folders:
            if not folder.is_dir():
                continue
            for f in list(folder.rglob("*.nbi")) + list(folder.rglob("*.nbc")):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(d)
        return True
    except OSError:  # a read-only install
        return False
