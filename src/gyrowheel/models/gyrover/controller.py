"""The scenario's ``[controller]`` table: validation, and the LQR design at load time.

Schema (docs/control.md has the reasons for every default)::

    [controller]
    type = "balance" | "heading" | "path"
    rate_hz = 200.0              # ticks per second (the zero-order hold period is 1 / rate_hz)
    u3 = 10.0                    # wheel-rate target, rad/s (default: the initial u3); T2 holds it
    lean_deg = 0.0               # balance: the lean to hold (a steady turn when not 0)
    heading_deg = 90.0           # heading: the heading q1 to turn to and hold
    psi_max_deg = 30.0           # heading, path: the largest heading error the law sees
    path = {type = "circle", radius = 3.0, turn = "left", centre = [x, y]}   # path only
    path = {type = "line", heading_deg = 180.0, offset = 0.0}                 # path only
    delay_ticks = 0              # the command of tick k is applied at tick k + delay_ticks
    schedule_u3 = [5.0, 10.0]    # optional: gains designed at these wheel rates, interpolated
    design_mass_scale = 1.0      # the design model's total mass times this, through Mp (mismatch)
    gains = [[...], [...]]       # optional: K given explicitly (2 rows, DESIGN_STATES order)
    [controller.bryson]          # acceptable size of each design state and input (Q = 1/max^2)
    [controller.limits]  q7_max_deg = 60.0, T1eq_max = 5.0, T2_max = 2.0
    [controller.noise]   seed = 0, and a standard deviation per state (q1..q5, q7, u1..u3; _deg)

Every error is one line naming the key (``ScenarioError``, exit 2 at the CLI).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import STATE_NAMES
from .control import Circle, Controller, Limits, Line, LinearLaw, Noise, travel_angle
from .lqr import DESIGN_STATES, Design, design, operating_point

__all__ = ["ControllerSpec", "parse", "DEFAULT_BRYSON", "TYPES"]

TYPES = ("balance", "heading", "path")
RATE_HZ = (1.0, 10000.0)  # controller ticks per second: a slow hold to a fast one; the robot's lean mode is ~1-10 Hz
MAX_DELAY_TICKS = 50  # the design's state grows by two per tick of delay (a 107-state Riccati at 50)
MAX_SCHEDULE = 20  # gain-scheduled designs, one Riccati solve each (20 at 50 ticks of delay: ~9 s)
BRYSON_RANGE = (1e-6, 1e6)  # a Bryson maximum (deg, rad/s, N m): its weight 1/max^2 stays in 1e-12..1e12

_KEYS = ("type", "rate_hz", "u3", "lean_deg", "heading_deg", "psi_max_deg", "path", "delay_ticks",
         "schedule_u3", "design_mass_scale", "gains", "bryson", "limits", "noise")
_ONLY = {"lean_deg": ("balance",), "heading_deg": ("heading",), "path": ("path",),
         "psi_max_deg": ("heading", "path")}
# the acceptable size of each design state's error and of each input (Bryson's rule, Q = 1/max^2);
# docs/control.md: how each was chosen (goals met in the reference with margin, no saturation)
DEFAULT_BRYSON = {
    "balance": {"q2_deg": 0.5, "u1": 2.0, "u2": 0.5, "u3": 1.0, "T1eq": 2.0, "T2": 1.0},
    "heading": {"psi_deg": 5.0, "q2_deg": 10.0, "u1": 5.0, "u2": 2.0, "u3": 1.0, "T1eq": 2.0, "T2": 1.0},
    "path": {"ie": 0.01, "e": 0.01, "psi_deg": 5.0, "q2_deg": 0.5, "u1": 2.0, "u2": 0.5, "u3": 1.0,
             "T1eq": 2.0, "T2": 1.0},
}
DEFAULT_LIMITS = {"q7_max_deg": 60.0, "T1eq_max": 5.0, "T2_max": 2.0}
DEFAULT_PSI_MAX_DEG = 30.0
_ANGLE_STATES = ("q1", "q2", "q3", "q7")


class _Err(ValueError):
    pass


@dataclass(frozen=True)
class ControllerSpec:
    """A validated ``[controller]`` table with its designs (one per scheduled wheel rate)."""

    type: str
    rate_hz: float
    u3: float
    table: dict  # the table as given, with the path resolved (to_dict)
    designs: tuple = ()
    target: object = None  # lqr.OperatingPoint: the target motion at the target wheel rate
    heading: float = 0.0
    psi_max: float = math.inf
    path: object = None
    limits: Limits = field(default_factory=Limits)
    noise: Noise = field(default_factory=Noise)
    delay_ticks: int = 0

    def build(self) -> Controller:
        """A fresh controller object (its own noise generator, integrator and log)."""
        law = LinearLaw(self.type, list(self.designs), heading=self.heading, path=self.path,
                        psi_max=self.psi_max, target=self.target)
        c = Controller(law, self.rate_hz, self.limits, self.noise, self.delay_ticks, name=self.type)
        c.spec = self
        return c

    def to_dict(self) -> dict:
        return dict(self.table)

    def describe(self) -> dict:
        """What was designed: states, gains, operating points (for a trajectory's meta)."""
        return {"type": self.type, "rate_hz": self.rate_hz, "states": list(self.designs[0].names),
                "delay_ticks": self.delay_ticks,
                "designs": [{"u3": d.op.u3, "q2": d.op.q2, "u2": d.op.u2, "kappa": d.op.kappa,
                             "K": d.K.tolist(), "closed_loop_radius": d.closed_loop_radius}
                            for d in self.designs],
                "path": self.path.to_dict() if self.path is not None else None}


def _num(v, key):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _Err(f"{key}: expected a finite number, got {v!r}")
    return float(v)


def _pos(v, key):
    v = _num(v, key)
    if v <= 0:
        raise _Err(f"{key}: must be positive, got {v!r}")
    return v


def _table(v, key):
    if not isinstance(v, dict):
        raise _Err(f"{key}: expected a table, got {v!r}")
    return v


def parse(tab, ctx: str, params, initial) -> ControllerSpec:
    """Validate ``tab`` and design the gains; ValueError('<ctx>: controller.<key>: ...')."""
    try:
        return _parse(_table(tab, "controller"), params, initial)
    except _Err as e:
        raise ValueError(f"{ctx}: {e}" if str(e).startswith("controller") else f"{ctx}: controller.{e}") from None


def _parse(tab: dict, params, initial) -> ControllerSpec:
    for k in tab:
        if k not in _KEYS:
            raise _Err(f"{k}: unknown key; known: {', '.join(_KEYS)}")
    kind = tab.get("type")
    if kind not in TYPES:
        raise _Err(f"type: expected one of {', '.join(TYPES)}, got {kind!r}")
    for k, types in _ONLY.items():
        if k in tab and kind not in types:
            raise _Err(f"{k}: only for type {' or '.join(types)}, not {kind!r}")
    if kind == "path" and "path" not in tab:
        raise _Err("path: missing (a table: type = \"circle\" or \"line\")")
    rate = _pos(tab.get("rate_hz", 200.0), "rate_hz")
    if not RATE_HZ[0] <= rate <= RATE_HZ[1]:
        raise _Err(f"rate_hz: must lie in [{RATE_HZ[0]:g}, {RATE_HZ[1]:g}] Hz (a tick is one zero-order hold "
                   f"period of the design), got {rate!r}")
    u3 = _num(tab.get("u3", initial.u3), "u3")
    delay = tab.get("delay_ticks", 0)
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise _Err(f"delay_ticks: expected a whole number >= 0, got {delay!r}")
    if delay > MAX_DELAY_TICKS:
        raise _Err(f"delay_ticks: at most {MAX_DELAY_TICKS} (each tick adds two states to the design's "
                   f"Riccati equation), got {delay!r}")
    scale = _pos(tab.get("design_mass_scale", 1.0), "design_mass_scale")
    sched = tab.get("schedule_u3")
    if sched is None:
        sched = [u3]
    else:
        if not isinstance(sched, list) or not sched:
            raise _Err(f"schedule_u3: expected a list of wheel rates, got {sched!r}")
        if len(sched) > MAX_SCHEDULE:
            raise _Err(f"schedule_u3: at most {MAX_SCHEDULE} wheel rates (one design each), got {len(sched)}")
        sched = sorted(_num(v, f"schedule_u3[{i}]") for i, v in enumerate(sched))
        if len(set(sched)) != len(sched):
            raise _Err("schedule_u3: the wheel rates must differ")
    lean = math.radians(_num(tab.get("lean_deg", 0.0), "lean_deg"))
    if abs(lean) >= math.radians(60.0):
        raise _Err(f"lean_deg: must lie within +-60 deg, got {math.degrees(lean):g}")
    heading = math.radians(_num(tab.get("heading_deg", 0.0), "heading_deg"))
    psi_max = math.radians(_pos(tab.get("psi_max_deg", DEFAULT_PSI_MAX_DEG), "psi_max_deg"))

    # bryson weights
    names = DESIGN_STATES[kind]
    bry = dict(DEFAULT_BRYSON[kind])
    known_b = [n + "_deg" if n in ("q2", "psi") else n for n in names] + ["T1eq", "T2"]
    for k, v in _table(tab.get("bryson", {}), "bryson").items():
        if k not in known_b:
            raise _Err(f"bryson.{k}: unknown key; known: {', '.join(known_b)}")
        bry[k] = _pos(v, f"bryson.{k}")
        if not BRYSON_RANGE[0] <= bry[k] <= BRYSON_RANGE[1]:
            raise _Err(f"bryson.{k}: must lie in [{BRYSON_RANGE[0]:g}, {BRYSON_RANGE[1]:g}] (weights 1/max^2 beyond "
                       f"it are not representable next to the others), got {v!r}")
    Q = {n: 1.0 / (math.radians(bry[n + "_deg"]) if n in ("q2", "psi") else bry[n]) ** 2 for n in names}
    R = {"T1eq": 1.0 / bry["T1eq"] ** 2, "T2": 1.0 / bry["T2"] ** 2}

    # limits
    lt = dict(DEFAULT_LIMITS)
    for k, v in _table(tab.get("limits", {}), "limits").items():
        if k not in DEFAULT_LIMITS:
            raise _Err(f"limits.{k}: unknown key; known: {', '.join(DEFAULT_LIMITS)}")
        lt[k] = _pos(v, f"limits.{k}")
    if lt["q7_max_deg"] > 90.0:
        raise _Err(f"limits.q7_max_deg: must be at most 90, got {lt['q7_max_deg']:g}")
    limits = Limits(math.radians(lt["q7_max_deg"]), lt["T1eq_max"], lt["T2_max"])

    # noise
    std = [0.0] * 9
    seed = 0
    known_n = ["seed"] + [n + "_deg" if n in _ANGLE_STATES else n for n in STATE_NAMES] + list(_ANGLE_STATES)
    for k, v in _table(tab.get("noise", {}), "noise").items():
        if k not in known_n:
            raise _Err(f"noise.{k}: unknown key; known: {', '.join(known_n)}")
        if k == "seed":
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise _Err(f"noise.seed: expected a whole number >= 0, got {v!r}")
            seed = v
            continue
        s = _num(v, f"noise.{k}")
        if s < 0:
            raise _Err(f"noise.{k}: must be >= 0, got {s!r}")
        base = k[:-4] if k.endswith("_deg") else k
        std[STATE_NAMES.index(base)] = math.radians(s) if k.endswith("_deg") else s
    noise = Noise(tuple(std), seed)

    # path
    path = None
    table = dict(tab)
    q1, q4, q5 = initial.q1, initial.q4, initial.q5
    travel = float(travel_angle(q1, u3))
    turn = "left"
    if kind == "path":
        path, turn = _path(_table(tab["path"], "path"), (q4, q5), travel)
        # the table keeps the path as given (its resolution from the start is deterministic)

    # design (or explicit gains)
    # the mismatch is in the carrier's lumped mass Mp (the uncertain payload): the design model's
    # total mass M is design_mass_scale times the robot's. Scaling Mw, Mp and Mg together would be
    # invisible (every force but T2 scales with them; docs/control.md, measured)
    try:
        dparams = params.replace(Mp=params.Mp + (scale - 1.0) * params.M)
    except ValueError as e:
        raise _Err(f"design_mass_scale: {e}") from None
    def target_at(u3s, key):
        try:
            if kind == "path" and isinstance(path, Circle):
                return operating_point(dparams, initial.Omega, u3s, radius=path.radius, turn=turn)
            return operating_point(dparams, initial.Omega, u3s, lean=lean if kind == "balance" else 0.0)
        except ValueError as e:
            raise _Err(f"{key}: no target motion at u3 = {u3s:g} rad/s: {e}") from None

    target = target_at(u3, "u3")
    designs = []
    for u3s in sched:
        key = "schedule_u3" if len(sched) > 1 else "u3"
        op = target_at(u3s, key)
        if "gains" in tab:
            designs.append(_explicit(tab["gains"], names, delay, op, 1.0 / rate))
            continue
        try:
            designs.append(design(dparams, op, kind, Q, R, 1.0 / rate, delay))
        except ValueError as e:
            raise _Err(f"{key}: {e}") from None
        except np.linalg.LinAlgError as e:
            raise _Err(f"bryson: the Riccati equation has no stabilising solution ({e})") from None
    return ControllerSpec(type=kind, rate_hz=rate, u3=u3, table=table, designs=tuple(designs), target=target,
                          heading=heading, psi_max=psi_max, path=path, limits=limits, noise=noise,
                          delay_ticks=delay)


def _explicit(gains, names, delay, op, dt) -> Design:
    n = len(names) + 2 * delay
    try:
        K = np.array(gains, dtype=float)
    except (TypeError, ValueError):
        raise _Err(f"gains: expected 2 rows of {n} numbers") from None
    if K.shape != (2, n) or not np.all(np.isfinite(K)):
        raise _Err(f"gains: expected 2 rows of {n} finite numbers (states {', '.join(names)}"
                   f"{' and the commands in flight' if delay else ''}), got shape {K.shape}")
    return Design(names=names, K=K, op=op, dt=dt, delay=delay, closed_loop_radius=math.nan)


def _path(pt: dict, P0, travel):
    kind = pt.get("type")
    if kind == "circle":
        for k in pt:
            if k not in ("type", "radius", "turn", "centre"):
                raise _Err(f"path.{k}: unknown key for a circle; known: type, radius, turn, centre")
        if "radius" not in pt:
            raise _Err("path.radius: missing (m)")
        R = _pos(pt["radius"], "path.radius")
        turn = pt.get("turn", "left")
        if turn not in ("left", "right"):
            raise _Err(f"path.turn: expected 'left' or 'right', got {turn!r}")
        if "centre" in pt:
            c = pt["centre"]
            if not isinstance(c, list) or len(c) != 2:
                raise _Err(f"path.centre: expected [x, y] in m, got {c!r}")
            centre = (_num(c[0], "path.centre[0]"), _num(c[1], "path.centre[1]"))
        else:  # through the start, tangent to the initial direction of travel
            s = 1.0 if turn == "left" else -1.0
            centre = (P0[0] - s * R * math.sin(travel), P0[1] + s * R * math.cos(travel))
        return Circle(centre, R, turn), turn
    if kind == "line":
        for k in pt:
            if k not in ("type", "heading_deg", "offset"):
                raise _Err(f"path.{k}: unknown key for a line; known: type, heading_deg, offset")
        th = math.radians(_num(pt["heading_deg"], "path.heading_deg")) if "heading_deg" in pt else travel
        off = _num(pt.get("offset", 0.0), "path.offset")
        p0 = (P0[0] - off * math.sin(th), P0[1] + off * math.cos(th))
        return Line(p0, th), "left"
    raise _Err(f"path.type: expected 'circle' or 'line', got {kind!r}")
