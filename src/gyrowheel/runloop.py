"""The one run loop every engine's stepper plugs into.

It owns, for all engines and models alike: the sample grid (:func:`sample_times`), stop events
(the model's declared events, ``ModelSpec.events``: for the robot the fall angle and the
model's domain, cos q2 -> 0, located to 1e-13 s on the engine's own dense output where it has
one, else on the cubic Hermite through the two states around the crossing, whose coordinate
rates come from the model's kinematics), the stop messages, progress, resampling onto the sample
grid, the budgets (wall time, engine steps: a clean stop with reason ``budget``, the rows so far
kept), a stiffness notice when an error-controlled engine's step collapses, and the controller ticks: a controller ``c(t, x) -> (T1eq, T2)``


Rows are the model's state: its coordinates then its speeds (``ModelSpec.state``; the robot's
[q1, q2, q3, q4, q5, q7, u1, u2, u3]).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .contract import Segment, Stepper
from .trajectory import Stop

__all__ = ["run", "RunResult", "sample_times", "hermite", "end_row", "stop_message", "MAX_SAMPLES",
           "SampleGridError", "check_samples", "STIFF_STEP_S", "ADVANCE_STEPS", "csv_bytes"]

# the sample grid is refused beyond this many rows (the default of --max-samples): a row is
# ~20 columns of ~24 characters of CSV, so 2e6 rows is about 1 GB of output
MAX_SAMPLES = 2_000_000
CSV_BYTES_PER_ROW = 20 * 24
# an error-controlled engine whose mean step over one advance falls below this has become
# stiff (the paper's robot at the validated Omega <= 1e4 rad/s steps at ~1e-4 s at rtol 1e-10)
STIFF_STEP_S = 1e-7
STIFF_MIN_STEPS = 10
# with a budget set, one advance of an error-controlled engine spans about this many of its
# steps (from the rate seen so far), so that the budgets are checked often
ADVANCE_STEPS = 20_000
ADVANCE_WALL_S = 0.1  # s: and about this much wall time (from the wall per step seen so far)
PROBE_TURNS = 20.0  # rad of the fastest initial rate in the first advance, with a budget set
EVENT_TOL = 1e-13  # s: bisection on the interpolant
PROGRESS_EVERY_S = 0.2  # wall seconds between progress calls


class SampleGridError(ValueError):
    """The sample grid is not well defined or too large; the message names the quantity."""


@dataclass
class RunResult:
    t: np.ndarray  # (N,) s
    q: np.ndarray  # (N, 6) q1..q5, q7
    u: np.ndarray  # (N, 3)
    stop: Stop
    extra: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    notices: list = field(default_factory=list)  # one-line notices (e.g. the stiffness notice)


def sample_times(duration: float, sample: float, max_samples: int = MAX_SAMPLES) -> np.ndarray:
    """0, sample, 2 sample, ... up to and including ``duration`` (appended if off the grid).

    Checked before anything is allocated: more than ``max_samples`` rows is refused."""
    n = check_samples(duration, sample, max_samples)
    n = int(math.floor(n + 1e-9))
    t = np.arange(n + 1) * sample
    if duration - t[-1] > 1e-9 * max(1.0, duration):
        t = np.append(t, duration)
    else:
        t[-1] = duration
    return t


def check_samples(duration: float, sample: float, max_samples: int = MAX_SAMPLES) -> float:
    """SampleGridError (one line) unless the grid of ``duration`` at ``sample`` is well defined
    and at most ``max_samples`` rows; returns duration / sample. Allocates nothing."""
    if not (isinstance(sample, (int, float)) and sample > 0 and math.isfinite(sample)):
        raise SampleGridError(f"sample interval must be a positive number of seconds, got {sample!r}")
    if not (duration > 0 and math.isfinite(duration)):
        raise SampleGridError(f"duration must be a positive number of seconds, got {duration!r}")
    n = duration / sample
    if n + 2 > max_samples:
        raise SampleGridError(f"duration: {duration:g} s at sample {sample:g} s is {(math.floor(n + 1e-9) + 1) if math.isfinite(n) else n:.7g} rows (about "
                              f"{_size(csv_bytes(n))} of CSV), more than the limit of {max_samples} rows "
                              f"(raise --sample, shorten the duration, or raise --max-samples)")
    return n


def csv_bytes(rows: float) -> float:
    """About how many bytes of CSV ``rows`` rows are (for the output-size message)."""
    return float(rows) * CSV_BYTES_PER_ROW


def _size(b: float) -> str:
    for unit, f in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= f:
            return f"{b / f:.3g} {unit}"
    return f"{b:.0f} B"


def stop_message(reason: str, t: float, detail: str = "") -> str:
    """The one wording of the stops that are not a model's events (budget, error), for every engine."""
    return f"stopped at t = {t:.6g} s: {detail}"


