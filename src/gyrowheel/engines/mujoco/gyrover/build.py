"""MJCF of the one-wheel robot, generated from :class:`gyrowheel.models.gyrover.params.Params`.

``robot_xml(params, **options)`` is the robot (models/gyrover/mjcf/gyrowheel.xml), ``scene_xml(params,
**options)`` the scene that includes it and adds the floor, the rim-floor contact pair and the
simulation options (models/gyrover/mjcf/scene.xml): the mujoco_menagerie layout. The engine's
``description_files`` (engine.py) register both, called with the paper's parameters and the engine's
default options;
the engine compiles the same two strings for each scenario's own parameters and settings
(:func:`compile_model`, the robot file handed over as an in-memory asset, so no file is read).

The kinematic chains (docs/engines/mujoco.md explains why the ball chain is the default):

``ball``::

    world
     └ centre   C*: slides x, y, z along a_x, a_y, a_z; never turns (a point mass at C*)
       └ wheel  ball joint "orientation" (frame C; the angular velocity is a coordinate);
         │      Mw with I_C, I_C, 2 I_C; the contact geom "rim"
         └ carrier  hinge "wheel" about -c3 = -b3 (q3: the carrier is C turned back by q3, so B);
           │        its pitch about b3 is held at zero by the tendon equality "no_pitch"
           │        (b1 stays horizontal); point mass Mp
           └ rotor  hinges "tilt" about -b1 (q7), then "spin" about f3 (q8); Mg with I_G, I_G, 2 I_G
    Bare disk (I_G = 0): no carrier hinge, no rotor joints; Mp and Mg point masses welded to the
    wheel; T2 acts on the ball joint about c3 (its reaction, like the paper's, goes to the frame).

``hinge`` (the earlier chain)::

    world
     └ carrier  frame = lean frame B; slides x, y, z (C* in A), hinge "heading" about a_z (q1),
       │        hinge "lean" about -b1 (q2); point mass Mp at C* (tiny inertia: MuJoCo needs one)
       ├ wheel  hinge "wheel" about b3 (q3); Mw with I_C, I_C, 2 I_C; the contact geom "rim"
       └ rotor  hinges "tilt" about -b1 (q7), then "spin" about f3 (q8), in one body (so the
                massless gimbal needs no body); Mg with I_G, I_G, 2 I_G.
                Bare disk (I_G = 0): no rotor joints, Mg a point mass welded to the carrier.

Body frames at qpos0 are B0 = (b1, b2, b3) with a_x = b1, a_y = -b3, a_z = b2. MuJoCo applies
the joints of a body in order, each about its axis as turned by the earlier ones, which gives
R_AB = R_z(q1) R_HB0 R_x(-q2) and R_AG = R_AB R_x(-q7) R_z(q8) exactly (hinge chain), and
R_AC = R_B0 R(quat), R_AB = R_AC R_z(-q3) (ball chain).

The rim touches the floor through one explicit contact pair (contype/conaffinity 0 elsewhere),
so the contact parameters are the pair's own, with a friction time constant of its own
(``solreffriction``), and nothing else is tested for collision.
"""

from __future__ import annotations

import math

import numpy as np

from ....models.gyrover import MODEL_FILE_HEADER as HEADER
from ....models.gyrover.bodies import mass_and_diagonal as _mi
from ....models.gyrover.params import DEFAULTS, Params

__all__ = ["OPTIONS", "robot_xml", "scene_xml", "compile_model", "ROBOT_FILE", "CENTRE_MASS",
           "PITCH_SITES", "KEYFRAME"]

ROBOT_FILE = "gyrowheel.xml"

# ball chain: the body "centre" (the translation stage) must have a mass (MuJoCo rejects a moving
# body without one); it takes this much of the driving unit's point mass Mp (both sit at C*)
CENTRE_MASS = 1e-9
# ball chain: the pitch constraint's sites: "up" H above C* on the centre body, "b1_plus" and
# "b1_minus" at +-L along b1 on the carrier; the tendons up->b1_plus and up->b1_minus have equal
# lengths exactly when b1 is horizontal (lengths^2 = H^2 + L^2 -+ 2 H L a_z.b1)
PITCH_SITES = (1.0, 0.1)  # H, L (m)

