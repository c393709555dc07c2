"""The Whipple bicycle in Exudyn: one ObjectKinematicTree (minimal coordinates) on two ObjectJointRollingDisc.

Built in Meijaard's axes (x forward, y right, z down; ``mapping.DOWN``): gravity is +g along z
and each rolling joint's ground plane has the upward normal -z, so no other frame conversion
exists. Links and joints (coordinates: ``mapping.py``)::

    ground --PrismaticX--PrismaticY--                     x, y: the rear contact P_R  [root "contact"]
           --RevoluteZ (yaw)--RevoluteX (roll)--
           --RevoluteY (pitch), at C_R = P_R + (0, 0, -rR) in the rolled frame--  rear frame B: mB at (xB, zB)
                |-- RevoluteY (rear_wheel) at C_R                              rear wheel R: mR, diag(IRxx, IRyy, IRxx)
                |-- RevoluteZ (steer) of a joint frame at the steer axis' ground point S whose z axis is the
                |   steer axis (pointing down: Ry(lam))                        front frame H: mH at (xH, zH)
                        |-- RevoluteY (front_wheel) at C_F, the joint frame turned back by Ry(lam)^T
                                                                               front wheel F: mF, diag(IFxx, IFyy, IFxx)

    root "centre" (the alternative): PrismaticX/Y/Z carry the rear wheel centre C_R, the pitch
    joint sits there with no offset.

    ObjectJointRollingDisc(ground, R) and (ground, F): each wheel's material contact point has
    zero velocity (the disc axis is the link's y, the plane normal -z). Both are written at
    velocity level; root "contact" leaves the rear one its two horizontal components (the rear
    wheel centre's height is exact by construction), the front one keeps all three (its normal
    component is the derivative of the contact condition that fixes the pitch).

Every mass, centre and inertia tensor is the body table's (``gyrowheel.models.whipple.bodies``),
written into each link's own frame at the reference configuration (the front frame's link axes
are turned by Ry(lam), its tensor with them); every joint offset is the geometry's
(``gyrowheel.models.whipple.geometry``: C_R, S, C_F in the reference configuration). The inputs
are the tree's joint forces: T_phi on roll, T_delta on steer, T_theta on rear_wheel (each the
generalized force of the reference's load: docs/engines/exudyn.md#the-bicycle).
"""

from __future__ import annotations

import numpy as np

from ....models.whipple import geometry as G
from ....models.whipple.bodies import by_name
from . import mapping

__all__ = ["WhippleModel", "tree_definition", "exudyn_module", "LINK_BODY"]

# the tree link of each model body (the others are massless stages: the root's prismatic links,
# yaw and roll)
LINK_BODY = {"pitch": "B", "rear_wheel": "R", "steer": "H", "front_wheel": "F"}


def exudyn_module():
    """``exudyn``, silenced."""
    import exudyn as exu

    exu.config.printToConsole = False
    return exu


