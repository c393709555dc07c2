"""The bicycle's modes for ``gyrowheel modes`` (the model's modes hook, ModelSpec.modes).

About the upright straight run at the scenario's forward speed v: Meijaard's linearisation
(linear.py, from the compiled nonlinear model) x' = A(v) x, x = (roll, steer, roll rate, steer
rate), its four eigenvalues named as in Meijaard et al. (2007), fig. 3: ``castor`` (the most
negative real root), ``capsize`` (the real root that crosses zero at the capsize speed),
``weave+`` / ``weave-`` (the weave pair; two real roots below the speed where they merge).
Boundaries along ``initial.v``: the weave speed (the weave pair's real part crosses zero;
unstable below), the capsize speed (unstable above) and the bifurcation speed where two real
roots merge into the weave pair, each by root finding (linear.py, to ~1e-14).

Engines (``measure``): the engine's own linearisation about the same straight run, from its
monodromy: the 4 x 4 map of (roll, steer, roll rate, steer rate) over ``T`` = 0.5 s by central
differences of eight runs from the upright state perturbed by +-eps in each, then
lambda = log(mu) / T of its eigenvalues mu (T shortened to 2 / the reference's weave frequency
where that is less, so that log is unique), named as the reference's (for a fixed-step engine they
are its discrete dynamics' eigenvalues). Its weave and capsize speeds: where the weave pair's and
the capsize root's real parts change sign along the swept speeds (``BOUNDARY_MODES``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ABOUT", "PLOT", "reference_at", "boundaries", "Mode", "measure", "BOUNDARY_MODES", "MONODROMY_T"]

ABOUT = ("upright",)
PLOT = "modes"  # every named mode is drawn as its own branch (real part solid, imaginary dashed)
MONODROMY_T = 0.5  # s: the monodromy's horizon (the weave's period at 5 m/s is 1.3 s; castor decays in 0.07 s)
STATE = ("roll", "steer", "roll_rate", "steer_rate")
# deg (1.7e-4 rad): the central differences' own error goes as its square (measured on Pinocchio,
# whipple_benchmark's v from 4 to 6.5 m/s: weave and capsize speeds +2.1e-7 and +9.2e-6 m/s at
# 0.2 deg, +5.4e-10 and +1.9e-8 at 0.01 deg); MuJoCo's speeds move by < 1e-5 m/s between them
DEFAULT_AMPLITUDE_DEG = 0.01
# a boundary's name -> the mode whose real part changes sign there
BOUNDARY_MODES = {"weave": "weave+", "capsize": "capsize"}


@dataclass(frozen=True)
class Mode:
    name: str
    kind: str  # "real" or "oscillatory"
    eig: complex


def name_modes(ev) -> list[Mode]:
    ev = sorted((complex(e) for e in ev), key=lambda z: (z.real, z.imag))
    osc = [e for e in ev if abs(e.imag) > 1e-12 * max(1.0, abs(e))]
    real = sorted((e for e in ev if e not in osc), key=lambda z: z.real)
    if len(osc) == 2:  # castor, capsize, and the weave pair
        castor, capsize = real[0], real[1]
        hi, lo = (osc[1], osc[0]) if osc[1].imag > 0 else (osc[0], osc[1])
        return [Mode("castor", "real", castor), Mode("capsize", "real", capsize),
                Mode("weave+", "oscillatory", hi), Mode("weave-", "oscillatory", lo)]
    # four real roots (below the bifurcation speed): the two largest become the weave pair
    return [Mode("castor", "real", real[0]), Mode("capsize", "real", real[1]), Mode("weave-", "real", real[2]),
            Mode("weave+", "real", real[3])]


def reference_at(sc, about: str):
    """(x0, A, B, modes) about the upright straight run at the scenario's speed."""
    from .linear import Linear

    if about not in ABOUT:
        raise ValueError(f"--about: the bicycle's operating point is upright, got {about!r}")
    lin = Linear(sc.params)
    v = float(sc.initial.v)
    A = lin.state_matrix(v)
    x0 = np.zeros(4)
    return x0, A, lin.input_matrix(), name_modes(np.linalg.eigvals(A))


