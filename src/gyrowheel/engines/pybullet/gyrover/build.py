"""The model: the robot as a PyBullet (Featherstone btMultiBody) kinematic chain, URDF from Params.

The chain is rooted at a fixed world link and reaches the wheel centre C* through three
prismatic joints, so that the carrier *is* the lean frame B (docs/engines/pybullet.md):

    world --x (prismatic, a_x)--> slide_x --y (prismatic, a_y)--> slide_y
      --z (prismatic, a_z)--> slide_z (at C*)
      --heading (revolute, a_z)--> heading (frame H, at C*)
      --lean (revolute, -x of B0 = -h1; origin rpy = (pi/2, 0, 0) turns H into B0)--> carrier (B)
          carrier: point mass Mp at C* (the driving unit; it leans and turns, never pitches)
          --wheel (revolute, +z = b3)--> wheel (frame C): Mw, I_C, I_C, 2 I_C; the contact shape
          --tilt (revolute, -x = -b1)--> gimbal (frame F): massless (tiny, see below)
              --rotor (revolute, +z = f3)--> rotor (frame G): Mg, I_G, I_G, 2 I_G

Joint coordinates against the paper's (docs/conventions.md): ``[xC, yC, zC, q1, q2, q3, q7, q8]``, the
centre's position and the paper's angles themselves (the axis signs are chosen for that).
``mapping.py`` is the only module that uses this.

What PyBullet needs beyond the analytic model (docs/engines/pybullet.md, "The model"):

* links without mass in the model (the three slides, the heading link, the gimbal) have mass 0
  and inertia 0 (``TINY_MASS``, ``TINY_INERTIA``): PyBullet accepts exact zeros when loaded
  with URDF_USE_INERTIA_FROM_FILE, and the mass-matrix test shows they add nothing; the carrier
  is a point mass (zero inertia);
* the bare disk (``I_G = 0``): the tilt and rotor joints become ``fixed`` and the rotor a point
  mass Mg at the centre, so there is no spin coordinate with zero inertia (a singular joint in
  the articulated-body algorithm); the chain keeps its 8 links;
* the contact rim is a ``<cylinder>`` about b3, loaded with URDF_USE_IMPLICIT_CYLINDER (else a
  32-gon hull). PyBullet adds a fixed ``BULLET_MARGIN`` = 1 mm collision margin to every convex
  shape, taken out of the core and swept around it: the cylinder of half-height h is a band of
  half-width h - 1 mm at radius Rw - 1 mm rounded by a 1 mm torus; h = 1 mm (the default) is the
  thinnest valid one. ``contact="mesh"`` (a polygon prism, convex hull) and ``"capsules"`` (a
  sphere-swept polygon) are the measured alternatives.

Joint limits: the prismatic joints get ``lower > upper`` (PyBullet creates a limit
constraint only when lower <= upper); revolutes are ``continuous``. ``velocity`` is written
high, but the engine clamps joint speeds by btMultiBody's own maxCoordinateVelocity (100 rad/s
by default), which build() raises with changeDynamics(maxJointVelocity=...).

Floats are written with ``repr`` so the model carries the parameters exactly.
"""

from __future__ import annotations

from ....models.gyrover import MODEL_FILE_HEADER as HEADER
from ....models.gyrover.bodies import mass_and_diagonal as _mi
from ....models.gyrover.params import DEFAULTS, Params

__all__ = ["urdf", "JOINTS", "LINKS", "TINY_MASS", "TINY_INERTIA", "CONTACTS", "DEFAULT_HALF_HEIGHT", "DEFAULT_RIM_OFFSET", "BULLET_MARGIN",
           "mesh_obj"]

# joint names in chain order (PyBullet joint index 0..7, link index = joint index)
JOINTS = ("x", "y", "z", "heading", "lean", "wheel", "tilt", "rotor")
LINKS = ("slide_x", "slide_y", "slide_z", "heading", "carrier", "wheel", "gimbal", "rotor")
WHEEL, TILT, ROTOR = 5, 6, 7

TINY_MASS = 0.0  # kg, links that the analytic model has no mass for (accepted as 0 with inertia from file)
TINY_INERTIA = 0.0  # kg m^2
CONTACTS = ("cylinder", "mesh", "capsules")
BULLET_MARGIN = 1e-3  # m: PyBullet puts this collision margin on every convex shape (not settable)
DEFAULT_HALF_HEIGHT = 1e-3  # m, contact cylinder half-height = the margin: the thinnest valid cylinder
DEFAULT_RIM_OFFSET = 0.0  # m, cylinder radius - Rw
_HALF_PI = "1.5707963267948966"
_BIG = "1e9"


