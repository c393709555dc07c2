"""Print ``equations.py``: the bicycle's derived pieces as numba-compiled scalar functions.

The derivation (:mod:`.derive`, ~20 s) must not run on every start, so its result is printed
once, with common subexpressions eliminated (``sympy.cse``), into a committed module; a test
derives again and checks the committed text against a fresh print. Regenerate with

    python -m gyrowheel.models.whipple.codegen

The printed code calls ``np.sin``/``np.cos``/``np.sqrt`` (not ``math.*``) so that the same
functions also compile for complex arguments: ``linear.py`` differentiates the compiled
right-hand side by the complex step, exact to rounding.
"""

from __future__ import annotations

from pathlib import Path

import sympy as sm

from ...integrate.codegen import NumbaPrinter, function_source, module_source, plain_symbols, write_source
from .derive import DEP, IND, derive
from .packed import OFFSET, T_DELTA, T_PHI, T_THETA

__all__ = ["generate_source", "write", "GENERATED_PATH", "plain"]

GENERATED_PATH = Path(__file__).resolve().parent / "equations.py"


class _Printer(NumbaPrinter):
    """np.* calls; small integer powers as products."""

    paren_powers = True

    def _print_np_func(self, expr):
        return f"np.{expr.func.__name__}({', '.join(self._print(a) for a in expr.args)})"

    _print_sin = _print_cos = _print_tan = _print_np_func

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        if e == sm.S.Half:
            return f"np.sqrt({self._print(b)})"
        if e == -sm.S.Half:
            return f"(1.0/np.sqrt({self._print(b)}))"
        if e.is_Rational and e.q == 2:  # x**(k/2)
            return f"(np.sqrt({self._print(b)})**{int(e.p)})"
        return super()._print_Pow(expr, rational=rational)  # small integer powers as products


def plain() -> dict:
    """Map the coordinates and speeds (functions of t) to plain symbols of the same names."""
    s = derive().sym
    return plain_symbols(s.q + s.u)


def _parameters(used: set) -> list:
    """Lines reading the parameters and inputs the expressions use from the packed array, in its order."""
    return [f"    {pname} = p[{i}]"
            for pname, i in list(OFFSET.items()) + [("T_phi", T_PHI), ("T_delta", T_DELTA), ("T_theta", T_THETA)]
            if pname in used]


def _function(name: str, args: list, exprs: list, doc: str, into: bool = False) -> str:
    """One compiled function: ``return (...)``, or with ``into`` the values written to ``out[i]``
    (a tuple mixing constants and state-dependent values would not index in numba, and the
    array takes the caller's dtype, float or complex)."""
    return function_source(name, args, exprs, doc, _Printer({"standard": "python3"}), _parameters, into)


def generate_source() -> str:
    m = derive()
    s = m.sym
    rep = plain()
    P = lambda e: sm.sympify(e).xreplace(rep)  # noqa: E731
    x, y, psi, phi, thB, delta, thR, thF = (rep[q] for q in s.q)
    u = [rep[ui] for ui in s.u]
    conf = [phi, thB, delta]

    hol = P(m.holonomic)
    Mf = m.mass_matrix
    upper = [P(Mf[i, j]) for i in range(6) for j in range(i, 6)]
    forcing = [P(e) for e in m.forcing]
    # the numeric code needs only these; anything else (x, y, psi, the wheel angles) would be a bug
    allowed = set(conf) | set(u) | {sm.Symbol(n, real=True) for n in OFFSET} | set(s.torques)
    for e in upper + forcing + [P(a) for a in m.constraint_matrix] + [P(a) for a in m.constraint_bias] + [hol]:
        extra = e.free_symbols - allowed
        if extra:
            raise AssertionError(f"unexpected symbols {extra} in the printed equations")

    rates = [P(a) for a in m.contact_rates]
    if any(e.free_symbols - {psi, u[2], u[4], sm.Symbol("rR", real=True)} for e in rates):
        raise AssertionError("the contact rates depend on more than psi, u_theta_B, u_theta_R, rR")
    ud_thB, ud_thR = sm.symbols("ud_theta_B ud_theta_R", real=True)
    rates_dot = [sm.diff(e, psi) * u[0] + sm.diff(e, u[2]) * ud_thB + sm.diff(e, u[4]) * ud_thR for e in rates]
    body = [
        _function("holonomic", conf + ["p"], [hol, sm.diff(hol, thB)],
                  "((Q - P) . n_z, its d/d theta_B) in m, m/rad: zero when the front wheel touches the ground."),
        _function("constraint_matrix", conf + ["p"], [P(a) for a in m.constraint_matrix],
                  "A (3 x 6, row-major): the front contact material point's velocity (y_x, y_y, n_z components) "
                  "= A u, u = (u_psi, u_phi, u_theta_B, u_delta, u_theta_R, u_theta_F).", into=True),
        _function("constraint_bias", conf + u + ["p"], [P(a) for a in m.constraint_bias],
                  "b (3) with d/dt (A u) = A u' + b.", into=True),
        _function("mass_forcing", conf + u + ["p"], upper + forcing,
                  "Kane's equations of the six speeds with the rear wheel rolling, Mf u' = ff: the upper "
                  "triangle of Mf row by row (21), then ff (6), with the torques of p.", into=True),
        _function("energy", conf + u + ["p"], [P(m.kinetic), P(m.potential)],
                  "(T, V) in J: kinetic energy, and potential energy with V = 0 for mass centres on the ground."),
        _function("contact_rates", [psi, u[2], u[4], "p"], rates,
                  "(x', y') in m/s: the rear contact point's velocity."),
        _function("contact_accelerations", [psi, u[0], u[2], u[4], ud_thB, ud_thR, "p"], rates_dot,
                  "(x'', y'') in m/s^2: the time derivative of contact_rates (psi' = u_psi)."),
    ]
    return module_source(
        body,
        ["Generated by gyrowheel.models.whipple.codegen from the Kane derivation (gyrowheel.models.whipple.derive).",
         "Do not edit: regenerate with `python -m gyrowheel.models.whipple.codegen`;",
         "tests/models/whipple/test_codegen.py checks it against a fresh derivation."],
        f"; independent speeds at {IND}, dependent at {DEP} of u",
        "The Whipple bicycle's printed equations: constraints, Kane's equations, energies (generated).",
        "import numba\nimport numpy as np",
    )


def write(path: Path | None = None) -> Path:
    return write_source(path or GENERATED_PATH, generate_source)


if __name__ == "__main__":
    print(write())
