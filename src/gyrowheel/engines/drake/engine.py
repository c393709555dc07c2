"""Drake engine: the robot as a MultibodyPlant, rolling on a rigid ground through frictional contact.

Model: ``model.py`` (SDFormat generated from Params, parsed by Drake; the ground, the servos and
the inputs added in code; ``model_options`` turns settings into model options); state
conversion: ``mapping.py``; the stepper (``Simulator.AdvanceTo``,
the discrete plant in chunks with a state logger, the continuous plant to each sample with
Drake's error-controlled integrator): ``sim.py``. Every default below was chosen by measurement
(bench/drake_study.py); the reasons are in docs/engines/drake.md ("Settings"), which each help
line points to. The Whipple bicycle (model ``whipple``): ``whipple/`` (build, mapping, sim,
bodies as the robot's ``gyrover/``), its settings ``WHIPPLE_KNOBS`` and ``whipple_options``; its
study in docs/engines/drake.md "The bicycle".
"""

from __future__ import annotations

from ...contract import EngineSpec, SettingsError
from ...settings import Setting
from .gyrover.build import APPROXIMATIONS, CONTACT_MODELS, GEOMETRIES, SAP_FAMILY, model_options, motors

__all__ = ["ENGINE", "SETTINGS", "model_options", "whipple_options", "motors", "INTEGRATORS", "DOC", "WHIPPLE_KNOBS"]

DOC = "docs/engines/drake.md"
# Drake's error-controlled integrators (systems::analysis, GetIntegrationSchemes()); the fixed-step
# ones (explicit_euler, semi_explicit_euler, runge_kutta2) are left out: the contact is stiff
INTEGRATORS = ("runge_kutta3", "runge_kutta5", "bogacki_shampine3", "radau3", "radau1", "implicit_euler",
               "velocity_implicit_euler", "cenic")


def _h(text: str, anchor: str) -> str:
    return f"{text} (study: {DOC}#{anchor})"


