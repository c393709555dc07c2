"""The bicycle's state row <-> the DART skeleton's generalized state: the only place where this
engine converts the bicycle's states.

The skeleton (``build.py``): a translational joint carries the rear wheel centre, then the joints
yaw, roll, pitch (Meijaard's R_B = Rz(yaw) Rx(roll) Ry(pitch)); the rear wheel, the front frame
(steer) and the front wheel are hinged below::

    jpos = [X, Y, Z, yaw, roll, pitch, rear_wheel, steer, front_wheel]      (9 coordinates)
    jvel = d/dt jpos

(X, Y, Z) is C_R in DART's world (x forward, y left, z up): p_dart = C p_meijaard, C = diag(1, -1, -1).

The rims are thin cylinders (:class:`Rim`: a flat band of half-width hh along the axle at radius
R, its edges rounded by rho with Bullet's detector). ``to_engine`` takes the positions from
:func:`gyrowheel.models.whipple.geometry.bodies` and the velocities from
:func:`gyrowheel.models.whipple.kinematics.velocities` (the model's own dependent rates), puts
C_R at the height where the *engine's* rear rim touches the ground (the knife edge's
rR cos(roll) + hh |sin roll| with the exact cylinder) and gives it the velocity that leaves
that rim's material contact point at rest; the angles and rates are the model's. ``from_engine``
reads the angles and the independent speeds off the joints (never wrapped) and the rear contact
point (x, y) as the knife edge's: rR from C_R down the yawed-and-rolled frame (independent of
C_R's height, so the round trip is exact). The diagnostics are the knife edges' of
:func:`geometry.knife_edge_contacts` on :func:`geometry.chain_poses` of the engine's state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ....models.whipple import geometry as geo
from ....models.whipple import kinematics as kin
from .build import WHIPPLE_HALF_HEIGHT, C

__all__ = ["C", "N_DOF", "J", "Rim", "rims", "to_engine", "from_engine", "poses", "contact_diagnostics",
           "roundtrip_error"]

N_DOF = 9
J = {"x": 0, "y": 1, "z": 2, "yaw": 3, "roll": 4, "pitch": 5, "rear_wheel": 6, "steer": 7, "front_wheel": 8}
_ROW = ("x", "y", "yaw", "roll", "pitch", "steer", "rear_wheel", "front_wheel")


@dataclass(frozen=True)
class Rim:
    """A wheel's contact rim as DART's detector sees it: a flat band of half-width ``hh`` (along the
    axle) at radius ``R``, its edges swept by a ball of radius ``rho`` (Bullet's margin; 0 for FCL,
    DART, ODE). The exact cylinder of radius r and half-height h is ``Rim.cylinder(r, h)``, the
    knife edge ``Rim(r)``."""

    R: float
    hh: float = 0.0
    rho: float = 0.0

    @classmethod
    def cylinder(cls, radius: float, half_height: float, margin: float = 0.0) -> "Rim":
        return cls(radius - margin, max(half_height - margin, 0.0), margin)

    def offset(self, axle):
        """The rim's lowest point relative to the wheel centre (N, 3), Meijaard's axes (z down),
        for unit axles (N, 3): R along the wheel plane's steepest descent, hh along the axle
        towards the ground, rho straight down."""
        axle = np.atleast_2d(axle)
        down = np.array([0.0, 0.0, 1.0])
        g = down - axle[:, 2:3] * axle
        n = np.linalg.norm(g, axis=1, keepdims=True)
        g = np.where(n > 1e-12, g / np.where(n > 1e-12, n, 1.0), down)
        s = np.where(axle[:, 2:3] >= 0.0, 1.0, -1.0)
        return self.R * g + self.hh * s * axle + self.rho * down


def rims(params, half_height: float, rim_offset: float = 0.0, margin: float = 0.0) -> tuple:
    """(rear, front) :class:`Rim` of the contact cylinders (``margin``: build.detector_margin's)."""
    return (Rim.cylinder(params.rR + rim_offset, half_height, margin),
            Rim.cylinder(params.rF + rim_offset, half_height, margin))


def to_engine(row, params, rear_rim: Rim | None = None):
    """(jpos (9,), jvel (9,)) of one state row (x, y, yaw, roll, pitch, steer, rear_wheel,
    front_wheel, roll_rate, rear_wheel_rate, steer_rate): the pitch and the yaw, pitch and front
    wheel rates the model's own (kinematics.velocities), C_R where the engine's rear rim
    (``rear_rim``; default the knife edge) touches the ground, moving so that the rim's material
    contact point is at rest."""
    row = np.asarray(row, dtype=float)
    v = kin.velocities(row, params)
    rim = rear_rim or Rim(params.rR)
    off = rim.offset(v["R_B"][:, 1])[0]
    c_r = np.array(v["C_R"], dtype=float)
    c_r[2] = -off[2]  # the rim's lowest point on the ground (z down)
    v_cr = -np.cross(v["w_R"], off)  # the rim's material contact point at rest
    jpos = np.empty(N_DOF)
    jpos[0:3] = C @ c_r
    yaw_d, roll_d, pitch_d, steer_d, rear_d, front_d = v["rates"]
    jpos[3:] = (row[2], row[3], v["pitch"], row[6], row[5], row[7])
    jvel = np.empty(N_DOF)
    jvel[0:3] = C @ v_cr
    jvel[3:] = (yaw_d, roll_d, pitch_d, rear_d, steer_d, front_d)
    return jpos, jvel


def _rear_contact(jpos, params):
    """(N, 3) Meijaard coordinates of the rear knife edge's contact: rR from C_R along the
    yawed-and-rolled frame's z (down)."""
    q = np.atleast_2d(jpos)
    c_r = q[:, 0:3] @ C  # C is its own inverse (and symmetric)
    yaw, roll = q[:, 3], q[:, 4]
    down = np.column_stack([np.sin(yaw) * np.sin(roll), -np.cos(yaw) * np.sin(roll), np.cos(roll)])
    return c_r + params.rR * down


def from_engine(jpos, jvel, params) -> np.ndarray:
    """State rows (N, 11) of N engine states: the joint readings, the rear contact point's (x, y)
    (:func:`_rear_contact`) and the independent speeds (roll, rear wheel and steer rates)."""
    q = np.atleast_2d(jpos)
    u = np.atleast_2d(jvel)
    p_r = _rear_contact(q, params)
    out = np.empty((len(q), 11))
    out[:, 0], out[:, 1] = p_r[:, 0], p_r[:, 1]
    for i, name in enumerate(_ROW[2:], start=2):
        out[:, i] = q[:, J[name]]
    out[:, 8] = u[:, J["roll"]]
    out[:, 9] = u[:, J["rear_wheel"]]
    out[:, 10] = u[:, J["steer"]]
    return out


def poses(jpos, jvel, params) -> dict:
    """Meijaard-frame poses and velocities of N engine states (geometry.chain_poses: the centre's
    height and velocity the engine's own, no rolling constraint imposed)."""
    q = np.atleast_2d(jpos)
    u = np.atleast_2d(jvel)
    return geo.chain_poses(q[:, 0:3] @ C, u[:, 0:3] @ C, q, u, J, params)


def contact_diagnostics(jpos, jvel, params, rear_rim: Rim | None = None, front_rim: Rim | None = None) -> dict:
    """Per wheel (``rear_``, ``front_``) the knife edge's ``slip`` (m/s) and ``penetration`` (m,
    geometry.knife_edge_contacts; the harness's ``slip``, ``penetration`` the larger of the two)
    and the engine rim's ``gap`` (m, its lowest point above the ground)."""
    P = poses(jpos, jvel, params)
    out = geo.knife_edge_contacts(P, params)
    for w, centre, R, r, rim in (("rear", P["C_R"], P["R_B"], params.rR, rear_rim),
                                 ("front", P["C_F"], P["R_H"], params.rF, front_rim)):
        off = (rim or Rim(r)).offset(R[:, :, 1])
        out[f"{w}_gap"] = -(centre[:, 2] + off[:, 2])
    return out


def roundtrip_error(scenario) -> float:
    """Max abs difference of state rows mapped to the generalized state and back (the knife edge
    and the default rim): the scenario's initial state and two asymmetric ones
    (models/whipple/scenario.py: roundtrip_states)."""
    from ....contract import roundtrip_states

    q, u = roundtrip_states(scenario)
    par = scenario.params
    err = 0.0
    for rim in (None, rims(par, WHIPPLE_HALF_HEIGHT)[0]):
        for i in range(len(q)):
            row = np.concatenate([q[i], u[i]])
            jpos, jvel = to_engine(row, par, rim)
            back = from_engine(jpos, jvel, par)[0]
            err = max(err, float(np.abs(back - row).max()))
    return err
