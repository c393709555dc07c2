"""The robot as a Pinocchio kinematic chain in minimal coordinates: URDF from Params, and the model.

The chain is rooted at the contact point P on the ground (docs/engines/pinocchio.md):

    world --contact_x (prismatic, a_x)--> slider_x --contact_y (prismatic, a_y)--> slider_y
      --heading (revolute, a_z)--> heading (frame H, at P)
      --lean (revolute, x of B0 = h1; origin rpy = (pi/2, 0, 0) turns H into B0)--> carrier (frame B, at P)
          carrier: point mass Mp at C* = P + Rw b2 (the driving unit)
          --wheel (revolute, b3, origin at C*)--> wheel (frame C): Mw, I_C, I_C, 2 I_C
          --tilt (revolute, b1, origin at C*)--> gimbal (frame F): massless
              --rotor (revolute, f3)--> rotor (frame G): Mg, I_G, I_G, 2 I_G

Every joint axis is +x, +y or +z of its frame, so Pinocchio makes them PX, PY, RZ, RX, RZ, RX,
RZ with one coordinate each (URDF ``revolute`` with huge limits, not ``continuous``, which
would give the two-coordinate unbounded joint). Joint angles against the paper's (docs/conventions.md):
``[q4, q5, q1, -q2, q3, -q7, q8]``; ``mapping.py`` is the only place that uses this.

Floats are written with ``repr`` so that the model carries the parameters exactly.
:func:`build_model` parses that text with Pinocchio (imported only there).
"""

from __future__ import annotations

import numpy as np

from ....models.gyrover import MODEL_FILE_HEADER as HEADER
from ....models.gyrover.bodies import mass_and_diagonal as _mi
from ....models.gyrover.params import DEFAULTS, Params

__all__ = ["urdf", "build_model", "LINKS", "JOINTS"]

# joint names in chain order (= Pinocchio joint ids 1..7)
JOINTS = ("contact_x", "contact_y", "heading", "lean", "wheel", "tilt", "rotor")
LINKS = ("world", "slider_x", "slider_y", "heading", "carrier", "wheel", "gimbal", "rotor")

_LIMIT = 1e9  # joint limits are never used by the dynamics; revolute keeps nq = 1 per joint
_HALF_PI = "1.5707963267948966"


def _f(x: float) -> str:
    return repr(float(x))


def _inertial(mass: float, ixx: float, iyy: float, izz: float, xyz: str = "0 0 0") -> str:
    return (f'    <inertial>\n      <origin xyz="{xyz}" rpy="0 0 0"/>\n      <mass value="{_f(mass)}"/>\n'
            f'      <inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0" '
            f'izz="{_f(izz)}"/>\n    </inertial>\n')


def _link(name: str, inertial: str = "", comment: str = "") -> str:
    c = f"  <!-- {comment} -->\n" if comment else ""
    if not inertial:
        return f'{c}  <link name="{name}"/>\n'
    return f'{c}  <link name="{name}">\n{inertial}  </link>\n'


def _joint(name: str, kind: str, parent: str, child: str, axis: str, xyz: str = "0 0 0",
           rpy: str = "0 0 0", comment: str = "") -> str:
    c = f"  <!-- {comment} -->\n" if comment else ""
    return (f'{c}  <joint name="{name}" type="{kind}">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>\n    <axis xyz="{axis}"/>\n'
            f'    <limit lower="{-_LIMIT:g}" upper="{_LIMIT:g}" effort="0" velocity="{_LIMIT:g}"/>\n'
            f'  </joint>\n')


def urdf(params: Params = DEFAULTS) -> str:
    """The URDF text of the chain for ``params`` (see the module docstring)."""
    p = params
    Rw = _f(p.Rw)
    centre = f"0 {Rw} 0"  # C* in the carrier frame B: P + Rw b2
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- {HEADER} -->\n",
        "<!-- gyrowheel Pinocchio model: minimal-coordinate chain rooted at the contact point P;\n"
        f"     params {p.as_dict()};\n"
        "     joint angles = [q4, q5, q1, -q2, q3, -q7, q8] (docs/conventions.md, docs/engines/pinocchio.md).\n"
        "     Rolling is imposed by projection onto the paper's speeds u1, u2, u3, not by the file. -->\n",
        '<robot name="gyrowheel_pinocchio">\n',
        _link("world", comment="inertial frame A; the ground is z = 0"),
        _joint("contact_x", "prismatic", "world", "slider_x", "1 0 0", comment="q4: P along a_x"),
        _link("slider_x"),
        _joint("contact_y", "prismatic", "slider_x", "slider_y", "0 1 0", comment="q5: P along a_y"),
        _link("slider_y"),
        _joint("heading", "revolute", "slider_y", "heading", "0 0 1", comment="q1: heading about a_z"),
        _link("heading", comment="frame H at P"),
        _joint("lean", "revolute", "heading", "carrier", "1 0 0", rpy=f"{_HALF_PI} 0 0",
               comment="angle -q2 about h1; rpy turns H into the upright B0 (b2 = a_z)"),
        _link("carrier", _inertial(*_mi(p, "carrier"), centre),
              comment="frame B at P (b1 heading, b2 P to C*, b3 axle); driving unit: point mass Mp at C*"),
        _joint("wheel", "revolute", "carrier", "wheel", "0 0 1", xyz=centre,
               comment="q3: wheel about the axle b3, T2 acts here (reaction on the carrier)"),
        _link("wheel", _inertial(*_mi(p, "wheel")),
              comment="frame C at C*: thin disk, I_C = Mw Rw^2 / 4 about a diameter"),
        _joint("tilt", "revolute", "carrier", "gimbal", "1 0 0", xyz=centre,
               comment="angle -q7 about b1 (prescribed)"),
        _link("gimbal", comment="frame F at C*, massless"),
        _joint("rotor", "revolute", "gimbal", "rotor", "0 0 1",
               comment="q8 about f3, q8dot = Omega (prescribed)"),
        _link("rotor", _inertial(*_mi(p, "rotor")),
              comment="frame G at C*: thin rotor, I_G = Mg Rg^2 / 4 (0 for the bare disk)"),
        "</robot>\n",
    ]
    return "".join(out)


def build_model(params: Params = DEFAULTS):
    """(Pinocchio model, URDF text) of the chain for ``params``, parsed from :func:`urdf`'s
    string, with gravity (0, 0, -g)."""
    import pinocchio as pin

    text = urdf(params)
    model = pin.buildModelFromXML(text)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -params.g]), np.zeros(3))
    return model, text
