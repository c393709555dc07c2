"""What a stepper returns from one advance (the engine contract's :class:`Segment`).

In the base layer so that a model's own reference stepper (gyrowheel.models.<name>) can build
one without importing the layers above the models.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["Segment"]


@dataclass
class Segment:
    """States an engine reached in one :meth:`Stepper.advance`, in the paper's coordinates.

    ``t`` (n,) s, increasing, after the previous segment's end; ``x`` (n, 9) rows
    [q1, q2, q3, q4, q5, q7, u1, u2, u3] (rad, m, rad/s); ``extra`` per-row diagnostics (n,).
    Rows are wherever the engine has states: at the requested sample times, at its own steps,
    or both. ``dense``: optional, the engine's own interpolant ``dense(t) -> (9,)`` valid on
    ``dense_span`` (the run loop uses it to locate events and samples there, else cubic
    Hermite between rows). ``failure``: (reason, message) when the engine could not reach the
    target (reason ``"domain"`` or ``"error"``); the rows then end where it got.
    """

    t: np.ndarray
    x: np.ndarray
    extra: dict = field(default_factory=dict)
    dense: Callable[[float], np.ndarray] | None = None
    dense_span: tuple[float, float] | None = None
    failure: tuple[str, str] | None = None
