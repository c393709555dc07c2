"""The model: the robot as a DART skeleton, built in code from Params and the body table.

The skeleton is rooted at the world and reaches the wheel centre C* through one translational
joint, so that the carrier *is* the lean frame B (docs/engines/dart.md, "The model"):

    world --xyz (TranslationalJoint: xC, yC, zC)--> slide (at C*, massless)
      --heading_lean (UniversalJoint: q1 about a_z, then q2 about -x; child transform
        R_x(pi/2) turns that frame into B0 turned by -q2 about b1 = B)--> carrier (B): point mass Mp
          --wheel (RevoluteJoint, +z = b3)--> wheel (frame C): Mw, I_C, I_C, 2 I_C; the contact cylinder
          --tilt (RevoluteJoint, -x = -b1)--> gimbal (frame F): massless
              --rotor (RevoluteJoint, +z = f3)--> rotor (frame G): Mg, I_G, I_G, 2 I_G

Generalized coordinates, in DART's order: ``[xC, yC, zC, q1, q2, q3, q7, q8]``, the centre's position
and the paper's angles themselves; velocities their time derivatives (the translational joint's
rates are the world-frame velocity of C*, its frames being unrotated). ``mapping.py`` is the only
module that uses this.

What DART needs beyond the analytic model:

* the massless helpers (slide, gimbal) and the point masses (carrier; the bare disk's rotor)
  are given exactly 0: DART warns on stderr for each (``console.quiet`` silences those calls)
  but its articulated-body recursion only inverts joint-projected articulated inertias, which
  the wheel and rotor below make regular (the mass-matrix test checks the result);
* the tilt and rotor joints are VELOCITY actuators (prescribed motion: DART's hybrid dynamics
  sets their acceleration to (command - velocity) / dt): the tilt lands on q7(t + dt) each step,
  the rotor is held at Omega (``rotor = "free"``: PASSIVE);
* the bare disk (I_G = 0): tilt and rotor are WeldJoints and the rotor a point mass at C*;
* the contact rim is DART's ``CylinderShape`` about b3 (radius Rw + rim_offset, height
  2 half_height) against a ``PlaneShape`` z = 0; Bullet's detector rounds the cylinder's edges
  by its safe margin, 0.1 x the smallest half-extent (:func:`detector_margin`).

Nothing is written to disk: there is no model file to drift (EngineSpec.description_files is empty).
"""

from __future__ import annotations

import math

import numpy as np

from ....models.gyrover.bodies import mass_and_diagonal as _mi

__all__ = ["JOINTS", "BODIES", "DOFS", "DETECTORS", "DEFAULT_HALF_HEIGHT", "detector_margin", "build_world", "set_lcp_solver"]

JOINTS = ("xyz", "heading_lean", "wheel", "tilt", "rotor")
BODIES = ("slide", "carrier", "wheel", "gimbal", "rotor")
DOFS = ("xC", "yC", "zC", "q1", "q2", "q3", "q7", "q8")
WHEEL_DOF, TILT_DOF, ROTOR_DOF = 5, 6, 7
DETECTORS = ("fcl", "dart", "bullet", "ode")
DEFAULT_HALF_HEIGHT = 2.5e-5  # m: the path error is 0.11 x the half-height per 3 s (docs/engines/dart.md)
BULLET_DEFAULT_MARGIN = 0.04  # m: Bullet's convex margin, capped at 0.1 x the smallest half-extent


def detector_margin(detector: str, radius: float, half_height: float) -> float:
    """The rounding radius (m) the collision detector gives the cylinder's edges: Bullet's
    btCylinderShapeZ keeps min(0.04, 0.1 min(half extents)) inside its extents (setSafeMargin);
    FCL, DART and ODE collide the exact cylinder."""
    if detector == "bullet":
        return min(BULLET_DEFAULT_MARGIN, 0.1 * min(radius, half_height))
    return 0.0


def _iso(R=None, t=(0.0, 0.0, 0.0)):
    import dartpy as dart

    T = dart.math.Isometry3()
    T.set_rotation(np.eye(3) if R is None else np.asarray(R, dtype=float))
    T.set_translation(np.asarray(t, dtype=float))
    return T


def _R_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _set_inertia(body, mass: float, diag) -> None:
    import dartpy as dart

    from ...console import quiet  # DART warns on stderr for every zero mass and inertia it is given

    quiet(lambda: body.setInertia(dart.dynamics.Inertia(float(mass), np.zeros(3), np.diag([float(x) for x in diag]))))