# Model and simulation options with the engine's defaults (the reasons are in the engine's
# SETTINGS, engine.py, and in docs/engines/mujoco.md).
OPTIONS = {
    "chain": "ball",
    "timestep": 1e-3,
    "integrator": "RK4",
    "cone": "elliptic",
    "impratio": 1.0,
    "noslip_iterations": 0,
    "tolerance": 1e-8,
    "iterations": 100,
    "solver": "Newton",
    "refsafe": False,
    "warmstart": False,
    "island": False,
    "rim": "ellipsoid",
    "rim_halfwidth": 1e-3,
    "condim": 3,
    "friction": 5.0,
    "solref": (1e-3, 1.0),
    "solreffriction": None,  # None: the normal direction's solref
    "solimp": (0.9999, 0.9999, 0.001, 0.5, 2.0),
    "pitch_solref": None,  # None: the contact's solref (ball chain's pitch constraint)
    "preload": 3e4,
    "rotor": "held",
    "rotor_kv": 1.0,
    "rotor_armature": 1e3,
    "rotor_rate": 10.0,
    "tilt_armature": 1e3,
    "tilt_omega": 50.0,
    "carrier_inertia": 1e-9,
}

# the body frames at qpos0: B0 with b1 = a_x, b2 = a_z, b3 = -a_y (a turn of +90 deg about
# a_x), as a MuJoCo quaternion (w, x, y, z)
_QUAT_B0 = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)


def _opts(options: dict) -> dict:
    unknown = set(options) - set(OPTIONS)
    if unknown:
        raise ValueError(f"mjcf: unknown option(s) {', '.join(sorted(unknown))}")
    o = dict(OPTIONS)
    o.update(options)
    if o["chain"] not in ("ball", "hinge"):
        raise ValueError(f"mjcf: chain must be ball or hinge, got {o['chain']!r}")
    return o


def _f(x: float) -> str:
    """Shortest round-trip text of a float (the files are compared byte for byte)."""
    return repr(float(x))


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def _rim_geom(params: Params, o: dict) -> str:
    w = o["rim_halfwidth"]
    if o["rim"] == "ellipsoid":
        shape = f'type="ellipsoid" size="{_v(params.Rw, params.Rw, w)}"'
    elif o["rim"] == "cylinder":
        shape = f'type="cylinder" size="{_v(params.Rw, w)}"'
    else:
        raise ValueError(f"mjcf: rim must be ellipsoid or cylinder, got {o['rim']!r}")
    return f'<geom name="rim" {shape} contype="0" conaffinity="0" rgba="0.2 0.2 0.25 1"/>'


KEYFRAME = "paper"  # the keyframe's name in the repository's files (the paper's initial state)


def _comment_text(s: str) -> str:
    """Text safe inside an XML comment (no ``--``)."""
    return str(s).replace("--", "- -")


def _keyframe(params: Params, o: dict, scenario=None, keyframe: str | None = None) -> list[str]:
    """The initial state as a keyframe, so that the scene opens rolling in a viewer: the paper's
    section 4 state (the repository's files), or ``scenario``'s own initial state (its q, u,
    Omega; the tilt rate and the drive torque of its inputs at t = 0), named ``keyframe``
    (default ``paper``, or the scenario's name)."""
    from ....models.gyrover.scenario import DEFAULT_INITIAL
    from .mapping import layout, to_engine

    q7dot, T2 = 0.0, 0.0
    if scenario is None:
        P = DEFAULT_INITIAL
        what = "the paper's section 4 initial state (lean 20 deg, u3 = 15 rad/s, rotor 1500 rad/s)"
        name = keyframe or KEYFRAME
    else:
        from ....models.gyrover.packed import inputs_at, pack

        ini = scenario.initial
        P = {k: float(getattr(ini, k)) for k in DEFAULT_INITIAL}
        _, q7dot, _, T2 = (float(v) for v in inputs_at(0.0, pack(scenario)))
        what = (f"the initial state of scenario {_comment_text(scenario.name)!r} (lean "
                f"{math.degrees(P['q2']):.6g} deg, u3 = {P['u3']:.6g} rad/s, rotor {P['Omega']:.6g} rad/s)")
        name = keyframe or scenario.name
    rotor = params.I_G > 0.0
    lay = layout(rotor, o["chain"])
    q = [P["q1"], P["q2"], P["q3"], P["q4"], P["q5"], P["q7"]]
    qpos, qvel = to_engine(np.array(q), np.array([P["u1"], P["u2"], P["u3"]]), q7dot, P["Omega"],
                           params.Rw, lay)
    ctrl = [T2]
    if rotor:
        A, w = o["tilt_armature"], o["tilt_omega"]
        ctrl.append(P["q7"] + 2.0 * A * w * q7dot / (A * w * w))  # the tilt servo's ctrl at the tilt rate
        if o["rotor"] in ("held", "servo"):
            ctrl.append(P["Omega"])
    if o["preload"] > 0:
        ctrl.append(0.0)
    return ["  <keyframe>",
            f"    <!-- {what} -->",
            f'    <key name="{_xml_attr(name)}" qpos="{_v(*qpos)}" qvel="{_v(*qvel)}" ctrl="{_v(*ctrl)}"/>',
            "  </keyframe>"]


