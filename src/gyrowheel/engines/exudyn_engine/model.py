"""The robot in Exudyn: one ObjectKinematicTree (minimal coordinates) on an ObjectJointRollingDisc.

Bodies and joints (coordinates and signs: ``mapping.py``)::

    ground --PrismaticX--PrismaticY--PrismaticZ-- (centre C*)       [root "centre", the default]
           --RevoluteZ (heading q1)--
           --RevoluteX after R_HB0 (lean, coordinate -q2)-- carrier link = frame B: point mass Mp at C*
                |-- RevoluteZ (q3) -- wheel link C: Mw, inertia diag(I_C, I_C, 2 I_C)
                |-- RevoluteX (-q7) -- gimbal F (massless)
                        |-- RevoluteZ (q8) -- rotor link G: Mg, inertia diag(I_G, I_G, 2 I_G)

    ObjectJointRollingDisc(ground, wheel link): the wheel's material contact point has zero
    velocity (all three components, at velocity level: the joint is written that way).
    CoordinateConstraint(tilt = -q7(t)): a position-level constraint whose offset functions give
    -q7(t) (index 3) and -q7dot(t) (index 2).
    CoordinateConstraint(spin rate = Omega, velocityLevel): the rotor motor holds q8dot.

The carrier is the lean link itself, so it follows B by construction (it leans and turns with
the wheel, does not spin with it and cannot pitch about the axle). T2 acts on the wheel
coordinate (jointForceVector / forceUserFunction: on the wheel, reaction on its parent, the
carrier). The bare disk (I_G = 0) has no gimbal and rotor links: Mg sits on the carrier as a
point mass at C*.

Root "contact" (the alternative of the study): PrismaticX/Y carry the contact point P, the
wheel and gimbal joints sit at Rw b2 from it, so the centre's height Rw cos q2 is exact and the
rolling joint keeps only its two horizontal constraints (constrainedAxes [1, 1, 0]).
"""

from __future__ import annotations

import math

import numpy as np

from ...trajectory import Stop
from ..base import EngineError, RunResult
from . import mapping

# B0 (upright lean frame) in the heading frame H: b1 = h1, b2 = a_z, b3 = -h2 (kinematics._R_HB0)
R_HB0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

IMPLICIT = ("trapezoidal_index2", "generalized_alpha", "newmark_index2")
EXPLICIT = {"explicit_euler": "ExplicitEuler", "explicit_midpoint": "ExplicitMidpoint", "rk33": "RK33",
            "rk44": "RK44", "rk67": "RK67", "ode23": "ODE23", "dopri5": "DOPRI5", "dverk6": "DVERK6",
            "velocity_verlet": "VelocityVerlet"}


def _exu():
    import exudyn as exu

    exu.config.printToConsole = False
    return exu


