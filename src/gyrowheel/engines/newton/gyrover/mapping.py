"""Paper coordinates <-> the Newton model's generalized state, both ways; the only module that converts.

The model (``build.py``) has the coordinates ``[xC, yC, zC, q1, q2, q3, q7, q8]``: the wheel centre
C* in A and the paper's angles themselves, so the mapping is the geometry of
``gyrowheel.models.gyrover.kinematics`` plus the shape of the engine's contact rim:

The chain is :mod:`gyrowheel.models.gyrover.chain`'s (shared with PyBullet's and DART's), its rim
an ellipsoid (``chain.EllipsoidRim``) or a sharp cylinder (``chain.Rim.cylinder``) about b3:

* to the engine: C* horizontally at P + Rw b2 (:func:`kinematics.centre`); its height such that
  the rim just touches z = 0; the rates q1dot,
  q2dot, q3dot of :func:`kinematics.body_velocities`; v(C*) such that the wheel's material point
  at the rim's lowest point is at rest; the tilt q7, q7dot from the inputs; the rotor angle q8
  and its rate Omega relative to the gimbal.
* back: q1, q2, q3, q7 as they are (generalized coordinates are never wrapped); P = C* - Rw b2
  gives q4, q5 (exactly the inverse of the above); w_C = q1dot a_z - q2dot b1 + q3dot b3
  projected on B gives u1, u2, u3; ``slip`` is the horizontal speed of the wheel's material point
  at the rim's lowest point, ``penetration`` = Rw cos q2 - z(C*) (as
  :func:`kinematics.contact_slip` defines it; it includes the rim's geometric offset, :meth:`Rim.dz`).

Newton holds the state in float32: this module works in float64 and the stepper rounds once
when it writes the state to the device (``sim.py``). With the rotor welded (the bare disk,
I_G = 0) the model has 6 coordinates (``n_dof``).
"""

from __future__ import annotations

from ....models.gyrover import chain
from ....models.gyrover.chain import N_DOF
from ....models.gyrover.chain import from_chain as from_engine
from ....models.gyrover.chain import to_chain as to_engine

__all__ = ["Rim", "to_engine", "from_engine", "N_DOF", "roundtrip_error"]


def Rim(R: float, hw: float = 0.0, kind: str = "ellipsoid"):
    """The engine's contact rim about b3, radius ``R``, half-width ``hw`` along b3: an
    ``ellipsoid`` (semi-axes R, R, hw: ``chain.EllipsoidRim``) or a ``cylinder`` (a flat band of
    half-width hw, sharp edges: ``chain.Rim.cylinder``). The knife edge is ``Rim(Rw)``."""
    if hw == 0.0:
        return chain.Rim(R)
    return chain.Rim.cylinder(R, hw) if kind == "cylinder" else chain.EllipsoidRim(R, hw)


def roundtrip_error(scenario) -> float:
    """Max abs difference of paper -> generalized state -> paper (chain.roundtrip_error) for the
    knife edge and the default ellipsoid and cylinder rims."""
    from .build import DEFAULT_HALF_WIDTH

    Rw = float(scenario.params.Rw)
    return chain.roundtrip_error(scenario, (Rim(Rw), Rim(Rw, DEFAULT_HALF_WIDTH, "ellipsoid"),
                                            Rim(Rw, DEFAULT_HALF_WIDTH, "cylinder")))
