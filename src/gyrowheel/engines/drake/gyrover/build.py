"""SDFormat of the one-wheel robot for Drake, generated from :class:`gyrowheel.models.gyrover.params.Params`.

``robot_sdf(params, **options)`` is the robot (models/gyrover/sdf/gyrowheel_drake.sdf, written by
``gyrowheel models`` with the paper's parameters and the engine's default options). The engine
parses the same string for each scenario's own parameters and settings (:func:`build_diagram`:
``Parser.AddModelsFromString``, no file is read) and adds the ground, the inputs and the servos
in code. The chain (docs/engines/drake.md, "The model")::

    world
     └ x, y, z    three prismatic joints along a_x, a_y, a_z: the wheel centre C* (massless stages)
       └ heading  revolute about a_z (q1)                             (massless stage H)
         └ carrier  revolute "lean" about -b1 (q2): frame B; point mass Mp at C*
           ├ wheel  revolute "axle" about b3 (q3), frame C; Mw, diag(I_C, I_C, 2 I_C); collision "rim"
           └ gimbal revolute "tilt" about -b1 (q7), frame F (massless)
             └ rotor revolute "spin" about f3 (q8), frame G; Mg, diag(I_G, I_G, 2 I_G)
    Bare disk (I_G = 0): no gimbal, tilt or spin; the rotor's point mass Mg is welded to the carrier.

Link poses at the zero configuration: the stages at the model frame (= A), the carrier, wheel,
gimbal and rotor at B0 (b1 = a_x, b2 = a_z, b3 = -a_y: a turn of +90 deg about a_x). Drake
composes a revolute joint's rotation on the parent's frame, so R_AB = R_z(q1) R_x(-q2) R_B0 =
R_z(q1) R_HB0 R_x(-q2) (the paper's), R_AC = R_AB R_z(q3), R_AF = R_AB R_x(-q7), R_AG = R_AF R_z(q8).

Actuators (``<limit><effort>`` nonzero: Drake adds a JointActuator): ``axle`` (T2 on the wheel
about b3, its reaction on the carrier), ``tilt`` and ``spin``: Drake's PD-controlled actuators
(SAP, the default; reflected inertia 0) or a large reflected inertia (``drake:rotor_inertia``,
gear ratio 1: a stiff geared motor, like MuJoCo's armature) driven by the servo of
:func:`build_diagram`. Every other joint has effort 0 (no actuator).
"""

from __future__ import annotations

import math

from ....models.gyrover import MODEL_FILE_HEADER as HEADER
from ....models.gyrover.bodies import mass_and_diagonal as _mi
from ....models.gyrover.params import DEFAULTS, Params

__all__ = ["OPTIONS", "robot_sdf", "GEOMETRIES", "JOINTS", "model_options", "motors", "SAP_FAMILY", "build_diagram",
           "plant_config"]

# joints in the order of the chain (the position and velocity indices come from Drake)
JOINTS = ("x", "y", "z", "heading", "lean", "axle", "tilt", "spin")
GEOMETRIES = ("ellipsoid", "cylinder", "sphere")

# model options with the engine's defaults (the reasons: engine.SETTINGS, docs/engines/drake.md)
OPTIONS = {
    "rim": "ellipsoid",
    "rim_halfwidth": 1e-3,
    # reflected inertias of the tilt and spin motors: 0 with the default PD-controlled actuators
    # (SAP), the setting's 1e3 kg m^2 with the armature servo (TAMSI, continuous): model_options
    "tilt_armature": 0.0,
    "rotor_armature": 0.0,
    "stage_mass": 0.0,  # kg, of Mp on each stage and the gimbal (STAGE_MASS with the convex integrator)
    # the rim's contact material (None: the property is left out and Drake's default applies);
    # the ground is rigid (build_diagram), so these are the pair's own values
    "stiffness": 1e8,  # point contact stiffness, N/m
    "dissipation": 10.0,  # Hunt-Crossley dissipation, s/m (TAMSI, Similar, Lagged, continuous)
    "relaxation_time": 0.1,  # s, SAP's linear dissipation (ignored by the others; Drake's default)
    "friction": 1.0,  # static = dynamic Coulomb coefficient
    "hydroelastic_modulus": None,  # Pa: a compliant-hydroelastic rim (contact_model hydroelastic*)
    "resolution_hint": 0.01,  # m, the hydroelastic rim's tessellation
}

