"""Every file the tool writes goes through here: safe names, paths checked to lie inside the
output folder, no symlink or special file ever followed or replaced, atomic writes, a manifest
of what the tool wrote (the only files it ever deletes), and a lock per output folder.

- :func:`safe_stem`: a name from data (scenario, engine, keys) as a file stem: the characters
  ``A-Z a-z 0-9 . _ -``, no separator, no leading dot, at most 64 characters; a name that had
  to change gets a short hash of the original, so two names never collide.
- :func:`write_file`, :func:`savefig`: the file appears whole or not at all (a temporary file
  created exclusively in the same folder, then renamed); an existing symlink, FIFO, device or
  folder at the target is refused in one line (:class:`OutputPathError`), never replaced.
- :class:`OutputDir` (a context manager, one per command's ``--out``): creates the folder (its
  parents only with ``parents``), takes the lock ``.gyrowheel.lock`` (a second run into the same
  folder refuses while the first runs), checks every write inside the block to lie inside it
  and to pass no symlink below it, and keeps ``.gyrowheel-manifest.json``: the files this tool
  wrote there, each with the SHA-256 of what it wrote. :meth:`OutputDir.remove_stale` deletes
  only files of the earlier manifest that this run did not write again and whose content is
  still what the tool wrote (a file the user replaced or edited, or one a forged or damaged
  manifest names, is kept: fuzzing defect D15); a user's own files are never touched. A
  manifest of the older form (names without digests) is trusted for nothing: its files are kept.
"""

from __future__ import annotations

import contextvars
import hashlib
import json
import os
import re
import stat
import tempfile
from pathlib import Path

__all__ = ["OutputPathError", "safe_stem", "write_file", "savefig", "OutputDir", "check_parent", "file_mode",
           "check_target", "clean_text", "MANIFEST", "LOCK"]

MANIFEST = ".gyrowheel-manifest.json"
LOCK = ".gyrowheel.lock"
STEM_MAX = 64
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")
# the output folder of the enclosing OutputDir block (every write is checked against it)
_ROOT: contextvars.ContextVar = contextvars.ContextVar("gyrowheel_output_root", default=None)


class OutputPathError(ValueError):
    """An output path that cannot be written as asked; the message names it."""


