"""The boom in minimal coordinates: an Exudyn ``ObjectKinematicTree`` of its joints.

Eight joint coordinates (theta1..theta4, d5 and the head's three pins: shackle, the
perpendicular pin, rotator) in place of the redundant model's 136 unknowns
(:mod:`cosim.mechanics.model`). The tree's links are the pitch frame, slew column, main boom,
jib, extension, shackle, rotator and head, each with its frame at its joint (z along the
joint axis, the orientation of the build pose ``q0``) and its coordinate measured from
``q0``. The jib four-bar is not closed by a constraint: its links G-J and J-K are carried by
the joint <-> cylinder transform of :mod:`cosim.kinematics` and their inertia is folded into
the joints (:mod:`cosim.mechanics.linkage_inertia`, an ``ObjectGenericODE2`` on the tree's
coordinates with their mass matrix and weight).

Each actuator drives one joint, cylinder variable c_i(q_i) with rate r_i = dc_i/dq_i. Its
force ``F_i = push_i - k_i c_i - d_i c_i'`` (the interface model of
:meth:`~cosim.mechanics.model.BoomModel.set_actuators`) acts as the joint torque r_i F_i:
before every solver step c_i is linearized about the pose predicted at the step's end
(q + h q_dot), so that the spring k_i r_i^2 and the damper d_i r_i^2 are the tree's joint
P and D terms, implicit in Exudyn's solver (renewed at every macro step), and the rest is its
joint force. Joint friction: the pin dampers of the redundant model, those of the linkage's
pins G, J, K through their rate ratios to theta4.

The read-out (:meth:`readout`) is that of the redundant model: actuator values and rates
from the transform, joints, the head's centre of mass, swing and velocity from the tree.
"""

from __future__ import annotations

import math

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from cosim.errors import ModelError, SimulationError
from cosim.kinematics.boom import BoomKinematics
from cosim.kinematics.layout import PINS
from cosim.kinematics.linkage_kernels import cylinders_rates, pack
from cosim.mechanics.data import HEAD_BODIES, BodyData, MechanicsData
from cosim.mechanics.force_laws import ForceLaws
from cosim.mechanics.interrupt import PreStepGuard
from cosim.mechanics.layout import ACTUATORS
from cosim.mechanics.linkage_inertia import LinkageInertia
from cosim.mechanics.model import BoomModel, SolverOptions
from cosim.mechanics.reduced_kernel import (
    PUSH,
    D,
    K,
    interface_start,
    joint_cylinders,
    joint_forces,
    joint_springs,
    moved,
)
from cosim.mechanics.rigid_body import axes_frame
from cosim.mechanics.tree_kernel import link_frames, tree_readout

#: the tree's links in order: boom joints, then the head's pins
LINKS = ("pitch", "column", "main", "jib", "extension") + HEAD_BODIES
_BOOM_PINS = ("O1", "O2", "O3", "O4")
_PRISMATIC = LINKS.index("extension")  # the tree's one prismatic joint
_OUT = exu.OutputVariableType
_CURRENT = exu.ConfigurationType.Current