# the mass of each stage and of the gimbal with the convex integrator (cenic rejects massless
# bodies), taken from the driving unit's point mass Mp; 0 otherwise (then every mass centre is C*;
# with it, the x and y stages' 1e-9 kg do not move with C*: 2.5e-10 of the weight)
STAGE_MASS = 1e-9
_B0 = f"0 0 0 {math.pi / 2!r} 0 0"  # pose of B0 in the model frame (roll +90 deg)


def _f(x: float) -> str:
    return repr(float(x))


def _inertial(m: float, ixx: float, iyy: float, izz: float) -> str:
    return (f"<inertial><mass>{_f(m)}</mass><inertia><ixx>{_f(ixx)}</ixx><iyy>{_f(iyy)}</iyy>"
            f"<izz>{_f(izz)}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>")


def _rim(p: Params, o: dict) -> str:
    w = o["rim_halfwidth"]
    if o["rim"] == "ellipsoid":
        g = f"<ellipsoid><radii>{_f(p.Rw)} {_f(p.Rw)} {_f(w)}</radii></ellipsoid>"
    elif o["rim"] == "cylinder":
        g = f"<cylinder><radius>{_f(p.Rw)}</radius><length>{_f(2 * w)}</length></cylinder>"
    elif o["rim"] == "sphere":  # a ball of radius Rw: touches below C*, not in the wheel plane (study only)
        g = f"<sphere><radius>{_f(p.Rw)}</radius></sphere>"
    else:
        raise ValueError(f"sdf: rim must be one of {', '.join(GEOMETRIES)}, got {o['rim']!r}")
    return f'<collision name="rim"><geometry>{g}</geometry>{_material(o)}</collision>'


def _material(o: dict) -> str:
    """The rim's drake:proximity_properties (only the values that are set)."""
    items = []
    if o["hydroelastic_modulus"] is not None:
        items.append("<drake:compliant_hydroelastic/>")
        items.append(f"<drake:hydroelastic_modulus>{_f(o['hydroelastic_modulus'])}</drake:hydroelastic_modulus>")
        items.append(f"<drake:mesh_resolution_hint>{_f(o['resolution_hint'])}</drake:mesh_resolution_hint>")
    for key, tag in (("stiffness", "point_contact_stiffness"), ("dissipation", "hunt_crossley_dissipation"),
                     ("relaxation_time", "relaxation_time")):
        if o[key] is not None:
            items.append(f"<drake:{tag}>{_f(o[key])}</drake:{tag}>")
    if o["friction"] is not None:
        items.append(f"<drake:mu_dynamic>{_f(o['friction'])}</drake:mu_dynamic>")
        items.append(f"<drake:mu_static>{_f(o['friction'])}</drake:mu_static>")
    return "<drake:proximity_properties>" + "".join(items) + "</drake:proximity_properties>"


def _joint(name: str, kind: str, parent: str, child: str, axis: str, effort: float | None = 0.0,
           armature: float | None = None) -> str:
    lim = "" if effort is None else f"<limit><effort>{_f(effort)}</effort></limit>"
    arm = (f"<drake:rotor_inertia>{_f(armature)}</drake:rotor_inertia><drake:gear_ratio>1.0</drake:gear_ratio>"
           if armature is not None else "")
    return (f'  <joint name="{name}" type="{kind}"><parent>{parent}</parent><child>{child}</child>'
            f'<axis><xyz expressed_in="__model__">{axis}</xyz>{lim}</axis>{arm}</joint>')