def tree_definition(params, lay: mapping.Layout) -> dict:
    """The kinematic tree's link lists for ``params`` (masses from PHYSICS.md) and link indices."""
    exu = _exu()
    JT = exu.JointType
    Z3 = np.zeros((3, 3))
    links = []  # (name, joint type, parent name, rotation, offset, mass, inertia about COM, COM)

    rotor = lay.rotor
    m_carrier = params.Mp + (0.0 if rotor else params.Mg)  # bare disk: the rotor is a point mass at C*
    if lay.root == "contact":
        links += [("xP", JT.PrismaticX, None, np.eye(3), (0, 0, 0), 0.0, Z3, (0, 0, 0)),
                  ("yP", JT.PrismaticY, "xP", np.eye(3), (0, 0, 0), 0.0, Z3, (0, 0, 0))]
        top, off = "yP", (0.0, params.Rw, 0.0)  # C* = P + Rw b2, b2 = the lean link's y axis
    else:
        links += [("xC", JT.PrismaticX, None, np.eye(3), (0, 0, 0), 0.0, Z3, (0, 0, 0)),
                  ("yC", JT.PrismaticY, "xC", np.eye(3), (0, 0, 0), 0.0, Z3, (0, 0, 0)),
                  ("zC", JT.PrismaticZ, "yC", np.eye(3), (0, 0, 0), 0.0, Z3, (0, 0, 0))]
        top, off = "zC", (0.0, 0.0, 0.0)
    links += [
        ("psi", JT.RevoluteZ, top, np.eye(3), (0, 0, 0), 0.0, Z3, (0, 0, 0)),
        # the carrier: lean link, frame B, point mass at C* (zero inertia)
        ("theta", JT.RevoluteX, "psi", R_HB0, (0, 0, 0), m_carrier, Z3, off),
        ("phi", JT.RevoluteZ, "theta", np.eye(3), off, params.Mw,
         np.diag([params.I_C, params.I_C, 2.0 * params.I_C]), (0, 0, 0)),
    ]
    if rotor:
        links += [
            ("tilt", JT.RevoluteX, "theta", np.eye(3), off, 0.0, Z3, (0, 0, 0)),  # gimbal: massless
            ("spin", JT.RevoluteZ, "tilt", np.eye(3), (0, 0, 0), params.Mg,
             np.diag([params.I_G, params.I_G, 2.0 * params.I_G]), (0, 0, 0)),
        ]
    names = [ln[0] for ln in links]
    assert tuple(names) == lay.names, (names, lay.names)
    idx = {n: i for i, n in enumerate(names)}
    return {
        "jointTypes": [ln[1] for ln in links],
        "linkParents": [-1 if ln[2] is None else idx[ln[2]] for ln in links],
        "jointHTs": [exu.HT(rotation=ln[3], translation=list(map(float, ln[4]))) for ln in links],
        "linkMasses": [float(ln[5]) for ln in links],
        "linkInertiasCOM": [np.array(ln[6], dtype=float) for ln in links],
        "linkCOMs": [list(map(float, ln[7])) for ln in links],
        "carrier": idx["theta"], "wheel": idx["phi"],
        "rotor": idx["spin"] if rotor else None, "gimbal": idx["tilt"] if rotor else None,
        "carrier_com": list(map(float, off)),
    }


