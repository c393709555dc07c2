"""The committed generated code matches a fresh derivation; golden derivatives for regression."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sm

from gyrowheel.models.gyrover import codegen
from gyrowheel.models.gyrover import equations as gen
from gyrowheel.models.gyrover.lagrange import derive_lagrange
from gyrowheel.models.gyrover.dynamics import rhs_py
from gyrowheel.models.gyrover.packed import inputs_at, pack
from gyrowheel.scenarios import from_dict
from gyrowheel.models.gyrover.friction import friction_torques

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_kane.json").read_text())


def test_committed_code_is_a_fresh_derivation():
    """Text equality: the derivation and the printer are deterministic for the pinned sympy."""
    fresh = codegen.generate_source()
    committed = codegen.GENERATED_PATH.read_text()
    assert committed == fresh, "kane/generated.py is stale: run `gyrowheel codegen`"


def test_generated_udot_matches_lambdified_derivation():
    from gyrowheel.models.gyrover.derive import derive

    K = derive()
    s = K.sym
    rep = codegen.plain_symbols()
    args = [rep[s.q[1]], s.q7s] + [rep[x] for x in s.u] + [s.q7d, s.q7dd, s.T2s, s.tau_rs, s.tau_ys,
                                                          s.g, s.M, s.Rw, s.I_C, s.I_G, s.Omega]
    f = K.forcing
    exprs = [(f[i] / K.Mtilde[i, i]).subs(rep) for i in range(3)]
    lam = sm.lambdify(args, exprs, "math")
    rng = np.random.default_rng(7)
    for _ in range(20):
        a = [rng.uniform(-1.3, 1.3), rng.uniform(-1, 1)] + list(rng.uniform(-20, 20, 3)) + \
            list(rng.uniform(-3, 3, 5)) + [9.81, rng.uniform(1, 10), rng.uniform(0.05, 0.5),
                                             rng.uniform(1e-3, 0.05), rng.uniform(0, 5e-3), rng.uniform(-2000, 2000)]
        np.testing.assert_allclose(gen.udot(*a), lam(*a), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("case", range(len(GOLDEN)))
def test_golden_state_derivatives(case):
    """Regression: xdot at stored asymmetric states (tests/data/make_golden.py), to 1e-13."""
    g = GOLDEN[case]
    sc = from_dict({"name": "golden", "duration": 1.0, "params": g["params"], "initial": g["initial"],
                    "inputs": g["inputs"], "friction": g["friction"]})
    xd = rhs_py(g["t"], np.array(g["x"]), pack(sc))
    np.testing.assert_allclose(xd, g["xdot"], rtol=1e-13, atol=1e-13)
    assert np.max(np.abs(xd[5:])) > 1e-3  # the states are not trivial equilibria


@pytest.fixture(scope="module")
def lagrange_udot():
    """udot from the independent Lagrange projection (solved numerically: it is linear in udot)."""
    L = derive_lagrange()
    syms = list(L.q) + list(L.u) + list(L.ud) + [L.q7, L.q7d, L.q7dd, L.T2, L.tau_r, L.tau_y]
    pars = [L.params[k] for k in ("g", "M", "R_w", "I_C", "I_G", "Omega", "M_p", "M_g")]
    fn = sm.lambdify(syms + pars, list(L.projected), "math")

    def solve(x, inputs, taus, par):
        base = list(x[:5]) + list(x[5:8])
        r = lambda ud: np.array(fn(*(base + list(ud) + list(inputs) + list(taus) + par)), dtype=float)  # noqa: E731
        r0 = r([0.0, 0.0, 0.0])
        J = np.column_stack([r(np.eye(3)[i]) - r0 for i in range(3)])
        return np.linalg.solve(J, -r0)

    return solve


@pytest.mark.parametrize("case", range(len(GOLDEN)))
def test_golden_values_agree_with_lagrange(case, lagrange_udot):
    g = GOLDEN[case]
    sc = from_dict({"name": "golden", "duration": 1.0, "params": g["params"], "initial": g["initial"],
                    "inputs": g["inputs"], "friction": g["friction"]})
    p = pack(sc)
    x = np.array(g["x"])
    q7, q7d, q7dd, T2 = inputs_at(g["t"], p)
    tb, tr, ty = friction_torques(sc.friction.code, sc.friction.packed(), x[1], x[5], x[6], x[7])
    par = sc.params
    ud = lagrange_udot(x, [q7, q7d, q7dd], [T2 + tb, tr, ty],
                       [par.g, par.M, par.Rw, par.I_C, par.I_G, sc.initial.Omega, par.Mp, par.Mg])
    np.testing.assert_allclose(ud, g["xdot"][5:], rtol=1e-11, atol=1e-11)


def test_numeric_eq19_matches_the_right_hand_side():
    """kane.eq19 / S_matrix (the numeric matrices users get) reproduce the compiled xdot."""
    from gyrowheel.models.gyrover.eq19 import S_matrix, eq19

    g = GOLDEN[2]  # params, tilt input and drive torque all non-trivial
    sc = from_dict({"name": "golden", "duration": 1.0, "params": g["params"], "initial": g["initial"],
                    "inputs": g["inputs"], "friction": g["friction"]})
    x = np.array(g["x"])
    q7, q7d, q7dd, T2 = inputs_at(g["t"], pack(sc))
    e = eq19(sc.params, x[1], q7, x[5:8], q7dd, sc.initial.Omega)
    assert e.Mtilde.shape == (3, 3) and np.count_nonzero(e.Mtilde - np.diag(np.diag(e.Mtilde))) == 0
    np.testing.assert_allclose(e.udot(q7d, T2), g["xdot"][5:], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(S_matrix(x[0], x[1], sc.params.Rw) @ x[5:8], g["xdot"][:5], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(e.Gtilde, [sc.params.g * sc.params.M * sc.params.Rw * math.sin(x[1]), 0, 0], rtol=1e-14)


@pytest.mark.parametrize("model", ["gyrover", "whipple"])
def test_the_codegen_command_checks_each_models_generated_file(model, monkeypatch, capsys):
    """`gyrowheel codegen --check --model M` reads M's ModelSpec.codegen module (it imported a module
    that had moved). The derivation itself is tested above; here it is replaced by the committed
    text (exit 0) and by a changed one (exit 1, naming the file)."""
    import importlib

    from gyrowheel import models
    from gyrowheel.cli import main

    cg = importlib.import_module(models.get(model).codegen)
    committed = cg.GENERATED_PATH.read_text()
    monkeypatch.setattr(cg, "generate_source", lambda: committed)
    assert main(["codegen", "--check", "--model", model]) == 0
    assert "matches a fresh derivation" in capsys.readouterr().out
    monkeypatch.setattr(cg, "generate_source", lambda: committed + "# changed\n")
    assert main(["codegen", "--check", "--model", model]) == 1
    assert str(cg.GENERATED_PATH) in capsys.readouterr().out
