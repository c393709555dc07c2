"""Which engine, at which settings, for my accuracy: ``gyrowheel advise`` and ``gyrowheel.advise``.

From the work-precision bench (``bench.csv``: each engine's accuracy knob swept against the
reference, gyrowheel.harness.bench), per engine, the cheapest configuration (median wall time
per simulated second) whose every error meets every accuracy target (the model's targets.toml
with the user's ``--target`` over it), at the targets' horizon; or, when none does, the
configuration that came closest (the smallest worst ratio of error to target) and what it
misses. A target the bench did not measure (no column for it in the table) is named, not
judged. ``run=True`` runs the engines' sweeps the table lacks first (into the same bench folder).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Advice", "advise", "lines"]


@dataclass
class Advice:
    engine: str
    outcome: str  # "meets", "cannot" (no tried setting meets every target), "no bench rows", "not installed"
    config: dict = field(default_factory=dict)  # variant, knob, knob_value, settings
    wall_per_sim_s: float | None = None
    checks: list = field(default_factory=list)  # (metric, value, target, ok)
    not_measured: list = field(default_factory=list)
    tried: int = 0
    note: str = ""

    def as_dict(self) -> dict:
        return {"engine": self.engine, "outcome": self.outcome, "config": self.config,
                "wall_per_sim_s": self.wall_per_sim_s, "checks": [list(c) for c in self.checks],
                "not_measured": self.not_measured, "tried": self.tried, "note": self.note}


def _checks(rec: dict, targets: dict) -> tuple[list, list]:
    checks, missing = [], []
    for k, t in targets.items():
        v = rec.get(k)
        if not isinstance(v, (int, float)) or (isinstance(v, float) and math.isnan(v)):
            missing.append(k)
            continue
        checks.append((k, float(v), t, v <= t))
    return checks, missing


def advise(scenario, targets: dict | None = None, engines=None, *, bench_dir="out/bench", run: bool = False,
           repeats: int = 1, quiet: bool = True) -> tuple[list, object]:
    """([Advice per engine], the Targets used) for ``scenario`` (a name, path, dict or Scenario)."""
    from .. import engines as eng
    from ..scenarios import coerce as load_scenario
    from . import bench as bn
    from .capabilities import supporting
    from .targets import targets_for

    sc = load_scenario(scenario)
    tg = targets_for(sc.model, sc.name, targets)
    horizon = float(tg.horizon_s or sc.duration)
    names = list(engines) if engines else [n for n in supporting(sc) if not eng.spec(n).reference]
    table = Path(bench_dir) / "bench.csv"

    def records():
        rows = bn.load_rows(table) if table.is_file() else []
        return [r for r in bn.wide(rows) if r["scenario"] == sc.name and math.isclose(r["duration"], horizon)
                and (r.get("model") or sc.model) == sc.model]

    recs = records()
    lacking = [n for n in names if not any(r["engine"] == n for r in recs)]
    if run and lacking:
        installed = [n for n in lacking if eng.is_available(n)[0]]
        if installed:
            bn.run_bench(bench_dir, [sc.name], installed, duration=horizon, repeats=repeats, quiet=quiet)
            recs = records()
    out = []
    for n in names:
        mine = [r for r in recs if r["engine"] == n and not r.get("note")
                and math.isfinite(r.get("wall_per_sim_s_median", math.nan))]
        if not mine:
            ok, why = eng.is_available(n)
            out.append(Advice(n, "no bench rows" if ok else "not installed",
                              note=(f"no rows for {sc.name} over {horizon:g} s in {table}; run `gyrowheel bench "
                                    f"--scenarios {sc.name} --engines {n} --duration {horizon:g} --out {bench_dir}` "
                                    "or give --run") if ok else why))
            continue
        scored = []
        for r in mine:
            checks, missing = _checks(r, tg.values)
            worst = max((v / t if t > 0 else (math.inf if v > 0 else 0.0)) for _, v, t, _ in checks) if checks else math.inf
            scored.append((r, checks, missing, worst))
        meeting = [s for s in scored if s[1] and all(c[3] for c in s[1])]
        pick = (min(meeting, key=lambda s: s[0]["wall_per_sim_s_median"]) if meeting
                else min(scored, key=lambda s: s[3]))
        r, checks, missing, _ = pick
        cfg = {"variant": r["variant"], "knob": r["knob"], "knob_value": r["knob_value"], "settings": r["settings"]}
        out.append(Advice(n, "meets" if meeting else "cannot", cfg, r["wall_per_sim_s_median"], checks, missing,
                          len(mine), "" if meeting else "no tried setting meets every target; the closest shown"))
    return out, tg


def _g(v) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def lines(advice, tg) -> list[str]:
    """One line per engine, for the terminal."""
    out = [f"targets ({tg.source}): " + ", ".join(f"{k} <= {_g(v)}" for k, v in tg.values.items())]
    for a in advice:
        if a.outcome in ("no bench rows", "not installed"):
            out.append(f"{a.engine:10s} {a.outcome}: {a.note}")
            continue
        c = a.config
        what = f"{c['variant']} {c['knob']}={_g(c['knob_value'])}"
        errs = ", ".join(f"{k} {_g(v)}{' <= ' if ok else ' > '}{_g(t)}" for k, v, t, ok in a.checks)
        cost = f"{1e3 * a.wall_per_sim_s:.3g} ms per simulated s"
        nm = f"; not measured by the bench: {', '.join(a.not_measured)}" if a.not_measured else ""
        if a.outcome == "meets":
            out.append(f"{a.engine:10s} meets every target at {what} ({errs}), {cost}, cheapest of {a.tried} tried{nm}")
        else:
            out.append(f"{a.engine:10s} cannot at any of {a.tried} tried settings; closest {what} ({errs}), {cost}{nm}")
    return out