def rates(x: np.ndarray, scenario) -> np.ndarray:
    """d/dt of the rows' coordinates from the model's kinematics (``ModelSpec.coordinate_rates``);
    the columns not in ``ModelSpec.hermite`` get 0 (they are interpolated linearly)."""
    return scenario.spec.rates(x, scenario)


def hermite(ta: float, xa: np.ndarray, tb: float, xb: np.ndarray, t, scenario) -> np.ndarray:
    """Rows at times ``t`` between two states: cubic Hermite in the model's ``hermite`` columns
    (rates from its kinematics), linear in the others (prescribed coordinates, speeds)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    h = tb - ta
    s = ((t - ta) / h)[:, None] if h > 0 else np.zeros((t.size, 1))
    lin = (1 - s) * xa[None, :] + s * xb[None, :]
    if h <= 0:
        return lin
    cols = list(scenario.spec.hermite)
    if not cols:
        return lin
    da, db = rates(xa, scenario)[0], rates(xb, scenario)[0]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    cub = h00 * xa + h10 * h * da + h01 * xb + h11 * h * db
    out = lin.copy()
    out[:, cols] = cub[:, cols]
    return out


def end_row(t, x, extra, t_target: float, last, scenario):
    """For a fixed-step engine whose last row lies past ``t_target`` (the end off its step grid):
    the rows with that last row replaced by the Hermite row at ``t_target`` (diagnostics
    linearly). ``last`` = (t, row, extra) of the row before these when there is only one."""
    if len(t) > 1:
        ta, xa, ea = t[-2], x[-2], {key: v[-2] for key, v in extra.items()}
    else:
        ta, xa, ea = last
    s = (t_target - ta) / (t[-1] - ta)
    xe = hermite(ta, xa, t[-1], x[-1], t_target, scenario)[0]
    t, x = t.copy(), x.copy()
    t[-1], x[-1] = t_target, xe
    extra = {key: v.copy() for key, v in extra.items()}
    for key, v in extra.items():
        v[-1] = (1 - s) * ea.get(key, np.nan) + s * v[-1]
    return t, x, extra


class _Interp:
    """Interpolation inside one segment: the engine's dense output where it covers, else Hermite."""

    def __init__(self, T, X, seg: Segment, scenario):
        self.T, self.X, self.seg, self.scenario = T, X, seg, scenario

    def __call__(self, t: float, j: int) -> np.ndarray:
        """The state at t in [T[j-1], T[j]]."""
        sp = self.seg.dense_span
        if self.seg.dense is not None and sp is not None and sp[0] - 1e-15 <= self.T[j - 1] and self.T[j] <= sp[1] + 1e-15:
            return np.asarray(self.seg.dense(t), dtype=float)
        return hermite(self.T[j - 1], self.X[j - 1], self.T[j], self.X[j], t, self.scenario)[0]


def _locate(f, a: float, b: float) -> float:
    """The first t in (a, b] with f(t) <= 0, given f(a) > 0 >= f(b), by bisection to EVENT_TOL."""
    lo, hi = a, b
    for _ in range(200):
        if hi - lo <= EVENT_TOL:
            break
        mid = 0.5 * (lo + hi)
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return hi