class ExudynSimulation:
    """One Exudyn model of a scenario, ready to run."""

    def __init__(self, scenario, settings: dict):
        from ...kane.rhs import inputs_at, pack
        from ...scenarios.friction import friction_torques

        exu = _exu()
        from exudyn import itemInterface as ii

        self.exu = exu
        self.scenario = scenario
        self.settings = settings
        integ = settings["integrator"]
        if integ in EXPLICIT:
            raise EngineError(
                f"engine 'exudyn': integrator {integ!r} is explicit: Exudyn's explicit solvers reject the "
                f"rolling joint, or, with constraints not eliminated, silently ignore it (the wheel falls "
                f"through the ground while reporting success); use {', '.join(IMPLICIT)}")
        par = scenario.params
        rotor = scenario.has_rotor
        self.lay = lay = mapping.layout(settings["root"], rotor)
        self.p = p = pack(scenario)
        self._inputs_at = inputs_at
        tree = tree_definition(par, lay)
        self.tree = tree

        c0, v0 = mapping.initial_coordinates(scenario, lay)
        self.c0, self.v0 = c0, v0
        SC = exu.SystemContainer()
        mbs = SC.AddSystem()
        self.SC, self.mbs = SC, mbs  # keep the container alive
        n = lay.n
        nG = mbs.AddNode(ii.NodeGenericODE2(referenceCoordinates=[0.0] * n, initialCoordinates=list(c0),
                                            initialCoordinates_t=list(v0), numberOfODE2Coordinates=n))
        self.node = nG

        # loads on the joint coordinates: T2 on the wheel (reaction on the carrier), friction
        fr = scenario.friction
        T2 = scenario.inputs.T2
        jf = []
        user_force = 0
        if fr.active or not (T2.kind == "constant"):
            code, fp = fr.code, fr.packed()
            i_phi, i_psi, i_th = lay.i_phi, lay.i_psi, lay.i_theta
            zeros = np.zeros(n)

            speeds = mapping.speeds_from_tree_rates

            def user_force(mbs_, t, itemNumber, q, q_t):
                f = zeros.copy()
                q2, u1, u2, u3 = speeds(q[i_th], q_t[i_psi], q_t[i_th], q_t[i_phi])
                s2 = math.sin(q2)
                tau_b, tau_r, tau_y = friction_torques(code, fp, q2, u1, u2, u3)
                T2t = inputs_at(t, p)[3]
                # T2 and the bearing torque: on the wheel about b3, reaction on the carrier (joint
                # force); ground torques tau_r b3 on the wheel and tau_y a_z on the heading frame:
                # generalized forces dw/dqdot . torque (w_C = q1dot a_z + theta_dot b1 + q3dot b3)
                f[i_phi] = T2t + tau_b + tau_r
                f[i_psi] = tau_r * s2 + tau_y
                return f

        elif not T2.is_zero:
            jf = [0.0] * n
            jf[lay.i_phi] = float(T2.values["value"])
        oKT = mbs.AddObject(ii.ObjectKinematicTree(
            nodeNumber=nG, jointTypes=tree["jointTypes"], linkParents=tree["linkParents"],
            jointHTs=tree["jointHTs"], linkInertiasCOM=exu.Matrix3DList(tree["linkInertiasCOM"]),
            linkCOMs=exu.Vector3DList(tree["linkCOMs"]), linkMasses=tree["linkMasses"],
            gravity=[0.0, 0.0, -par.g], jointForceVector=jf, forceUserFunction=user_force,
            visualization=ii.VObjectKinematicTree(show=False)))
        self.oKT = oKT

        # rolling without slip
        oGround = mbs.AddObject(ii.ObjectGround(visualization=ii.VObjectGround(show=False)))
        mGround = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=oGround, visualization=ii.VMarkerBodyRigid(show=False)))
        # the rolling joint's disc axis is the marker's x axis: turn it onto the wheel's axle (link z)
        R_axle = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
        mWheel = mbs.AddMarker(ii.MarkerKinematicTreeRigid(
            objectNumber=oKT, linkNumber=tree["wheel"], localHT=exu.HT(rotation=R_axle, translation=[0.0, 0.0, 0.0]),
            visualization=ii.VMarkerKinematicTreeRigid(show=False)))
        axes = [1, 1, 0] if lay.root == "contact" else [1, 1, 1]
        self.oRoll = mbs.AddObject(ii.ObjectJointRollingDisc(
            markerNumbers=[mGround, mWheel], discRadius=par.Rw, constrainedAxes=axes,
            visualization=ii.VObjectJointRollingDisc(show=False)))

        # prescribed tilt and rotor speed
        self.oTilt = self.oSpin = None
        if rotor:
            nGr = mbs.AddNode(ii.NodePointGround(visualization=ii.VNodePointGround(show=False)))
            mGc = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nGr, coordinate=0))
            mTilt = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nG, coordinate=lay.i_tilt))
            kw = {}
            if not scenario.inputs.T1eq.is_zero:
                kw["offsetUserFunction"] = lambda mbs_, t, itemNumber, lOffset: -inputs_at(t, p)[0]
                kw["offsetUserFunction_t"] = lambda mbs_, t, itemNumber, lOffset: -inputs_at(t, p)[1]
            self.oTilt = mbs.AddObject(ii.CoordinateConstraint(
                markerNumbers=[mGc, mTilt], offset=float(c0[lay.i_tilt]),
                visualization=ii.VCoordinateConstraint(show=False), **kw))
            if settings["rotor"] == "held":
                mSpin = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nG, coordinate=lay.i_spin))
                self.oSpin = mbs.AddObject(ii.CoordinateConstraint(
                    markerNumbers=[mGc, mSpin], offset=float(scenario.initial.Omega), velocityLevel=True,
                    visualization=ii.VCoordinateConstraint(show=False)))

        # sensors, every step, in memory only
        OV = exu.OutputVariableType

        def node_sensor(ov):
            return mbs.AddSensor(ii.SensorNode(nodeNumber=nG, outputVariableType=ov, storeInternal=True,
                                               writeToFile=False, visualization=ii.VSensorNode(show=False)))

        def link_sensor(link, ov, pos=(0.0, 0.0, 0.0)):
            return mbs.AddSensor(ii.SensorKinematicTree(
                objectNumber=oKT, linkNumber=link, localPosition=list(pos), outputVariableType=ov,
                storeInternal=True, writeToFile=False, visualization=ii.VSensorKinematicTree(show=False)))

        self.sensors = {"c": node_sensor(OV.Coordinates), "cd": node_sensor(OV.Coordinates_t)}
        if settings["diagnostics"]:
            w = tree["wheel"]
            self.sensors.update({
                "wheel_x": link_sensor(w, OV.Position), "wheel_v": link_sensor(w, OV.Velocity),
                "wheel_w": link_sensor(w, OV.AngularVelocity), "wheel_R": link_sensor(w, OV.RotationMatrix),
                "carrier_x": link_sensor(tree["carrier"], OV.Position, tree["carrier_com"]),
                "carrier_v": link_sensor(tree["carrier"], OV.Velocity, tree["carrier_com"]),
            })
            if rotor:
                r = tree["rotor"]
                self.sensors.update({
                    "rotor_x": link_sensor(r, OV.Position), "rotor_v": link_sensor(r, OV.Velocity),
                    "rotor_w": link_sensor(r, OV.AngularVelocity), "rotor_R": link_sensor(r, OV.RotationMatrix),
                })
        # passive frame markers on the links (read by link_pose; no equations)
        self.link_markers = {
            name: mbs.AddMarker(ii.MarkerKinematicTreeRigid(
                objectNumber=oKT, linkNumber=tree[name], localPosition=[0.0, 0.0, 0.0],
                visualization=ii.VMarkerKinematicTreeRigid(show=False)))
            for name in ("carrier", "wheel", "gimbal", "rotor") if tree[name] is not None}
        mbs.Assemble()
        self.i_theta_sys = mbs.GetNodeODE2Index(nG) + lay.i_theta

    # ------------------------------------------------------------------------------------------
    def simulation_settings(self, duration: float):
        """(SimulationSettings, number of steps, h) for a run over ``duration``, silent."""
        exu = self.exu
        s = self.settings
        nsteps = max(1, int(math.ceil(duration / s["dt"] - 1e-9)))
        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.startTime, ti.endTime, ti.numberOfSteps = 0.0, float(duration), nsteps
        ti.verboseMode = ti.verboseModeFile = 0
        ti.adaptiveStep = bool(s["adaptive_step"])
        ss.show.statistics = False
        ss.show.computationTime = False
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = 0.0  # every step (kept in memory: storeInternal, no files)
        nw = ti.newton
        nw.relativeTolerance = s["newton_rtol"]
        nw.absoluteTolerance = s["newton_atol"]
        nw.maxIterations = s["newton_max_iterations"]
        nw.useModifiedNewton = bool(s["modified_newton"])
        ga = ti.generalizedAlpha
        integ = s["integrator"]
        if integ == "trapezoidal_index2":  # = Newmark beta 1/4, gamma 1/2 with index-2 constraints
            ga.useNewmark, ga.useIndex2Constraints = True, True
            ga.newmarkBeta, ga.newmarkGamma = 0.25, 0.5
        elif integ == "newmark_index2":
            ga.useNewmark, ga.useIndex2Constraints = True, True
            ga.newmarkBeta, ga.newmarkGamma = s["newmark_beta"], s["newmark_gamma"]
        else:  # generalized_alpha: index 3 (Exudyn allows index 2 only with Newmark)
            ga.useNewmark, ga.useIndex2Constraints = False, False
            ga.spectralRadius = s["spectral_radius"]
        ga.computeInitialAccelerations = True
        return ss, nsteps, float(duration) / nsteps

    def _solver(self, ss):
        """The Exudyn solver object for a run (all implicit integrators share this class)."""
        return self.exu.MainSolverImplicitSecondOrder()

    # ------------------------------------------------------------------------------------------
    def run(self, t_samples, progress=None) -> RunResult:
        mbs = self.mbs
        t_samples = np.asarray(t_samples, dtype=float)
        duration = float(t_samples[-1])
        fall = math.radians(self.scenario.events.fall_angle_deg)
        ss, nsteps, h = self.simulation_settings(duration)
        i_th = self.i_theta_sys
        every = max(1, nsteps // 50)
        state = {"k": 0}
        getq = mbs.systemData.GetODE2Coordinates

        def pre_step(mbs_, t):
            state["k"] += 1
            if abs(getq()[i_th]) >= fall:  # fallen: stop here (the rows end at this step)
                return False
            if progress is not None and state["k"] % every == 0:
                progress(t)
            return True

        mbs.SetPreStepUserFunction(pre_step)
        solver = self._solver(ss)
        self.solver = solver
        stop_msg = ""
        ok = True
        try:
            ok = solver.SolveSystem(mbs, ss)
            if not ok:
                stop_msg = "Exudyn: " + (solver.GetErrorString() or "the solver stopped")
        except Exception as e:  # Newton failure, singular system, ...
            ok = False
            stop_msg = f"Exudyn: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        finally:
            mbs.SetPreStepUserFunction(0)

        data = {k: np.asarray(mbs.GetSensorStoredData(v)) for k, v in self.sensors.items()}
        steps = data["c"]
        ts = steps[:, 0] if steps.ndim == 2 and len(steps) else np.zeros(0)
        C = steps[:, 1:] if len(ts) else np.zeros((0, self.lay.n))
        CD = data["cd"][:, 1:] if len(ts) else np.zeros((0, self.lay.n))
        rest = {k: (v[:, 1:] if v.ndim == 2 and len(v) else np.zeros((0, 1))) for k, v in data.items()
                if k not in ("c", "cd")}

        # where the run ended
        finite = np.all(np.isfinite(C), axis=1) & np.all(np.isfinite(CD), axis=1)
        lean = np.abs(C[:, self.lay.i_theta]) if len(C) else np.zeros(0)
        reason, t_stop, msg = "end", duration, ""
        last = len(ts) - 1
        bad = np.nonzero(~finite)[0]
        if len(bad):
            last = bad[0] - 1
            reason, msg = "domain", "non-finite state"
        fell = np.nonzero(lean[: last + 1] >= fall)[0]
        if len(fell):
            last = fell[0]
            reason, msg = "fall", f"|q2| reached {self.scenario.events.fall_angle_deg} deg"
        elif reason == "end" and not ok:
            reason, msg = "error", stop_msg
        elif reason == "end" and ts[last] < duration - 1e-9 * max(1.0, duration):
            reason, msg = "error", stop_msg or "the Exudyn solver stopped early"
        last = max(last, 0)
        t_stop = float(ts[last]) if len(ts) else 0.0
        if reason == "end":
            t_stop = duration

        # samples: pick the step at each sample time, or interpolate (cubic Hermite) between steps
        ts_, C_, CD_ = ts[: last + 1], C[: last + 1], CD[: last + 1]
        keep = t_samples[t_samples <= t_stop + 1e-9 * max(1.0, t_stop)]
        if reason != "end" and (len(keep) == 0 or abs(keep[-1] - t_stop) > 1e-12):
            keep = np.append(keep, t_stop)
        Cs, CDs, pos = _resample(ts_, C_, CD_, keep)
        rows = {k: _lin(ts_, v[: last + 1], keep, pos) for k, v in rest.items()}

        Rw = self.scenario.params.Rw
        pap = mapping.paper_from_coordinates(self.lay, Cs, CDs, Rw)
        q, u = pap["q"], pap["u"]
        q[:, 0] = _unwrap_start(q[:, 0], self.scenario.initial.q1)
        q[:, 2] = _unwrap_start(q[:, 2], self.scenario.initial.q3)
        if not self.lay.rotor:  # no tilt coordinate: the prescribed tilt
            q[:, 5] = [self._inputs_at(float(ti), self.p)[0] for ti in keep]

        extra = {}
        if self.lay.rotor:
            q7_in = np.array([self._inputs_at(float(ti), self.p)[0] for ti in keep])
            extra["tilt_residual"] = q[:, 5] - q7_in
            extra["rotor_rate_deviation"] = pap["q8dot"] - self.scenario.initial.Omega
            if self.settings["rotor"] == "free":
                extra["q8dot"] = pap["q8dot"]  # the harness's energies then use the actual spin rate
        if self.settings["diagnostics"] and len(keep):
            extra.update(self._diagnostics(rows))
        elif len(keep):  # the same residual from the coordinates (the tree's kinematics)
            ck = mapping.contact_kinematics(*mapping.wheel_from_coordinates(self.lay, Cs, CDs, Rw), Rw)
            extra["constraint_residual"] = np.linalg.norm(ck["vP"], axis=-1)
        if len(keep) and reason == "end":
            worst = float(np.max(extra["constraint_residual"]))
            if not worst <= self.settings["residual_limit"]:
                reason = "error"
                msg = (f"the rolling constraint does not hold: contact point speed {worst:.3g} m/s "
                       f"> residual_limit {self.settings['residual_limit']:g}")
        it = solver.it
        stats = {
            "steps": max(0, len(ts_) - 1), "h": h, "newton_iterations": int(it.newtonStepsCount),
            "newton_per_step": float(it.newtonStepsCount) / max(1, len(ts_) - 1),
            "jacobians": int(it.newtonJacobiCount),
            "rejected_modified_newton": int(it.rejectedModifiedNewtonSteps),
            "solver": self.settings["integrator"],
        }
        return RunResult(t=keep, q=q, u=u, stop=Stop(reason, t_stop, msg), extra=extra, stats=stats)

    # ------------------------------------------------------------------------------------------
    def _diagnostics(self, rows) -> dict:
        """Constraint residuals and the engine's own energy, from the engine's link outputs."""
        par = self.scenario.params
        R = rows["wheel_R"].reshape(-1, 3, 3)
        ck = mapping.contact_kinematics(R, rows["wheel_x"], rows["wheel_v"], rows["wheel_w"], par.Rw)
        out = {"constraint_residual": np.linalg.norm(ck["vP"], axis=-1), "slip": ck["slip"],
               "penetration": ck["penetration"]}
        # T + V with the masses and inertias read back from the engine's tree
        mbs, oKT = self.mbs, self.oKT
        masses = np.asarray(mbs.GetObjectParameter(oKT, "linkMasses"), dtype=float)
        inert = [np.asarray(J, dtype=float) for J in mbs.GetObjectParameter(oKT, "linkInertiasCOM")]
        g = -float(np.asarray(mbs.GetObjectParameter(oKT, "gravity"))[2])
        tr = self.tree

        def body(prefix, link):
            m = masses[link]
            x, v = rows[prefix + "_x"], rows[prefix + "_v"]
            E = 0.5 * m * np.sum(v * v, -1) + m * g * x[:, 2]
            if prefix + "_w" in rows:
                Rb = rows[prefix + "_R"].reshape(-1, 3, 3)
                wl = np.einsum("nji,nj->ni", Rb, rows[prefix + "_w"])  # body-frame angular velocity
                E = E + 0.5 * np.einsum("ni,ij,nj->n", wl, inert[link], wl)
            return E

        E = body("wheel", tr["wheel"]) + body("carrier", tr["carrier"])
        if self.lay.rotor:
            E = E + body("rotor", tr["rotor"])
        out["engine_energy"] = E
        return out

    # ------------------------------------------------------------------------------------------
    def mass_matrix(self, c):
        """The system mass matrix (ODE2 part) that Exudyn assembles at tree coordinates ``c``."""
        exu, mbs = self.exu, self.mbs
        ss, _, _ = self.simulation_settings(1e-3)
        solver = exu.MainSolverImplicitSecondOrder()
        solver.InitializeSolver(mbs, ss)
        try:
            mbs.systemData.SetODE2Coordinates(list(map(float, c)))
            solver.ComputeMassMatrix(mbs)
            n = self.lay.n
            return np.array(solver.GetSystemMassMatrix())[:n, :n]
        finally:
            solver.FinalizeSolver(mbs, ss)

    def link_pose(self, c, cd, link: str):
        """(R_A_link, origin, origin velocity, angular velocity) of a link ('carrier', 'wheel',
        'gimbal', 'rotor') as Exudyn computes them at tree coordinates ``c`` and rates ``cd``
        (the link frame's origin: C* for the wheel, gimbal and rotor; P or C* for the carrier)."""
        exu, mbs = self.exu, self.mbs
        mbs.systemData.SetODE2Coordinates(list(map(float, c)))
        mbs.systemData.SetODE2Coordinates_t(list(map(float, cd)))
        OV = exu.OutputVariableType
        m = self.link_markers[link]
        out = [np.asarray(mbs.GetMarkerOutput(m, ov), dtype=float)
               for ov in (OV.RotationMatrix, OV.Position, OV.Velocity, OV.AngularVelocity)]
        return out[0].reshape(3, 3), out[1], out[2], out[3]


def _resample(ts, C, CD, t):
    """Coordinates and rates at times ``t``: the step's values where a step lands on the time,
    else a cubic Hermite interpolation between the two steps around it (O(h^4))."""
    if len(ts) == 0:
        return np.zeros((len(t), C.shape[1])), np.zeros((len(t), C.shape[1])), np.zeros(len(t), int)
    k = np.clip(np.searchsorted(ts, t, side="left"), 0, len(ts) - 1)
    exact = np.abs(ts[k] - t) <= 1e-9 * np.maximum(1.0, np.abs(t))
    km = np.clip(k - 1, 0, len(ts) - 1)
    exact_m = np.abs(ts[km] - t) <= 1e-9 * np.maximum(1.0, np.abs(t))
    Cs, CDs = C[k].copy(), CD[k].copy()
    Cs[exact_m & ~exact], CDs[exact_m & ~exact] = C[km][exact_m & ~exact], CD[km][exact_m & ~exact]
    pos = np.where(exact_m & ~exact, km, k).astype(float)
    interp = ~(exact | exact_m)
    if np.any(interp):
        i1 = k[interp]
        i0 = np.clip(i1 - 1, 0, len(ts) - 1)
        t0, t1 = ts[i0], ts[i1]
        dt = np.where(t1 > t0, t1 - t0, 1.0)
        s = ((t[interp] - t0) / dt)[:, None]
        hh = dt[:, None]
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        Cs[interp] = h00 * C[i0] + h10 * hh * CD[i0] + h01 * C[i1] + h11 * hh * CD[i1]
        # rate: derivative of the Hermite cubic
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        CDs[interp] = (d00 * C[i0] + d01 * C[i1]) / hh + d10 * CD[i0] + d11 * CD[i1]
        pos[interp] = i0 + s[:, 0]
    return Cs, CDs, pos


def _lin(ts, V, t, pos):
    """Linear interpolation of step-wise diagnostics at fractional step positions ``pos``."""
    if len(ts) == 0 or V.size == 0:
        return np.zeros((len(t),) + V.shape[1:])
    i0 = np.clip(np.floor(pos).astype(int), 0, len(ts) - 1)
    i1 = np.clip(i0 + 1, 0, len(ts) - 1)
    w = (pos - i0)[:, None]
    return (1 - w) * V[i0] + w * V[i1]


def _unwrap_start(a, ref):
    """Tree angles are continuous already; shift by 2 pi so that a[0] is within pi of ``ref``."""
    a = np.asarray(a, dtype=float)
    if a.size:
        a = a - 2 * np.pi * np.round((a[0] - ref) / (2 * np.pi))
    return a