def safe_stem(name, max_len: int = STEM_MAX) -> str:
    """``name`` as a safe file stem (see the module docstring)."""
    text = str(name)
    s = _UNSAFE.sub("_", text).lstrip(".").strip("_") or "x"
    if s == text and len(s) <= max_len:
        return s
    h = hashlib.sha1(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{s[:max_len - 9].rstrip('.')}-{h}"


def clean_text(text) -> str:
    """Text from data for a terminal or a one-line message: control characters (escape
    sequences, bells, carriage returns) shown as ``\\xNN``, never sent to the terminal."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", str(text))


def file_mode() -> int:
    """The mode a new file gets under the process's umask (0666 & ~umask)."""
    mask = None
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    mask = int(line.split()[1], 8)
                    break
    except (OSError, ValueError):
        pass
    if mask is None:  # not Linux: read it by setting it (and back at once)
        mask = os.umask(0o022)
        os.umask(mask)
    return 0o666 & ~mask


def _kind(mode: int) -> str:
    for test, what in ((stat.S_ISLNK, "a symlink"), (stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "not a regular file"


def check_target(path, what: str = "output") -> Path:
    """OutputPathError unless ``path`` is absent or a regular file (never a symlink, FIFO,
    device or folder: those are refused, not followed or replaced); inside an OutputDir block
    also unless it lies inside that folder with no symlink on the way."""
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputPathError(f"{what} {str(path)!r}: is {_kind(st.st_mode)}; refusing to write through or "
                              "replace it (remove it, or choose another --out)")
    root = _ROOT.get()
    if root is not None:
        _inside(root, path, what)
    return path


def _inside(root: Path, path: Path, what: str) -> None:
    """OutputPathError unless ``path`` lies inside ``root`` with no symlink between them."""
    p = Path(os.path.abspath(path))
    try:
        rel = p.relative_to(root)
    except ValueError:
        raise OutputPathError(f"{what} {str(path)!r}: lies outside the output folder {str(root)!r}") from None
    cur = root
    for part in rel.parts[:-1]:
        cur = cur / part
        try:
            st = os.lstat(cur)
        except FileNotFoundError:
            return
        if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
            raise OutputPathError(f"{what} {str(path)!r}: {str(cur)!r} is {_kind(st.st_mode)}, not a folder of "
                                  "the output; refusing to write through it")


def check_parent(path, parents: bool = False, what: str = "output") -> Path:
    """The folder that ``path`` goes in: created (with its parents) when ``parents``, else it
    must exist (OutputPathError naming it)."""
    parent = Path(path).parent
    if parents:
        mkdirs(parent, what)
    elif not parent.is_dir():
        raise OutputPathError(f"{what} {str(path)!r}: the folder {str(parent)!r} does not exist "
                              "(create it, or give --parents)")
    return parent


def mkdirs(folder, what: str = "output") -> Path:
    """Create ``folder`` and its missing parents, refusing a symlink or a file on the way
    (inside an OutputDir block: only below its root)."""
    folder = Path(os.path.abspath(folder))
    root = _ROOT.get()
    if root is not None:
        _inside(root, folder / "x", what)
    missing = []
    cur = folder
    while True:
        try:
            st = os.lstat(cur)
        except FileNotFoundError:
            missing.append(cur)
            if cur.parent == cur:
                break
            cur = cur.parent
            continue
        if not stat.S_ISDIR(st.st_mode):
            # a symlinked folder above the output root is the user's own layout; below it, refused
            if not (stat.S_ISLNK(st.st_mode) and cur.is_dir() and (root is None or not _below(cur, root))):
                raise OutputPathError(f"{what} {str(folder)!r}: {str(cur)!r} is {_kind(st.st_mode)}, not a folder")
        break
    for d in reversed(missing):
        try:
            os.mkdir(d)
        except FileExistsError:
            pass
    return folder


def _below(p: Path, root: Path) -> bool:
    try:
        Path(p).relative_to(root)
        return Path(p) != root
    except ValueError:
        return False


def _tmp_in(path: Path, suffix: str = "") -> tuple[int, str]:
    """A temporary file created exclusively beside ``path`` (a planted name is never followed)."""
    return tempfile.mkstemp(prefix="." + path.name[:40] + ".", suffix=".tmp" + suffix, dir=path.parent)


def write_file(path, data, parents: bool = False, what: str = "output") -> Path:
    """Write ``data`` (str or bytes) so that the file appears whole or not at all, with the mode
    the umask gives a new file; see :func:`check_target` for what is refused."""
    path = Path(path)
    check_target(path, what)
    check_parent(path, parents, what)
    _record(path)
    fd, tmp = _tmp_in(path)
    try:
        os.fchmod(fd, file_mode())
        with os.fdopen(fd, "wb" if isinstance(data, (bytes, bytearray)) else "w") as fh:
            fh.write(data)
        check_target(path, what)  # nothing was planted there meanwhile
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def savefig(fig, path, what: str = "figure", **kwargs) -> Path:
    """``fig.savefig`` to ``path`` atomically (the format from the suffix), as :func:`write_file`."""
    path = Path(path)
    check_target(path, what)
    check_parent(path, True, what)
    _record(path)
    fd, tmp = _tmp_in(path, path.suffix)
    os.close(fd)
    try:
        os.chmod(tmp, file_mode())
        fig.savefig(tmp, format=path.suffix.lstrip(".") or None, **kwargs)
        check_target(path, what)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


_WRITTEN: contextvars.ContextVar = contextvars.ContextVar("gyrowheel_output_written", default=None)
_HEX64 = re.compile(r"[0-9a-f]{64}")


def _digest(path: Path) -> str | None:
    """SHA-256 (hex) of a regular file's bytes; None if it is not one (gone, a link, a folder)."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        return h.hexdigest()
    except OSError:
        return None


def _record(path: Path) -> None:
    w = _WRITTEN.get()
    root = _ROOT.get()
    if w is not None and root is not None:
        try:
            w.add(str(Path(os.path.abspath(path)).relative_to(root)))
        except ValueError:
            pass


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputDir:
    """One command's output folder (see the module docstring)::

        with OutputDir(out, parents=args.parents) as od:
            write_file(od.root / "compare.json", text)   # checked: inside, no symlink, atomic
            od.remove_stale("plots")                     # only this tool's earlier files
    """

    def __init__(self, root, parents: bool = False, what: str = "--out"):
        self.given = Path(root)
        self.parents = parents
        self.what = what
        self.root: Path | None = None
        self.written: set = set()
        self.previous: dict = {}  # rel -> the SHA-256 the earlier run recorded (None: unknown)
        self._tokens = []
        self._locked = False
        self.created = False
        self._abandon = False

    def abandon(self) -> None:
        """On leaving the block, remove what this run wrote (a run that did nothing worth
        keeping), and the folder itself when this run created it and nothing else is in it."""
        self._abandon = True

    def __enter__(self) -> "OutputDir":
        g = self.given
        try:
            st = os.lstat(g)
        except FileNotFoundError:
            st = None
        if st is not None and not stat.S_ISDIR(os.stat(g).st_mode if stat.S_ISLNK(st.st_mode) else st.st_mode):
            raise OutputPathError(f"{self.what} {str(g)!r}: is {_kind(st.st_mode)}, not a folder")
        if st is None:
            parent = Path(os.path.abspath(g)).parent
            if not parent.is_dir() and not self.parents:
                raise OutputPathError(f"{self.what} {str(g)!r}: the folder {str(parent)!r} does not exist "
                                      "(create it, or give --parents)")
            mkdirs(g, self.what)
            self.created = True
        self.root = Path(os.path.realpath(g))
        self._lock()
        self.previous = self._read_manifest()
        self._tokens = [_ROOT.set(self.root), _WRITTEN.set(self.written)]
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for tok in reversed(self._tokens):
            tok.var.reset(tok)
        self._tokens = []
        if self._abandon:
            for rel in self.written - set(self.previous):
                try:
                    if stat.S_ISREG(os.lstat(self.root / rel).st_mode):
                        os.unlink(self.root / rel)
                except FileNotFoundError:
                    pass
            self._unlock()
            if self.created:
                try:
                    os.unlink(self.root / MANIFEST)
                except FileNotFoundError:
                    pass
                try:
                    os.rmdir(self.root)
                except OSError:  # not empty: something else is there
                    pass
            return
        try:
            # the manifest keeps what this run wrote and what the earlier ones wrote that is still there
            files = {}
            for rel in sorted(set(self.previous) | self.written):
                p = self.root / rel
                if rel in self.written:
                    digest = _digest(p)  # this run's own file, just written
                else:  # an earlier run's, still there: kept with its digest while it is unchanged
                    digest = self.previous[rel] if self._ours(rel) else None
                if digest is not None:
                    files[rel] = digest
            text = json.dumps({"format": 2, "files": files}, indent=1) + "\n"
            tok = _ROOT.set(None)
            try:
                write_file(self.root / MANIFEST, text, what="manifest")
            finally:
                _ROOT.reset(tok)
        finally:
            self._unlock()

    # the lock ------------------------------------------------------------------------
    def _lock(self) -> None:
        p = self.root / LOCK
        for _ in range(2):
            try:
                fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                try:
                    pid = int(p.read_text().strip() or "0")
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and _pid_alive(pid):
                    raise OutputPathError(f"{self.what} {str(self.given)!r}: another gyrowheel run (pid {pid}) is "
                                          f"writing there; wait for it, or remove {str(p)!r} if it is gone") from None
                try:  # a lock left by a run that is gone
                    os.unlink(p)
                except FileNotFoundError:
                    pass
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()}\n")
            self._locked = True
            return
        raise OutputPathError(f"{self.what} {str(self.given)!r}: could not take the lock {str(p)!r}")

    def _unlock(self) -> None:
        if self._locked:
            try:
                os.unlink(self.root / LOCK)
            except FileNotFoundError:
                pass
            self._locked = False

    # the manifest --------------------------------------------------------------------
    def _read_manifest(self) -> dict:
        """rel -> recorded SHA-256 (None where the manifest gives none: the older list form)."""
        p = self.root / MANIFEST
        try:
            doc = json.loads(p.read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            return {}
        files = doc.get("files", []) if isinstance(doc, dict) else []
        if isinstance(files, dict):
            items = [(k, v if isinstance(v, str) and _HEX64.fullmatch(v) else None) for k, v in files.items()]
        elif isinstance(files, list):
            items = [(f, None) for f in files]
        else:
            return {}
        return {f: d for f, d in items
                if isinstance(f, str) and f and ".." not in Path(f).parts and not Path(f).is_absolute()}

    def _ours(self, rel: str) -> bool:
        """Whether ``rel`` is a regular file whose content is what an earlier run recorded."""
        want = self.previous.get(rel)
        if want is None:
            return False
        p = self.root / rel
        try:
            _inside(self.root, p, self.what)
            if not stat.S_ISREG(os.lstat(p).st_mode):
                return False
        except (OutputPathError, OSError):
            return False
        return _digest(p) == want

    def path(self, *parts: str) -> Path:
        """A path inside the folder from name parts (each made a safe stem where it comes from
        data; see :func:`safe_stem`); checked like every write."""
        p = self.root.joinpath(*parts)
        _inside(self.root, p, self.what)
        return p

    def remove_stale(self, folder: str = "", keep_suffixes: tuple = ()) -> list[str]:
        """Delete the regular files under ``folder`` that an earlier run of this tool wrote (its
        manifest) and this run did not write again; nothing else. Returns what it removed."""
        gone = []
        pre = (folder.rstrip("/") + "/") if folder else ""
        for rel in sorted(set(self.previous) - self.written):
            if not rel.startswith(pre):
                continue
            if self._ours(rel):
                os.unlink(self.root / rel)
                gone.append(rel)
        for rel in gone:
            del self.previous[rel]
        return gone

    def forget(self, rel: str) -> None:
        """Remove one of this tool's earlier files now (e.g. the result file, before a rerun
        rewrites its parts, so that an interrupted rerun never leaves an old result beside new parts)."""
        p = self.root / rel
        if rel in self.written or self._ours(rel):
            try:
                if stat.S_ISREG(os.lstat(p).st_mode):
                    os.unlink(p)
            except FileNotFoundError:
                pass
            self.previous.pop(rel, None)
            self.written.discard(rel)


_STREAM_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")  # all but \t \n \r


class CleanStream:
    """A text stream that shows control characters (escape sequences, bells) as ``\\xNN``
    instead of sending them to the terminal; tab, newline and carriage return (progress lines)
    pass. The CLI writes its stdout and stderr through it, so that text from data (a scenario's
    name or description) can never drive the terminal."""

    def __init__(self, stream):
        self._s = stream

    def write(self, text) -> int:
        return self._s.write(_STREAM_CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", str(text)))

    def __getattr__(self, name):
        return getattr(self._s, name)