def _xml_attr(s: str) -> str:
    from xml.sax.saxutils import escape

    return escape(str(s), {'"': "&quot;"})


def _rotor_body(p: Params, o: dict, indent: str) -> list[str]:
    """The rotor body with its tilt and spin joints (robot), or the bare disk's point mass Mg."""
    L = []
    a = L.append
    if p.I_G > 0.0:
        held = o["rotor"] == "held"
        a(f'{indent}<body name="rotor">')
        a(f"{indent}  <!-- tilt: F = B turned by -q7 about b1; a stiff geared motor (armature) holds the "
          "prescribed q7(t) -->")
        a(f'{indent}  <joint name="tilt" type="hinge" axis="-1 0 0" armature="{_f(o["tilt_armature"])}"/>')
        if held:
            a(f"{indent}  <!-- spin about f3: the armature holds q8dot at Omega (the paper's assumption 5) -->")
            a(f'{indent}  <joint name="spin" type="hinge" axis="0 0 1" armature="{_f(o["rotor_armature"])}"/>')
        elif o["rotor"] == "servo":
            a(f"{indent}  <!-- spin about f3, driven by a plain speed servo (no armature) -->")
            a(f'{indent}  <joint name="spin" type="hinge" axis="0 0 1"/>')
        else:
            a(f"{indent}  <!-- spin about f3: free (no motor) -->")
            a(f'{indent}  <joint name="spin" type="hinge" axis="0 0 1"/>')
        a(f'{indent}  <inertial pos="0 0 0" mass="{_f(_mi(p, "rotor")[0])}" diaginertia="{_v(*_mi(p, "rotor")[1:])}"/>')
        a(f'{indent}  <geom name="rotor" type="cylinder" size="{_v(p.Rg, 0.005)}" contype="0" '
          'conaffinity="0" group="1" rgba="0.6 0.1 0.1 1"/>')
        a(f"{indent}</body>")
    else:
        a(f"{indent}<!-- bare disk (I_G = 0): the rotor is a point mass Mg at C* -->")
        a(f'{indent}<body name="rotor">')
        a(f'{indent}  <inertial pos="0 0 0" mass="{_f(_mi(p, "rotor")[0])}" diaginertia="0 0 0"/>')
        a(f"{indent}</body>")
    return L


def _spoke(p: Params) -> str:
    return (f'<geom name="spoke" type="box" size="{_v(0.9 * p.Rw, 0.004, 0.004)}" contype="0" '
            'conaffinity="0" group="1" rgba="0.9 0.6 0.1 1"/>')