def _f(x: float) -> str:
    return repr(float(x))


def _inertial(mass: float, ixx: float, iyy: float, izz: float) -> str:
    return (f'    <inertial>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="{_f(mass)}"/>\n'
            f'      <inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0" '
            f'izz="{_f(izz)}"/>\n    </inertial>\n')


def _tiny() -> str:
    return _inertial(TINY_MASS, TINY_INERTIA, TINY_INERTIA, TINY_INERTIA)


def _link(name: str, inertial: str, extra: str = "", comment: str = "") -> str:
    c = f"  <!-- {comment} -->\n" if comment else ""
    return f'{c}  <link name="{name}">\n{inertial}{extra}  </link>\n'


def _joint(name: str, kind: str, parent: str, child: str, axis: str, rpy: str = "0 0 0",
           comment: str = "") -> str:
    c = f"  <!-- {comment} -->\n" if comment else ""
    s = (f'{c}  <joint name="{name}" type="{kind}">\n'
         f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
         f'    <origin xyz="0 0 0" rpy="{rpy}"/>\n')
    if kind != "fixed":
        s += f'    <axis xyz="{axis}"/>\n'
        s += '    <dynamics damping="0.0" friction="0.0"/>\n'
    if kind == "prismatic":  # lower > upper: no limit constraint (see the module docstring)
        s += f'    <limit lower="1.0" upper="-1.0" effort="{_BIG}" velocity="{_BIG}"/>\n'
    elif kind == "continuous":
        s += f'    <limit effort="{_BIG}" velocity="{_BIG}"/>\n'
    return s + "  </joint>\n"


def _collision(params: Params, contact: str, half_height: float, rim_offset: float, mesh_path: str | None,
               capsules: int = 256) -> str:
    if contact == "capsules":  # a sphere-swept polygon: capsules of radius half_height along the chords
        import math

        r = half_height
        Rv = params.Rw + rim_offset - r  # vertex radius: the swept envelope reaches Rw at the vertices
        chord = 2.0 * Rv * math.sin(math.pi / capsules)
        out = []
        for k in range(capsules):
            th = 2.0 * math.pi * (k + 0.5) / capsules
            rm = Rv * math.cos(math.pi / capsules)
            out.append(f'    <collision>\n      <origin xyz="{rm * math.cos(th)!r} {rm * math.sin(th)!r} 0" '
                       f'rpy="{-math.pi / 2!r} 0 {th!r}"/>\n'
                       f'      <geometry><capsule radius="{r!r}" length="{chord!r}"/></geometry>\n    </collision>\n')
        return "".join(out)
    if contact == "cylinder":
        geom = f'<cylinder radius="{_f(params.Rw + rim_offset)}" length="{_f(2.0 * half_height)}"/>'
    elif contact == "mesh":
        geom = f'<mesh filename="{mesh_path or "gyrowheel_rim.obj"}" scale="1 1 1"/>'
    else:
        raise ValueError(f"contact {contact!r}: choose one of {', '.join(CONTACTS)}")
    return (f'    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <geometry>{geom}</geometry>\n'
            f'    </collision>\n')


def mesh_obj(params: Params, half_height: float, n: int = 256, radius: float | None = None) -> str:
    """A thin prism on a regular n-gon of circumradius ``radius`` (default Rw; Wavefront OBJ, the
    'mesh' option). PyBullet turns it into a convex hull (plus its 1 mm margin); the n-gon's
    lowest point rises and falls by radius (1 - cos(pi / n)) as the wheel rolls (13 um for
    n = 256 at 0.17 m)."""
    import math

    R = params.Rw if radius is None else radius

    lines = ["# gyrowheel contact rim: regular polygon prism"]
    for z in (-half_height, half_height):
        for k in range(n):
            a = 2 * math.pi * k / n
            lines.append(f"v {R * math.cos(a)!r} {R * math.sin(a)!r} {z!r}")
    lines.append("f " + " ".join(str(k + 1) for k in range(n)))
    lines.append("f " + " ".join(str(n + k + 1) for k in reversed(range(n))))
    for k in range(n):
        a, b = k + 1, (k + 1) % n + 1
        lines.append(f"f {a} {b} {b + n} {a + n}")
    return "\n".join(lines) + "\n"


