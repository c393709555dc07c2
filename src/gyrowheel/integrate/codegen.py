"""Printing derived sympy expressions as a committed module of numba-compiled scalar functions:
the model-independent part of each model's ``codegen`` (the models' ``equations.py``).

A model's codegen derives its expressions and picks what to print; this module prints them:
:class:`NumbaPrinter` (small integer powers as products), :func:`function_source` (one
``@numba.njit(cache=True)`` function, common subexpressions eliminated with ``sympy.cse``),
:func:`module_source` (the functions under a header stamped with the sympy version and a digest
of the body) and :func:`write_source` (replaces the file atomically). The printed text is
compared with the committed files by tests, so any change here must print the same text.

Needs sympy (the ``derive`` extra); nothing imports this module at run time.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Callable

import sympy as sm
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["NumbaPrinter", "plain_symbols", "function_source", "module_source", "write_source"]


class NumbaPrinter(PythonCodePrinter):
    """Python code for numba: x**k and x**-k with 1 <= |k| <= 4 (k != 1) as products,
    ``x*x`` and ``1.0/(x*x)``, or with :attr:`paren_powers` ``(x*x)`` and ``(1.0/(x*x))``;
    other powers as :class:`PythonCodePrinter` prints them."""

    paren_powers = False

    def _print_small_power(self, b, e):
        """The product for an integer power e of b in [-4, -1] or [2, 4], else None."""
        if e.is_Integer and 1 < int(e) <= 4:
            s = "*".join([self.parenthesize(b, 100)] * int(e))
            return f"({s})" if self.paren_powers else s
        if e.is_Integer and -4 <= int(e) < 0:
            s = "1.0/(" + "*".join([self.parenthesize(b, 100)] * (-int(e))) + ")"
            return f"({s})" if self.paren_powers else s
        return None

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        s = self._print_small_power(b, e)
        return s if s is not None else super()._print_Pow(expr, rational=rational)


def plain_symbols(functions) -> dict:
    """Map functions of t (such as q_i(t), u_i(t)) to real symbols of the same names, for printing."""
    return {f: sm.Symbol(f.func.__name__, real=True) for f in functions}


def function_source(name: str, params: list, exprs: list, doc: str, printer: PythonCodePrinter,
                    prelude: Callable[[set], list] | None = None, into: bool = False) -> str:
    """One compiled function ``name(*params)`` of the expressions ``exprs``, common subexpressions
    eliminated (``x0, x1, ...``): ``return (...)``, or with ``into`` the values written to
    ``out[i]`` (``out`` appended to the parameters). ``prelude``, given the names of the free
    symbols the printed expressions use, returns lines to put before the subexpressions (such
    as reading parameters from an array)."""
    reps, red = sm.cse(exprs, symbols=sm.numbered_symbols("x"), optimizations="basic")
    names = [str(a) for a in params] + (["out"] if into else [])
    lines = ["@numba.njit(cache=True)", f"def {name}({', '.join(names)}):", f'    """{doc}"""']
    if prelude is not None:
        used = set()
        for e in [r for _, r in reps] + list(red):
            used |= {str(a) for a in e.free_symbols}
        lines += prelude(used)
    for sym, e in reps:
        lines.append(f"    {sym} = {printer.doprint(e)}")
    if into:
        lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(red)]
    else:
        outs = ", ".join(printer.doprint(e) for e in red)
        lines.append(f"    return ({outs},)" if len(red) == 1 else f"    return ({outs})")
    return "\n".join(lines)


def module_source(functions: list, comments: list, stamp: str, doc: str, imports: str) -> str:
    """The module text: the ``comments`` lines (without ``# ``), then ``# sympy <version>; body
    sha256 <digest of the functions' text>`` and ``stamp``, the docstring ``doc``, the
    ``imports`` block and the functions."""
    text = "\n\n\n".join(functions) + "\n"
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    head = "".join(f"# {c}\n" for c in comments) + f"# sympy {sm.__version__}; body sha256 {digest}{stamp}\n"
    return head + f'"""{doc}"""\n\n' + imports + "\n\n\n" + text


def write_source(path: Path, generate: Callable[[], str]) -> Path:
    """Write ``generate()`` to ``path`` (through a temporary file beside it, then a rename)."""
    path = Path(path)
    src = generate()
    tmp = path.with_suffix(".tmp")
    tmp.write_text(src)
    tmp.replace(path)
    return path
