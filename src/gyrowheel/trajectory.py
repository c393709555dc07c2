"""The one Trajectory type: every engine's result, in the model's coordinates.

Columns (SI, radians): ``t``, the model's coordinates and speeds (``ModelSpec.state``; the
robot's: ``q1, q2, q3, q4, q5, q7, u1, u2, u3``) and then named diagnostics (the model's
invariants, for the robot ``energy`` T + V and ``jacobi`` h in J; for engines also ``slip``
m/s, ``penetration`` m, constraint residuals, ...). ``meta`` carries the provenance: model,
engine and version, settings, scenario, stop reason, timing, commit and machine, and the state
column names (``meta["state"]``).

CSV layout: the first line is ``# gyrowheel-trajectory <json meta>``, the second the column
names, then one row per sample. Read it back with :meth:`Trajectory.read_csv`, or with
``numpy.genfromtxt(f, delimiter=",", names=True, skip_header=1)`` /
``pandas.read_csv(f, comment="#")``.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .output import OutputPathError, check_parent, file_mode, write_file

__all__ = ["Trajectory", "STATE_COLUMNS", "write_atomic", "Stop", "OutputPathError", "check_parent",
           "file_mode"]

# files and code written before the model axis carry no state names: they are the robot's
# (model "gyrover"); every Trajectory since names its state in meta["state"]
LEGACY_STATE = (("q1", "q2", "q3", "q4", "q5", "q7"), ("u1", "u2", "u3"))
STATE_COLUMNS = ("t",) + LEGACY_STATE[0] + LEGACY_STATE[1]  # the legacy layout (gyrover's)
MAGIC = "# gyrowheel-trajectory "


STOP_REASONS = ("end", "fall", "domain", "error", "budget", "interrupted")  # Stop.reason


@dataclass(frozen=True)
class Stop:
    """Why a run ended: ``end`` (reached the duration), ``fall`` (|q2| reached the scenario's
    fall angle), ``domain`` (cos q2 -> 0 or a non-finite state), ``error`` (the engine failed),
    ``budget`` (the wall-time or step budget was spent; the rows so far are kept),
    ``interrupted`` (SIGINT or SIGTERM: never stored as a result; engines.simulate raises)."""

    reason: str
    t: float
    message: str = ""

    def as_dict(self) -> dict:
        return {"reason": self.reason, "t": self.t, "message": self.message}


@dataclass
class Trajectory:
    t: np.ndarray  # (N,) s
    q: np.ndarray  # (N, nq): the model's coordinates (``coordinates``)
    u: np.ndarray  # (N, nu): the model's speeds (``speeds``)
    extra: dict = field(default_factory=dict)  # name -> (N,) array
    meta: dict = field(default_factory=dict)
    coordinates: tuple | None = None  # names of q's columns (default: meta["state"], else the legacy robot's)
    speeds: tuple | None = None  # names of u's columns

    def __post_init__(self):
        st = self.meta.get("state") if isinstance(self.meta, dict) else None
        if self.coordinates is None:
            self.coordinates = tuple(st["coordinates"]) if isinstance(st, dict) and "coordinates" in st else LEGACY_STATE[0]
        if self.speeds is None:
            self.speeds = tuple(st["speeds"]) if isinstance(st, dict) and "speeds" in st else LEGACY_STATE[1]
        self.coordinates, self.speeds = tuple(self.coordinates), tuple(self.speeds)
        self.t = np.asarray(self.t, dtype=float)
        self.q = np.asarray(self.q, dtype=float).reshape(-1, len(self.coordinates))
        self.u = np.asarray(self.u, dtype=float).reshape(-1, len(self.speeds))
        n = self.t.shape[0]
        if self.q.shape[0] != n or self.u.shape[0] != n:
            raise ValueError("Trajectory: t, q and u must have the same number of rows")
        for k, v in list(self.extra.items()):
            v = np.asarray(v, dtype=float)
            if v.shape != (n,):
                raise ValueError(f"Trajectory: extra column {k!r} must have shape ({n},)")
            self.extra[k] = v
        self._index = {c: (0, i) for i, c in enumerate(self.coordinates)}
        self._index.update({c: (1, i) for i, c in enumerate(self.speeds)})

    # access by name --------------------------------------------------------------------
    @property
    def state_columns(self) -> tuple:
        """``t``, the coordinates and the speeds."""
        return ("t",) + self.coordinates + self.speeds

    @property
    def columns(self) -> tuple:
        return self.state_columns + tuple(self.extra)

    @property
    def model(self) -> str | None:
        """The model's name (meta["model"]; files from before the model axis: None)."""
        return self.meta.get("model")

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        w = self._index.get(name)
        if w is not None:
            return self.q[:, w[1]] if w[0] == 0 else self.u[:, w[1]]
        if name in self.extra:
            return self.extra[name]
        raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}")

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def stop(self) -> Stop:
        s = self.meta.get("stop") or {"reason": "end", "t": float(self.t[-1]) if len(self) else 0.0}
        return Stop(s["reason"], s["t"], s.get("message", ""))

    @property
    def engine(self) -> str:
        return self.meta.get("engine", "?")

    def table(self) -> np.ndarray:
        cols = [self.t[:, None], self.q, self.u] + [v[:, None] for v in self.extra.values()]
        return np.hstack(cols)

    def to_numpy(self, columns=None) -> np.ndarray:
        """(N, k) float array of ``columns`` (names, default every column: ``self.columns``)."""
        if columns is None:
            return self.table()
        return np.column_stack([self[c] for c in columns]) if len(columns) else np.zeros((len(self), 0))

    def to_pandas(self):
        """A pandas DataFrame of every column (``t`` a column, SI units, radians); the provenance
        is in ``df.attrs["meta"]``. Needs pandas (``pip install pandas``)."""
        try:
            import pandas as pd
        except ModuleNotFoundError:
            raise ModuleNotFoundError("Trajectory.to_pandas needs pandas: pip install pandas") from None
        df = pd.DataFrame(self.table(), columns=list(self.columns))
        df.attrs["meta"] = self.meta
        return df

    # CSV ----------------------------------------------------------------------------------
    @classmethod
    def from_numpy(cls, array, columns, *, scenario=None, coordinates=None, speeds=None, engine: str = "user",
                   meta: dict | None = None) -> "Trajectory":
        """A Trajectory from an (N, k) array whose columns are named ``columns``: ``t``, every
        coordinate and speed, and any extra columns. The state's names are ``scenario``'s model's
        (a Scenario: kept in the metadata, so the metrics can compute the model's invariants,
        energy and Jacobi integral, for it), or ``coordinates`` and ``speeds`` given, or the
        robot's (q1..q7, u1..u3)."""
        a = np.asarray(array, dtype=float)
        columns = [str(c) for c in columns]
        if a.ndim != 2 or a.shape[1] != len(columns):
            raise ValueError(f"Trajectory.from_numpy: an (N, {len(columns)}) array for {len(columns)} column names, "
                             f"got shape {a.shape}")
        if len(set(columns)) != len(columns):
            raise ValueError("Trajectory.from_numpy: column names repeat")
        spec = getattr(scenario, "spec", None)
        coords = tuple(coordinates or (spec.coordinates if spec is not None else LEGACY_STATE[0]))
        spds = tuple(speeds or (spec.speeds if spec is not None else LEGACY_STATE[1]))
        missing = [c for c in ("t",) + coords + spds if c not in columns]
        if missing:
            raise ValueError(f"Trajectory.from_numpy: the state needs the columns t, {', '.join(coords + spds)}; "
                             f"missing: {', '.join(missing)} (gyrowheel.score scores a partial table)")
        col = {c: a[:, i] for i, c in enumerate(columns)}
        md = dict(meta or {})
        md.setdefault("engine", engine)
        if spec is not None:
            md.setdefault("model", spec.name)
            md.setdefault("scenario", scenario.to_dict())
        md.setdefault("state", {"coordinates": list(coords), "speeds": list(spds)})
        md.setdefault("stop", {"reason": "end", "t": float(col["t"][-1]) if len(col["t"]) else 0.0})
        extra = {c: v for c, v in col.items() if c not in ("t",) + coords + spds}
        return cls(col["t"], np.column_stack([col[c] for c in coords]), np.column_stack([col[c] for c in spds]),
                   extra, md)

    @classmethod
    def from_pandas(cls, df, **kwargs) -> "Trajectory":
        """A Trajectory from a DataFrame whose columns are named as :meth:`from_numpy` needs."""
        return cls.from_numpy(df.to_numpy(dtype=float), list(df.columns), **kwargs)

    def to_csv_text(self) -> str:
        buf = io.StringIO()
        meta = dict(self.meta)
        meta["state"] = {"coordinates": list(self.coordinates), "speeds": list(self.speeds)}
        buf.write(MAGIC + json.dumps(_jsonable(meta), sort_keys=True) + "\n")
        buf.write(",".join(self.columns) + "\n")
        np.savetxt(buf, self.table(), delimiter=",", fmt="%.17g")
        return buf.getvalue()

    def write_csv(self, path, parents: bool = False) -> Path:
        return write_atomic(path, self.to_csv_text(), parents=parents)

    @classmethod
    def read_csv(cls, path) -> "Trajectory":
        """A trajectory CSV written by :meth:`write_csv`, validated: ValueError naming the file,
        the line and what is wrong (not a gyrowheel trajectory, metadata that is not a JSON
        object, a stop or state entry of the wrong shape, a row of the wrong length, a value that
        is not a number, a non-finite or absurd time or state, times that do not increase)."""
        path = Path(path)
        try:
            with open(path, encoding="utf-8") as fh:
                first = fh.readline()
                if not first.startswith(MAGIC):
                    raise ValueError(f"{path}: not a gyrowheel trajectory (line 1 must start with {MAGIC.strip()!r})")
                try:
                    meta = json.loads(first[len(MAGIC):])
                except ValueError as e:
                    raise ValueError(f"{path}: line 1: the metadata is not valid JSON ({e})") from None
                names = fh.readline().strip().split(",")
                rest = fh.read()
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not a text file") from None
        except OSError as e:
            raise ValueError(f"{path}: cannot be read ({e.strerror or e})") from None
        if not isinstance(meta, dict):
            raise ValueError(f"{path}: line 1: the metadata must be a JSON object, got {type(meta).__name__}")
        _check_meta(meta, path)
        st = meta.get("state")
        coords, speeds = ((tuple(st["coordinates"]), tuple(st["speeds"])) if st is not None else LEGACY_STATE)
        head = ("t",) + coords + speeds
        k = len(head)
        if tuple(names[:k]) != head:
            raise ValueError(f"{path}: line 2: the columns must start with {','.join(head)}")
        if len(set(names)) != len(names) or any(not n for n in names):
            raise ValueError(f"{path}: line 2: column names must be distinct and non-empty")
        rows = []
        for i, line in enumerate(rest.splitlines(), start=3):
            if not line.strip():
                continue
            cells = line.split(",")
            if len(cells) != len(names):
                raise ValueError(f"{path}: line {i}: {len(cells)} values for {len(names)} columns")
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                bad = next(c for c in cells if not _is_float(c))
                raise ValueError(f"{path}: line {i}: {bad.strip()[:40]!r} is not a number") from None
        data = np.array(rows, dtype=float).reshape(-1, len(names))
        state = data[:, :k]
        fin = np.isfinite(state) & (np.abs(state) <= MAX_ABS)
        if not fin.all():
            r, c = np.argwhere(~fin)[0]
            raise ValueError(f"{path}: line {r + 3}: column {names[c]} is {float(state[r, c]):g}, not a finite value of at "
                             f"most {MAX_ABS:g} in size")
        if len(data) > 1 and not np.all(np.diff(data[:, 0]) > 0):
            r = int(np.argmax(~(np.diff(data[:, 0]) > 0))) + 1
            raise ValueError(f"{path}: line {r + 3}: the time does not increase")
        nq = len(coords)
        extra = {n: data[:, i] for i, n in enumerate(names) if i >= k}
        return cls(t=data[:, 0], q=data[:, 1:1 + nq], u=data[:, 1 + nq:k], extra=extra, meta=meta,
                   coordinates=coords, speeds=speeds)