def _number_or_default(value):
    """A positive number, or "default" (None: the property is left to Drake's default)."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "default"):
        return "default"
    if isinstance(value, bool):
        raise ValueError("expected a number or default")
    v = float(value)
    if not v >= 0.0:
        raise ValueError("must not be negative")
    return v


SETTINGS = {
    "plant": Setting("discrete", _h("discrete (time step dt, a contact solver) | continuous (an "
                                    "error-controlled integrator)", "plant"), str,
                     choices=("discrete", "continuous")),
    "dt": Setting(1e-3, _h("discrete plant: time step, s", "timestep"), float, positive=True),
    "approximation": Setting("sap", _h("discrete plant: contact approximation", "approximation"), str,
                             choices=APPROXIMATIONS),
    "contact_model": Setting("point", _h("point | hydroelastic | hydroelastic_with_fallback", "geometry"),
                             str, choices=CONTACT_MODELS),
    "integrator": Setting("radau3", _h("continuous plant: Drake integrator", "continuous"), str,
                          choices=INTEGRATORS),
    "accuracy": Setting(1e-3, _h("continuous plant: the integrator's target accuracy", "continuous"),
                        float, positive=True),
    "max_step": Setting(1e-3, _h("continuous plant: largest step, s", "continuous"), float, positive=True),
    "stiffness": Setting(1e8, _h("rim point-contact stiffness, N/m (default: Drake's, from "
                                 "penetration_allowance)", "stiffness"), float,
                         parse_fn=_number_or_default),
    "dissipation": Setting(10.0, _h("rim Hunt-Crossley dissipation, s/m (TAMSI, Similar, Lagged, "
                                    "continuous; default: Drake's)", "stiffness"), float,
                           parse_fn=_number_or_default),
    "relaxation_time": Setting(0.1, _h("rim relaxation time, s (SAP's linear dissipation; default: "
                                       "Drake's)", "stiffness"), float, parse_fn=_number_or_default),
    "friction": Setting(1.0, _h("Coulomb friction coefficient of the rim on the ground", "friction"), float,
                        positive=True),
    "stiction_tolerance": Setting(1e-4, _h("m/s: the regularized friction's slip at full friction "
                                           "(continuous plant, TAMSI)", "stiction"), float, positive=True),
    "penetration_allowance": Setting(1e-3, _h("m: Drake's default stiffness and dissipation come from it "
                                              "(stiffness = default)", "defaults"), float, positive=True),
    "near_rigid_threshold": Setting(1.0, _h("SAP's near-rigid threshold (0 = off)", "approximation"),
                                    float, minimum=0.0),
    "rim": Setting("ellipsoid", _h("rim collision geometry: ellipsoid (a knife edge) | cylinder | sphere",
                                   "geometry"), str, choices=GEOMETRIES),
    "rim_halfwidth": Setting(1e-3, _h("half-width of the rim geometry, m", "geometry"), float, positive=True),
    "hydroelastic_modulus": Setting(0.0, _h("Pa; > 0 makes the rim compliant-hydroelastic (with "
                                            "contact_model hydroelastic*)", "geometry"), float, minimum=0.0),
    "resolution_hint": Setting(0.01, _h("m, the hydroelastic rim's mesh resolution", "geometry"), float,
                               positive=True),
    "motors": Setting("auto", _h("how the tilt and the rotor are held: pd (Drake's PD-controlled actuators, "
                                 "implicit in SAP, no reflected inertia) | armature (a reflected inertia "
                                 "and a servo in the diagram) | auto (pd with SAP, else armature)", "motors"),
                      str, choices=("auto", "pd", "armature")),
    "pd_kp": Setting(1e6, _h("motors = pd: tilt stiffness, N m/rad", "motors"), float, positive=True),
    "pd_kd": Setting(1e4, _h("motors = pd: tilt and rotor damping, N m s/rad", "motors"), float, positive=True),
    "tilt_armature": Setting(1e3, _h("reflected inertia of the tilt motor, kg m^2", "motors"), float,
                             positive=True),
    "tilt_omega": Setting(50.0, _h("tilt servo natural frequency, rad/s", "motors"), float, positive=True),
    "rotor_armature": Setting(1e3, _h("reflected inertia of the rotor motor, kg m^2", "motors"), float,
                              positive=True),
    "rotor_rate": Setting(10.0, _h("rotor speed servo: kd = rotor_armature * rate, 1/s", "motors"), float,
                          minimum=0.0),
    "height": Setting("knife", _h("initial centre height: knife (Rw cos q2) | rest (pressed in by the "
                                  "static load M g / stiffness)", "stiffness"), str, choices=("knife", "rest")),
    "chunk": Setting(0.25, "simulated seconds per advance: one AdvanceTo (discrete), or one per sample in it "
                     "(continuous); results do not depend on it", float, positive=True),
}


def whipple_options(settings: dict) -> dict:
    """The bicycle's SDF options of the effective settings (whipple/build.py: OPTIONS)."""
    s = settings

    def d(name):
        return None if s[name] == "default" else s[name]

    return {"rim": s["rim"], "rim_halfwidth": s["rim_halfwidth"], "stiffness": d("stiffness"),
            "dissipation": d("dissipation"), "relaxation_time": d("relaxation_time"), "friction": s["friction"],
            "hydroelastic_modulus": s["hydroelastic_modulus"] if s["hydroelastic_modulus"] > 0 else None,
            "resolution_hint": s["resolution_hint"]}


def build(scenario, settings: dict):
    if getattr(scenario, "model", "gyrover") == "whipple":
        from .whipple.sim import DrakeWhippleStepper

        if settings["contact_model"] == "hydroelastic" and settings["hydroelastic_modulus"] <= 0:
            raise SettingsError("engine 'drake': contact_model = hydroelastic needs hydroelastic_modulus > 0 "
                                f"(a compliant rim; {DOC}#geometry)")
        if settings["stiffness"] == 0.0:
            raise SettingsError("engine 'drake': stiffness must be positive (or default)")
        return DrakeWhippleStepper(scenario, settings, whipple_options(settings))
    from .gyrover.sim import DrakeStepper

    if settings["contact_model"] == "hydroelastic" and settings["hydroelastic_modulus"] <= 0:
        raise SettingsError("engine 'drake': contact_model = hydroelastic needs hydroelastic_modulus > 0 "
                            f"(a compliant rim; {DOC}#geometry)")
    if motors(settings) == "pd" and (settings["plant"] != "discrete" or settings["approximation"] not in SAP_FAMILY):
        raise SettingsError("engine 'drake': motors = pd needs plant = discrete with the SAP solver (sap, similar, "
                            "lagged): Drake's PD-controlled actuators are discrete only, and TAMSI applies them "
                            f"explicitly, which blows up at these gains ({DOC}#motors)")
    if (motors(settings) == "armature" and settings["plant"] == "discrete"
            and settings["approximation"] in SAP_FAMILY and scenario.params.has_rotor):
        raise SettingsError(f"engine 'drake': motors = armature with approximation = {settings['approximation']} "
                            "freezes the robot (SAP's convergence test is relative to the generalized momentum, "
                            f"which the armature's dominates); use motors = pd ({DOC}#motors)")
    if settings["plant"] == "continuous" and settings["integrator"] == "cenic" and scenario.params.has_rotor:
        raise SettingsError("engine 'drake': integrator = cenic freezes the robot (like SAP, its convergence test "
                            "is relative to the generalized momentum, which the rotor's armature dominates, and "
                            f"PD-controlled actuators are discrete only); the bare disk runs ({DOC}#motors)")
    if settings["stiffness"] == 0.0:
        raise SettingsError("engine 'drake': stiffness must be positive (or default)")
    return DrakeStepper(scenario, settings)


