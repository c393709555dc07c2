"""Controllers for the run loop: ``c(t, x) -> (T1eq, T2)`` with ``c.rate_hz``.

The run loop calls a controller at t = k / rate_hz with the state row x reached there (the
paper's [q1, q2, q3, q4, q5, q7, u1, u2, u3] from the engine's own mapping) and the engine holds
the returned tilt rate T1eq (rad/s) and drive torque T2 (N m) until the next tick: q7 is
piecewise linear, T2 piecewise constant. Everything a tick does happens here, in the same order
for every engine: measurement noise (seeded, Gaussian, per state), the control law on the
measured state, a delay of whole ticks (the command computed at tick k is applied at tick
k + d), and the limits on |T1eq|, |T2| and |q7| (the tilt rate is cut so that q7 stays inside
+-q7_max until the next tick, from the tilt the actuator reports, x[5] without noise). Each tick
is recorded (:attr:`Controller.log`): the command, the applied inputs, what saturated, and the
law's task errors (cross-track e, heading error psi).

A controller is stateful (noise generator, commands in flight, integrator, log):
:meth:`Controller.reset` puts it back to its state before the first tick, and
``engines.simulate`` calls it before every run, so one object runs identically in every engine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import STATE_NAMES
from .lqr import Design

__all__ = ["Controller", "Limits", "Noise", "Replay", "LinearLaw", "Line", "Circle", "wrap",
           "LOG_COLUMNS", "SAT_T1EQ", "SAT_T2", "SAT_Q7"]

I = {n: i for i, n in enumerate(STATE_NAMES)}
# bits of the ``saturated`` column
SAT_T1EQ, SAT_T2, SAT_Q7 = 1, 2, 4
# T1eq_cmd, T2_cmd: the command reaching the actuator at the tick (after the delay, before the limits)
LOG_COLUMNS = ("t", "T1eq_cmd", "T2_cmd", "T1eq", "T2", "saturated", "e", "psi")


def wrap(a):
    """An angle (rad) wrapped to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Limits:
    """|q7| <= q7_max (rad), |T1eq| <= T1eq_max (rad/s), |T2| <= T2_max (N m); inf = no limit."""

    q7_max: float = math.inf
    T1eq_max: float = math.inf
    T2_max: float = math.inf


@dataclass(frozen=True)
class Noise:
    """Gaussian measurement noise: standard deviation per state (STATE_NAMES order, SI), seed."""

    std: tuple = (0.0,) * 9
    seed: int = 0

    @property
    def active(self) -> bool:
        return any(s > 0 for s in self.std)


@dataclass(frozen=True)
class Line:
    """A straight line through ``p0`` (m) with tangent angle ``theta`` (rad from a_x)."""

    p0: tuple
    theta: float
    kappa: float = 0.0

    def errors(self, x, y, travel):
        """(e, psi): the signed distance of the contact point to the line (m, left of the
        tangent positive) and the travel direction's angle from the tangent (rad)."""
        dx, dy = np.asarray(x) - self.p0[0], np.asarray(y) - self.p0[1]
        e = -math.sin(self.theta) * dx + math.cos(self.theta) * dy
        return e, wrap(np.asarray(travel) - self.theta)

    def to_dict(self) -> dict:
        return {"type": "line", "p0": list(self.p0), "theta": self.theta}


@dataclass(frozen=True)
class Circle:
    """A circle of ``radius`` (m) about ``centre`` (m), run left (counter-clockwise) or right."""

    centre: tuple
    radius: float
    turn: str = "left"

    @property
    def kappa(self) -> float:
        return (1.0 if self.turn == "left" else -1.0) / self.radius

    def errors(self, x, y, travel):
        """(e, psi) as for :class:`Line`: e = R - r run left, r - R run right (left of the
        tangent positive), psi from the tangent at the nearest point."""
        dx, dy = np.asarray(x) - self.centre[0], np.asarray(y) - self.centre[1]
        r = np.hypot(dx, dy)
        ang = np.arctan2(dy, dx)
        if self.turn == "left":
            return self.radius - r, wrap(np.asarray(travel) - (ang + 0.5 * math.pi))
        return r - self.radius, wrap(np.asarray(travel) - (ang - 0.5 * math.pi))

    def to_dict(self) -> dict:
        return {"type": "circle", "centre": list(self.centre), "radius": self.radius, "turn": self.turn}


