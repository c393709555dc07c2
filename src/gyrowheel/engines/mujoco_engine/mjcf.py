"""MJCF of the one-wheel robot, generated from :class:`gyrowheel.params.Params`.

``robot_xml(params, **options)`` is the robot (models/mjcf/gyrowheel.xml), ``scene_xml(params,
**options)`` the scene that includes it and adds the floor and the simulation options
(models/mjcf/scene.xml): the mujoco_menagerie layout. The registry in gyrowheel/models.py
calls both with the paper's parameters and the engine's default options; the engine compiles
the same two strings for each scenario's own parameters and settings (:func:`compile_model`,
the robot file handed over as an in-memory asset, so no file is read).

The kinematic chain (docs/engines/mujoco.md explains why):

    world
     └ carrier  frame = lean frame B; slides x, y, z (C* in A), hinge "heading" about a_z (q1),
       │        hinge "lean" about -b1 (q2); point mass Mp at C* (tiny inertia: MuJoCo needs one)
       ├ wheel  hinge "wheel" about b3 (q3); Mw with I_C, I_C, 2 I_C; the contact geom "rim"
       └ rotor  hinges "tilt" about -b1 (q7), then "spin" about f3 (q8), in one body (so the
                massless gimbal needs no body); Mg with I_G, I_G, 2 I_G.
                Bare disk (I_G = 0): no rotor joints, Mg a point mass welded to the carrier.

Joint axes are in the carrier's frame at qpos0, B0 = (b1, b2, b3) with a_x = b1, a_y = -b3,
a_z = b2. MuJoCo applies the joints of a body in order, each about its axis as turned by the
earlier ones, which gives R_AB = R_z(q1) R_HB0 R_x(-q2) and R_AG = R_AB R_x(-q7) R_z(q8) exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ...models import HEADER
from ...params import PAPER, Params

__all__ = ["OPTIONS", "robot_xml", "scene_xml", "compile_model", "ROBOT_FILE"]

ROBOT_FILE = "gyrowheel.xml"

# Model and simulation options with the engine's defaults (the reasons are in the engine's
# SETTINGS, __init__.py, and in docs/engines/mujoco.md).
OPTIONS = {
    "timestep": 1e-3,
    "integrator": "RK4",
    "cone": "elliptic",
    "impratio": 1.0,
    "noslip_iterations": 0,
    "tolerance": 1e-10,
    "iterations": 100,
    "solver": "Newton",
    "refsafe": False,
    "rim": "ellipsoid",
    "rim_halfwidth": 1e-3,
    "condim": 3,
    "friction": 5.0,
    "solref": (0.8e-3, 1.0),
    "solimp": (0.9999, 0.9999, 0.001, 0.5, 2.0),
    "floor_solref": None,  # None: the rim's
    "floor_solimp": None,
    "rotor": "held",
    "rotor_kv": 1.0,
    "rotor_armature": 1e3,
    "rotor_rate": 10.0,
    "tilt_armature": 1e3,
    "tilt_omega": 50.0,
    "carrier_inertia": 1e-9,
}

# the carrier's orientation at qpos0: B0 with b1 = a_x, b2 = a_z, b3 = -a_y (a turn of +90 deg
# about a_x), as a MuJoCo quaternion (w, x, y, z)
_QUAT_B0 = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)


def _opts(options: dict) -> dict:
    unknown = set(options) - set(OPTIONS)
    if unknown:
        raise ValueError(f"mjcf: unknown option(s) {', '.join(sorted(unknown))}")
    o = dict(OPTIONS)
    o.update(options)
    return o


def _f(x: float) -> str:
    """Shortest round-trip text of a float (the files are compared byte for byte)."""
    return repr(float(x))


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def _contact_attrs(o: dict, floor: bool = False) -> str:
    solref = o["floor_solref"] if floor and o["floor_solref"] is not None else o["solref"]
    solimp = o["floor_solimp"] if floor and o["floor_solimp"] is not None else o["solimp"]
    return (f'condim="{int(o["condim"])}" friction="{_v(o["friction"], 0.0, 0.0)}" '
            f'solref="{_v(*solref)}" solimp="{_v(*solimp)}"')


def _rim_geom(params: Params, o: dict) -> str:
    w = o["rim_halfwidth"]
    if o["rim"] == "ellipsoid":
        shape = f'type="ellipsoid" size="{_v(params.Rw, params.Rw, w)}"'
    elif o["rim"] == "cylinder":
        shape = f'type="cylinder" size="{_v(params.Rw, w)}"'
    else:
        raise ValueError(f"mjcf: rim must be ellipsoid or cylinder, got {o['rim']!r}")
    return f'<geom name="rim" {shape} {_contact_attrs(o)} rgba="0.2 0.2 0.25 1"/>'


def _keyframe(params: Params, o: dict) -> list[str]:
    """The paper's section 4 initial state, so that the scene opens rolling in a viewer."""
    from ...scenarios.scenario import PAPER_INITIAL as P
    from .mapping import layout, to_engine

    rotor = params.I_G > 0.0
    lay = layout(rotor)
    q = [P["q1"], P["q2"], P["q3"], P["q4"], P["q5"], P["q7"]]
    qpos, qvel = to_engine(np.array(q), np.array([P["u1"], P["u2"], P["u3"]]), 0.0, P["Omega"],
                           params.Rw, lay)
    ctrl = [0.0]
    if rotor:
        ctrl.append(P["q7"])
        if o["rotor"] in ("held", "servo"):
            ctrl.append(P["Omega"])
    return ["  <keyframe>",
            "    <!-- the paper's section 4 initial state (lean 20 deg, u3 = 15 rad/s, rotor 1500 rad/s) -->",
            f'    <key name="paper" qpos="{_v(*qpos)}" qvel="{_v(*qvel)}" ctrl="{_v(*ctrl)}"/>',
            "  </keyframe>"]