# how the engine builds the one-wheel robot (joints, rim geometry, motors, rotor): the model's build
# knobs; the rest are the engine's own (EngineSpec.settings / model_settings)
GYROVER_BUILD = ('rim', 'rim_halfwidth', 'motors', 'pd_kp', 'pd_kd', 'tilt_armature', 'tilt_omega', 'rotor_armature', 'rotor_rate', 'height')
ENGINE_KNOBS = {k: v for k, v in SETTINGS.items() if k not in GYROVER_BUILD}
GYROVER_KNOBS = {k: v for k, v in SETTINGS.items() if k in GYROVER_BUILD}
# how the engine builds the bicycle (docs/engines/drake.md "The bicycle"): the rims' geometry and the
# initial height, with the robot's defaults and choices (so that a model-less schema, every model's
# knobs merged, parses the same for both); the contact and plant knobs are the engine's
B = "the-bicycle"
WHIPPLE_KNOBS = {
    "rim": Setting("ellipsoid", _h("both rims' collision geometry: ellipsoid (a knife edge) | cylinder | sphere", B),
                   str, choices=GEOMETRIES),
    "rim_halfwidth": Setting(1e-3, _h("half-width of the rims' geometry, m", B), float, positive=True),
    "height": Setting("knife", _h("initial rear wheel centre height: knife (rR above the rear contact) | rest "
                                  "(pressed in by the rear wheel's static load / stiffness)", B), str,
                      choices=("knife", "rest")),
}


def _unused(settings: dict) -> frozenset:
    """The settings the chosen plant does not read."""
    if settings.get("plant") == "continuous":
        return frozenset({"dt", "approximation", "relaxation_time", "near_rigid_threshold"})
    return frozenset({"integrator", "accuracy", "max_step"})


ENGINE = EngineSpec(
    name="drake",
    error_source='The discrete plant treats the gyroscopic terms explicitly (the 19 Hz nutation grows at w^2 dt / 2 per second: large at dt 1 ms, small only near 25 us); the continuous plant is limited by its regularized friction (the wheel creeps in proportion to the stiction tolerance). On the bicycle (no fast rotor) the errors of the discrete plant are first order in dt (its semi-implicit Euler step), not of its contact.',
    summary="frictional contact of a knife-edge rim in Drake's MultibodyPlant (discrete SAP or continuous)",
    packages=(("drake", "pydrake"),),
    knob="dt",
    settings=ENGINE_KNOBS,
    model_settings={"gyrover": GYROVER_KNOBS, "whipple": WHIPPLE_KNOBS},
    models=("gyrover", "whipple"),
    build=build,
    doc=DOC,
    style={"color": "C5", "linestyle": "-.", "marker": "v"},
    sweep=(("sap", {"approximation": "sap"}, "dt", (1e-3, 5e-4, 2.5e-4, 1e-4)),
           ("tamsi", {"approximation": "tamsi"}, "dt", (1e-3, 5e-4, 2.5e-4, 1e-4)),
           ("continuous radau3", {"plant": "continuous", "integrator": "radau3"}, "accuracy", (1e-2, 1e-3, 1e-4))),
    shown=("plant", "approximation", "integrator"),
    unused=_unused,
    supports=frozenset({"inputs.T1eq", "inputs.T2", "inputs.T_phi", "inputs.T_delta", "inputs.T_theta"}),
    description_files={"models/gyrover/sdf/gyrowheel_drake.sdf": "gyrowheel.engines.drake.gyrover.build:robot_sdf",
                       "models/whipple/sdf/bicycle.sdf": "gyrowheel.engines.drake.whipple.build:bicycle_sdf"},
    mapping_roundtrip={"gyrover": "gyrowheel.engines.drake.gyrover.mapping:roundtrip_error",
                       "whipple": "gyrowheel.engines.drake.whipple.mapping:roundtrip_error"},
    bodies={"gyrover": "gyrowheel.engines.drake.gyrover.bodies:read_bodies",
            "whipple": "gyrowheel.engines.drake.whipple.bodies:read_bodies"},
)
