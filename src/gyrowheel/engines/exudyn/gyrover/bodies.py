"""The robot's masses and inertias read back from Exudyn's kinematic tree (EngineSpec.bodies)."""

from __future__ import annotations

import numpy as np

from ....contract import BodyPart


def read_bodies(stepper) -> list:
    mbs, oKT, lay = stepper.model.mbs, stepper.model.oKT, stepper.lay
    masses = np.asarray(mbs.GetObjectParameter(oKT, "linkMasses"), dtype=float)
    inertias = [np.asarray(J, dtype=float) for J in mbs.GetObjectParameter(oKT, "linkInertiasCOM")]
    # the lean link "theta" is the carrier; the bare disk welds the rotor's point mass onto it
    carries = {"theta": ("carrier",) if lay.rotor else ("carrier", "rotor"), "phi": ("wheel",), "spin": ("rotor",)}
    return [BodyPart(n, carries.get(n, ()), float(masses[i]), inertias[i]) for i, n in enumerate(lay.names)]