class _Output:
    """The sample rows being filled, plus the stop row."""

    def __init__(self, t_samples: np.ndarray, n_row: int):
        self.ts = t_samples
        self.n_row = n_row
        n = t_samples.shape[0] + 1
        self.t = np.empty(n)
        self.x = np.empty((n, n_row))
        self.extra: dict = {}
        self.k = 0  # next sample index
        self.n = 0  # rows written

    def put(self, t, x, extra: dict) -> None:
        """Append rows: t (m,), x (m, n_row), extra {name: (m,)} (or one row as scalars)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        m = t.shape[0]
        i = self.n
        self.t[i:i + m] = t
        self.x[i:i + m] = np.asarray(x, dtype=float).reshape(m, self.n_row)
        for key, v in extra.items():
            col = self.extra.get(key)
            if col is None:
                col = self.extra[key] = np.full(self.t.shape[0], np.nan)
            col[i:i + m] = v
        self.n += m


def _extra_at(E: dict, T: np.ndarray, j: int, t: float) -> dict:
    """Diagnostics at t in [T[j-1], T[j]], linearly."""
    if not E:
        return {}
    h = T[j] - T[j - 1]
    s = (t - T[j - 1]) / h if h > 0 else 1.0
    return {k: (1 - s) * v[j - 1] + s * v[j] for k, v in E.items()}


def run(stepper: Stepper, scenario, t_samples: np.ndarray, *,
        progress: Callable[[float], None] | None = None, controller=None,
        max_wall_s: float | None = None, max_steps: int | None = None,
        notice: Callable[[str], None] | None = None, interrupts: dict | None = None) -> RunResult:
    """Run ``stepper`` over ``t_samples`` (s, increasing, from 0); see the module docstring.

    ``max_wall_s`` (wall s) and ``max_steps`` (the engine's own steps, ``stepper.stats()["steps"]``)
    are budgets: when one is spent the run stops cleanly with reason ``budget`` and keeps the
    rows so far; each is checked after every advance (a fixed-step engine overshoots by at most
    one advance; with a budget set an advance spans at most ~ADVANCE_STEPS steps). ``notice``
    gets one-line notices (the step size collapsed: the problem became stiff). ``interrupts``:
    ``{"hit": [...], "deferred": bool}`` shared with a signal handler (engines.simulate): the run
    loop defers signals while the engine advances and stops with reason ``interrupted`` after the
    advance one came in."""
    t_samples = np.ascontiguousarray(t_samples, dtype=float)
    t_end = float(t_samples[-1])
    spec = scenario.spec
    events = _Events(spec, scenario)
    tol = 1e-10 * max(1.0, t_end)
    out = _Output(t_samples, spec.n_state)
    wall0 = time.perf_counter()
    last_prog = wall0

    s0 = stepper.start()
    x_prev = np.asarray(s0.x, dtype=float)[-1]
    e_prev = {k: float(np.asarray(v)[-1]) for k, v in s0.extra.items()}
    t_prev = 0.0
    stop = None
    if not np.all(np.isfinite(x_prev)):
        raise ValueError("the initial state is not finite")
    while out.k < len(t_samples) and t_samples[out.k] <= tol:
        out.put(float(t_samples[out.k]), x_prev, e_prev)
        out.k += 1

    period = None
    next_tick = math.inf
    if controller is not None:
        period = 1.0 / float(controller.rate_hz)
        if stepper.dt:
            ratio = period / stepper.dt
            if abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise ValueError(f"the controller period {period:g} s is not a multiple of the engine's "
                                 f"time step {stepper.dt:g} s")
        stepper.set_inputs(0.0, *_values(controller(0.0, x_prev.copy())))
        next_tick = period

    chunk = stepper.chunk
    i_tick = 1
    notices: list = []
    adaptive = not stepper.dt
    budgeted = max_wall_s is not None or max_steps is not None
    steps_prev = _steps(stepper)
    span_cap = None  # simulated s per advance, with a budget set
    if budgeted:
        if adaptive:  # a first advance of one sample interval (at most 1 ms, and at most ~PROBE_TURNS
            # turns of the fastest rate in the initial state) measures the step rate
            rate = spec.fastest_rate(scenario, x_prev)
            span_cap = min(float(t_samples[1]) if len(t_samples) > 1 else t_end, 1e-3, PROBE_TURNS / rate)
        else:
            span_cap = min(ADVANCE_STEPS, max_steps or ADVANCE_STEPS) * float(stepper.dt)
        span_cap = max(span_cap, 10 * tol)
    while stop is None and t_prev < t_end - tol:
        if chunk:
            target = min(t_end, t_prev + chunk)
        else:  # one sample interval
            target = float(t_samples[min(out.k, len(t_samples) - 1)])
            if target <= t_prev + tol:
                target = t_end
        target = min(target, next_tick)
        if span_cap is not None:
            target = min(target, t_prev + span_cap)
        # a target within tol of a sample time is that sample time
        j = int(np.searchsorted(t_samples, target - tol))
        if j < len(t_samples) and abs(t_samples[j] - target) <= tol:
            target = float(t_samples[j])
        k_hi = int(np.searchsorted(t_samples, target + tol, side="right"))
        want = t_samples[out.k:k_hi]
        w_adv = time.perf_counter()
        if interrupts is not None:
            interrupts["deferred"] = True
        try:
            seg = stepper.advance(target, want)
        finally:
            if interrupts is not None:
                interrupts["deferred"] = False
        w_adv = time.perf_counter() - w_adv
        if interrupts is not None and interrupts["hit"]:
            stop = Stop("interrupted", t_prev, stop_message("interrupted", t_prev, detail="interrupted by a signal"))
            break
        t_before = t_prev
        stop, t_prev, x_prev, e_prev = _take(seg, out, t_prev, x_prev, e_prev, target, tol, events, scenario,
                                             t_samples)
        steps_now = _steps(stepper)
        if steps_now is not None and steps_prev is not None and steps_now > steps_prev and t_prev > t_before:
            h_mean = (t_prev - t_before) / (steps_now - steps_prev)
            # judged on at least STIFF_MIN_STEPS steps (a step cut short by the target is not a collapse)
            if adaptive and h_mean < STIFF_STEP_S and steps_now - steps_prev >= STIFF_MIN_STEPS and not notices:
                msg = (f"stiff: the step size collapsed to {h_mean:.3g} s (mean over {steps_now - steps_prev} steps) "
                       f"at t = {t_prev:.6g} s; the run may be slow: bound it with --max-wall or --max-steps, "
                       "and check the scenario against the validated ranges (docs/scenarios.md)")
                notices.append(msg)
                if notice is not None:
                    notice(msg)
            if budgeted and adaptive:
                per_step = w_adv / (steps_now - steps_prev)
                left = min(ADVANCE_STEPS, max(10, int(ADVANCE_WALL_S / per_step) if per_step > 0 else ADVANCE_STEPS))
                if max_steps is not None:
                    left = min(left, max(max_steps - steps_now, 1))
                # at most twice the last span: a step that keeps shrinking is caught within a few advances
                span_cap = max(min(left * h_mean, 2.0 * (t_prev - t_before)), 10 * tol)
        if budgeted and not adaptive and max_steps is not None and steps_now is not None:
            left = min(ADVANCE_STEPS, max(max_steps - steps_now, 1))
            span_cap = max(left * float(stepper.dt), 10 * tol)
        steps_prev = steps_now
        if stop is not None:
            break
        now = time.perf_counter()
        if progress is not None and now - last_prog >= PROGRESS_EVERY_S:
            progress(t_prev)
            last_prog = now
        if max_wall_s is not None and now - wall0 > max_wall_s and t_prev < t_end - tol:
            stop = Stop("budget", t_prev, stop_message(
                "budget", t_prev, detail=f"the wall-time budget of {max_wall_s:g} s is spent (raise --max-wall)"))
            _put_stop(out, t_prev, x_prev, e_prev, tol)
            break
        if max_steps is not None and steps_now is not None and steps_now >= max_steps and t_prev < t_end - tol:
            stop = Stop("budget", t_prev, stop_message(
                "budget", t_prev, detail=f"the step budget of {max_steps} engine steps is spent "
                f"({steps_now} taken; raise --max-steps)"))
            _put_stop(out, t_prev, x_prev, e_prev, tol)
            break
        if controller is not None and t_prev >= next_tick - tol and t_prev < t_end - tol:
            stepper.set_inputs(t_prev, *_values(controller(t_prev, x_prev.copy())))
            i_tick += 1
            next_tick = i_tick * period
    if stop is None:
        stop = Stop("end", t_end)
    if progress is not None:
        progress(stop.t)
    n = out.n
    x = out.x[:n]
    extra = {k: v[:n] for k, v in out.extra.items()}
    return RunResult(t=out.t[:n].copy(), q=x[:, :spec.nq].copy(), u=x[:, spec.nq:].copy(), stop=stop, extra=extra,
                     stats=stepper.stats(), notices=notices)


def _values(v) -> tuple:
    """A controller's output as floats (one per model input)."""
    return tuple(float(a) for a in np.atleast_1d(np.asarray(v, dtype=float)))


class _Events:
    """The model's stop events on a scenario: column indices, limits (in the column's unit) and
    messages (``ModelSpec.events``)."""

    def __init__(self, spec, scenario):
        self.items = [(ev, spec.index(ev.column), float(ev.limit(scenario))) for ev in spec.events]
        # (column, the smallest limit on it): no row is past any event when every |x| is below these
        least: dict = {}
        for _, col, lim in self.items:
            least[col] = min(lim, least.get(col, math.inf))
        self.least_limits = tuple(least.items())

    def first_over(self, X: np.ndarray, n: int):
        """(row j >= 1, event, column, limit) of the first row in X[1:n] past any event's limit
        (the event reached first at that row wins, in declaration order), or None."""
        if not self.items or n <= 1:
            return None
        best = None
        for ev, col, lim in self.items:
            over = np.abs(X[1:n, col]) >= lim
            if over.any():
                j = int(np.argmax(over)) + 1
                if best is None or j < best[0]:
                    best = (j, ev, col, lim)
        return best


def _steps(stepper) -> int | None:
    """The engine's step count so far (``stats()["steps"]``), or None where it has none."""
    v = stepper.stats().get("steps")
    return int(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _put_stop(out: _Output, t: float, x: np.ndarray, e: dict, tol: float) -> None:
    """The stop state as the last row, unless a sample row is already there."""
    if out.n == 0 or out.t[out.n - 1] < t - tol:
        out.put(t, x, e)


def _take_on_samples(st, sx, seg: Segment, out: _Output, target, tol, events: _Events, t_samples):
    """:func:`_take` of the usual segment, in a few array operations: it reaches the target, every
    row is finite, none is past an event's limit, it reports no failure, and its first rows are the
    samples it covers (rows after them are allowed, rows before or between them are not). Returns
    what :func:`_take` returns (its stop None), or None where the segment is not such a one
    (:func:`_take` then folds it row by row, as before; issue 22)."""
    m = st.shape[0]
    if m == 0 or seg.failure is not None or st[-1] < target - tol:
        return None
    if not math.isfinite(float(sx.sum())):  # a non-finite row (or an overflowing sum): the full path
        return None
    for col, lim in events.least_limits:
        if float(np.abs(sx[:, col]).max()) >= lim:
            return None
    t_last = float(st[-1])
    k0 = out.k
    k1 = int(np.searchsorted(t_samples, t_last + tol, side="right"))
    mm = k1 - k0
    if mm > m:
        return None
    if mm > 0 and not np.array_equal(st[:mm], t_samples[k0:k1]):  # (the samples themselves: increasing)
        if float(np.abs(st[:mm] - t_samples[k0:k1]).max()) > tol or (mm > 1 and not (np.diff(st[:mm]) > 0).all()):
            return None
    extra = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in seg.extra.items()}
    if mm > 0:
        out.put(t_samples[k0:k1], sx[:mm], {k: v[:mm] for k, v in extra.items()})
    out.k = k1
    return None, t_last, sx[-1].copy(), {k: v[-1] for k, v in extra.items()}


def _take(seg: Segment, out: _Output, t_prev, x_prev, e_prev, target, tol, events: _Events, scenario, t_samples):
    """Fold one segment into the output; returns (stop or None, t, x, extra) of the last state."""
    st = np.asarray(seg.t, dtype=float).reshape(-1)
    sx = np.asarray(seg.x, dtype=float).reshape(-1, out.n_row)
    fast = _take_on_samples(st, sx, seg, out, target, tol, events, t_samples)
    if fast is not None:
        return fast
    T = np.concatenate([[t_prev], st])
    X = np.vstack([x_prev[None, :], sx])
    E = {k: np.concatenate([[e_prev.get(k, np.nan)], np.asarray(v, dtype=float).reshape(-1)])
         for k, v in seg.extra.items()}
    stop = None
    n = len(T)
    # non-finite rows end the run at the last finite one
    finite = np.all(np.isfinite(X), axis=1)
    if not finite.all():
        n = int(np.argmin(finite))
        stop = Stop("domain", float(T[n - 1]), stop_message(
            "domain", float(T[n - 1]), detail="the engine's state became non-finite"))
    # the first row past a stop-event margin
    hit = events.first_over(X, n)
    interp = _Interp(T, X, seg, scenario)
    t_stop = None
    if hit is not None:
        j, ev, col, lim = hit
        if abs(X[j - 1, col]) >= lim:
            t_ev = float(T[j - 1])
        else:
            t_ev = _locate(lambda tt: lim - abs(interp(tt, j)[col]), float(T[j - 1]), float(T[j]))
        stop = Stop(ev.reason, t_ev, ev.message(math.degrees(lim), t_ev))
        t_stop, n = t_ev, j + 1
    elif stop is None and seg.failure is not None:
        reason, msg = seg.failure
        stop = Stop(reason, float(T[n - 1]), stop_message(reason, float(T[n - 1]), detail=msg))
    elif stop is None and T[n - 1] < target - tol:
        stop = Stop("error", float(T[n - 1]), stop_message(
            "error", float(T[n - 1]), detail="the engine stopped short of the target without saying why"))
    t_last = t_stop if t_stop is not None else float(T[n - 1])
    # samples inside (t_prev, t_last]: rows where the engine has them, else interpolated
    k0 = out.k
    k1 = int(np.searchsorted(t_samples, t_last + tol, side="right"))
    if k1 > k0:
        ts = t_samples[k0:k1]
        j = np.clip(np.searchsorted(T[:n], ts - tol), 1, n - 1)
        exact = np.abs(T[j] - ts) <= tol
        if exact.all():
            out.put(ts, X[j], {k: v[j] for k, v in E.items()})
        else:
            for i, (tsi, ji) in enumerate(zip(ts, j)):
                if exact[i]:
                    out.put(tsi, X[ji], {k: v[ji] for k, v in E.items()})
                else:
                    out.put(tsi, interp(float(tsi), int(ji)), _extra_at(E, T, int(ji), float(tsi)))
        out.k = k1
    if t_stop is not None:
        jj = n - 1
        x_last, e_last = interp(t_stop, jj), _extra_at(E, T, jj, t_stop)
    else:
        x_last, e_last = X[n - 1], {k: v[n - 1] for k, v in E.items()}
    if stop is not None:
        _put_stop(out, t_last, x_last, e_last, tol)
    return stop, t_last, x_last, e_last