def build_skeleton(params, *, half_height: float = DEFAULT_HALF_HEIGHT, rim_offset: float = 0.0,
                   friction: float = 1.0, restitution: float = 0.0, rotor_free: bool = False):
    """The robot's skeleton for ``params`` (see the module docstring)."""
    import dartpy as dart

    D = dart.dynamics
    p = params
    bare = p.I_G == 0.0
    sk = D.Skeleton("gyrowheel")
    j_xyz, slide = sk.createTranslationalJointAndBodyNodePair(None)
    j_hl, carrier = sk.createUniversalJointAndBodyNodePair(slide)
    j_hl.setAxis1(np.array([0.0, 0.0, 1.0]))
    j_hl.setAxis2(np.array([-1.0, 0.0, 0.0]))
    # child -> joint frame: B = (R_z(q1) R_x(-q2)) R_x(pi/2), i.e. the joint frame is B R_x(-pi/2)
    j_hl.setTransformFromChildBodyNode(_iso(_R_x(-math.pi / 2)))
    j_w, wheel = sk.createRevoluteJointAndBodyNodePair(carrier)
    j_w.setAxis(np.array([0.0, 0.0, 1.0]))
    if bare:
        j_t, gimbal = sk.createWeldJointAndBodyNodePair(carrier)
        j_r, rotor = sk.createWeldJointAndBodyNodePair(gimbal)
    else:
        j_t, gimbal = sk.createRevoluteJointAndBodyNodePair(carrier)
        j_t.setAxis(np.array([-1.0, 0.0, 0.0]))
        j_r, rotor = sk.createRevoluteJointAndBodyNodePair(gimbal)
        j_r.setAxis(np.array([0.0, 0.0, 1.0]))
        j_t.setActuatorType(D.ActuatorType.VELOCITY)
        j_r.setActuatorType(D.ActuatorType.PASSIVE if rotor_free else D.ActuatorType.VELOCITY)
    for j, n in zip((j_xyz, j_hl, j_w, j_t, j_r), JOINTS):
        j.setName(n)
    for b, n in zip((slide, carrier, wheel, gimbal, rotor), BODIES):
        b.setName(n)
    for j in (j_xyz, j_hl, j_w) + (() if bare else (j_t, j_r)):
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
    _set_inertia(slide, 0.0, (0.0, 0.0, 0.0))
    _set_inertia(gimbal, 0.0, (0.0, 0.0, 0.0))
    for b, name in ((carrier, "carrier"), (wheel, "wheel"), (rotor, "rotor")):
        m, *diag = _mi(p, name)
        _set_inertia(b, m, diag)
    shape = D.CylinderShape(float(p.Rw + rim_offset), float(2.0 * half_height))
    sn = wheel.createShapeNode(shape)
    sn.setName("rim")
    sn.createCollisionAspect()
    dyn = sn.createDynamicsAspect()
    dyn.setFrictionCoeff(float(friction))
    dyn.setRestitutionCoeff(float(restitution))
    sk.setSelfCollisionCheck(False)
    return sk


def build_ground(friction: float = 1.0, restitution: float = 0.0):
    """The ground: a welded body with the plane z = 0."""
    import dartpy as dart

    D = dart.dynamics
    g = D.Skeleton("ground")
    _, body = g.createWeldJointAndBodyNodePair(None)
    body.setName("ground")
    sn = body.createShapeNode(D.PlaneShape(np.array([0.0, 0.0, 1.0]), 0.0))
    sn.setName("plane")
    sn.createCollisionAspect()
    dyn = sn.createDynamicsAspect()
    dyn.setFrictionCoeff(float(friction))
    dyn.setRestitutionCoeff(float(restitution))
    return g


def collision_detector(name: str):
    import dartpy as dart

    C = dart.collision
    if name == "fcl":
        det = C.FCLCollisionDetector()
        det.setPrimitiveShapeType(C.FCLCollisionDetector.PrimitiveShape.PRIMITIVE)  # not a tessellated mesh
        return det
    return {"dart": C.DARTCollisionDetector, "bullet": C.BulletCollisionDetector,
            "ode": C.OdeCollisionDetector}[name]()


def set_lcp_solver(cs, name: str, iterations: int) -> None:
    """The contact's boxed LCP solver on the world's BoxedLcpConstraintSolver ``cs``. dartpy gives
    neither solver a constructor: the world's own are used, its primary (Dantzig) for "dantzig"
    (with its secondary, PGS, as DART's fallback when Dantzig fails) and its secondary (PGS) as
    the primary for "pgs", with ``iterations`` and Dantzig as its fallback."""
    import dartpy as dart

    pgs = cs.getSecondaryBoxedLcpSolver()
    if pgs is None or pgs.getType() != "PgsBoxedLcpSolver":
        raise RuntimeError(f"DART's secondary LCP solver is {pgs and pgs.getType()}, not PGS")
    opt = dart.constraint.PgsBoxedLcpSolverOption()
    opt.mMaxIteration = int(iterations)
    pgs.setOption(opt)
    if name == "pgs":  # PGS first, the world's Dantzig as the fallback (DART refuses a primary equal to its secondary)
        dantzig = cs.getBoxedLcpSolver()
        cs.setSecondaryBoxedLcpSolver(None)
        cs.setBoxedLcpSolver(pgs)
        cs.setSecondaryBoxedLcpSolver(dantzig)
        if cs.getSecondaryBoxedLcpSolver().getType() != "DantzigBoxedLcpSolver":
            raise RuntimeError("DART's fallback LCP solver is not Dantzig")
    got = cs.getBoxedLcpSolver().getType()
    if got != {"dantzig": "DantzigBoxedLcpSolver", "pgs": "PgsBoxedLcpSolver"}[name]:
        raise RuntimeError(f"DART's LCP solver is {got}, not {name}")


def build_world(params, s: dict):
    """(world, robot skeleton, ground skeleton) for the settings ``s``."""
    import dartpy as dart

    w = dart.simulation.World("gyrowheel")
    w.setGravity(np.array([0.0, 0.0, -float(params.g)]))
    w.setTimeStep(float(s["dt"]))
    sk = build_skeleton(params, half_height=s["half_height"], rim_offset=s["rim_offset"], friction=s["friction"],
                        restitution=s["restitution"], rotor_free=s["rotor"] == "free")
    ground = build_ground(s["friction"], s["restitution"])  # both shapes mu: DART combines them by min
    w.addSkeleton(sk)
    w.addSkeleton(ground)
    w.setCollisionDetector(collision_detector(s["collision"]))
    cs = w.getConstraintSolver()  # a BoxedLcpConstraintSolver (Dantzig, PGS as its fallback, by default)
    set_lcp_solver(cs, s["lcp"], s["pgs_iterations"])
    cs.setSplitImpulseEnabled(bool(s["split_impulse"]))
    return w, sk, ground
