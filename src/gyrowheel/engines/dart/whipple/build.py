"""The model: the Whipple bicycle as a DART skeleton, built in code from Params and the body table.

Frames (``mapping.C``): Meijaard's ground axes are x forward, y right, z down; DART's world here
is x forward, y left, z up (gravity -g z, the ground plane z = 0). The two differ by a half turn
about x, C = diag(1, -1, -1): a point or vector p becomes C p, a rotation axis a becomes C a, and
every body frame at the zero joint state is parallel to the world's, so an inertia tensor I
becomes C I C (DART takes the full tensor about the mass centre; no principal axes needed).

The skeleton (DOF index = the order below; the zero joint state is Meijaard's reference
configuration: upright, straight, rear contact at the origin)::

    world --xyz (TranslationalJoint: X, Y, Z of the rear wheel centre C_R, DART's axes)--> slide (massless)
      --yaw (RevoluteJoint about -z: Meijaard's z down)--> yaw (massless)
        --roll (RevoluteJoint about x)--> roll (massless)
          --pitch (RevoluteJoint about -y)--> rear_frame B: mB, I_B at (xB, zB); origin C_R
            ├ rear_wheel (RevoluteJoint about -y at C_R) -> rear_wheel R: mR, diag(IRxx, IRyy, IRxx); the rear rim
            └ steer (RevoluteJoint about C d, d = (sin lam, 0, cos lam) Meijaard's, pointing down,
              │      through the axis' ground point S = (w + c, 0, 0)) -> front_frame H: mH, I_H; origin S
              └ front_wheel (RevoluteJoint about -y at C_F = (w, 0, -rF)) -> front_wheel F: mF,
                            diag(IFxx, IFyy, IFxx); the front rim

Generalized coordinates ``[X, Y, Z, yaw, roll, pitch, rear_wheel, steer, front_wheel]`` (mapping.J):
C_R in DART's world and Meijaard's angles themselves (R_B = Rz(yaw) Rx(roll) Ry(pitch)); the
translational joint's rates are the world-frame velocity of C_R (its frames are unrotated).

Every mass, tensor and mass centre comes from the model's body table
(:func:`gyrowheel.models.whipple.bodies.bodies`), every joint's place and axis from its geometry
(:func:`gyrowheel.models.whipple.geometry.bodies` at the reference configuration). The helpers
(slide, yaw, roll) are given exactly 0 mass and inertia (DART warns on stderr for each: silenced
around those calls); the articulated-body recursion inverts only joint-projected articulated
inertias, which the bodies below make regular (the mass-matrix test checks it). Every joint is
a FORCE actuator without limits, damping, springs or joint friction; the inputs are joint forces:
``T_phi`` on roll, ``T_delta`` on steer, ``T_theta`` on the rear wheel (each exactly the
reference's generalized force: the joint coordinates are Meijaard's).

The rims: the robot's best DART rim (docs/engines/dart.md "The rim"): a ``CylinderShape`` about
each axle (radius r + rim_offset, height 2 half_height; FCL with PrimitiveShape.PRIMITIVE, DART's
and ODE's detectors collide it exactly, Bullet's rounds its edges by detector_margin) against
the robot's ground plane. Nothing is written to disk (no model file to drift).
"""

from __future__ import annotations

import math

import numpy as np

from ....models.whipple import geometry as geo
from ....models.whipple.bodies import bodies as body_table
from ..gyrover.build import _iso, _R_x, _set_inertia, build_ground, collision_detector, detector_margin, set_lcp_solver

WHIPPLE_HALF_HEIGHT = 1e-6  # m: the bicycle's rims (bench/dart_whipple_study.py "rim")

__all__ = ["JOINTS", "BODIES", "CARRIES", "C", "frame_offsets", "build_skeleton", "build_world", "detector_margin"]

C = np.diag([1.0, -1.0, -1.0])  # Meijaard's ground axes -> DART's world axes (a half turn about x)
JOINTS = ("xyz", "yaw", "roll", "pitch", "rear_wheel", "steer", "front_wheel")
BODIES = ("slide", "yaw", "roll", "rear_frame", "rear_wheel", "front_frame", "front_wheel")
# DART body node -> the model bodies it carries (models/whipple/bodies.py); the others are massless
CARRIES = {"rear_frame": ("B",), "rear_wheel": ("R",), "front_frame": ("H",), "front_wheel": ("F",)}
RIMS = {"rear": "rear_wheel", "front": "front_wheel"}


def frame_offsets(p) -> dict:
    """The chain's fixed places in Meijaard's reference configuration (geometry.py at the zero
    row): the rear wheel centre ``C_R`` (origin of the rear frame and wheel), the steer axis'
    ground point ``S`` (the front frame's), the front wheel centre ``C_F`` (the front wheel's) and
    the steer axis ``d`` (unit, pointing down), Meijaard's axes."""
    ref = geo.bodies(np.zeros(8), p)
    d = ref["S_ground"] - ref["S_top"]
    return {"C_R": ref["C_R"], "S": ref["S_ground"], "C_F": ref["C_F"], "d": d / np.linalg.norm(d)}