def travel_angle(q1, u3):
    """The direction in which the contact point moves (rad from a_x): -h1 for u3 > 0
    (docs/conventions.md: a positive u3 rolls the wheel towards -h1)."""
    return np.asarray(q1) + (math.pi if u3 >= 0 else 0.0)


class Controller:
    """The tick machinery around a law ``law(t, y, dt) -> ((T1eq, T2), e, psi)``."""

    def __init__(self, law, rate_hz: float, limits: Limits = Limits(), noise: Noise = Noise(),
                 delay_ticks: int = 0, name: str = ""):
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f"rate_hz must be a positive number, got {rate_hz!r}")
        if delay_ticks < 0 or int(delay_ticks) != delay_ticks:
            raise ValueError(f"delay_ticks must be a whole number >= 0, got {delay_ticks!r}")
        self.law, self.rate_hz, self.limits, self.noise = law, float(rate_hz), limits, noise
        self.delay_ticks, self.name = int(delay_ticks), name
        self.reset()

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    def reset(self) -> None:
        """Back to the state before the first tick (noise seed, nothing in flight, empty log)."""
        self._rng = np.random.default_rng(self.noise.seed)
        self._flight = [(0.0, 0.0)] * self.delay_ticks
        self._log: list[tuple] = []
        if hasattr(self.law, "reset"):
            self.law.reset()

    def __call__(self, t: float, x) -> tuple[float, float]:
        x = np.asarray(x, dtype=float)
        y = x + self._rng.standard_normal(9) * np.asarray(self.noise.std) if self.noise.active else x
        (c1, c2), e, psi = self.law(t, y, self.period)
        self._flight.append((float(c1), float(c2)))
        a1, a2 = self._flight.pop(0)
        lim, sat = self.limits, 0
        T1 = min(max(a1, -lim.T1eq_max), lim.T1eq_max)
        if T1 != a1:
            sat |= SAT_T1EQ
        if math.isfinite(lim.q7_max):  # keep q7 inside the limit until the next tick
            q7 = x[I["q7"]]
            hi, lo = (lim.q7_max - q7) / self.period, (-lim.q7_max - q7) / self.period
            T1c = min(max(T1, min(lo, 0.0)), max(hi, 0.0))
            if T1c != T1:
                sat |= SAT_Q7
            T1 = T1c
        T2 = min(max(a2, -lim.T2_max), lim.T2_max)
        if T2 != a2:
            sat |= SAT_T2
        if hasattr(self.law, "saturated"):
            self.law.saturated(sat)
        self._log.append((t, a1, a2, T1, T2, sat, e, psi))
        return T1, T2

    @property
    def log(self) -> dict:
        """The ticks so far: {column: array} with LOG_COLUMNS (s, rad/s, N m, bits, m, rad)."""
        arr = np.array(self._log, dtype=float).reshape(-1, len(LOG_COLUMNS))
        return {k: arr[:, i] for i, k in enumerate(LOG_COLUMNS)}

    def columns_at(self, t) -> dict:
        """The log held (zero-order) at the times t: the trajectory's ``ctrl_*`` columns."""
        lg = self.log
        t = np.asarray(t, dtype=float)
        if lg["t"].size == 0:
            return {}
        j = np.clip(np.searchsorted(lg["t"], t + 1e-12, side="right") - 1, 0, lg["t"].size - 1)
        return {"ctrl_T1eq": lg["T1eq"][j], "ctrl_T2": lg["T2"][j], "ctrl_T1eq_cmd": lg["T1eq_cmd"][j],
                "ctrl_T2_cmd": lg["T2_cmd"][j], "saturated": lg["saturated"][j], "ctrl_e": lg["e"][j],
                "ctrl_psi": lg["psi"][j]}