def _frame_z(d: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``d`` and whose y axis is the rear frame's y (d lies in B's x-z plane)."""
    y = np.array([0.0, 1.0, 0.0])
    return np.column_stack([np.cross(y, d), y, d])


def tree_definition(params, lay: mapping.Layout) -> dict:
    """The kinematic tree's link lists for ``params`` and the link indices."""
    exu = exudyn_module()
    JT = exu.JointType
    I3, Z3, o = np.eye(3), np.zeros((3, 3)), np.zeros(3)
    ref = G.bodies(np.zeros(8), params)  # the reference configuration: upright, straight, at the origin
    P_R, C_R, S, C_F = ref["P_R"], ref["C_R"], ref["S_ground"], ref["C_F"]
    R_S = _frame_z(mapping.steer_axis(params))  # the steer joint's frame in B
    if lay.root == "contact":
        base = [("x", JT.PrismaticX, None, I3, o), ("y", JT.PrismaticY, "x", I3, o)]
        top, pitch_at = "y", C_R - P_R  # in the rolled frame: (0, 0, -rR)
    else:
        base = [("xc", JT.PrismaticX, None, I3, o), ("yc", JT.PrismaticY, "xc", I3, o),
                ("zc", JT.PrismaticZ, "yc", I3, o)]
        top, pitch_at = "zc", o
    # (name, joint type, parent, joint rotation and offset in the parent link's frame)
    joints = base + [
        ("yaw", JT.RevoluteZ, top, I3, o),
        ("roll", JT.RevoluteX, "yaw", I3, o),
        ("pitch", JT.RevoluteY, "roll", I3, pitch_at),
        ("steer", JT.RevoluteZ, "pitch", R_S, S - C_R),
        ("rear_wheel", JT.RevoluteY, "pitch", I3, o),
        ("front_wheel", JT.RevoluteY, "steer", R_S.T, R_S.T @ (C_F - S)),
    ]
    names = [j[0] for j in joints]
    assert tuple(names) == lay.names, (names, lay.names)
    idx = {n: i for i, n in enumerate(names)}
    # each body link's frame in the reference configuration (ground axes): origin and rotation
    frame0 = {"pitch": (C_R, I3), "rear_wheel": (C_R, I3), "steer": (S, R_S), "front_wheel": (C_F, I3)}
    table = by_name(params)
    masses, inertias, coms = [], [], []
    for n in names:
        if n in LINK_BODY:
            b = table[LINK_BODY[n]]
            origin, R0 = frame0[n]
            masses.append(float(b.mass))
            inertias.append(R0.T @ np.array(b.inertia, dtype=float) @ R0)
            coms.append(list(map(float, R0.T @ (np.array(b.centre, dtype=float) - origin))))
        else:
            masses.append(0.0)
            inertias.append(Z3.copy())
            coms.append([0.0, 0.0, 0.0])
    return {
        "jointTypes": [j[1] for j in joints],
        "linkParents": [-1 if j[2] is None else idx[j[2]] for j in joints],
        "jointHTs": [exu.HT(rotation=j[3], translation=list(map(float, j[4]))) for j in joints],
        "linkMasses": masses, "linkInertiasCOM": inertias, "linkCOMs": coms,
        "index": idx, "R_S": R_S, "frame0": {n: frame0[n][1] for n in LINK_BODY},
    }


def joint_forces(lay: mapping.Layout, T_phi: float, T_delta: float, T_theta: float) -> list:
    """The tree's joint force vector of the three input torques: the reference's loads (T_phi Y.x
    on B from the ground; T_delta s on H, -T_delta s on B; T_theta B.y on R, -T_theta B.y on B)
    have these generalized forces and no others, since the roll, steer and rear wheel joints
    turn about exactly those axes (derive.py)."""
    f = [0.0] * lay.n
    f[lay.index("roll")] = float(T_phi)
    f[lay.index("steer")] = float(T_delta)
    f[lay.index("rear_wheel")] = float(T_theta)
    return f


