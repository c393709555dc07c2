"""The model: the robot built with Newton's ``ModelBuilder`` in code, from Params and the body table.

Three links, the model's three bodies, each with its mass and central inertia from
``gyrowheel.models.gyrover.bodies`` (every mass centre at the wheel centre C*, the origin of
each link's frame), and no massless helper: Newton's D6 joint carries several axes at once, so

    world --root (D6: slides x, y, z of C*; then q1 about a_z, q2 about -x; child transform
      R_x(-pi/2), so that the link's frame is the lean frame B)--> carrier (B): point mass Mp
        --wheel (revolute, +z = b3)--> wheel (frame C): Mw, I_C, I_C, 2 I_C; the contact rim
        --gimbal (D6: q7 about -x = -b1, then q8 about +z = f3)--> rotor (frame G): Mg, I_G, I_G, 2 I_G

Newton's D6 composes its angular axes intrinsically (``compute_2d_rotational_dofs``: the second
axis turned by the first angle), so the root's rotation is R_z(q1) R_x(-q2) and the gimbal's
R_x(-q7) R_z(q8), those of docs/conventions.md. Generalized coordinates, Newton's order:
``[xC, yC, zC, q1, q2, q3, q7, q8]``, velocities their time derivatives (``mapping.py``). The bare
disk (I_G = 0): the rotor is a point mass Mg on a fixed joint (6 coordinates).

What Newton needs beyond the analytic model:

* the shapes carry no mass (density 0), so the links hold exactly the body table's numbers;
* the tilt q7 and the rotor spin q8 are Newton joint drives (``target_ke``, ``target_kd`` on
  ``joint_target_q``/``joint_target_qd``): a stiff PD servo onto q7(t) and q7dot (the tilt,
  prescribed) and a velocity servo onto Omega (the rotor, ``rotor = "motor"``; ``"free"``: no
  drive); the solvers differ in how they apply it (MuJoCo: actuators; the others: joint forces);
* the contact rim on the wheel (about b3), against Newton's ground plane z = 0: an ellipsoid
  (Rw + rim_offset, Rw + rim_offset, half_width), or a cylinder of half-height half_width;
  torsional and rolling friction 0 (Newton's defaults are not), restitution 0.

Nothing is written to disk (EngineSpec.description_files is empty).
"""

from __future__ import annotations

import math

import numpy as np

from ....models.gyrover.bodies import mass_and_diagonal as _mi

__all__ = ["JOINTS", "BODIES", "DOFS", "RIMS", "DEFAULT_HALF_WIDTH", "build_model", "WHEEL_DOF", "TILT_DOF",
           "ROTOR_DOF"]

JOINTS = ("root", "wheel", "gimbal")
BODIES = ("carrier", "wheel", "rotor")
DOFS = ("xC", "yC", "zC", "q1", "q2", "q3", "q7", "q8")
WHEEL_DOF, TILT_DOF, ROTOR_DOF = 5, 6, 7
RIMS = ("ellipsoid", "cylinder")
DEFAULT_HALF_WIDTH = 1e-3  # m: the rim's half-width along b3 (docs/engines/newton.md#rim)
# solvers that need a rotational inertia on every moving link: the maximal-coordinate ones (their pose
# updates divide by it) and MuJoCo (its compiler refuses a moving body below mjMINVAL)
NEEDS_INERTIA = ("xpbd", "semi_implicit", "mujoco")
PLACEHOLDER_INERTIA = 1e-6  # kg m^2 per axis on a link the model gives none (the carrier; the bare disk's
# rotor): the setting placeholder_inertia's default


def _quat_x(a: float):
    """Warp's quaternion (x, y, z, w) of a turn by a about x."""
    return (math.sin(a / 2.0), 0.0, 0.0, math.cos(a / 2.0))