def _opts(options: dict) -> dict:
    unknown = set(options) - set(OPTIONS)
    if unknown:
        raise ValueError(f"sdf: unknown option(s) {', '.join(sorted(unknown))}")
    o = dict(OPTIONS)
    o.update(options)
    return o


def robot_sdf(params: Params = DEFAULTS, **options) -> str:
    """The robot as SDFormat 1.9 (bodies, joints, actuators, the rim's collision geometry; no
    ground and no contact properties: those are added in code, per setting)."""
    o = _opts(options)
    p = params
    rotor = p.I_G > 0.0
    L = []
    a = L.append
    a('<?xml version="1.0"?>')
    a(f"<!-- {HEADER}. -->")
    a("<!-- One-wheel Gyrover-type robot for Drake, docs/engines/drake.md. Params: "
      + ", ".join(f"{k} = {v!r}" for k, v in p.as_dict().items()) + ". -->")
    a('<sdf version="1.9" xmlns:drake="http://drake.mit.edu">')
    a('<model name="gyrowheel">')
    a("  <!-- the wheel centre C*: three massless prismatic stages along a_x, a_y, a_z -->")
    ms = o["stage_mass"]
    if ms > 0:
        a(f"  <!-- each stage (and the gimbal) carries {ms!r} kg of the point mass Mp (Drake's convex")
        a("       integrator rejects a body without mass) -->")
    for name in ("x_stage", "y_stage", "z_stage", "heading_stage"):
        a(f'  <link name="{name}">{_inertial(ms, 0.0, 0.0, 0.0)}</link>')
    a(_joint("x", "prismatic", "world", "x_stage", "1 0 0"))
    a(_joint("y", "prismatic", "x_stage", "y_stage", "0 1 0"))
    a(_joint("z", "prismatic", "y_stage", "z_stage", "0 0 1"))
    a("  <!-- heading q1 about a_z; lean q2 about -b1: the carrier is the lean frame B -->")
    a(_joint("heading", "revolute", "z_stage", "heading_stage", "0 0 1"))
    a("  <!-- carrier = lean frame B: the driving unit's point mass Mp at C* -->")
    n_small = 5 if rotor else 4
    a(f'  <link name="carrier"><pose>{_B0}</pose>{_inertial(_mi(p, "carrier")[0] - n_small * ms, *_mi(p, "carrier")[1:])}</link>')
    a(_joint("lean", "revolute", "heading_stage", "carrier", "-1 0 0"))
    a("  <!-- wheel C: q3 about b3; the drive torque T2 acts on it, its reaction on the carrier -->")
    a(f'  <link name="wheel"><pose>{_B0}</pose>{_inertial(*_mi(p, "wheel"))}')
    a(f"    {_rim(p, o)}")
    a("  </link>")
    a(_joint("axle", "revolute", "carrier", "wheel", "0 -1 0", effort=None))
    if rotor:
        a("  <!-- gimbal F (massless): tilt q7 about -b1; its motor: Drake's PD actuator (SAP), or a stiff")
        a("       geared motor (a reflected inertia) with a servo in the diagram (TAMSI, continuous) -->")
        a(f'  <link name="gimbal"><pose>{_B0}</pose>{_inertial(ms, 0.0, 0.0, 0.0)}</link>')
        a(_joint("tilt", "revolute", "carrier", "gimbal", "-1 0 0", effort=None, armature=o["tilt_armature"]))
        a("  <!-- rotor G: spin q8 about f3, held at Omega by its motor (as the tilt's) -->")
        a(f'  <link name="rotor"><pose>{_B0}</pose>{_inertial(*_mi(p, "rotor"))}</link>')
        a(_joint("spin", "revolute", "gimbal", "rotor", "0 -1 0", effort=None, armature=o["rotor_armature"]))
    else:
        a("  <!-- bare disk (I_G = 0): the rotor is a point mass Mg at C*, welded to the carrier -->")
        a(f'  <link name="rotor"><pose>{_B0}</pose>{_inertial(*_mi(p, "rotor"))}</link>')
        a('  <joint name="rotor_weld" type="fixed"><parent>carrier</parent><child>rotor</child></joint>')
    a("</model>")
    a("</sdf>")
    return "\n".join(L) + "\n"


