"""`gyrowheel modes`: the reference's linearisation anchored to published closed forms, the
boundaries it locates, the matrix pencil fit, and the command's files.

Each closed-form test names its source. Tolerances: 1e-10 relative where the closed form is
exact (measured agreement is 1e-13 or better, the rounding of the generated code), 1e-9 for
the boundaries (measured 1e-15: Brent's method converges to the rounding of lambda^2).
"""

import csv
import json
import math

import numpy as np
import pytest

from gyrowheel.cli import main
from gyrowheel.harness.modes import (engine_task, parse_sweep, perturbed_scenario, reference_boundaries,
                                     reference_rows, run_modes, scenario_at)
from gyrowheel.harness.spectra import fit_pair, matrix_pencil
from gyrowheel.models.gyrover import DEFAULTS, Params
from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.linear import linearise, operating_point, pair_square, spectrum
from gyrowheel.models.gyrover.packed import pack_free
from gyrowheel.models.gyrover.steady import steady_turn_u2
from gyrowheel.scenarios import from_dict, load

RTOL = 1e-10  # exact closed forms
BTOL = 1e-9  # stability boundaries


def _uniform_disk(m, r, g=9.81) -> Params:
    """A thin uniform disk: all the mass in the wheel, no rotor (I_G = 0)."""
    return Params(g=g, Mw=m, Mp=0.0, Mg=0.0, Rw=r, Rg=0.0)


def _scenario(params: Params, **initial) -> object:
    return from_dict({"name": "t", "duration": 1.0, "params": params.as_dict(), "initial": initial})


# ------------------------------------------------------------------ sympy's rolling disc

@pytest.mark.parametrize("case", [0, 1])
def test_sympy_test_kane5_state_derivatives(case):
    """sympy, sympy/physics/mechanics/tests/test_kane5.py (sympy 1.14), ``_verify_rolling_disc_
    numerically``: state derivatives of a uniform disk (g, r, m = 9.81, 0.26, 3.43) at two
    states, printed there to 15 digits. Their disk is oriented z-x-y (yaw q1, lean q2 about
    the heading, spin q3 about the axle y) with speeds in the disk frame; in ours (docs/
    conventions.md) b1 = x, b2 = z, b3 = -y of their intermediate frame, so q2 = -q2', q3 =
    -q3', u1 = c u1' + s u3', u2 = -s u1' + c u3', u3 = -u2' (c, s = cos q3', sin q3'). Their
    u4', u5' (the contact point's velocity) are q4dot, q5dot here, and their rates are q4ddot,
    q5ddot: the linearisation's rows times xdot (the chain rule), which checks A as well."""
    q_vals, u_vals, expected = [
        ((0.3, 0.1, 1.97, -0.35, 2.27), (-0.2, 1.3, 0.15),
         [0.126603940595934, 0.215942571601660, 1.28736069604936, 0.319764288376543, 0.0989146857254898,
          -0.925848952664489, -0.0181350656532944, 2.91695398184589, -0.00992793421754526, 0.0412861634829171]),
        ((3.97, -0.28, 8.2, -0.35, 2.27), (-0.25, -2.2, 0.62),
         [0.0259159090798597, 0.668041660387416, -2.19283799213811, 0.385441810852219, 0.420109283790573,
          1.45030568179066, -0.0110924422400793, -8.35617840186040, -0.154098542632173, -0.146102664410010]),
    ][case]
    params = _uniform_disk(3.43, 0.26)
    q1, q2p, q3p, q4, q5 = q_vals
    u1p, u2p, u3p = u_vals
    c, s = math.cos(q3p), math.sin(q3p)
    x = np.array([q1, -q2p, -q3p, q4, q5, c * u1p + s * u3p, -s * u1p + c * u3p, -u2p])
    xd = rhs_py(0.0, x, pack_free(params, 0.0))
    e = expected
    th_d = e[2]
    u1d = c * e[5] + s * e[7] + th_d * (-s * u1p + c * u3p)
    u2d = -s * e[5] + c * e[7] + th_d * (-c * u1p - s * u3p)
    ours = [xd[0], -xd[1], -xd[2], xd[3], xd[4]]
    theirs_u = [u1d, u2d, -e[6]]
    A, _ = linearise(params, x, 0.0, 0.0)
    acc = A @ xd
    np.testing.assert_allclose(ours, e[:5], rtol=RTOL, atol=1e-13)
    np.testing.assert_allclose(xd[5:], theirs_u, rtol=RTOL, atol=1e-13)
    np.testing.assert_allclose(acc[3:5], e[8:10], rtol=RTOL, atol=1e-13)
    assert np.max(np.abs(xd[5:])) > 0.1