class WhippleModel:
    """The Exudyn system of one bicycle scenario, assembled."""

    def __init__(self, scenario, settings: dict, p: np.ndarray):
        exu = exudyn_module()
        from exudyn import itemInterface as ii

        self.exu, self.ii = exu, ii
        self.scenario, self.settings, self.p = scenario, settings, p
        self.params = par = scenario.params
        self.lay = lay = mapping.layout(settings["root"])
        self.tree = tree_definition(par, lay)
        self.c0, self.v0 = mapping.initial_coordinates(scenario, lay, p)
        self.SC = exu.SystemContainer()
        self.mbs = mbs = self.SC.AddSystem()  # keep the container alive
        self.node = mbs.AddNode(ii.NodeGenericODE2(
            referenceCoordinates=[0.0] * lay.n, initialCoordinates=list(map(float, self.c0)),
            initialCoordinates_t=list(map(float, self.v0)), numberOfODE2Coordinates=lay.n))
        tr = self.tree
        u = scenario.inputs
        self.oKT = mbs.AddObject(ii.ObjectKinematicTree(
            nodeNumber=self.node, jointTypes=tr["jointTypes"], linkParents=tr["linkParents"],
            jointHTs=tr["jointHTs"], linkInertiasCOM=exu.Matrix3DList(tr["linkInertiasCOM"]),
            linkCOMs=exu.Vector3DList(tr["linkCOMs"]), linkMasses=tr["linkMasses"],
            gravity=list(map(float, par.g * mapping.DOWN)),
            jointForceVector=joint_forces(lay, u.T_phi, u.T_delta, u.T_theta),
            visualization=ii.VObjectKinematicTree(show=False)))
        self._add_rolling()
        self._add_sensors()
        mbs.Assemble()
        self.i_sys = mbs.GetNodeODE2Index(self.node)

    def link(self, name: str) -> int:
        return self.tree["index"][name]

    def _add_rolling(self) -> None:
        """Rolling without slip: each wheel's material contact point at rest."""
        ii, mbs, par = self.ii, self.mbs, self.params
        oGround = mbs.AddObject(ii.ObjectGround(visualization=ii.VObjectGround(show=False)))
        mGround = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=oGround, visualization=ii.VMarkerBodyRigid(show=False)))
        self.oRoll = {}
        for wheel, r, axes in (("rear_wheel", par.rR, [1, 1, 0] if self.lay.root == "contact" else [1, 1, 1]),
                               ("front_wheel", par.rF, [1, 1, 1])):
            m = mbs.AddMarker(ii.MarkerKinematicTreeRigid(
                objectNumber=self.oKT, linkNumber=self.link(wheel), localPosition=[0.0, 0.0, 0.0],
                visualization=ii.VMarkerKinematicTreeRigid(show=False)))
            self.oRoll[wheel] = mbs.AddObject(ii.ObjectJointRollingDisc(
                markerNumbers=[mGround, m], discRadius=float(r), discAxis=[0.0, 1.0, 0.0],
                planeNormal=list(map(float, -mapping.DOWN)), constrainedAxes=axes,
                visualization=ii.VObjectJointRollingDisc(show=False)))

    def set_inputs(self, T_phi: float, T_delta: float, T_theta: float) -> None:
        """Hold the three input torques from now on (the tree's joint forces)."""
        self.mbs.SetObjectParameter(self.oKT, "jointForceVector", joint_forces(self.lay, T_phi, T_delta, T_theta))

    def _add_sensors(self) -> None:
        """Sensors, every step, in memory only: coordinates, rates and (diagnostics) the bodies'
        link outputs (origin position and velocity, angular velocity, rotation matrix)."""
        ii, mbs, exu = self.ii, self.mbs, self.exu
        OV = exu.OutputVariableType

        def node_sensor(ov):
            return mbs.AddSensor(ii.SensorNode(nodeNumber=self.node, outputVariableType=ov, storeInternal=True,
                                               writeToFile=False, visualization=ii.VSensorNode(show=False)))

        def link_sensor(link, ov):
            return mbs.AddSensor(ii.SensorKinematicTree(
                objectNumber=self.oKT, linkNumber=self.link(link), localPosition=[0.0, 0.0, 0.0],
                outputVariableType=ov, storeInternal=True, writeToFile=False,
                visualization=ii.VSensorKinematicTree(show=False)))

        self.sensors = {"c": node_sensor(OV.Coordinates), "cd": node_sensor(OV.Coordinates_t)}
        if self.settings["diagnostics"]:
            for link in LINK_BODY:
                self.sensors.update({
                    f"{link}_x": link_sensor(link, OV.Position), f"{link}_v": link_sensor(link, OV.Velocity),
                    f"{link}_w": link_sensor(link, OV.AngularVelocity),
                    f"{link}_R": link_sensor(link, OV.RotationMatrix)})
        # passive frame markers on the body links (read by link_pose; no equations)
        self.link_markers = {
            link: mbs.AddMarker(ii.MarkerKinematicTreeRigid(
                objectNumber=self.oKT, linkNumber=self.link(link), localPosition=[0.0, 0.0, 0.0],
                visualization=ii.VMarkerKinematicTreeRigid(show=False)))
            for link in LINK_BODY}

    # ------------------------------------------------------------------------------------------
    def held(self) -> tuple:
        """The link masses, central inertias (link frames) and mass centres (link frames) the tree holds."""
        mbs, oKT = self.mbs, self.oKT
        masses = np.asarray(mbs.GetObjectParameter(oKT, "linkMasses"), dtype=float)
        J, X = mbs.GetObjectParameter(oKT, "linkInertiasCOM"), mbs.GetObjectParameter(oKT, "linkCOMs")
        inert = [np.asarray(J[i], dtype=float) for i in range(len(J))]  # (index: the lists do not iterate safely)
        coms = [np.asarray(X[i], dtype=float) for i in range(len(X))]
        return masses, inert, coms

    def engine_energy(self, rows: dict) -> np.ndarray:
        """T + V (J) from the link outputs ``rows`` (sensor name -> (n, k)) with the masses,
        centres and inertias read back from the tree; V = -sum m g z (z down)."""
        masses, inert, coms = self.held()
        g = float(np.asarray(self.mbs.GetObjectParameter(self.oKT, "gravity")) @ mapping.DOWN)
        E = 0.0
        for link in LINK_BODY:
            i = self.link(link)
            R = rows[f"{link}_R"].reshape(-1, 3, 3)
            w = rows[f"{link}_w"]
            arm = R @ coms[i]
            x = rows[f"{link}_x"] + arm
            v = rows[f"{link}_v"] + np.cross(w, arm)
            wl = np.einsum("nji,nj->ni", R, w)  # body-frame angular velocity
            E = E + 0.5 * masses[i] * np.sum(v * v, -1) + 0.5 * np.einsum("ni,ij,nj->n", wl, inert[i], wl) \
                - masses[i] * g * x[:, 2]
        return E

    def contacts(self, rows: dict) -> dict:
        """Both wheels' contacts (``mapping.contact_points``) from the link outputs."""
        par = self.params
        out = {}
        for link, r in (("rear_wheel", par.rR), ("front_wheel", par.rF)):
            out[link] = mapping.contact_points(rows[f"{link}_R"].reshape(-1, 3, 3), rows[f"{link}_x"],
                                               rows[f"{link}_v"], rows[f"{link}_w"], r)
        return out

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
        """(rotation matrix, origin, origin velocity, angular velocity) of a body link ('pitch' = B,
        'rear_wheel', 'steer' = H in its joint-frame axes, 'front_wheel') as Exudyn computes them at
        tree coordinates ``c`` and rates ``cd``. It overwrites the system's current state: not
        during a run."""
        exu, mbs = self.exu, self.mbs
        mbs.systemData.SetODE2Coordinates(list(map(float, c)))
        mbs.systemData.SetODE2Coordinates_t(list(map(float, cd)))
        OV = exu.OutputVariableType
        m = self.link_markers[link]
        out = [np.asarray(mbs.GetMarkerOutput(m, ov), dtype=float)
               for ov in (OV.RotationMatrix, OV.Position, OV.Velocity, OV.AngularVelocity)]
        return out[0].reshape(3, 3), out[1], out[2], out[3]

    def poses(self, c, cd) -> dict:
        """The bodies' poses in ``mapping.row_from_poses``' terms, from Exudyn's link outputs (H's
        frame is its link frame turned back by the steer joint's rotation)."""
        RB, CR, vR, wB = self.link_pose(c, cd, "pitch")
        RR, _, _, wR = self.link_pose(c, cd, "rear_wheel")
        RHl, _, _, wH = self.link_pose(c, cd, "steer")
        RF, CF, vF, wF = self.link_pose(c, cd, "front_wheel")
        return {"R_B": RB, "R_H": RHl @ self.tree["R_S"].T, "R_R": RR, "R_F": RF, "C_R": CR, "C_F": CF,
                "w_B": wB, "w_H": wH, "w_R": wR, "w_F": wF, "v_CR": vR, "v_CF": vF}