# ----------------------------------------------------------------------------- settings -> options

# the approximations that Drake's SAP solver solves (its convergence test is relative to the
# generalized momentum, which a 1e3 kg m^2 armature at 1500 rad/s dominates: docs "motors")
SAP_FAMILY = ("sap", "similar", "lagged")


def motors(settings: dict) -> str:
    """pd or armature (auto: pd with the SAP solver's approximations, else armature)."""
    m = settings["motors"]
    if m == "auto":
        return "pd" if settings["plant"] == "discrete" and settings["approximation"] in SAP_FAMILY else "armature"
    return m


def model_options(settings: dict) -> dict:
    """The SDF options of the effective settings (the one place where settings become model options)."""
    s = settings

    def d(name):
        return None if s[name] == "default" else s[name]

    pd = motors(s) == "pd"
    return {
        "rim": s["rim"], "rim_halfwidth": s["rim_halfwidth"],
        "tilt_armature": 0.0 if pd else s["tilt_armature"], "rotor_armature": 0.0 if pd else s["rotor_armature"],
        "stiffness": d("stiffness"), "dissipation": d("dissipation"), "relaxation_time": d("relaxation_time"),
        "friction": s["friction"],
        "hydroelastic_modulus": s["hydroelastic_modulus"] if s["hydroelastic_modulus"] > 0 else None,
        "resolution_hint": s["resolution_hint"],
        "stage_mass": STAGE_MASS if s["plant"] == "continuous" and s["integrator"] == "cenic" else 0.0,
    }


# ----------------------------------------------------------------------------- the diagram

# Drake's names of the discrete contact approximations and contact models (MultibodyPlantConfig)
# the ground's point stiffness: finite (Drake's SAP turns an infinite one into NaN), so large that the
# pair's series stiffness k g / (k + g) and its weighted dissipation are the rim's to 1e-12
GROUND_STIFFNESS = 1e20
APPROXIMATIONS = ("sap", "tamsi", "similar", "lagged")
CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")