def _sympy_upright_A(q1, q3d):
    """sympy's test_linearize.py, ``test_linearize_rolling_disc_kane``, ``A_sol``: the upright
    uniform disk with m = r = g = 1, states (q1..q5, u1..u3) in that test's conventions."""
    sq, cq = math.sin(q1), math.cos(q1)
    return np.array([
        [0, 0, 0, 0, 0, 0, 0, 1],
        [0, 0, 0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 0, 0, 1, 0],
        [sq * q3d, 0, 0, 0, 0, -sq, -cq, 0],
        [-cq * q3d, 0, 0, 0, 0, cq, -sq, 0],
        [0, 0.8, 0, 0, 0, 0, 0, 1.2 * q3d],
        [0, 0, 0, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, -2 * q3d, 0, 0],
    ], dtype=float)


@pytest.mark.parametrize("W", [0.0, 0.3, 1.0 / math.sqrt(3.0), 1.0, 4.0])
def test_sympy_test_linearize_upright_disk(W):
    """sympy, sympy/physics/mechanics/tests/test_linearize.py (sympy 1.14),
    ``test_linearize_rolling_disc_kane``: the upright uniform disk with m = r = g = 1 spinning
    at q3d; its A_sol, and "eigenvalues at critical speed are all zero" at q3d = 1/sqrt(3).
    The coordinates differ, so the invariants are compared: tr(A^k), k = 1..8 (with Newton's
    identities, the characteristic polynomial), and lambda^2 of the pair, 4/5 - 12/5 q3d^2."""
    params = _uniform_disk(1.0, 1.0, g=1.0)
    q1 = 0.3
    x0 = operating_point(params, "upright", 0.0, 0.0, W, 0.0)
    x0[0] = q1
    A, _ = linearise(params, x0, 0.0, 0.0)
    S = _sympy_upright_A(q1, W)
    Ak, Sk = np.eye(8), np.eye(8)
    for _ in range(8):
        Ak, Sk = Ak @ A, Sk @ S
        assert abs(np.trace(Ak) - np.trace(Sk)) <= 1e-12 * max(1.0, abs(np.trace(Sk)))
    lam2 = 0.8 - 2.4 * W * W
    assert math.isclose(pair_square(A), lam2, rel_tol=RTOL, abs_tol=1e-14)
    if W == 1.0 / math.sqrt(3.0):
        # all eight eigenvalues vanish: the characteristic polynomial is lambda^8
        Ak = np.eye(8)
        for _ in range(8):
            Ak = Ak @ A
            assert abs(np.trace(Ak)) < 1e-14
        assert abs(pair_square(A)) < 1e-15
    else:
        assert abs(lam2) > 0.1


# ------------------------------------------------------------------ Greenhill 1911

def _upright_lambda2(p: Params, W: float, Omega: float) -> float:
    """lambda^2 of the upright rolling gyrostat, from the linearised equations of a body of
    revolution on a sharp edge (Greenhill 1911, §13; Routh, Advanced Rigid Dynamics, ch. v):
    transverse central inertia A = I_C + I_G, wheel axial inertia C = 2 I_C, flywheel momentum
    K = 2 I_G Omega on the axle, mass M, radius a, rolling at wheel rate W:

        lambda^2 = (M g a - ((C + M a^2) W + K) (C W + K) / A) / (A + M a^2).

    Its zero is the stability condition; K = 0 and the thin uniform disk give Greenhill's (23),
    W^2 = g / (3 a); W = 0 gives his (24), K^2 = A M g a."""
    A = p.I_C + p.I_G
    C = 2 * p.I_C
    K = 2 * p.I_G * Omega
    Ma2 = p.M * p.Rw ** 2
    return (p.M * p.g * p.Rw - ((C + Ma2) * W + K) * (C * W + K) / A) / (A + Ma2)