class ReducedBoomModel(BoomModel):
    """The boom as an Exudyn kinematic tree at joint pose ``q0`` (rad, rad, rad, rad, m).

    The interface of :class:`~cosim.mechanics.model.BoomModel` (actuation, force laws,
    payload, time stepping, state, read-out; its time stepping is inherited) without the
    redundant model's joint locks; :meth:`hold` finds the holding forces from the
    generalized forces at rest.
    """

    #: a new Newton matrix when k r^2 + 2 d r^2 / h moved by this fraction (the Newton
    #: iterations stay about as many)
    jacobian_stiffness_change = 0.3
    #: the jib links' mass matrix and generalized force are renewed when a joint moved by
    #: more than this (rad, m) or a joint rate by more than ``link_rate_change`` (rad/s, m/s)
    link_pose_change = 1e-3
    link_rate_change = 0.02

    def __init__(self, kin: BoomKinematics, mech: MechanicsData, q0: np.ndarray,
                 options: SolverOptions | None = None) -> None:
        self.kin, self.mech = kin, mech
        self.options = options or SolverOptions(sparse=False)
        self.q0 = kin.check_joints(np.asarray(q0, dtype=float)).copy()
        g = np.asarray(mech.gravity, dtype=float)
        if np.linalg.norm(g) <= 0.0:
            raise ModelError(f"{mech.source} [mechanics].gravity must not be zero (the head "
                             "needs a direction to hang)")
        self.gravity, self.up = g, -g / np.linalg.norm(g)
        self._frames0 = kin.body_frames(self.q0)
        self._points0 = kin.points_world(self.q0)
        self._axes0 = kin.joint_axes_world(self.q0)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.data: dict[str, BodyData] = {}
        self._build_tree()
        self.linkage = LinkageInertia(kin, mech.bodies)
        self._links = self.mbs.AddObject(eii.ObjectGenericODE2(
            nodeNumbers=[self._node], massMatrix=np.zeros((8, 8)), forceVector=np.zeros(8),
            visualization=eii.VObjectGenericODE2(show=False)))
        self.mbs.Assemble()
        self.settings = self._make_settings()
        self._solver: exu.MainSolverImplicitSecondOrder | None = None
        self._q_last = self.q0.copy()
        self._moves = 0
        self._state_read: tuple = (-1,)  # see _joint_state
        self._laws = ForceLaws()
        self._follow_laws = False
        n = len(ACTUATORS)
        self._linkage_p = pack(kin.pitch_law, kin.main_law, kin.jib_law)
        #: the macro step's interface terms (:mod:`cosim.mechanics.reduced_kernel`); the
        #: force laws write their pushes into its first row (BoomModel._pre_step)
        self._w = np.zeros((5, n))
        self._push = self._w[PUSH]
        self._zeros = np.zeros(n)
        # what goes to Exudyn: the tree's joint forces, predicted joints, P and D (8,); the
        # links' mass matrix (8, 8) and generalized force (8,)
        self._f, self._x_p, self._P, self._D = (np.zeros(8) for _ in range(4))
        self._M_links, self._f_links = np.zeros((8, 8)), np.zeros(8)
        self._ramping = True  # the linearization is renewed before every solver step
        self._t_macro = 0.0
        self._stiffness = [0.0] * (2 * n)
        self._jacobian_h = 0.0
        self._jacobian_iteration = self._jacobian_tolerance = [0.0] * n
        self._jacobian_stale = True
        self._keep_jacobian = False
        self._rates = self._cylinders(self.q0)[1]  # r_i of the macro step's P and D
        self._h_solver = self.options.max_step
        self._link_at: tuple[np.ndarray, np.ndarray] | None = None  # joints, rates
        self.pre_step_hooks = []
        self._hook = PreStepGuard(self._pre_step)
        self.mbs.SetPreStepUserFunction(self._hook)
        self._update_macro(0.0)

    # ------------------------------------------------------------------ building
    def _build_tree(self) -> None:
        """The eight links: frame at the joint (z along its axis, build-pose orientation),
        centre of mass and inertia in it, joint offsets and rotations from the parent."""
        tip = self.kin.forward(self.q0)[:3, 3]
        a1 = self._axes0["O4"]
        R_hang = self._hang_frame()
        joints = [(self._points0[p], self._axes0[p]) for p in _BOOM_PINS]
        joints.append((self._frames0["extension"][:3, 3], self._axes0["extension"]))
        body_frames = [self._frames0[b] for b in LINKS[:5]]
        point = tip.copy()
        for name, axis in zip(HEAD_BODIES, (a1, R_hang[:, 1], self.up), strict=True):
            joints.append((point.copy(), axis))
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R_hang, point
            body_frames.append(T)
            point = point - self.mech.head[name].length * self.up
        self.head_data = self.mech.head["head"].body
        self._link_R = [axes_frame(axis) for _, axis in joints]
        self._link_o = [o for o, _ in joints]
        offsets, rotations, coms, inertias, masses = [], [], [], [], []
        R_parent, o_parent = np.eye(3), np.zeros(3)
        for i, name in enumerate(LINKS):
            R, o, T = self._link_R[i], self._link_o[i], body_frames[i]
            rotations.append(R_parent.T @ R)
            offsets.append(R_parent.T @ (o - o_parent))
            data = self.mech.bodies[name] if i < 5 else self.mech.head[name].body
            self.data[name] = data
            com, inertia = self._in_link(i, data, T)
            coms.append(com)
            inertias.append(inertia)
            masses.append(data.mass)
            R_parent, o_parent = R, o
        self._body_T = body_frames
        self._node = self.mbs.AddNode(eii.NodeGenericODE2(
            referenceCoordinates=[0.0] * 8, initialCoordinates=[0.0] * 8,
            initialCoordinates_t=[0.0] * 8, numberOfODE2Coordinates=8))
        jt = exu.JointType
        self._tree = self.mbs.AddObject(eii.ObjectKinematicTree(
            nodeNumber=self._node, gravity=self.gravity.tolist(),
            jointTypes=[jt.RevoluteZ] * 4 + [jt.PrismaticZ] + [jt.RevoluteZ] * 3,
            linkParents=list(range(-1, 7)), jointTransformations=exu.Matrix3DList(rotations),
            jointOffsets=exu.Vector3DList(offsets), linkCOMs=exu.Vector3DList(coms),
            linkInertiasCOM=exu.Matrix3DList(inertias), linkMasses=masses,
            jointForceVector=[0.0] * 8, jointPositionOffsetVector=[0.0] * 8,
            jointVelocityOffsetVector=[0.0] * 8, jointPControlVector=[0.0] * 8,
            jointDControlVector=[0.0] * 8, visualization=eii.VObjectKinematicTree(show=False)))
        self._coms, self._inertias, self._masses = coms, inertias, masses
        self._rot, self._off = np.array(rotations), np.array(offsets)  # for tree_kernel
        marker = self.mbs.AddMarker
        self._com_marker = [marker(eii.MarkerKinematicTreeRigid(
            objectNumber=self._tree, linkNumber=i, localPosition=coms[i].tolist()))
            for i in range(8)]
        self._origin_marker = [marker(eii.MarkerKinematicTreeRigid(
            objectNumber=self._tree, linkNumber=i, localPosition=[0.0, 0.0, 0.0]))
            for i in range(8)]
        # D-H frame {3} of the main boom in its link frame (the four-bar's plane)
        T_main = np.eye(4)
        T_main[:3, :3], T_main[:3, 3] = self._link_R[2], self._link_o[2]
        self._main_to_dh3 = np.linalg.inv(T_main) @ self._frames0["main"]
        m = self.mech
        pins = [m.joint_damping, m.joint_damping, m.joint_damping, m.joint_damping,
                m.slide_damping, m.shackle_damping, m.shackle_damping, m.rotator_damping]
        self._pin_damping = np.array(pins)
        if set(PINS) != {*_BOOM_PINS, "G", "J", "K"}:
            raise ModelError("the reduced boom knows the pins O1-O4, G, J, K only")

    def _in_link(self, i: int, data: BodyData, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (m) and inertia (kg m^2) of ``data`` (given in the body frame ``T``
        at the build pose) in the frame of link ``i``."""
        R = self._link_R[i].T @ T[:3, :3]
        com = self._link_R[i].T @ (T[:3, :3] @ data.com + T[:3, 3] - self._link_o[i])
        return com, R @ data.inertia @ R.T

    # ------------------------------------------------------------------ actuation
    def _cylinders(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cylinder variables c (5,) (m, rad) and rates dc_i/dq_i (5,) at joints ``q`` (5,;
        float64) by the kinematics' compiled linkage (no range check: an end stop may push a
        joint slightly past its range); :class:`SimulationError` where the linkage cannot be
        assembled."""
        c, r = np.empty(5), np.empty(5)
        cylinders_rates(self._linkage_p, np.ascontiguousarray(q, dtype=float), c, r)
        if not math.isfinite(c[0] + c[2] + c[3]):
            raise SimulationError(f"the jib linkage cannot be assembled at q = {q.tolist()}")
        return c, r

    def set_actuators(self, force: np.ndarray, stiffness: np.ndarray, s0: np.ndarray,
                      damping: np.ndarray | None = None, s_dot0: np.ndarray | None = None,
                      force_rate: np.ndarray | None = None) -> None:  # fmt: skip
        """As :meth:`BoomModel.set_actuators`: actuator i pushes with ``force[i] +
        force_rate[i] tau - stiffness[i] (s_i - s0[i]) - damping[i] (s_dot_i - s_dot0[i])``."""
        def vector(a: np.ndarray | None) -> np.ndarray:
            return self._zeros if a is None else np.ascontiguousarray(a, dtype=float)

        w, d, v0 = self._w, vector(damping), vector(s_dot0)
        if interface_start(vector(force), vector(stiffness), vector(s0), d, v0,
                           vector(force_rate), w):
            self._stiffness = w[K].tolist() + w[D].tolist()
            if self._interface_moved():
                self._jacobian_stale = True
        self._laws.start(w[PUSH], d, v0)

    def _set_joint_springs(self) -> None:
        """The tree's joint P and D: k r^2, d r^2 and the pin friction (r of the macro
        step's start)."""
        joint_springs(self._w, self._rates, self._pin_damping, self.mech.joint_damping,
                      self._pin_ratio2, self._P, self._D)
        set_par = self.mbs.SetObjectParameter
        set_par(self._tree, "jointPControlVector", self._P)
        set_par(self._tree, "jointDControlVector", self._D)

    def _set_forces(self, tau: float) -> None:
        """The joint forces at ``tau`` (s) into the macro step: r_i (push_i - k_i c_i) with
        c_i linearized about the predicted end of the coming solver step."""
        x, v = self._joint_state()[:2]
        # the damper d r^2 of the P-D terms holds r of the macro step's start: the rest here
        if not joint_forces(self._linkage_p, x, v, self.q0, self._h_solver, tau, self._w,
                            self._f, self._x_p):
            raise SimulationError("the jib linkage cannot be assembled at q = "
                                  f"{(self._x_p[:5] + self.q0).tolist()}")
        set_par = self.mbs.SetObjectParameter
        set_par(self._tree, "jointForceVector", self._f)
        set_par(self._tree, "jointPositionOffsetVector", self._x_p)

    def _update_macro(self, t: float) -> None:
        """At a macro step's start: the rates r_i of the joint springs and, once the joints
        moved by ``link_pose_change`` or their rates by ``link_rate_change`` since the last
        time, the linkage's pin ratios and the links' mass matrix and generalized force."""
        x, v, _, self._rates = self._joint_state()
        last = self._link_at
        if last is not None and not moved(x, v, *last, self.link_pose_change,
                                          self.link_rate_change):
            self._set_joint_springs()
            return
        self._link_at = x, v  # (the read state's arrays: not modified)
        axes, origins, frame3 = self._main_chain()
        M5, f5, ratios = self.linkage.terms(t, x[:5] + self.q0, v[:5], axes, origins, frame3,
                                            self.gravity)
        self._pin_ratio2 = float(ratios @ ratios)
        self._set_joint_springs()
        M, f = self._M_links, self._f_links
        M[:5, :5], f[:5] = M5, f5
        set_par = self.mbs.SetObjectParameter
        set_par(self._links, "massMatrix", M)
        set_par(self._links, "forceVector", f)

    def _main_chain(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World axes (3, 3) and points (3, 3) of the joints theta1..theta3 and the world
        pose (4, 4) of the main boom's D-H frame {3}."""
        R, o = np.empty((len(LINKS), 3, 3)), np.empty((len(LINKS), 3))
        link_frames(self._rot, self._off, _PRISMATIC, self._joint_state()[0], R, o)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R[2], o[2]
        return R[:3, :, 2].copy(), o[:3].copy(), T @ self._main_to_dh3

    def start(self, t0: float, h: float) -> None:
        """Initialise the implicit solver at ``t0`` (s) for steps of ``h`` (s); its starting
        accelerations see the forces at ``t0``."""
        self._h_solver = h
        self._moves += 1  # the state may have been set from outside
        self._update_macro(t0)
        self._set_forces(0.0)
        super().start(t0, h)

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` (s); :meth:`BoomModel.step` after renewing the
        macro step's joint springs and linkage terms."""
        h_solver = h / max(1, math.ceil(h / self.options.max_step - 1e-9))
        if self._solver is None:
            self.start(t, h_solver)
        self._h_solver = h_solver
        self._update_macro(t)
        super().step(t, h)

    def set_gravity(self, g: np.ndarray) -> None:
        """The field (3,) (m/s^2, world) every mass feels from the coming solver step on:
        gravity less the chassis' acceleration (:class:`cosim.mechanics.chassis.
        BaseAcceleration`); the jib links' weight follows at the next macro step."""
        self.gravity = np.asarray(g, dtype=float)
        self.mbs.SetObjectParameter(self._tree, "gravity", self.gravity.tolist())
        self._link_at = None

    def _set_head_inertia(self, data: BodyData) -> None:
        i = LINKS.index("head")
        com, inertia = self._in_link(i, data, self._body_T[i])
        self._coms[i], self._inertias[i], self._masses[i] = com, inertia, data.mass
        set_par = self.mbs.SetObjectParameter
        set_par(self._tree, "linkMasses", list(self._masses))
        set_par(self._tree, "linkCOMs", exu.Vector3DList(self._coms))
        set_par(self._tree, "linkInertiasCOM", exu.Matrix3DList(self._inertias))
        self.mbs.SetMarkerParameter(self._com_marker[i], "localPosition", com.tolist())
        self.data["head"] = data
        self._jacobian_stale = True

    def set_state(self, state: tuple) -> None:
        super().set_state(state)
        self.linkage.reset()
        self._link_at = None

    # ------------------------------------------------------------------ statics
    def hold(self) -> np.ndarray:
        """The actuator forces (N, N m) that hold the build pose, the head hanging at rest:
        minus the generalized forces at rest over the cylinder rates; applied."""
        solver = exu.MainSolverImplicitSecondOrder()
        self._link_at = None
        self._update_macro(0.0)
        if not solver.InitializeSolver(self.mbs, self.settings):
            raise SimulationError(f"Exudyn solver initialisation failed: "
                                  f"{solver.GetErrorString()}")
        solver.ComputeODE2RHS(self.mbs)
        generalized = np.asarray(solver.GetSystemResidual())[:5]
        solver.FinalizeSolver(self.mbs, self.settings)
        forces = -generalized / self._rates
        self.set_actuators(forces, np.zeros(5), self.kin.to_cylinders(self.q0))
        self._moves += 1
        return forces

    def lock(self, c: np.ndarray) -> None:
        raise ModelError("the reduced boom has no joint locks; use the redundant boom")

    def unlock(self) -> None:
        return None

    # ------------------------------------------------------------------ read-out
    def _joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tree's coordinates x (8,) (from q0) and rates (8,), the cylinder variables c
        and rates r = dc/dq (5,) of the boom joints: read once per state (``_moves`` counts
        its changes); not to be modified."""
        if self._state_read[0] != self._moves:
            sd = self.mbs.systemData
            x, v = sd.GetODE2Coordinates(_CURRENT), sd.GetODE2Coordinates_t(_CURRENT)
            c, r, s_dot = np.empty(5), np.empty(5), np.empty(5)
            if not joint_cylinders(self._linkage_p, x, v, self.q0, c, r, s_dot):
                raise SimulationError("the jib linkage cannot be assembled at q = "
                                      f"{(x[:5] + self.q0).tolist()}")
            self._state_read = (self._moves, x, v, c, r, s_dot)
        return self._state_read[1:5]

    def actuators(self) -> tuple[np.ndarray, np.ndarray]:
        """Actuator values s (m, rad) and rates s_dot (m/s, rad/s) from the joints."""
        c, s_dot = self._law_inputs()
        return c.copy(), s_dot

    def _law_inputs(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`actuators` for the force laws before a solver step; not to be modified."""
        self._joint_state()
        return self._state_read[3], self._state_read[5]

    def readout(self) -> np.ndarray:
        """All measurements (23,) as :meth:`BoomModel.readout`: actuator values and rates,
        joints, head centre of mass (m), swing angles (rad), head velocity (m/s), from the
        tree's frames (:func:`cosim.mechanics.tree_kernel.tree_readout`)."""
        x, v, c, r = self._joint_state()
        out = np.empty(23)
        tree_readout(self._rot, self._off, _PRISMATIC, self._coms[-1], self.up, x, v, self.q0,
                     c, r, out)
        self._q_last = out[10:15].copy()
        return out

    def tool_point(self) -> np.ndarray:
        """World position (m) of the head's hanging point (the shackle pin's centre)."""
        return np.asarray(self.mbs.GetMarkerOutput(self._origin_marker[5], _OUT.Position))

    def mechanical_energy(self) -> float:
        """Kinetic plus gravitational potential energy (J) of the tree's links and the jib
        linkage's two links, zero level at z = 0 of the world frame."""
        get = self.mbs.GetMarkerOutput
        energy = 0.0
        for i in range(len(LINKS)):
            m = self._masses[i]
            p = np.asarray(get(self._com_marker[i], _OUT.Position))
            v = np.asarray(get(self._com_marker[i], _OUT.Velocity))
            R = np.asarray(get(self._com_marker[i], _OUT.RotationMatrix)).reshape(3, 3)
            w = R.T @ np.asarray(get(self._com_marker[i], _OUT.AngularVelocity))
            energy += 0.5 * m * v @ v + 0.5 * w @ self._inertias[i] @ w - m * self.gravity @ p
        x, v = self._joint_state()[:2]
        axes, origins, frame3 = self._main_chain()
        return energy + self.linkage.energy(x[:5] + self.q0, v[:5], axes, origins, frame3,
                                            self.gravity)