def boundaries(sc, about: str, key: str, values, at) -> list[dict]:
    """The weave, capsize and bifurcation speeds inside the swept range of ``initial.v`` (for
    the scenario's parameters); along another key, where the weave pair's or the capsize root's
    real part changes sign between neighbouring values, refined by Brent's method (``at(v)``:
    the scenario at a swept value)."""
    from .linear import Linear

    vals = np.asarray(values, dtype=float)
    lo, hi = float(vals.min()), float(vals.max())
    out = []
    if key == "initial.v":
        lin = Linear(sc.params)
        vmax = max(10.0, hi)
        try:
            vb, root = lin.bifurcation_speed(vmax)
            if lo <= vb <= hi:
                out.append({"value": vb, "name": "bifurcation", "unstable_side": "below",
                            "note": f"two real roots merge into the weave pair (double root {root:.12g} 1/s)"})
        except (ValueError, RuntimeError):
            pass
        for name, fn, side in (("weave", lin.weave_speed, "below"), ("capsize", lin.capsize_speed, "above")):
            try:
                x = fn(vmax)
            except (ValueError, RuntimeError):
                continue
            if lo <= x <= hi:
                out.append({"value": float(x), "name": name, "unstable_side": side})
        return sorted(out, key=lambda b: b["value"])
    from scipy.optimize import brentq

    def f(name, x):
        for m in reference_at(at(x), about)[3]:
            if m.name == name:
                return m.eig.real
        return math.nan

    for name in ("weave+", "capsize"):
        s = [f(name, v) for v in vals]
        for i in range(len(vals) - 1):
            a, b = s[i], s[i + 1]
            if np.isfinite(a) and np.isfinite(b) and a != 0 and np.sign(a) != np.sign(b):
                x = brentq(lambda z: f(name, z), vals[i], vals[i + 1], xtol=1e-12 * (1 + abs(vals[i])))
                out.append({"value": float(x), "name": name.rstrip("+"), "unstable_side": "above" if b > 0 else "below"})
    return sorted(out, key=lambda b: b["value"])


def perturbed(sc, key: str, eps: float, duration: float) -> dict:
    """The upright straight run at the scenario's speed, ``key`` (one of STATE) perturbed by
    ``eps`` (rad or rad/s), no input torques, over ``duration`` s: a scenario dict (the harness
    makes the Scenario; models sit below the scenarios layer)."""
    d = sc.to_dict()
    d["initial"] = {"v": float(sc.initial.v), key: float(eps)}
    d["inputs"] = {}
    d["duration"] = float(duration)
    d.pop("controller", None)
    return d


def measure(sc, about: str, amplitude_rad: float, simulate, T: float = MONODROMY_T) -> dict:
    """The engine's modes about the upright run (the module docstring): ``simulate(d)`` runs the
    engine on the scenario dict ``d`` and returns its Trajectory. Returns {"modes": [Mode], "duration": T,
    "multipliers": the monodromy's eigenvalues, "status": "fitted" or why not}."""
    if about not in ABOUT:
        raise ValueError(f"--about: the bicycle's operating point is upright, got {about!r}")
    # log(mu) is unique only while |Im lambda| T < pi: T at most 2 / the reference's weave frequency
    w = max(abs(m.eig.imag) for m in reference_at(sc, about)[3])
    if w > 0:
        T = min(T, 2.0 / w)
    T = round(T, 3)  # a whole number of milliseconds (the engines' samples)
    eps = float(amplitude_rad)
    Phi = np.zeros((4, 4))
    for j, k in enumerate(STATE):
        ends = []
        for sgn in (1.0, -1.0):
            tr = simulate(perturbed(sc, k, sgn * eps, T))
            if tr.stop.reason != "end" or abs(tr.t[-1] - T) > 1e-9:
                return {"modes": [], "duration": float(tr.t[-1]) if len(tr.t) else 0.0, "multipliers": [],
                        "status": f"run stopped early ({tr.stop.reason} at {tr.t[-1]:.4g} s; {k} {sgn * eps:+.3g})"}
            ends.append([float(tr[c][-1]) for c in STATE])
        Phi[:, j] = (np.array(ends[0]) - np.array(ends[1])) / (2 * eps)
    mu = np.linalg.eigvals(Phi).astype(complex)
    if not np.all(np.isfinite(mu)) or np.any(mu == 0):
        return {"modes": [], "duration": T, "multipliers": mu.tolist(), "status": "the monodromy is singular"}
    lam = np.log(mu) / T
    return {"modes": name_modes(lam), "duration": T, "multipliers": mu.tolist(), "status": "fitted"}