def robot_xml(params: Params = PAPER, **options) -> str:
    """The robot: bodies, joints, actuators, sensors and a keyframe (no floor, no options)."""
    o = _opts(options)
    p = params
    has_rotor = p.I_G > 0.0
    ci = o["carrier_inertia"]
    L = []
    a = L.append
    a(f"<!-- {HEADER}. -->")
    a("<!-- One-wheel Gyrover-type robot, docs/engines/mujoco.md. Params: "
      + ", ".join(f"{k} = {v!r}" for k, v in p.as_dict().items()) + ". -->")
    a('<mujoco model="gyrowheel">')
    a('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    a("  <worldbody>")
    a("    <!-- carrier = lean frame B: leans and turns with the wheel, never pitches about the axle -->")
    a(f'    <body name="carrier" quat="{_v(*_QUAT_B0)}">')
    a('      <joint name="x" type="slide" axis="1 0 0"/>')
    a('      <joint name="y" type="slide" axis="0 0 -1"/>')
    a('      <joint name="z" type="slide" axis="0 1 0"/>')
    a('      <joint name="heading" type="hinge" axis="0 1 0"/>')
    a('      <joint name="lean" type="hinge" axis="-1 0 0"/>')
    a(f"      <!-- point mass Mp; the inertia {ci!r} kg m^2 only because MuJoCo rejects zero -->")
    a(f'      <inertial pos="0 0 0" mass="{_f(p.Mp)}" diaginertia="{_v(ci, ci, ci)}"/>')
    a('      <body name="wheel">')
    a('        <joint name="wheel" type="hinge" axis="0 0 1"/>')
    a(f'        <inertial pos="0 0 0" mass="{_f(p.Mw)}" diaginertia="{_v(p.I_C, p.I_C, 2 * p.I_C)}"/>')
    a("        <!-- the contact geom: a knife-edge rim (a very thin ellipsoid) touches where the analytic "
      "model does -->")
    a("        " + _rim_geom(p, o))
    a(f'        <geom name="spoke" type="box" size="{_v(0.9 * p.Rw, 0.004, 0.004)}" contype="0" '
      'conaffinity="0" group="1" rgba="0.9 0.6 0.1 1"/>')
    a("      </body>")
    if has_rotor:
        held = o["rotor"] == "held"
        a('      <body name="rotor">')
        a("        <!-- tilt: F = B turned by -q7 about b1; a stiff geared motor (armature) holds the "
          "prescribed q7(t) -->")
        a(f'        <joint name="tilt" type="hinge" axis="-1 0 0" armature="{_f(o["tilt_armature"])}"/>')
        if held:
            a("        <!-- spin about f3: the armature holds q8dot at Omega (the paper's assumption 5) -->")
            a(f'        <joint name="spin" type="hinge" axis="0 0 1" armature="{_f(o["rotor_armature"])}"/>')
        elif o["rotor"] == "servo":
            a("        <!-- spin about f3, driven by a plain speed servo (no armature) -->")
            a('        <joint name="spin" type="hinge" axis="0 0 1"/>')
        else:
            a("        <!-- spin about f3: free (no motor) -->")
            a('        <joint name="spin" type="hinge" axis="0 0 1"/>')
        a(f'        <inertial pos="0 0 0" mass="{_f(p.Mg)}" diaginertia="{_v(p.I_G, p.I_G, 2 * p.I_G)}"/>')
        a(f'        <geom name="rotor" type="cylinder" size="{_v(p.Rg, 0.005)}" contype="0" '
          'conaffinity="0" group="1" rgba="0.6 0.1 0.1 1"/>')
        a("      </body>")
    else:
        a("      <!-- bare disk (I_G = 0): the rotor is a point mass Mg welded to the carrier -->")
        a('      <body name="rotor">')
        a(f'        <inertial pos="0 0 0" mass="{_f(p.Mg)}" diaginertia="0 0 0"/>')
        a("      </body>")
    a("    </body>")
    a("  </worldbody>")
    a("  <actuator>")
    a("    <!-- T2 on the wheel about b3, its reaction on the carrier (a joint torque acts on both) -->")
    a('    <motor name="drive" joint="wheel" gear="1"/>')
    if has_rotor:
        A, w = o["tilt_armature"], o["tilt_omega"]
        kp, kv = A * w * w, 2.0 * A * w
        a(f"    <!-- tilt servo: kp = A w^2, kv = 2 A w (A the tilt armature, w = {w!r} rad/s); "
          "ctrl = q7 + (kv q7dot + A q7ddot) / kp -->")
        a(f'    <general name="tilt" joint="tilt" gainprm="{_f(kp)}" biastype="affine" '
          f'biasprm="{_v(0.0, -kp, -kv)}"/>')
        if o["rotor"] in ("held", "servo"):
            if o["rotor"] == "held":
                kr = o["rotor_armature"] * o["rotor_rate"]
                a(f"    <!-- rotor speed servo: kv = A_r rate (rate {o['rotor_rate']!r} 1/s); ctrl = Omega -->")
            else:
                kr = o["rotor_kv"]
                a("    <!-- rotor speed servo, kv in N m s; ctrl = Omega -->")
            a(f'    <general name="spin" joint="spin" gainprm="{_f(kr)}" biastype="affine" '
              f'biasprm="{_v(0.0, 0.0, -kr)}"/>')
    a("  </actuator>")
    a("  <sensor>")
    a('    <e_kinetic name="kinetic"/>')
    a('    <e_potential name="potential"/>')
    a("    <!-- the rim contact as MuJoCo sees it, evaluated at the start of each step -->")
    a('    <contact name="rim_contact" geom1="rim" data="found force dist linvel" num="1"/>')
    a("  </sensor>")
    L.extend(_keyframe(p, o))
    a("</mujoco>")
    return "\n".join(L) + "\n"


def scene_xml(params: Params = PAPER, **options) -> str:
    """The scene: simulation options, the floor, and the robot file included."""
    o = _opts(options)
    flag = "" if o["refsafe"] else ' refsafe="disable"'
    L = []
    a = L.append
    a(f"<!-- {HEADER}. -->")
    a("<!-- Scene of the one-wheel robot: floor z = 0, gravity -g a_z, the engine's default options. -->")
    a('<mujoco model="gyrowheel scene">')
    a(f'  <include file="{ROBOT_FILE}"/>')
    a(f'  <option timestep="{_f(o["timestep"])}" integrator="{o["integrator"]}" cone="{o["cone"]}" '
      f'impratio="{_f(o["impratio"])}" noslip_iterations="{int(o["noslip_iterations"])}" '
      f'solver="{o["solver"]}" tolerance="{_f(o["tolerance"])}" iterations="{int(o["iterations"])}" '
      f'gravity="{_v(0.0, 0.0, -params.g)}">')
    a(f'    <flag energy="enable"{flag}/>')
    a("  </option>")
    a("  <worldbody>")
    a('    <light pos="0 0 3" dir="0 0 -1" directional="true"/>')
    a("    <!-- the same contact parameters as the rim: MuJoCo averages solref/solimp of the two geoms -->")
    a(f'    <geom name="floor" type="plane" size="0 0 0.05" {_contact_attrs(o, floor=True)} '
      'rgba="0.8 0.8 0.8 1"/>')
    a("  </worldbody>")
    a("</mujoco>")
    return "\n".join(L) + "\n"


def compile_model(params: Params = PAPER, **options):
    """MjModel compiled from the two generated strings (no file is read)."""
    import mujoco

    robot = robot_xml(params, **options)
    scene = scene_xml(params, **options)
    return mujoco.MjModel.from_xml_string(scene, assets={ROBOT_FILE: robot.encode()})
