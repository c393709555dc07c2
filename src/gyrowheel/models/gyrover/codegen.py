"""Generate ``models/gyrover/equations.py``: the derived equations as numba-compiled scalar functions.

The symbolic derivation (``kane.derive``, ~10 s) must not run on every start, so its result is
printed once, with common subexpressions eliminated, into a committed module. A test derives
again and checks the committed code against it. Regenerate with ``gyrowheel codegen``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import sympy as sm
from sympy.printing.pycode import PythonCodePrinter

from .derive import derive

__all__ = ["generate_source", "write", "GENERATED_PATH", "plain_symbols"]

GENERATED_PATH = Path(__file__).resolve().parent / "equations.py"


class _Printer(PythonCodePrinter):
    """math.* calls; x**2 as x*x (numba turns small integer powers into products anyway)."""

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        if e.is_Integer and 1 < int(e) <= 4:
            bs = self.parenthesize(b, 100)
            return "*".join([bs] * int(e))
        if e.is_Integer and -4 <= int(e) < 0:
            bs = self.parenthesize(b, 100)
            return "1.0/(" + "*".join([bs] * (-int(e))) + ")"
        return super()._print_Pow(expr, rational=rational)

    def _print_Mul(self, expr):
        # a divisor x**k (1 < k <= 4) would print as a/x*x...: put the products in parentheses
        factors = sm.Mul.make_args(expr)
        neg = [f for f in factors if f.is_Pow and f.exp.is_Integer and -4 <= int(f.exp) < -1]
        if not neg:
            return super()._print_Mul(expr)
        rest = sm.Mul(*[f for f in factors if f not in neg])
        den = "*".join(self._print_Pow(sm.Pow(f.base, -f.exp, evaluate=False)) for f in neg)
        if rest == 1:
            return f"1.0/({den})"
        return f"{self.parenthesize(rest, 50)}/({den})"


def plain_symbols():
    """Map q_i(t), u_i(t) to plain symbols q1..q5, u1..u3 for printing."""
    m = derive()
    s = m.sym
    rep = {}
    for f in s.q + s.u:
        rep[f] = sm.Symbol(f.func.__name__, real=True)
    return rep


def _function(name: str, args: list, exprs: list, doc: str) -> str:
    pr = _Printer({"standard": "python3"})
    reps, red = sm.cse(exprs, symbols=sm.numbered_symbols("x"), optimizations="basic")
    lines = ["@numba.njit(cache=True)", f"def {name}({', '.join(str(a) for a in args)}):", f'    """{doc}"""']
    for sym, e in reps:
        lines.append(f"    {sym} = {pr.doprint(e)}")
    outs = ", ".join(pr.doprint(e) for e in red)
    lines.append(f"    return ({outs},)" if len(red) == 1 else f"    return ({outs})")
    return "\n".join(lines)


def generate_source() -> str:
    m = derive()
    s = m.sym
    rep = plain_symbols()
    P = lambda e: sm.sympify(e).subs(rep)  # noqa: E731
    q1, q2 = P(s.q[0]), P(s.q[1])
    u1, u2, u3 = (P(x) for x in s.u)
    par = [s.g, s.M, s.Rw, s.I_C, s.I_G, s.Omega]

    f = m.forcing
    udot = [P(f[i] / m.Mtilde[i, i]) for i in range(3)]
    off = [m.Mtilde[i, j] for i in range(3) for j in range(3) if i != j]
    if any(sm.simplify(x) != 0 for x in off):
        raise AssertionError("Mtilde is not diagonal: codegen assumes it is")

    args_udot = [q2, s.q7s, u1, u2, u3, s.q7d, s.q7dd, s.T2s, s.tau_rs, s.tau_ys] + par
    terms = (
        [P(m.Mtilde[i, i]) for i in range(3)]
        + [P(x) for x in m.Ntilde]
        + [P(x) for x in m.Gtilde]
        + [P(x) for x in m.Etilde]
        + [P(x) for x in m.Ftilde]
    )
    args_terms = [q2, s.q7s, u1, u2, u3, s.q7dd] + par
    T2, T1, T0 = m.T_parts
    energy = [P(m.kinetic), P(m.potential), P(m.jacobi)]
    args_energy = [q2, s.q7s, u1, u2, u3, s.q7d] + par
    qdot = [P(x) for x in m.S * sm.Matrix(s.u)]
    args_qdot = [q1, q2, u1, u2, u3, s.Rw]

    # the exact linearisation (model/linear.py): d xdot / d (state, inputs) with friction off,
    # xdot = (q1dot..q5dot, u1dot..u3dot); q3, q4, q5 appear nowhere, so their columns are zero
    # and are left out; q7 is a column because a tilt-rate input moves it (q7dot = T1eq)
    no_friction = {s.tau_rs: 0, s.tau_ys: 0}
    xdot = qdot + [e.subs(no_friction) for e in udot]
    jac_vars = [q1, q2, u1, u2, u3, s.q7s, s.q7d, s.T2s]
    jac = [sm.diff(e, v) for e in xdot for v in jac_vars]
    args_jac = [q1, q2, s.q7s, u1, u2, u3, s.q7d, s.q7dd, s.T2s] + par

    body = [
        _function("udot", args_udot, udot,
                  "(u1dot, u2dot, u3dot) in rad/s^2: Mtilde^-1 (Etilde tau + Ftilde tau_f - Ntilde - Gtilde)."),
        _function("terms", args_terms, terms,
                  "Flattened (m11, m22, m33, n1, n2, n3, g1, g2, g3, e11, e12, e21, e22, e31, e32, "
                  "f11, f12, f21, f22, f31, f32) of paper Eq. 19."),
        _function("energy", args_energy, energy,
                  "(T, V, h) in J: kinetic (rotor spin included), potential, Jacobi integral T2 - T0 + V."),
        _function("qdot", args_qdot, qdot, "(q1dot, ..., q5dot) = S(q) u (paper Eq. 23-24, 29)."),
        _function("jacobian", args_jac, jac,
                  "d(q1dot..q5dot, u1dot..u3dot) / d(q1, q2, u1, u2, u3, q7, T1eq, T2), friction off, "
                  "row-major 8 x 8 (the exact linearisation; model/linear.py)."),
    ]
    text = "\n\n\n".join(body) + "\n"
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    head = (
        "# Generated by gyrowheel.models.gyrover.codegen from the Kane derivation (gyrowheel.models.gyrover.derive).\n"
        "# Do not edit: regenerate with `gyrowheel codegen`; tests/test_codegen.py checks it.\n"
        f"# sympy {sm.__version__}; body sha256 {digest}\n"
        '"""Numba-compiled right-hand side, Eq. 19 terms, energies and kinematics (generated)."""\n\n'
        "import math\n\nimport numba\n\n\n"
    )
    return head + text


def write(path: Path | None = None) -> Path:
    path = Path(path or GENERATED_PATH)
    src = generate_source()
    tmp = path.with_suffix(".tmp")
    tmp.write_text(src)
    tmp.replace(path)
    return path