def test_greenhill_thin_disk_critical_speed():
    """A. G. Greenhill, "Gyroscope and Gyrostat", Encyclopaedia Britannica, 11th ed. (1911),
    vol. 12, §13, eq. (23): "on a sharp edge ... a thin uniform disk ... requires V^2 / 2g >
    a / 6", i.e. the wheel rate W = V / a must exceed sqrt(g / (3 a)). The reference's boundary
    (root of lambda^2 over u3) equals it to 1e-9, and the eigenvalues equal the closed form
    to 1e-10 over the sweep."""
    for m, r in [(1.25, 0.17), (3.43, 0.26), (0.2, 0.05)]:
        p = _uniform_disk(m, r)
        sc = _scenario(p, q2=0.0, u3=1.0, Omega=0.0)
        vals = np.linspace(0.0, 2.5 * math.sqrt(p.g / (3 * r)), 9)
        bs = reference_boundaries(sc, "upright", "initial.u3", vals)
        assert len(bs) == 1 and bs[0]["unstable_side"] == "below"
        assert math.isclose(bs[0]["value"], math.sqrt(p.g / (3 * r)), rel_tol=BTOL)
        for W in vals:
            A, _ = linearise(p, operating_point(p, "upright", 0, 0, W, 0), 0.0, 0.0)
            assert math.isclose(pair_square(A), _upright_lambda2(p, W, 0.0), rel_tol=RTOL, abs_tol=1e-12)
    # the paper's disk (the carrier and rotor as point masses at the centre) is not uniform:
    # same formula, its own A, C, M
    p = DEFAULTS.replace(Rg=0.0)
    Wc = math.sqrt(p.M * p.g * p.Rw / (2 * (2 * p.I_C + p.M * p.Rw ** 2)))
    bs = reference_boundaries(load("paper_disk"), "upright", "initial.u3", np.linspace(0, 20, 41))
    assert len(bs) == 1 and math.isclose(bs[0]["value"], Wc, rel_tol=BTOL)


def test_greenhill_gyrostat_on_the_axle():
    """Greenhill 1911 (above), §13, eq. (24): "the gyrostat can hold itself upright on the
    plane without advance ... provided K^2 / AM - g (a - rho) is positive" (rho = 0 on a sharp
    edge). The robot at q7 = 0 is such a gyrostat: the rotor's momentum K = 2 I_G Omega lies on
    the axle. Without advance (u3 = 0) the boundary over Omega is K^2 = A M g a; rolling, the
    boundary over u3 at fixed Omega is the positive root of lambda^2 = 0 (a quadratic in W),
    and the eigenvalues follow the closed form over both sweeps."""
    p = DEFAULTS
    A_ = p.I_C + p.I_G
    Om_c = math.sqrt(A_ * p.M * p.g * p.Rw) / (2 * p.I_G)
    sc = _scenario(p, q2=0.0, q7=0.0, u3=0.0, Omega=1.0)
    bs = reference_boundaries(sc, "upright", "initial.Omega", np.linspace(0.0, 400.0, 9))
    assert len(bs) == 1 and bs[0]["unstable_side"] == "below"
    assert math.isclose(bs[0]["value"], Om_c, rel_tol=BTOL)
    Om = 50.0
    C, K, Ma2 = 2 * p.I_C, 2 * p.I_G * Om, p.M * p.Rw ** 2
    a2, a1, a0 = (C + Ma2) * C, K * (2 * C + Ma2), K * K - p.M * p.g * p.Rw * A_
    Wc = (-a1 + math.sqrt(a1 * a1 - 4 * a2 * a0)) / (2 * a2)
    bs = reference_boundaries(_scenario(p, q2=0.0, u3=1.0, Omega=Om), "upright", "initial.u3",
                              np.linspace(0.0, 10.0, 11))
    assert len(bs) == 1 and math.isclose(bs[0]["value"], Wc, rel_tol=BTOL)
    n = 0
    for W in (0.0, 1.0, Wc, 15.0):
        for Om_ in (-1500.0, 0.0, 60.0, Om_c, 1500.0):
            A, _ = linearise(p, operating_point(p, "upright", 0, 0, W, Om_), 0.0, Om_)
            ref = _upright_lambda2(p, W, Om_)
            assert math.isclose(pair_square(A), ref, rel_tol=RTOL, abs_tol=1e-9)
            n += abs(ref) > 1.0
    assert n >= 15