class Built:
    """The Drake diagram of one run: ``diagram``, ``plant``, the ``inputs`` TrajectorySource
    (feed-forward actuation u_ff(t)), the ``logger`` (discrete plant: the state at every step),
    the rim and ground geometry ids, and ``joints`` {name: Joint}."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def plant_config(time_step: float, approximation: str = "sap", contact_model: str = "point",
                 stiction_tolerance: float | None = None, penetration_allowance: float | None = None,
                 near_rigid_threshold: float | None = None):
    """MultibodyPlantConfig of the settings (None: Drake's default)."""
    from pydrake.multibody.plant import MultibodyPlantConfig

    cfg = MultibodyPlantConfig(time_step=time_step, contact_model=contact_model,
                               discrete_contact_approximation=approximation if time_step > 0 else "")
    if stiction_tolerance is not None:
        cfg.stiction_tolerance = stiction_tolerance
    if penetration_allowance is not None:
        cfg.penetration_allowance = penetration_allowance
    if near_rigid_threshold is not None:
        cfg.sap_near_rigid_threshold = near_rigid_threshold
    return cfg


def build_diagram(params: Params, options: dict, config, *, gains, log_period: float | None,
                  pd_gains=None):
    """The plant of ``robot_sdf(params, **options)`` with a rigid ground, gravity -g a_z, and the
    actuation u = u_ff(t) - K x: ``gains`` = (kp_tilt, kd_tilt, kd_spin); u_ff comes from the
    TrajectorySource ``inputs`` (the stepper sets its trajectory). ``pd_gains`` = (kp_tilt,
    kd_tilt, kd_spin): instead, the tilt and spin actuators are Drake's PD-controlled actuators
    (implicit in SAP; discrete plant only), their desired state [qd, vd] from the
    TrajectorySource ``desired`` (K is then zero). ``log_period``: a VectorLogSink of the
    plant's state at that period (None: no logger)."""
    import numpy as np
    from pydrake.geometry import AddContactMaterial, AddRigidHydroelasticProperties, HalfSpace, ProximityProperties
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Adder, LogVectorOutput, MatrixGain, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    o = _opts(options)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(config, builder)
    Parser(plant).AddModelsFromString(robot_sdf(params, **o), "sdf")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -params.g])
    # the ground: rigid (infinite point stiffness, rigid hydroelastic, zero relaxation time), so
    # the pair's stiffness, dissipation and relaxation time are the rim's; the same friction
    # coefficient, so Drake's combination 2 mu1 mu2 / (mu1 + mu2) is the rim's too
    props = ProximityProperties()
    mu = o["friction"] if o["friction"] is not None else 1.0
    AddContactMaterial(properties=props, point_stiffness=GROUND_STIFFNESS if o["stiffness"] is not None else None,
                       dissipation=o["dissipation"], friction=CoulombFriction(mu, mu))
    props.AddProperty("material", "relaxation_time", 0.0)
    AddRigidHydroelasticProperties(props)
    ground = plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "ground", props)
    if pd_gains is not None and params.I_G > 0.0:
        from pydrake.multibody.tree import PdControllerGains

        kp, kd, kd_spin = pd_gains
        plant.GetJointActuatorByName("tilt").set_controller_gains(PdControllerGains(p=kp, d=kd))
        plant.GetJointActuatorByName("spin").set_controller_gains(PdControllerGains(p=0.0, d=kd_spin))
    plant.Finalize()
    joints = {j: plant.GetJointByName(j) for j in JOINTS if plant.HasJointNamed(j)}
    nx = plant.num_positions() + plant.num_velocities()
    nq = plant.num_positions()
    nu = plant.num_actuators()
    K = np.zeros((nu, nx))
    acts = {plant.get_joint_actuator(a).joint().name(): plant.get_joint_actuator(a).input_start()
            for a in plant.GetJointActuatorIndices()}
    if "tilt" in joints and pd_gains is None:
        kp, kd, kd_spin = gains
        K[acts["tilt"], joints["tilt"].position_start()] = kp
        K[acts["tilt"], nq + joints["tilt"].velocity_start()] = kd
        K[acts["spin"], nq + joints["spin"].velocity_start()] = kd_spin
    feedback = builder.AddSystem(MatrixGain(-K))
    inputs = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.zeros((nu, 2)))))
    add = builder.AddSystem(Adder(2, nu))
    builder.Connect(plant.get_state_output_port(), feedback.get_input_port())
    builder.Connect(feedback.get_output_port(), add.get_input_port(0))
    builder.Connect(inputs.get_output_port(), add.get_input_port(1))
    builder.Connect(add.get_output_port(), plant.get_actuation_input_port())
    desired = None
    if pd_gains is not None and "tilt" in joints:
        desired = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold([0.0, 1.0],
                                                                                      np.zeros((2 * nu, 2)))))
        builder.Connect(desired.get_output_port(),
                        plant.get_desired_state_input_port(plant.GetModelInstanceByName("gyrowheel")))
    logger = LogVectorOutput(plant.get_state_output_port(), builder, log_period) if log_period else None
    diagram = builder.Build()
    rim = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("wheel"))[0]
    return Built(diagram=diagram, plant=plant, scene_graph=scene_graph, inputs=inputs, desired=desired, logger=logger,
                 joints=joints, actuators=acts, K=K, rim=rim, ground=ground)
