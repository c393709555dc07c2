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

The time-varying inputs (tilt, T2) and friction enter through user functions that read the
stepper's packed array (``gyrowheel.models.gyrover.packed``): ``set_inputs`` changes that array in place.
"""

from __future__ import annotations

import math

import numpy as np

from ....models.gyrover.bodies import mass_and_diagonal as _mi
from ....models.gyrover import kinematics as K
from ....models.gyrover.packed import friction_at, inputs_at
from . import mapping

__all__ = ["ExudynModel", "tree_definition", "exudyn_module"]

# B0 (the upright lean frame) in the heading frame H: the lean joint's rotation
R_HB0 = K.R_AB(0.0, 0.0)
# the rolling joint's disc axis is the marker's x axis: this turns it onto the wheel's axle (link z)
R_AXLE = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def exudyn_module():
    """``exudyn``, silenced."""
    import exudyn as exu

    exu.config.printToConsole = False
    return exu


def tree_definition(params, lay: mapping.Layout) -> dict:
    """The kinematic tree's link lists for ``params`` (masses from docs/conventions.md) and link indices."""
    exu = exudyn_module()
    JT = exu.JointType
    Z3 = np.zeros((3, 3))
    links = []  # (name, joint type, parent name, rotation, offset, mass, inertia about COM, COM)

    rotor = lay.rotor
    m_carrier = _mi(params, "carrier")[0] + (0.0 if rotor else _mi(params, "rotor")[0])  # bare disk: the rotor is a point mass at C*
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
        ("phi", JT.RevoluteZ, "theta", np.eye(3), off, _mi(params, "wheel")[0],
         np.diag(_mi(params, "wheel")[1:]), (0, 0, 0)),
    ]
    if rotor:
        links += [
            ("tilt", JT.RevoluteX, "theta", np.eye(3), off, 0.0, Z3, (0, 0, 0)),  # gimbal: massless
            ("spin", JT.RevoluteZ, "tilt", np.eye(3), (0, 0, 0), _mi(params, "rotor")[0],
             np.diag(_mi(params, "rotor")[1:]), (0, 0, 0)),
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


def _force_function(lay: mapping.Layout, p: np.ndarray):
    """The tree's forceUserFunction: T2(t) and the friction torques as generalized forces."""
    n = lay.n
    i_phi, i_psi, i_th = lay.i_phi, lay.i_psi, lay.i_theta
    zeros = np.zeros(n)
    speeds = mapping.speeds_from_tree_rates

    def user_force(mbs_, t, itemNumber, q, q_t):
        f = zeros.copy()
        q2, u1, u2, u3 = speeds(q[i_th], q_t[i_psi], q_t[i_th], q_t[i_phi])
        s2 = math.sin(q2)
        tau_b, tau_r, tau_y = friction_at(p, q2, u1, u2, u3)
        T2t = inputs_at(t, p)[3]
        # T2 and the bearing torque: on the wheel about b3, reaction on the carrier (joint
        # force); ground torques tau_r b3 on the wheel and tau_y a_z on the heading frame:
        # generalized forces dw/dqdot . torque (w_C = q1dot a_z + theta_dot b1 + q3dot b3)
        f[i_phi] = T2t + tau_b + tau_r
        f[i_psi] = tau_r * s2 + tau_y
        return f

    return user_force


def _tilt_functions(p: np.ndarray) -> dict:
    """The tilt constraint's offset user functions: -q7(t) and -q7dot(t) from the packed array."""
    return {"offsetUserFunction": lambda mbs_, t, itemNumber, lOffset: -inputs_at(t, p)[0],
            "offsetUserFunction_t": lambda mbs_, t, itemNumber, lOffset: -inputs_at(t, p)[1]}


class ExudynModel:
    """The Exudyn system of one scenario, assembled; its inputs are read from the packed array ``p``."""

    def __init__(self, scenario, settings: dict, p: np.ndarray):
        exu = exudyn_module()
        from exudyn import itemInterface as ii

        self.exu, self.ii = exu, ii
        self.scenario, self.settings, self.p = scenario, settings, p
        self.lay = lay = mapping.layout(settings["root"], scenario.params.has_rotor)
        self.tree = tree_definition(scenario.params, lay)
        self.c0, self.v0 = mapping.initial_coordinates(scenario, lay)
        self.SC = exu.SystemContainer()
        self.mbs = mbs = self.SC.AddSystem()  # keep the container alive
        self.node = mbs.AddNode(ii.NodeGenericODE2(
            referenceCoordinates=[0.0] * lay.n, initialCoordinates=list(self.c0),
            initialCoordinates_t=list(self.v0), numberOfODE2Coordinates=lay.n))
        # the user functions are needed for time-varying inputs and friction; a constant T2
        # and a constant tilt go in as constants (until set_inputs asks for the functions)
        ins = scenario.inputs
        self.user_loads = bool(scenario.friction.active or ins.T2.kind != "constant")
        self.user_tilt = not ins.T1eq.is_zero
        self._add_tree()
        self._add_rolling()
        self._add_rotor()
        self._add_sensors()
        mbs.Assemble()
        self.i_theta_sys = mbs.GetNodeODE2Index(self.node) + lay.i_theta

    def _add_tree(self) -> None:
        ii, exu, tree, lay = self.ii, self.exu, self.tree, self.lay
        jf = [0.0] * lay.n
        T2 = self.scenario.inputs.T2
        if not self.user_loads and not T2.is_zero:
            jf[lay.i_phi] = float(T2.values["value"])
        self.oKT = self.mbs.AddObject(ii.ObjectKinematicTree(
            nodeNumber=self.node, jointTypes=tree["jointTypes"], linkParents=tree["linkParents"],
            jointHTs=tree["jointHTs"], linkInertiasCOM=exu.Matrix3DList(tree["linkInertiasCOM"]),
            linkCOMs=exu.Vector3DList(tree["linkCOMs"]), linkMasses=tree["linkMasses"],
            gravity=[0.0, 0.0, -self.scenario.params.g], jointForceVector=jf,
            forceUserFunction=_force_function(lay, self.p) if self.user_loads else 0,
            visualization=ii.VObjectKinematicTree(show=False)))

    def _add_rolling(self) -> None:
        """Rolling without slip: the wheel's material contact point at rest."""
        ii, mbs = self.ii, self.mbs
        oGround = mbs.AddObject(ii.ObjectGround(visualization=ii.VObjectGround(show=False)))
        mGround = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=oGround, visualization=ii.VMarkerBodyRigid(show=False)))
        mWheel = mbs.AddMarker(ii.MarkerKinematicTreeRigid(
            objectNumber=self.oKT, linkNumber=self.tree["wheel"],
            localHT=self.exu.HT(rotation=R_AXLE, translation=[0.0, 0.0, 0.0]),
            visualization=ii.VMarkerKinematicTreeRigid(show=False)))
        axes = [1, 1, 0] if self.lay.root == "contact" else [1, 1, 1]
        self.oRoll = mbs.AddObject(ii.ObjectJointRollingDisc(
            markerNumbers=[mGround, mWheel], discRadius=self.scenario.params.Rw, constrainedAxes=axes,
            visualization=ii.VObjectJointRollingDisc(show=False)))

    def _add_rotor(self) -> None:
        """The prescribed tilt and the rotor's speed (held) as coordinate constraints."""
        ii, mbs, lay = self.ii, self.mbs, self.lay
        self.oTilt = self.oSpin = None
        if not lay.rotor:
            return
        nGr = mbs.AddNode(ii.NodePointGround(visualization=ii.VNodePointGround(show=False)))
        mGc = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nGr, coordinate=0))
        mTilt = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=lay.i_tilt))
        kw = _tilt_functions(self.p) if self.user_tilt else {}
        self.oTilt = mbs.AddObject(ii.CoordinateConstraint(
            markerNumbers=[mGc, mTilt], offset=float(self.c0[lay.i_tilt]),
            visualization=ii.VCoordinateConstraint(show=False), **kw))
        if self.settings["rotor"] == "held":
            mSpin = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=lay.i_spin))
            self.oSpin = mbs.AddObject(ii.CoordinateConstraint(
                markerNumbers=[mGc, mSpin], offset=float(self.scenario.initial.Omega), velocityLevel=True,
                visualization=ii.VCoordinateConstraint(show=False)))

    def use_input_functions(self) -> None:
        """Read the tilt and T2 from the packed array from now on (``set_inputs``), also where the
        scenario's inputs were constants."""
        mbs = self.mbs
        if not self.user_loads:
            mbs.SetObjectParameter(self.oKT, "jointForceVector", [0.0] * self.lay.n)
            mbs.SetObjectParameter(self.oKT, "forceUserFunction", _force_function(self.lay, self.p))
            self.user_loads = True
        if not self.user_tilt and self.oTilt is not None:
            for k, f in _tilt_functions(self.p).items():
                mbs.SetObjectParameter(self.oTilt, k, f)
            self.user_tilt = True

    def _add_sensors(self) -> None:
        """Sensors, every step, in memory only: coordinates, rates and (diagnostics) link outputs."""
        ii, mbs, exu, tree = self.ii, self.mbs, self.exu, self.tree
        OV = exu.OutputVariableType

        def node_sensor(ov):
            return mbs.AddSensor(ii.SensorNode(nodeNumber=self.node, outputVariableType=ov, storeInternal=True,
                                               writeToFile=False, visualization=ii.VSensorNode(show=False)))

        def link_sensor(link, ov, pos=(0.0, 0.0, 0.0)):
            return mbs.AddSensor(ii.SensorKinematicTree(
                objectNumber=self.oKT, linkNumber=link, localPosition=list(pos), outputVariableType=ov,
                storeInternal=True, writeToFile=False, visualization=ii.VSensorKinematicTree(show=False)))

        self.sensors = {"c": node_sensor(OV.Coordinates), "cd": node_sensor(OV.Coordinates_t)}
        if self.settings["diagnostics"]:
            w = tree["wheel"]
            self.sensors.update({
                "wheel_x": link_sensor(w, OV.Position), "wheel_v": link_sensor(w, OV.Velocity),
                "wheel_w": link_sensor(w, OV.AngularVelocity), "wheel_R": link_sensor(w, OV.RotationMatrix),
                "carrier_x": link_sensor(tree["carrier"], OV.Position, tree["carrier_com"]),
                "carrier_v": link_sensor(tree["carrier"], OV.Velocity, tree["carrier_com"]),
            })
            if self.lay.rotor:
                r = tree["rotor"]
                self.sensors.update({
                    "rotor_x": link_sensor(r, OV.Position), "rotor_v": link_sensor(r, OV.Velocity),
                    "rotor_w": link_sensor(r, OV.AngularVelocity), "rotor_R": link_sensor(r, OV.RotationMatrix),
                })
        # passive frame markers on the links (read by link_pose; no equations)
        self.link_markers = {
            name: mbs.AddMarker(ii.MarkerKinematicTreeRigid(
                objectNumber=self.oKT, linkNumber=tree[name], localPosition=[0.0, 0.0, 0.0],
                visualization=ii.VMarkerKinematicTreeRigid(show=False)))
            for name in ("carrier", "wheel", "gimbal", "rotor") if tree[name] is not None}

    # ------------------------------------------------------------------------------------------
    def engine_energy(self, rows: dict) -> np.ndarray:
        """T + V from the link outputs ``rows`` (sensor name -> (n, k)) with the masses and
        inertias read back from the engine's tree."""
        mbs, oKT, tr = self.mbs, self.oKT, self.tree
        masses = np.asarray(mbs.GetObjectParameter(oKT, "linkMasses"), dtype=float)
        inert = [np.asarray(J, dtype=float) for J in mbs.GetObjectParameter(oKT, "linkInertiasCOM")]
        g = -float(np.asarray(mbs.GetObjectParameter(oKT, "gravity"))[2])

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
        return E

    def mass_matrix(self, c, simulation_settings):
        """The system mass matrix (ODE2 part) that Exudyn assembles at tree coordinates ``c``."""
        exu, mbs, ss = self.exu, self.mbs, simulation_settings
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
        (the link frame's origin: C* for the wheel, gimbal and rotor; P or C* for the carrier).
        It overwrites the system's current state: not during a run."""
        exu, mbs = self.exu, self.mbs
        mbs.systemData.SetODE2Coordinates(list(map(float, c)))
        mbs.systemData.SetODE2Coordinates_t(list(map(float, cd)))
        OV = exu.OutputVariableType
        m = self.link_markers[link]
        out = [np.asarray(mbs.GetMarkerOutput(m, ov), dtype=float)
               for ov in (OV.RotationMatrix, OV.Position, OV.Velocity, OV.AngularVelocity)]
        return out[0].reshape(3, 3), out[1], out[2], out[3]