# ------------------------------------------------------------------ Le Saux, Leine, Glocker 2005

@pytest.mark.parametrize("q2_deg,u3", [(20.0, 15.0), (-20.0, 15.0), (20.0, -15.0), (60.0, 2.0), (5.0, 40.0),
                                       (45.0, 0.0), (75.0, 0.0)])
def test_le_saux_steady_circle_of_a_uniform_disk(q2_deg, u3):
    """The steady circular motion of a thin uniform disk rolling without slip, as in C. Le Saux,
    R. I. Leine, C. Glocker, "Dynamics of a rolling disk in the presence of dry friction",
    J. Nonlinear Sci. 15 (2005) 27-61, whose frictionless stationary solutions are the
    classical ones (Routh; K. T. McDonald, "The rolling motion of a disk on a horizontal
    plane", 2000): with inclination alpha of the disk to the ground (alpha = 90 deg - |q2|),
    precession rate Omega_p = q1dot and the centre on a circle of radius b,

        Omega_p^2 (a cos alpha + 6 b) = 4 g cot alpha,

    and with b = 0 (u3 = 0: the centre at rest, the "Euler disk") Omega_p^2 = 4 g / (a sin alpha).
    The steady turn of the reference (u2 = "steady") satisfies it to 1e-10."""
    p = _uniform_disk(3.43, 0.26)
    q2 = math.radians(q2_deg)
    u2 = steady_turn_u2(p, q2, 0.0, u3, 0.0)
    x0 = np.array([0, q2, 0, 0, 0, 0, u2, u3])
    xd = rhs_py(0.0, x0, pack_free(p, 0.0))
    assert np.max(np.abs(xd[5:])) < 1e-12  # steady
    Om_p = xd[0]  # q1dot = u2 / cos q2
    speed = math.hypot(xd[3], xd[4])  # contact point
    alpha = math.pi / 2 - abs(q2)
    b = p.Rw * abs(u3) / abs(Om_p)  # the centre moves at Rw |u3| (docs/conventions.md)
    lhs = Om_p ** 2 * (p.Rw * math.cos(alpha) + 6 * b)
    assert math.isclose(lhs, 4 * p.g / math.tan(alpha), rel_tol=RTOL)
    if u3 == 0.0:
        assert math.isclose(Om_p ** 2, 4 * p.g / (p.Rw * math.sin(alpha)), rel_tol=RTOL)
        # the contact point runs round a circle of radius a cos alpha about the resting centre
        assert math.isclose(speed / abs(Om_p), p.Rw * math.cos(alpha), rel_tol=RTOL)
    # and the linearisation about it has the structure of docs/modes.md: a nutation pair
    modes = spectrum(linearise(p, x0, 0.0, 0.0)[0])
    assert modes[6].kind == "oscillatory" and modes[6].eig.imag > 1.0


# ------------------------------------------------------------------ the harness and the command

def test_matrix_pencil_recovers_damped_sinusoids():
    """Synthetic channels with known poles: recovered to 1e-9 (noise-free; measured 1e-12)."""
    t = np.arange(0.0, 2.0, 1e-3)
    Y = np.vstack([0.3 + 0.01 * np.exp(-0.2 * t) * np.cos(50 * t + 0.3),
                   1.0 + 0.5 * np.exp(-0.2 * t) * np.sin(50 * t)])
    f = fit_pair(t, Y)
    assert f.oscillatory
    assert abs(f.lam[0] - complex(-0.2, 50.0)) < 1e-9 and math.isclose(f.pair_square, -2500.0, rel_tol=1e-9)
    f = fit_pair(t[:600], np.vstack([0.3 + 0.01 * np.exp(3 * t[:600]) + 0.02 * np.exp(-3 * t[:600])]))
    assert not f.oscillatory and abs(f.lam[0] - 3.0) < 1e-9 and abs(f.lam[1] + 3.0) < 1e-9
    lam, amp = matrix_pencil(t, Y[:1], 3)
    assert np.sum(np.abs(lam) < 1e-9) == 1  # the constant


