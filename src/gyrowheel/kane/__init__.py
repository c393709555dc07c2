"""The analytic reference: Kane's equations of the one-wheel robot (docs/derivation.md).

``derive()`` gives the symbolic Mtilde, Ntilde, Gtilde, Etilde, S(q), energy and Jacobi integral
(sympy, ~10 s); ``eq19()``, ``S_matrix()``, ``energies_at()`` give them as numbers from the
committed generated code; the engine ``kane`` (gyrowheel.engines) integrates them.
"""

from .numeric import Eq19, S_matrix, energies_at, eq19

__all__ = ["eq19", "Eq19", "S_matrix", "energies_at", "derive"]


def derive():
    """The symbolic derivation (imports sympy; cached per process)."""
    from .derive import derive as _derive

    return _derive()