def urdf(params: Params = DEFAULTS, *, contact: str = "cylinder", half_height: float = DEFAULT_HALF_HEIGHT,
         rim_offset: float = DEFAULT_RIM_OFFSET, mesh_path: str | None = None, floating: bool = False,
         carrier_inertia: float = 0.0, capsules: int = 256) -> str:
    """The URDF text of the chain for ``params`` (see the module docstring).

    ``floating=True`` gives the measured alternative (docs/engines/pybullet.md): the carrier is a
    floating base (6 DOF) carrying wheel, tilt and rotor; its pitch about the axle is then free.
    ``carrier_inertia`` (kg m^2, about each carrier axis) is 0 in the model; the floating variant
    needs one (a point-mass carrier that may pitch makes the mass matrix singular)."""
    p = params
    bare = p.I_G == 0.0
    rotor_kind = "fixed" if bare else "continuous"
    head = [
        '<?xml version="1.0"?>\n',
        f"<!-- {HEADER} -->\n",
    ]
    if floating:
        head += [
            "<!-- gyrowheel PyBullet model, floating-base variant: the carrier is the base (6 DOF, pitch free);\n"
            f"     params {p.as_dict()}; contact {contact}, half-height {half_height!r} m, rim offset {rim_offset!r} m. -->\n",
            '<robot name="gyrowheel_pybullet_floating">\n',
        ]
        chain = []
    else:
        head += [
            "<!-- gyrowheel PyBullet model: fixed-base chain x, y, z, heading, lean -> carrier = lean frame B;\n"
            f"     params {p.as_dict()}; contact {contact}, half-height {half_height!r} m, rim offset {rim_offset!r} m;\n"
            "     joint coordinates = [xC, yC, zC, q1, q2, q3, q7, q8] (docs/conventions.md, docs/engines/pybullet.md).\n"
            "     Load with URDF_USE_INERTIA_FROM_FILE | URDF_USE_IMPLICIT_CYLINDER; build() also zeroes damping,\n"
            "     disables the default velocity motors and raises maxJointVelocity. -->\n",
            '<robot name="gyrowheel_pybullet">\n',
        ]
        chain = [
            '  <!-- inertial frame A; the ground plane z = 0 is a separate body -->\n',
            '  <link name="world"/>\n',
            _joint("x", "prismatic", "world", "slide_x", "1 0 0", comment="xC: the centre along a_x"),
            _link("slide_x", _tiny()),
            _joint("y", "prismatic", "slide_x", "slide_y", "0 1 0", comment="yC: the centre along a_y"),
            _link("slide_y", _tiny()),
            _joint("z", "prismatic", "slide_y", "slide_z", "0 0 1", comment="zC: the centre's height"),
            _link("slide_z", _tiny()),
            _joint("heading", "continuous", "slide_z", "heading", "0 0 1", comment="q1 about a_z"),
            _link("heading", _tiny(), comment="frame H"),
            _joint("lean", "continuous", "heading", "carrier", "-1 0 0", rpy=f"{_HALF_PI} 0 0",
                   comment="q2: B = B0 turned by -q2 about b1 (B0 = H turned by +90 deg about h1)"),
        ]
    body = [
        _link("carrier", _inertial(_mi(p, "carrier")[0], carrier_inertia, carrier_inertia, carrier_inertia),
              comment="frame B: the driving unit, point mass Mp at C*"),
        _joint("wheel", "continuous", "carrier", "wheel", "0 0 1", comment="q3 about b3; T2 acts here"),
        _link("wheel", _inertial(*_mi(p, "wheel")),
              _collision(p, contact, half_height, rim_offset, mesh_path, capsules), comment="frame C: thin disk Mw, I_C, I_C, 2 I_C"),
        _joint("tilt", rotor_kind, "carrier", "gimbal", "-1 0 0",
               comment="q7: F = B turned by -q7 about b1" + (" (fixed: I_G = 0)" if bare else "")),
        _link("gimbal", _tiny(), comment="frame F: massless gimbal"),
        _joint("rotor", rotor_kind, "gimbal", "rotor", "0 0 1",
               comment="q8 about f3, q8dot = Omega" + (" (fixed: I_G = 0)" if bare else "")),
        _link("rotor", _inertial(*_mi(p, "rotor")),
              comment="frame G: rotor Mg, I_G, I_G, 2 I_G" + (" (point mass: I_G = 0)" if bare else "")),
        "</robot>\n",
    ]
    return "".join(head + chain + body)
