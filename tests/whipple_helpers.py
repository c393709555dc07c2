"""What the bicycle's engine tests share (tests/test_engine_*_whipple.py): asymmetric states, a
custom scenario, the body Jacobians from the model's geometry alone, the weave fit and the
engine's monodromy. One copy of each; every engine file imports them.

Frames: Meijaard's axes (x forward, y right, z down), lengths m, angles rad.
"""

from __future__ import annotations

import numpy as np

from gyrowheel import engines, scenarios
from gyrowheel.models.whipple import geometry as geo
from gyrowheel.models.whipple.bodies import bodies as body_table
from gyrowheel.models.whipple.dynamics import pitch
from gyrowheel.models.whipple.packed import pack

TORQUES = ("T_phi", "T_delta", "T_theta")


def custom(duration, **initial_and_inputs):
    """A bicycle scenario named "custom" over ``duration`` s: the keywords are its initial state,
    the input torques (T_phi, T_delta, T_theta, N m) and ``fall_angle_deg`` (its events)."""
    inputs = {k: initial_and_inputs.pop(k) for k in TORQUES if k in initial_and_inputs}
    events = {"fall_angle_deg": initial_and_inputs.pop("fall_angle_deg")} if "fall_angle_deg" in initial_and_inputs \
        else {}
    return scenarios.from_dict({"model": "whipple", "name": "custom", "duration": duration,
                                "initial": initial_and_inputs, "inputs": inputs, "events": events})