# the largest |time| or |state value| a stored trajectory may hold (beyond it plots overflow; no
# engine result comes near it)
MAX_ABS = 1e12


def _is_float(c: str) -> bool:
    try:
        float(c)
        return True
    except ValueError:
        return False


def _check_meta(meta: dict, path) -> None:
    """The metadata entries the tool reads back, checked for shape (ValueError naming them)."""
    stop = meta.get("stop")
    if stop is not None and not (isinstance(stop, dict) and isinstance(stop.get("reason"), str)
                                 and isinstance(stop.get("t"), (int, float)) and not isinstance(stop.get("t"), bool)):
        raise ValueError(f"{path}: line 1: meta 'stop' must be an object with a text 'reason' and a number 't'")
    st = meta.get("state")
    if st is not None and not (isinstance(st, dict) and all(
            isinstance(st.get(k), list) and st[k] and all(isinstance(n, str) and n for n in st[k])
            for k in ("coordinates", "speeds"))):
        raise ValueError(f"{path}: line 1: meta 'state' must name its 'coordinates' and 'speeds' (lists of names)")
    for key in ("scenario", "settings", "timing"):
        if key in meta and not isinstance(meta[key], dict):
            raise ValueError(f"{path}: line 1: meta {key!r} must be an object, got {type(meta[key]).__name__}")
    for key in ("engine", "model"):
        if key in meta and not isinstance(meta[key], str):
            raise ValueError(f"{path}: line 1: meta {key!r} must be a text, got {type(meta[key]).__name__}")


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_jsonable(v) for v in x.tolist()]
    if isinstance(x, (np.floating,)):
        x = float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


def write_atomic(path, text: str, parents: bool = False) -> Path:
    """Write a file so that it either appears whole or not at all (gyrowheel.output.write_file:
    a symlink, FIFO, device or folder at the target is refused, never replaced)."""
    return write_file(path, text, parents=parents)