def test_kane_engine_spectrum_matches_the_linearisation():
    """The reference integrated (engine kane) about the paper's steady turn, perturbed along
    the nutation eigenvector by 0.2 and 0.1 deg: the fitted frequency equals the exact one to
    5e-5 and halving the amplitude changes it by less than 5e-5 (measured 1.1e-5 and 2.7e-6 of
    the exact one, and 8e-6 between them: the amplitude's second-order effect), and there is
    no growth (|sigma| < 1e-4 1/s; measured 7e-7 over 1 s)."""
    sc = load("steady_turn_robot")
    x0 = operating_point(sc.params, "steady", sc.initial.q2, 0.0, sc.initial.u3, sc.initial.Omega)
    A, _ = linearise(sc.params, x0, 0.0, sc.initial.Omega)
    w_ref = math.sqrt(-pair_square(A))
    ims = []
    for a in (0.2, 0.1):
        rows = engine_task({"engine": "kane", "scenario": sc.to_dict(), "about": "steady", "key": "initial.Omega",
                            "value": sc.initial.Omega, "amplitude_deg": a, "duration": 1.0})
        assert [r["status"] for r in rows] == ["fitted", "fitted"] and rows[0]["mode"] == "nutation+"
        ims.append(rows[0]["im"])
        assert abs(rows[0]["im"] / w_ref - 1) < 5e-5
        assert abs(rows[0]["re"]) < 1e-4
    assert abs(ims[1] / ims[0] - 1) < 5e-5
    # the perturbation lies along the pair: it does not move the run onto another steady turn
    ps = perturbed_scenario(sc, "steady", 0.2, 1.0)
    assert ps.initial.u1 == pytest.approx(0.0, abs=1e-12) and ps.initial.q2 != sc.initial.q2


def test_parse_sweep_and_scenario_keys():
    k, v = parse_sweep("initial.u3=0:20:41")
    assert k == "initial.u3" and len(v) == 41 and v[1] == 0.5
    assert parse_sweep("params.Rw=0.1,0.2")[1].tolist() == [0.1, 0.2]
    for bad in ("u3=0:1:3", "initial.u3", "initial.u3=0:1:0", "initial.u3=a,b", "duration.x=1"):
        with pytest.raises(ValueError, match="--sweep"):
            parse_sweep(bad)
    sc = load("steady_turn_robot")
    assert math.isclose(scenario_at(sc, "initial.q2_deg", 30.0).initial.q2, math.radians(30.0))
    assert scenario_at(sc, "params.Rw", 0.2).params.Rw == 0.2


def test_modes_command_writes_csv_json_and_plot(tmp_path):
    """`gyrowheel modes` on the paper's disk about upright rolling: eight eigenvalues per swept
    value, the boundary of Greenhill's condition to 1e-9, and the plot."""
    out = tmp_path / "m"
    rc = main(["modes", "--scenario", "paper_disk", "--about", "upright", "--sweep", "initial.u3=0:20:21",
               "--out", str(out), "--quiet"])
    assert rc == 0
    rows = list(csv.DictReader((out / "modes.csv").open()))
    assert list(rows[0])[:2] == ["engine", "initial.u3"] and {"re", "im", "mode", "kind"} <= set(rows[0])
    assert len(rows) == 21 * 8
    assert sum(r["kind"] == "zero: ignorable" for r in rows) == 21 * 4
    doc = json.loads((out / "modes.json").read_text())
    p = DEFAULTS.replace(Rg=0.0)
    Wc = math.sqrt(p.M * p.g * p.Rw / (2 * (2 * p.I_C + p.M * p.Rw ** 2)))
    assert math.isclose(doc["boundaries"]["reference"][0]["value"], Wc, rel_tol=BTOL)
    assert "git" in doc["provenance"]
    assert (out / "modes.png").stat().st_size > 10_000
    assert main(["modes", "--scenario", "paper_disk", "--sweep", "bogus", "--out", str(out)]) == 2


def test_reference_rows_about_steady_turns_and_missing_ones():
    """Over the lean, about the steady turn of the robot: a nutation pair everywhere it exists;
    where the quadratic has no root the sweep says so instead of failing."""
    sc = load("steady_turn_robot")
    rows = reference_rows(sc, "steady", "initial.q2_deg", [5.0, 20.0, 40.0])
    nut = [r for r in rows if r["mode"] == "nutation+"]
    assert len(nut) == 3 and all(r["im"] > 50 for r in nut)
    res = run_modes(sc, "steady", "initial.u3", [15.0])
    assert res["boundaries"] == [] and len(res["reference_rows"]) == 8
