"""Each model's body table (ModelSpec.bodies) against its own derivation.

The table is what every engine builder writes and what tests/test_engine_contract.py reads
back from each engine; here it is checked against the model: the kinetic energy summed body
by body from the table (mass centre and angular velocities from the model's kinematics)
equals the derived energy, at asymmetric states. Tolerances: both sides are closed-form
double-precision sums of O(10) terms of size <= ~1e3 J, so they agree to ~1e-13 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gyrowheel import models


def _T_from_table(table, v, w, R):
    """Sum of 1/2 m |v|^2 + 1/2 w . (R I R^T) w over the bodies (v, w, R: per body, in A)."""
    T = 0.0
    for b in table:
        Ib = R[b.name] @ np.asarray(b.inertia) @ R[b.name].T
        T += 0.5 * b.mass * v[b.name] @ v[b.name] + 0.5 * w[b.name] @ Ib @ w[b.name]
    return T


@pytest.mark.parametrize("changes", [{}, {"Mw": 1.7, "Mp": 3.1, "Mg": 2.9, "Rw": 0.21, "Rg": 0.07}, {"Rg": 0.0}],
                         ids=["defaults", "uneven", "bare-disk"])
def test_gyrover_kinetic_energy_from_the_body_table_is_the_derived_one(changes):
    from gyrowheel.models.gyrover import equations as gen
    from gyrowheel.models.gyrover import kinematics as kin
    from gyrowheel.models.gyrover.bodies import bodies
    from gyrowheel.models.gyrover.params import DEFAULTS

    p = DEFAULTS.replace(**changes)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q1, q2, q3, q7, q8 = rng.uniform(-1.2, 1.2, 5)
        u1, u2, u3 = rng.uniform(-5.0, 5.0, 3)
        q7d, Om = rng.uniform(-2.0, 2.0), rng.uniform(-300.0, 300.0)
        vel = kin.body_velocities(q1, q2, q7, u1, u2, u3, q7d, Om, p.Rw)
        v = {n: vel["v_C"] for n in ("carrier", "wheel", "rotor")}  # every mass centre is C*
        w = {"carrier": vel["w_B"], "wheel": vel["w_C"], "rotor": vel["w_G"]}
        R = {"carrier": kin.R_AB(q1, q2), "wheel": kin.R_AC(q1, q2, q3), "rotor": kin.R_AG(q1, q2, q7, q8)}
        T = _T_from_table(bodies(p), v, w, R)
        T_gen = gen.energy(q2, q7, u1, u2, u3, q7d, p.g, p.M, p.Rw, p.I_C, p.I_G, Om)[0]
        np.testing.assert_allclose(T, T_gen, rtol=1e-12, atol=0)
        assert T > 0.1  # the state really moves


def test_whipple_body_table_gives_meijaards_mass_matrix_and_the_derived_energy():
    """Meijaard et al. (2007) Appendix A: the whole bicycle's roll inertia about the ground line
    through the contacts, ITxx = sum (I_xx + m z^2), is M[0, 0]; here summed from the body table
    by the parallel-axis theorem. And at the upright reference configuration at rest, a roll
    and steer rate give the derived kinetic energy 1/2 qdot^T M qdot (M: Appendix A's)."""
    from gyrowheel.models.whipple import dynamics as dyn
    from gyrowheel.models.whipple.benchmark import canonical_matrices
    from gyrowheel.models.whipple.bodies import bodies
    from gyrowheel.models.whipple.packed import pack
    from gyrowheel.models.whipple.params import BENCHMARK

    M = canonical_matrices(BENCHMARK)[0]
    I_O = np.zeros((3, 3))  # about the rear contact, ground axes
    for b in bodies(BENCHMARK):
        r = np.asarray(b.centre)
        I_O += np.asarray(b.inertia) + b.mass * (r @ r * np.eye(3) - np.outer(r, r))
    np.testing.assert_allclose(I_O[0, 0], M[0, 0], rtol=1e-14, atol=0)
    np.testing.assert_allclose(M[0, 0], 80.81722, rtol=0, atol=5e-6)  # Meijaard's Eq. (A18) digits
    p = pack(BENCHMARK)
    for phid, deld in ((1.0, 0.0), (0.0, 1.0), (0.7, -1.3)):
        x = np.zeros(11)
        x[8], x[10] = phid, deld  # roll_rate, steer_rate; the rear wheel at rest (v = 0)
        T = dyn.energy(x, p)[0]
        qd = np.array([phid, deld])
        np.testing.assert_allclose(T, 0.5 * qd @ M @ qd, rtol=1e-12, atol=0)
        assert T > 0.0
