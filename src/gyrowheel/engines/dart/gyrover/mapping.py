"""Paper coordinates <-> the DART skeleton's generalized state, both ways; the only module that converts.

The skeleton (``build.py``) has the coordinates ``[xC, yC, zC, q1, q2, q3, q7, q8]``: the wheel centre
C* in A and the paper's angles themselves, the chain that :mod:`gyrowheel.models.gyrover.chain`
maps (shared with PyBullet's): the model's kinematics plus the engine's contact rim (:class:`Rim`:
the exact cylinder for FCL, DART and ODE, Bullet's rounded one for its detector). With the tilt
and rotor welded (the bare disk, I_G = 0) the skeleton has 6 coordinates (``n_dof``).
"""

from __future__ import annotations

from ....models.gyrover import chain
from ....models.gyrover.chain import N_DOF, Rim
from ....models.gyrover.chain import from_chain as from_engine
from ....models.gyrover.chain import to_chain as to_engine

__all__ = ["Rim", "to_engine", "from_engine", "N_DOF", "roundtrip_error"]


def roundtrip_error(scenario) -> float:
    """Max abs difference of paper -> generalized state -> paper (chain.roundtrip_error) for the
    knife edge, the exact default cylinder and Bullet's rounded one."""
    from .build import DEFAULT_HALF_HEIGHT, detector_margin

    Rw = float(scenario.params.Rw)
    return chain.roundtrip_error(scenario, (Rim(Rw), Rim.cylinder(Rw, DEFAULT_HALF_HEIGHT), Rim.cylinder(
        Rw, DEFAULT_HALF_HEIGHT, detector_margin("bullet", Rw, DEFAULT_HALF_HEIGHT))))