def _bodies_hinge(p: Params, o: dict) -> list[str]:
    ci = o["carrier_inertia"]
    L = []
    a = L.append
    a("    <!-- carrier = lean frame B: leans and turns with the wheel, never pitches about the axle -->")
    a(f'    <body name="carrier" quat="{_v(*_QUAT_B0)}">')
    a('      <joint name="x" type="slide" axis="1 0 0"/>')
    a('      <joint name="y" type="slide" axis="0 0 -1"/>')
    a('      <joint name="z" type="slide" axis="0 1 0"/>')
    a('      <joint name="heading" type="hinge" axis="0 1 0"/>')
    a('      <joint name="lean" type="hinge" axis="-1 0 0"/>')
    a(f"      <!-- point mass Mp; the inertia {ci!r} kg m^2 only because MuJoCo rejects zero -->")
    a(f'      <inertial pos="0 0 0" mass="{_f(_mi(p, "carrier")[0])}" diaginertia="{_v(ci, ci, ci)}"/>')
    a('      <body name="wheel">')
    a('        <joint name="wheel" type="hinge" axis="0 0 1"/>')
    a(f'        <inertial pos="0 0 0" mass="{_f(_mi(p, "wheel")[0])}" diaginertia="{_v(*_mi(p, "wheel")[1:])}"/>')
    a("        <!-- the contact geom: a knife-edge rim (a very thin ellipsoid) touches where the analytic "
      "model does -->")
    a("        " + _rim_geom(p, o))
    a("        " + _spoke(p))
    a("      </body>")
    L.extend(_rotor_body(p, o, "      "))
    a("    </body>")
    return L


def _bodies_ball(p: Params, o: dict) -> list[str]:
    ci = o["carrier_inertia"]
    rotor = p.I_G > 0.0
    H, Lp = PITCH_SITES
    L = []
    a = L.append
    a("    <!-- centre: the wheel centre C*, translating only; it never turns, so the wheel's ball joint")
    a("         below makes the wheel's angular velocity (in its own frame) a coordinate -->")
    a('    <body name="centre">')
    a('      <joint name="x" type="slide" axis="1 0 0"/>')
    a('      <joint name="y" type="slide" axis="0 1 0"/>')
    a('      <joint name="z" type="slide" axis="0 0 1"/>')
    a(f"      <!-- {CENTRE_MASS!r} kg of the point mass Mp (MuJoCo needs a mass on a moving body) -->")
    a(f'      <inertial pos="0 0 0" mass="{_f(CENTRE_MASS)}" diaginertia="{_v(ci, ci, ci)}"/>')
    if rotor:
        a(f'      <site name="up" pos="0 0 {_f(H)}"/>')
    a(f'      <body name="wheel" quat="{_v(*_QUAT_B0)}">')
    a('        <joint name="orientation" type="ball"/>')
    a(f'        <inertial pos="0 0 0" mass="{_f(_mi(p, "wheel")[0])}" diaginertia="{_v(*_mi(p, "wheel")[1:])}"/>')
    a("        <!-- the contact geom: a knife-edge rim (a very thin ellipsoid) touches where the analytic "
      "model does -->")
    a("        " + _rim_geom(p, o))
    a("        " + _spoke(p))
    a("        <!-- carrier = lean frame B: the wheel turned back by q3 about the axle; point mass Mp -->")
    a('        <body name="carrier">')
    if rotor:
        a('          <joint name="wheel" type="hinge" axis="0 0 -1"/>')
        a(f'          <inertial pos="0 0 0" mass="{_f(_mi(p, "carrier")[0] - CENTRE_MASS)}" diaginertia="{_v(ci, ci, ci)}"/>')
        a(f'          <site name="b1_plus" pos="{_f(Lp)} 0 0"/>')
        a(f'          <site name="b1_minus" pos="{_f(-Lp)} 0 0"/>')
        L.extend(_rotor_body(p, o, "          "))
    else:
        a("          <!-- bare disk: nothing on the carrier turns, so it is welded to the wheel -->")
        a(f'          <inertial pos="0 0 0" mass="{_f(_mi(p, "carrier")[0] - CENTRE_MASS)}" diaginertia="{_v(ci, ci, ci)}"/>')
        L.extend(_rotor_body(p, o, "          "))
    a("        </body>")
    a("      </body>")
    a("    </body>")
    return L