def build_model(params, s: dict, device: str):
    """(newton.Model, {link: placeholder inertia}) of the robot for the settings ``s`` (see the module
    docstring). The solvers of ``NEEDS_INERTIA`` give a link without rotational inertia (the
    carrier's point mass, the bare disk's rotor) the setting ``placeholder_inertia`` per axis; Featherstone
    holds the table's zeros."""
    import newton
    import warp as wp

    p = params
    bare = p.I_G == 0.0
    B = newton.ModelBuilder(up_axis=newton.Axis.Z, gravity=(0.0, 0.0, -float(p.g)))
    Dof = newton.ModelBuilder.JointDofConfig
    B.default_joint_cfg.armature = 0.0
    if s["solver"] == "mujoco":
        newton.solvers.SolverMuJoCo.register_custom_attributes(B)
    free = dict(limit_lower=-1e10, limit_upper=1e10, limit_ke=0.0, limit_kd=0.0, armature=0.0, damping=0.0,
                friction=0.0, effort_limit=1e10, velocity_limit=1e10)

    placeholders = {}

    def body(name):
        m, ixx, iyy, izz = _mi(p, name)
        if s["solver"] in NEEDS_INERTIA and ixx == iyy == izz == 0.0:
            ixx = iyy = izz = float(s["placeholder_inertia"])
            placeholders[name] = ixx
        return B.add_link(mass=float(m), inertia=wp.mat33(float(ixx), 0.0, 0.0, 0.0, float(iyy), 0.0, 0.0, 0.0,
                                                         float(izz)), label=name, lock_inertia=True)

    carrier = body("carrier")
    j_root = B.add_joint_d6(-1, carrier, label="root",
                            linear_axes=[Dof(axis=a, **free) for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1))],
                            angular_axes=[Dof(axis=(0, 0, 1), **free), Dof(axis=(-1, 0, 0), **free)],
                            child_xform=wp.transform((0.0, 0.0, 0.0), wp.quat(*_quat_x(-math.pi / 2.0))))
    wheel = body("wheel")
    j_wheel = B.add_joint_revolute(carrier, wheel, axis=(0.0, 0.0, 1.0), label="wheel",
                                   collision_filter_parent=True, **free)
    rotor = body("rotor")
    if bare:
        j_gimbal = B.add_joint_fixed(carrier, rotor, label="gimbal")
    else:
        M = newton.JointTargetMode
        tilt = Dof(axis=(-1, 0, 0), **{**free, "target_ke": float(s["tilt_ke"]), "target_kd": float(s["tilt_kd"])},
                   actuator_mode=M.POSITION_VELOCITY)
        motor = s["rotor"] == "motor"
        spin = Dof(axis=(0, 0, 1), **{**free, "target_ke": 0.0, "target_kd": float(s["rotor_kd"]) if motor else 0.0},
                   actuator_mode=M.VELOCITY if motor else M.NONE)
        j_gimbal = B.add_joint_d6(carrier, rotor, label="gimbal", angular_axes=[tilt, spin],
                                  collision_filter_parent=True)
    B.add_articulation([j_root, j_wheel, j_gimbal], label="gyrowheel")

    cfg = newton.ModelBuilder.ShapeConfig(density=0.0, mu=float(s["friction"]), mu_torsional=0.0, mu_rolling=0.0,
                                          restitution=0.0, ke=float(s["ke"]), kd=float(s["kd"]), kf=float(s["kf"]),
                                          margin=0.0)
    R = float(p.Rw + s["rim_offset"])
    hw = float(s["half_width"])
    if s["rim"] == "ellipsoid":
        B.add_shape_ellipsoid(wheel, rx=R, ry=R, rz=hw, cfg=cfg, label="rim")
    else:
        B.add_shape_cylinder(wheel, radius=R, half_height=hw, cfg=cfg, label="rim")
    ground_cfg = newton.ModelBuilder.ShapeConfig(density=0.0, mu=float(s["friction"]), mu_torsional=0.0,
                                                 mu_rolling=0.0, restitution=0.0, ke=float(s["ke"]),
                                                 kd=float(s["kd"]), kf=float(s["kf"]), margin=0.0)
    B.add_ground_plane(cfg=ground_cfg)
    model = B.finalize(device=device, skip_validation_inertia=True)  # the table's numbers as given (a zero
    # inertia on the carrier's point mass would be raised to a tolerance: the reduced solvers need none)
    return model, placeholders


def rim_dims(params, s: dict) -> tuple:
    """(kind, R, half_width) of the contact rim."""
    return s["rim"], float(params.Rw + s["rim_offset"]), float(s["half_width"])


def central_inertias(model) -> list:
    """[(label, mass, inertia 3x3, com)] of the built model's links, as Newton holds them."""
    mass = model.body_mass.numpy()
    inertia = model.body_inertia.numpy()
    com = model.body_com.numpy()
    return [(model.body_label[i], float(mass[i]), np.asarray(inertia[i], dtype=float), np.asarray(com[i], dtype=float))
            for i in range(len(mass))]