def states(params, n=4, seed=3):
    """Asymmetric state rows (every coordinate and speed nonzero, roll of both signs), the pitch
    solved from the contact constraint."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        roll = (-1) ** i * rng.uniform(0.05, 0.4)
        steer = rng.uniform(-0.4, 0.4)
        row = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-3, 3), roll, 0.0, steer,
                        rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-1, 1), rng.uniform(-30, -5),
                        rng.uniform(-2, 2)])
        row[4] = pitch(roll, steer, 0.0, pack(params))
        out.append(row)
    return out


def body_jacobians(params, q, rear_contact, h=1e-3):
    """Mass-centre velocity and angular velocity Jacobians (3 x 9 each) of the four bodies R, F, B,
    H from the model's geometry (geometry.bodies) and body table alone, by fourth-order central
    differences in the engine's nine joint coordinates ``q`` (three translations, then yaw, roll,
    pitch, rear wheel, steer, front wheel as in the generated chains). ``rear_contact(q[0:3])``:
    the rear wheel's centre C_R in Meijaard's axes from the engine's three translations (its height
    is a coordinate there); the other bodies move rigidly with it. Returns (J, poses at q)."""
    tab = {b.name: b for b in body_table(params)}
    ref = geo.bodies(np.zeros(8), params)

    def poses(q):
        row = np.array([0.0, 0.0, q[3], q[4], q[5], q[7], q[6], q[8]])
        g = geo.bodies(row, params)
        c_r = rear_contact(q[0:3])
        off = c_r - g["C_R"]
        return {"R": (c_r, g["R_wR"]), "F": (g["C_F"] + off, g["R_wF"]),
                "B": (c_r + g["R_B"] @ (np.array(tab["B"].centre) - ref["C_R"]), g["R_B"]),
                "H": (g["S_ground"] + off + g["R_H"] @ (np.array(tab["H"].centre) - ref["S_ground"]), g["R_H"])}

    P0 = poses(q)
    J = {b: (np.zeros((3, 9)), np.zeros((3, 9))) for b in P0}
    for i in range(9):
        e = np.zeros(9)
        e[i] = h
        P = {k: poses(q + k * e) for k in (-2, -1, 1, 2)}
        for b in P0:
            dp = (P[-2][b][0] - 8 * P[-1][b][0] + 8 * P[1][b][0] - P[2][b][0]) / (12 * h)
            dR = (P[-2][b][1] - 8 * P[-1][b][1] + 8 * P[1][b][1] - P[2][b][1]) / (12 * h)
            W = dR @ P0[b][1].T
            J[b][0][:, i] = dp
            J[b][1][:, i] = (W[2, 1] - W[1, 2]) / 2, (W[0, 2] - W[2, 0]) / 2, (W[1, 0] - W[0, 1]) / 2
    return J, P0


def mass_matrix_from_bodies(params, J, P0):
    """sum over the bodies of m Jv' Jv + Jw' (R I R') Jw: the mass matrix the body table and the
    geometry give (the tensors in the reference axes turned with each body)."""
    tab = {b.name: b for b in body_table(params)}
    M = np.zeros((9, 9))
    for b, (Jv, Jw) in J.items():
        R = P0[b][1]
        M += tab[b].mass * Jv.T @ Jv + Jw.T @ (R @ np.array(tab[b].inertia) @ R.T) @ Jw
    return M


def fit_weave(t, y, t0=0.5, every=1):
    """(sigma, omega): roll = A e^(sigma t) cos(omega t + phi) + B e^(lambda t) by least squares
    after t0 (the weave and the capsize mode; the caster mode has died out), on every ``every``-th
    sample (10 at 1 ms samples: the same rates to 1e-4 relative, 20x faster)."""
    from scipy.optimize import least_squares

    m = t >= t0
    t, y = t[m][::every] - t0, y[m][::every]

    def f(p):
        A, s, w, ph, B, lam = p
        return A * np.exp(s * t) * np.cos(w * t + ph) + B * np.exp(lam * t) - y

    best = min((least_squares(f, [np.abs(y).max(), -0.5, 4.0, ph, 0.0, -0.3]) for ph in (0.0, 1.5, 3.0, 4.5)),
               key=lambda r: r.cost)
    return best.x[1], abs(best.x[2])


def monodromy(engine: str, v: float, settings: dict, T: float, eps: float):
    """The eigenvalues (1/s) of the engine's motion linearised about the upright straight run at
    speed v: the 4x4 map of (roll, steer, roll rate, steer rate) over T seconds by central
    differences of runs from the upright state perturbed by +-eps in each, then log(mu) / T (for a
    fixed-step engine: its discrete dynamics' eigenvalues). The engine's own transient (contact
    rims settling into the ground) is the same in the + and - runs and cancels. The harness's
    version, with T tied to the weave's period, is models/whipple/modes.py ``measure``."""
    keys = ("roll", "steer", "roll_rate", "steer_rate")
    Phi = np.zeros((4, 4))
    for j, k in enumerate(keys):
        ends = [engines.simulate(engine, custom(T, v=v, **{k: s * eps}), settings, sample=T / 5)
                for s in (1.0, -1.0)]
        Phi[:, j] = [(ends[0][c][-1] - ends[1][c][-1]) / (2 * eps) for c in keys]
    return np.log(np.linalg.eigvals(Phi).astype(complex)) / T


class Linearised:
    """An engine's monodromy at its own horizon T (s) and perturbation eps (rad, rad/s), each
    overridable per call (``engine=`` too): ``monodromy(v, settings)``, the weave pair's real part
    ``weave_real_part(v, settings)`` and the capsize root (the real eigenvalue nearest zero)
    ``capsize_root(v, settings)``, all in 1/s."""

    def __init__(self, engine: str, T: float, eps: float):
        self.engine, self.T, self.eps = engine, T, eps

    def monodromy(self, v, settings, T=None, eps=None, engine=None):
        return monodromy(engine or self.engine, v, settings, self.T if T is None else T,
                         self.eps if eps is None else eps)

    def weave_real_part(self, v, settings, **kw):
        lam = self.monodromy(v, settings, **kw)
        return float(np.max(lam[np.abs(lam.imag) > 1e-6].real))

    def capsize_root(self, v, settings, **kw):
        lam = self.monodromy(v, settings, **kw)
        real = lam[np.abs(lam.imag) <= 1e-6].real
        return float(real[np.argmin(np.abs(real))])


def line(*cells):
    """One Markdown table row, printed at once (the studies' output)."""
    print("| " + " | ".join(str(c) for c in cells) + " |", flush=True)