def robot_xml(params: Params = DEFAULTS, *, scenario=None, keyframe: str | None = None, **options) -> str:
    """The robot: bodies, joints, actuators, sensors and a keyframe (no floor, no options). The
    keyframe is the paper's initial state named ``paper`` (the repository's file), or with
    ``scenario`` that scenario's initial state, named ``keyframe`` (default: the scenario's name);
    the rest of the file does not depend on them (the engine sets each run's state itself)."""
    o = _opts(options)
    p = params
    has_rotor = p.I_G > 0.0
    ball = o["chain"] == "ball"
    L = []
    a = L.append
    a(f"<!-- {HEADER}. -->")
    a(f"<!-- One-wheel Gyrover-type robot ({o['chain']} chain), docs/engines/mujoco.md. Params: "
      + ", ".join(f"{k} = {v!r}" for k, v in p.as_dict().items()) + ". -->")
    a('<mujoco model="gyrowheel">')
    a('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    a("  <worldbody>")
    L.extend(_bodies_ball(p, o) if ball else _bodies_hinge(p, o))
    a("  </worldbody>")
    if ball and has_rotor:
        pr = o["pitch_solref"] if o["pitch_solref"] is not None else o["solref"]
        a("  <!-- the carrier never pitches about the axle: b1 stays horizontal (equal tendon lengths) -->")
        a("  <tendon>")
        a('    <spatial name="up_plus"><site site="up"/><site site="b1_plus"/></spatial>')
        a('    <spatial name="up_minus"><site site="up"/><site site="b1_minus"/></spatial>')
        a("  </tendon>")
        a("  <equality>")
        a(f'    <tendon name="no_pitch" tendon1="up_plus" tendon2="up_minus" polycoef="0 1 0 0 0" '
          f'solref="{_v(*pr)}" solimp="{_v(*o["solimp"])}"/>')
        a("  </equality>")
    a("  <actuator>")
    if ball and not has_rotor:
        a("    <!-- T2 on the wheel about its axle c3 = b3; the reaction goes to the frame (the carrier is a")
        a("         point mass that cannot pitch, docs/conventions.md) -->")
        a('    <motor name="drive" joint="orientation" gear="0 0 1 0 0 0"/>')
    else:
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
    if o["preload"] > 0:
        a(f"    <!-- preload: {_f(o['preload'])} N pressing the rim into the floor along the contact normal, at")
        a("         the contact (an adhesion-type body transmission; the contact carries it back, so the net")
        a("         force is zero) to keep the contact closed; ctrl is not used -->")
        a(f'    <general name="preload" body="wheel" gainprm="0" biastype="affine" '
          f'biasprm="{_v(o["preload"], 0.0, 0.0)}"/>')
    a("  </actuator>")
    a("  <sensor>")
    a('    <e_kinetic name="kinetic"/>')
    a('    <e_potential name="potential"/>')
    a("    <!-- the rim contact as MuJoCo sees it, evaluated at the start of each step -->")
    a('    <contact name="rim_contact" geom1="rim" data="found force dist linvel" num="1"/>')
    a("  </sensor>")
    L.extend(_keyframe(p, o, scenario, keyframe))
    a("</mujoco>")
    return "\n".join(L) + "\n"


def scene_xml(params: Params = DEFAULTS, **options) -> str:
    """The scene: simulation options, the floor, the rim-floor contact pair, the robot file included."""
    o = _opts(options)
    flags = []
    if not o["refsafe"]:
        flags.append('refsafe="disable"')
    if not o["warmstart"]:
        flags.append('warmstart="disable"')
    if not o["island"]:
        flags.append('island="disable"')
    sf = o["solreffriction"] if o["solreffriction"] is not None else o["solref"]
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
    a(f'    <flag energy="enable" {" ".join(flags)}/>'.replace(" />", "/>"))
    a("  </option>")
    a("  <worldbody>")
    a('    <light pos="0 0 3" dir="0 0 -1" directional="true"/>')
    a('    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>')
    a("  </worldbody>")
    a("  <!-- the only contact: rim on floor, with its own parameters (no averaging of two geoms') -->")
    a("  <contact>")
    a(f'    <pair name="rim_floor" geom1="rim" geom2="floor" condim="{int(o["condim"])}" '
      f'friction="{_v(o["friction"], o["friction"], 0.0, 0.0, 0.0)}" solref="{_v(*o["solref"])}" '
      f'solreffriction="{_v(*sf)}" solimp="{_v(*o["solimp"])}"/>')
    a("  </contact>")
    a("</mujoco>")
    return "\n".join(L) + "\n"


def compile_model(params: Params = DEFAULTS, **options):
    """MjModel compiled from the two generated strings (no file is read)."""
    import mujoco

    robot = robot_xml(params, **options)
    scene = scene_xml(params, **options)
    return mujoco.MjModel.from_xml_string(scene, assets={ROBOT_FILE: robot.encode()})
