"""Friction readings: the paper's "mu_S = 0.1 Nm", made explicit (off unless a scenario asks).

The paper names a friction value but not where it acts. Each reading below is a named model
of a scenario's ``[friction]`` table; docs/friction.md shows what each does to the paper's
cases and why the built-in ``*_friction`` scenarios use the one they use.

``none``       no friction (default).
``bearing``    Coulomb torque ``mu`` (N m) in the drive bearing between wheel and carrier,
               opposing the wheel's spin relative to the carrier, q3dot = u3 - u2 tan q2. It
               enters through the T2 channel (on the wheel, reaction on the carrier).
``rolling``    Coulomb rolling-resistance torque ``mu`` (N m) from the ground on the wheel
               about its axle b3, opposing the rolling rate u3 = omega_C . b3.
``yaw_pitch``  Viscous damping after Xu and Ou (2005, Table 2.1, mu_s and mu_g, "friction
               coefficient in yaw and pitch directions"): a torque ``-mu_yaw q1dot`` about
               a_z on the heading frame (power -mu_yaw q1dot^2) and ``-mu_pitch u3`` about the
               axle b3 on the wheel (power -mu_pitch u3^2), both from the ground; N m s.

The Coulomb laws use a regularised sign, tanh(v / v_eps), so that the right-hand side stays
smooth for the error-controlled integrator; ``v_eps`` (rad/s, default 0.01) is far below the
rates of every built-in scenario (|q3dot|, |u3| ~ 15 rad/s), where tanh is 1 to 1e-600.

The three torques are the loads ``tau_b`` (bearing, added to T2), ``tau_r`` (ground on the
wheel about b3) and ``tau_y`` (ground on the heading frame about a_z) of the Kane derivation;
:func:`friction_torques` is their one numeric implementation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["Friction", "FrictionError", "MODELS", "friction_torques"]

MODELS = {"none": 0, "bearing": 1, "rolling": 2, "yaw_pitch": 3}
_KEYS = {
    "none": (),
    "bearing": ("mu", "v_eps"),
    "rolling": ("mu", "v_eps"),
    "yaw_pitch": ("mu_yaw", "mu_pitch"),
}
_DEFAULTS = {"v_eps": 0.01}


class FrictionError(ValueError):
    """A malformed friction table; the message names the key."""


@dataclass(frozen=True)
class Friction:
    model: str = "none"
    mu: float = 0.0
    v_eps: float = 0.01
    mu_yaw: float = 0.0
    mu_pitch: float = 0.0

    @classmethod
    def from_spec(cls, spec: dict, where: str = "friction") -> "Friction":
        if not isinstance(spec, dict):
            raise FrictionError(f"{where}: expected a table, got {spec!r}")
        spec = dict(spec)
        model = spec.pop("model", "none")
        if model not in MODELS:
            raise FrictionError(f"{where}.model: unknown friction model {model!r}; known: {', '.join(MODELS)}")
        vals = {}
        for k, v in spec.items():
            if k not in _KEYS[model]:
                raise FrictionError(
                    f"{where}.{k}: unknown key for friction model {model!r}; known: "
                    f"{', '.join(_KEYS[model]) or '(none)'}"
                )
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FrictionError(f"{where}.{k}: expected a finite number, got {v!r}")
            if v < 0:
                raise FrictionError(f"{where}.{k}: must not be negative, got {v!r}")
            vals[k] = float(v)
        for k in _KEYS[model]:
            if k not in vals and k not in _DEFAULTS:
                raise FrictionError(f"{where}.{k}: missing for friction model {model!r}")
        if vals.get("v_eps", 1.0) == 0.0:
            raise FrictionError(f"{where}.v_eps: must be positive")
        return cls(model=model, **vals)

    def to_spec(self) -> dict:
        d = {"model": self.model}
        for k in _KEYS[self.model]:
            d[k] = getattr(self, k)
        return d

    @property
    def code(self) -> int:
        return MODELS[self.model]

    def packed(self) -> np.ndarray:
        """[mu, v_eps, mu_yaw, mu_pitch] for :func:`friction_torques`."""
        return np.array([self.mu, self.v_eps, self.mu_yaw, self.mu_pitch])

    @property
    def active(self) -> bool:
        return self.model != "none"


@numba.njit(cache=True)
def friction_torques(code, fp, q2, u1, u2, u3):
    """(tau_b, tau_r, tau_y) in N m for the state (see module docstring)."""
    if code == 1:
        q3d = u3 - u2 * math.tan(q2)
        return -fp[0] * math.tanh(q3d / fp[1]), 0.0, 0.0
    if code == 2:
        return 0.0, -fp[0] * math.tanh(u3 / fp[1]), 0.0
    if code == 3:
        q1d = u2 / math.cos(q2)
        return 0.0, -fp[3] * u3, -fp[2] * q1d
    return 0.0, 0.0, 0.0
