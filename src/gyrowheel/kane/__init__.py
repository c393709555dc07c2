"""The analytic reference: Kane's equations of the one-wheel robot (docs/derivation.md).

``derive()`` gives the symbolic Mtilde, Ntilde, Gtilde, Etilde, S(q), energy and Jacobi integral
(needs sympy, the ``derive`` extra; ~10 s); ``codegen`` prints them into the committed
``gyrowheel.models.gyrover.equations``; ``integrator`` and ``sim`` integrate them; ``engine`` declares
the reference as the engine ``kane``. The numbers of Eq. 19 are in ``gyrowheel.models.gyrover.eq19``.
"""

__all__ = ["derive"]


def derive():
    """The symbolic derivation (imports sympy; cached per process)."""
    from ..models.gyrover.derive import derive as _derive

    return _derive()
