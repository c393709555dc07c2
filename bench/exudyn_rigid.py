"""Study variant (not the engine's model): the robot as separate rigid bodies.

Study-only code (moved here from the engine package). Used by bench/exudyn_study.py to measure what the kinematic tree buys. The wheel is a rigid
body (Euler parameters or a rotation vector) carrying the carrier's point mass Mp at C*; the
rotor is a second rigid body on a revolute joint about the axle; ObjectJointRollingDisc holds
the wheel on the ground. With a constant tilt q7 = 0 the carrier (a point mass with no inertia)
adds nothing but mass, so this is the tree model with ``rotor="free"``: only a free rotor, q7 = 0,
T2 = 0 and no friction are supported here.
"""

from __future__ import annotations

import math
import time

import numpy as np

from gyrowheel.contract import EngineError
from gyrowheel.models.gyrover import kinematics as K
from gyrowheel.models.gyrover.packed import inputs_at, pack


def rigid_bodies_initial(scenario) -> dict:
    """Initial poses and velocities (A coordinates) of the wheel and the rotor as free rigid
    bodies: ``R_AC, x_C, v_C, w_C`` and ``R_AG, w_G`` (q8 = 0), from the scenario's state."""
    ini, Rw = scenario.initial, scenario.params.Rw
    q7, q7d, _, _ = inputs_at(0.0, pack(scenario))
    bv = K.body_velocities(ini.q1, ini.q2, q7, ini.u1, ini.u2, ini.u3, q7d, ini.Omega, Rw)
    return {"R_AC": K.R_AC(ini.q1, ini.q2, ini.q3), "x_C": K.centre(ini.q1, ini.q2, ini.q4, ini.q5, Rw),
            "v_C": bv["v_C"], "w_C": bv["w_C"], "R_AG": K.R_AG(ini.q1, ini.q2, q7, 0.0), "w_G": bv["w_G"],
            "q7": q7}


def paper_from_wheel(R_AC, x_C, w_C, Rw, q1_0=0.0, q3_0=0.0):
    """(q (N, 6) with q7 = 0, u (N, 3)) from a wheel's sampled pose and angular velocity; the
    angles unwrapped to start within pi of q1_0, q3_0."""
    q1, q2, q3, q4, q5, u1, u2, u3 = K.state_from_wheel(R_AC, x_C, w_C, Rw)
    q1, q3 = K.unwrap_like(q1, q1_0), K.unwrap_like(q3, q3_0)
    return np.stack([q1, q2, q3, q4, q5, np.zeros_like(q1)], -1), np.stack([u1, u2, u3], -1)


def simulate_rigid(scenario, dt=1e-3, node="euler_parameters", newton_tol=1e-10, sample=1e-3):
    """Run the rigid-body variant; returns dict t, q, u, wall_s, newton_per_step, ok, message."""
    import exudyn as exu
    from exudyn import itemInterface as ii
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    exu.config.printToConsole = False
    if not (scenario.inputs.T1eq.is_zero and scenario.initial.q7 == 0.0 and scenario.inputs.T2.is_zero
            and not scenario.friction.active):
        raise EngineError("rigid-body variant: only q7 = 0, T2 = 0 and no friction")
    par = scenario.params
    ini = rigid_bodies_initial(scenario)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ntype = {"euler_parameters": exu.NodeType.RotationEulerParameters,
             "rotation_vector": exu.NodeType.RotationRotationVector}[node]
    rotor = scenario.params.has_rotor
    m_wheel = par.Mw + par.Mp + (0.0 if rotor else par.Mg)
    wheel = mbs.CreateRigidBody(
        inertia=RigidBodyInertia(mass=m_wheel, inertiaTensor=np.diag([par.I_C, par.I_C, 2 * par.I_C])),
        referencePosition=list(ini["x_C"]), referenceRotationMatrix=ini["R_AC"],
        initialVelocity=list(ini["v_C"]), initialAngularVelocity=list(ini["w_C"]),
        gravity=[0.0, 0.0, -par.g], nodeType=ntype, show=False)
    if rotor:
        rot = mbs.CreateRigidBody(
            inertia=RigidBodyInertia(mass=par.Mg, inertiaTensor=np.diag([par.I_G, par.I_G, 2 * par.I_G])),
            referencePosition=list(ini["x_C"]), referenceRotationMatrix=ini["R_AG"],
            initialVelocity=list(ini["v_C"]), initialAngularVelocity=list(ini["w_G"]),
            gravity=[0.0, 0.0, -par.g], nodeType=ntype, show=False)
        mbs.CreateRevoluteJoint(itemNumbers=[wheel, rot], position=list(ini["x_C"]),
                                axis=list(ini["R_AC"][:, 2]), useGlobalFrame=True, show=False)
    oGround = mbs.AddObject(ii.ObjectGround(visualization=ii.VObjectGround(show=False)))
    mG = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=oGround))
    R_axle = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    mW = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=wheel,
                                          localHT=exu.HT(rotation=R_axle, translation=[0.0, 0.0, 0.0])))
    mbs.AddObject(ii.ObjectJointRollingDisc(markerNumbers=[mG, mW], discRadius=par.Rw,
                                            visualization=ii.VObjectJointRollingDisc(show=False)))
    OV = exu.OutputVariableType
    sens = {k: mbs.AddSensor(ii.SensorBody(bodyNumber=wheel, outputVariableType=ov, storeInternal=True,
                                           writeToFile=False, visualization=ii.VSensorBody(show=False)))
            for k, ov in (("x", OV.Position), ("w", OV.AngularVelocity), ("R", OV.RotationMatrix))}
    mbs.Assemble()
    ss = exu.SimulationSettings()
    T = scenario.duration
    n = int(math.ceil(T / dt - 1e-9))
    ti = ss.timeIntegration
    ti.endTime, ti.numberOfSteps, ti.verboseMode, ti.adaptiveStep = T, n, 0, False
    ti.newton.relativeTolerance = ti.newton.absoluteTolerance = newton_tol
    ti.generalizedAlpha.useNewmark = ti.generalizedAlpha.useIndex2Constraints = True
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.0
    ss.show.statistics = ss.show.computationTime = False
    solver = exu.MainSolverImplicitSecondOrder()
    t0 = time.perf_counter()
    msg = ""
    try:
        ok = solver.SolveSystem(mbs, ss)
    except Exception as e:
        ok, msg = False, str(e).splitlines()[0]
    wall = time.perf_counter() - t0
    d = {k: np.asarray(mbs.GetSensorStoredData(v)) for k, v in sens.items()}
    t = d["x"][:, 0]
    stride = max(1, int(round(sample / (T / n))))
    sel = slice(0, None, stride)
    q, u = paper_from_wheel(d["R"][sel, 1:].reshape(-1, 3, 3), d["x"][sel, 1:], d["w"][sel, 1:], par.Rw,
                                    scenario.initial.q1, scenario.initial.q3)
    steps = max(1, int(solver.it.currentStepIndex))
    return {"t": t[sel], "q": q, "u": u, "wall_s": wall, "newton_per_step": solver.it.newtonStepsCount / steps,
            "ok": ok, "message": msg}