def _free(j) -> None:
    j.setLimitEnforcement(False)
    for k in range(j.getNumDofs()):
        j.setDampingCoefficient(k, 0.0)
        j.setSpringStiffness(k, 0.0)
        j.setCoulombFriction(k, 0.0)
        j.setVelocityLowerLimit(k, -math.inf)
        j.setVelocityUpperLimit(k, math.inf)
        j.setForceLowerLimit(k, -math.inf)
        j.setForceUpperLimit(k, math.inf)
        j.setAccelerationLowerLimit(k, -math.inf)
        j.setAccelerationUpperLimit(k, math.inf)
        j.setPositionLowerLimit(k, -math.inf)
        j.setPositionUpperLimit(k, math.inf)


def _body_inertia(node, body, origin) -> None:
    """A body-table Body on ``node``: its mass, its mass centre relative to the node's origin
    ``origin`` and its central tensor, both in DART's axes (C p, C I C)."""
    import dartpy as dart

    com = C @ (np.asarray(body.centre, dtype=float) - origin)
    I = C @ np.asarray(body.inertia, dtype=float) @ C
    node.setInertia(dart.dynamics.Inertia(float(body.mass), com, I))


def _rim(node, radius: float, half_height: float, friction: float, restitution: float) -> None:
    import dartpy as dart

    sn = node.createShapeNode(dart.dynamics.CylinderShape(float(radius), float(2.0 * half_height)))
    sn.setRelativeTransform(_iso(_R_x(math.pi / 2)))  # the cylinder's z along the axle (y)
    sn.setName(f"{node.getName()}_rim")
    sn.createCollisionAspect()
    dyn = sn.createDynamicsAspect()
    dyn.setFrictionCoeff(float(friction))
    dyn.setRestitutionCoeff(float(restitution))


def build_skeleton(params, *, half_height: float, rim_offset: float = 0.0, friction: float = 1.0,
                   restitution: float = 0.0):
    """The bicycle's skeleton for ``params`` (see the module docstring)."""
    import dartpy as dart

    D = dart.dynamics
    p = params
    tab = {b.name: b for b in body_table(p)}
    off = frame_offsets(p)
    c_r, s_g, c_f = off["C_R"], off["S"], off["C_F"]
    sk = D.Skeleton("whipple")
    j_xyz, slide = sk.createTranslationalJointAndBodyNodePair(None)
    j_yaw, yaw = sk.createRevoluteJointAndBodyNodePair(slide)
    j_yaw.setAxis(np.array([0.0, 0.0, -1.0]))
    j_roll, roll = sk.createRevoluteJointAndBodyNodePair(yaw)
    j_roll.setAxis(np.array([1.0, 0.0, 0.0]))
    j_pitch, rear = sk.createRevoluteJointAndBodyNodePair(roll)
    j_pitch.setAxis(np.array([0.0, -1.0, 0.0]))
    j_rw, rwheel = sk.createRevoluteJointAndBodyNodePair(rear)
    j_rw.setAxis(np.array([0.0, -1.0, 0.0]))
    j_st, front = sk.createRevoluteJointAndBodyNodePair(rear)
    j_st.setTransformFromParentBodyNode(_iso(None, C @ (s_g - c_r)))
    j_st.setAxis(C @ off["d"])
    j_fw, fwheel = sk.createRevoluteJointAndBodyNodePair(front)
    j_fw.setTransformFromParentBodyNode(_iso(None, C @ (c_f - s_g)))
    j_fw.setAxis(np.array([0.0, -1.0, 0.0]))
    joints = (j_xyz, j_yaw, j_roll, j_pitch, j_rw, j_st, j_fw)
    nodes = (slide, yaw, roll, rear, rwheel, front, fwheel)
    for j, n in zip(joints, JOINTS):
        j.setName(n)
        _free(j)
    for b, n in zip(nodes, BODIES):
        b.setName(n)
    for b in (slide, yaw, roll):
        _set_inertia(b, 0.0, (0.0, 0.0, 0.0))
    for node, name, origin in ((rear, "B", c_r), (rwheel, "R", c_r), (front, "H", s_g), (fwheel, "F", c_f)):
        _body_inertia(node, tab[name], origin)
    _rim(rwheel, p.rR + rim_offset, half_height, friction, restitution)
    _rim(fwheel, p.rF + rim_offset, half_height, friction, restitution)
    sk.setSelfCollisionCheck(False)
    return sk


def build_world(params, s: dict):
    """(world, bicycle skeleton, ground skeleton) for the settings ``s``."""
    import dartpy as dart

    w = dart.simulation.World("gyrowheel_whipple")
    w.setGravity(np.array([0.0, 0.0, -float(params.g)]))
    w.setTimeStep(float(s["dt"]))
    sk = build_skeleton(params, half_height=s["half_height"], rim_offset=s["rim_offset"], friction=s["friction"],
                        restitution=s["restitution"])
    ground = build_ground(s["friction"], s["restitution"])  # both shapes mu: DART combines them by min
    w.addSkeleton(sk)
    w.addSkeleton(ground)
    w.setCollisionDetector(collision_detector(s["collision"]))
    cs = w.getConstraintSolver()
    set_lcp_solver(cs, s["lcp"], s["pgs_iterations"])
    cs.setSplitImpulseEnabled(bool(s["split_impulse"]))
    return w, sk, ground