class Replay:
    """A law that replays prescribed signals T1eq(t), T2(t) (callables returning the value, or
    model.signals.Signal, whose first output is the value), sampled in the middle of the coming
    hold (t + dt / 2, so that a jump on a tick is not at the mercy of rounding): for
    piecewise-constant signals that change on ticks, exactly the open-loop inputs."""

    def __init__(self, T1eq, T2):
        self.T1eq, self.T2 = T1eq, T2

    @staticmethod
    def _value(f, t):
        v = f(t)
        return float(v[0] if isinstance(v, tuple) else v)

    def __call__(self, t, y, dt):
        tm = t + 0.5 * dt
        return (self._value(self.T1eq, tm), self._value(self.T2, tm)), math.nan, math.nan


class LinearLaw:
    """u = u* - K z: state feedback on the task's error coordinates (model/lqr.py), with the
    gains scheduled over the measured wheel rate u3 (linear between the designs, held outside).

    ``designs``: one :class:`~gyrowheel.models.gyrover.lqr.Design` per scheduled wheel rate (all with the
    same states), ``target`` the motion the errors are taken from (lqr.OperatingPoint at the
    target wheel rate), ``heading`` the target heading (rad) for the heading task, ``path`` a
    :class:`Line` or :class:`Circle` for the path task; ``psi_max`` bounds the heading error the
    law sees (rad), so that a large turn is made at a bounded lean."""

    def __init__(self, task: str, designs: list[Design], heading: float = 0.0, path=None,
                 psi_max: float = math.inf, target=None):
        if not designs:
            raise ValueError("LinearLaw: no design")
        self.task, self.heading, self.path, self.psi_max = task, heading, path, psi_max
        # the target motion (lqr.OperatingPoint); by default the single design's operating point
        self.target = target if target is not None else designs[0].op
        self.designs = sorted(designs, key=lambda d: d.op.u3)
        self.names = designs[0].names
        self.delay = designs[0].delay
        self._u3 = np.array([d.op.u3 for d in self.designs])
        self._K = np.stack([d.K for d in self.designs])
        self.reset()

    def reset(self) -> None:
        self._ie = 0.0
        self._past = [np.zeros(2)] * self.delay  # commands in flight (deviations), oldest first
        self._hold = False

    def saturated(self, bits: int) -> None:
        self._hold = bits != 0  # anti-windup: the integral stops while an input is cut

    def gains(self, u3: float):
        """(K, design) at the wheel rate u3."""
        if len(self.designs) == 1:
            return self._K[0], self.designs[0]
        k = int(np.clip(np.searchsorted(self._u3, u3) - 1, 0, len(self._u3) - 2))
        s = float(np.clip((u3 - self._u3[k]) / (self._u3[k + 1] - self._u3[k]), 0.0, 1.0))
        d = self.designs[k] if s < 0.5 else self.designs[k + 1]
        return (1 - s) * self._K[k] + s * self._K[k + 1], d

    def __call__(self, t, y, dt):
        K, _ = self.gains(float(y[I["u3"]]))
        op = self.target
        e, psi = math.nan, math.nan
        if self.task == "heading":
            psi = float(wrap(y[I["q1"]] - self.heading))
        elif self.task == "path":
            e, psi = (float(v) for v in self.path.errors(y[I["q4"]], y[I["q5"]], travel_angle(y[I["q1"]], op.u3)))
        z = []
        for nm in self.names:
            if nm == "ie":
                z.append(self._ie)
            elif nm == "e":
                z.append(e)
            elif nm == "psi":
                z.append(min(max(psi, -self.psi_max), self.psi_max))
            elif nm == "q2":
                z.append(y[I["q2"]] - op.q2)
            elif nm == "u2":
                z.append(y[I["u2"]] - op.u2)
            elif nm == "u3":
                z.append(y[I["u3"]] - op.u3)
            else:
                z.append(y[I[nm]])
        z = np.array(z + [v for c in self._past for v in c])
        du = -K @ z
        if self.delay:
            self._past = self._past[1:] + [du]
        if "ie" in self.names and not self._hold:
            self._ie += dt * e
        return (float(du[0]), float(du[1])), e, psi
