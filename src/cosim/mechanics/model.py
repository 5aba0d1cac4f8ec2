"""Exudyn multibody model of the harvester boom with its jib linkage and the hanging head.

Redundant-coordinate rigid bodies (Euler parameters) for the pitch frame, slew column, main
boom, jib, extension, the two jib-linkage links (rocker G-J, coupler J-K) and the hanging
head (shackle, rotator, head). Pins are revolute joints, the extension a prismatic joint;
the four-bar G-J-K-O4 is closed at its last pin by a planar pin constraint (the two in-plane
translations; the out-of-plane directions are already fixed by the other pins, so a full
revolute joint there would be redundant). The cylinders are force elements between their
attachment points, the slew drive a torque about the slew pin; :meth:`BoomModel.lock` adds
a lock constraint per actuator holding it at a given value (for statics and for a rigid,
locked boom), :meth:`BoomModel.unlock` takes them out of the system again.

Actuator order (arrays): pitch (L_AB), slew (theta2), main (L_CM), jib (L_DE), extension
(d5; its force acts along the extension cylinder H-I, which is parallel to the slide).
Actuator sign: a positive force pushes the cylinder ends apart (positive torque turns the
slew in +theta2).

Cost (benchmarks/bench_boom.py): about 0.1 ms per solver step on one core, about 3 Newton
iterations of ~25 us each (residual, constraint reactions, sparse solve; 136 unknowns). A new
Newton matrix (Jacobian and sparse LU, ~0.15 ms) is made only when needed, see :meth:`step`;
Exudyn's SolveSteps alone would make one at every call. The read-out of all outputs is one
matrix product (~35 us). The minimal-coordinate ObjectKinematicTree with markers for the
cylinders and the loop closure measured about 8x slower on the same chain, so the redundant
formulation is kept. A Newton ``relative_tolerance`` of 1e-6 saves one iteration.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import exudyn as exu
import exudyn.graphics as gfx
import exudyn.itemInterface as eii
import numpy as np
from exudyn.rigidBodyUtilities import RigidBodyInertia

from cosim.errors import ModelError, SimulationError
from cosim.kinematics.boom import CYLINDER_POINTS, PINS, BoomKinematics
from cosim.kinematics.linkage import wrap_near
from cosim.mechanics.data import HEAD_BODIES, MOVING_BODIES, BodyData, MechanicsData
from cosim.mechanics.force_laws import ForceLaws
from cosim.mechanics.interrupt import PreStepGuard

ACTUATORS = ("pitch", "slew", "main", "jib", "ext")
#: cylinder force element of each linear actuator, by actuator index
LINEAR_CYLINDERS = {0: "L_AB", 2: "L_CM", 3: "L_DE", 4: "L_HI"}
#: the links of the jib linkage: pin at the origin, far pin at [length, 0, 0]
_LINK_ENDS = {"link_GJ": ("G", "J", "l_GJ"), "link_JK": ("J", "K", "l_JK")}
_CLOSURE_TOL = 1e-6
_HEAD_STATIC_STIFFNESS = 1e8  # N m/rad, head pins, only during static solutions
#: a new Newton matrix when an interface stiffness moved by this fraction since the last one
_JACOBIAN_STIFFNESS_CHANGE = 0.05
#: ... or when the previous step needed more Newton iterations than this
_JACOBIAN_MAX_ITERATIONS = 3
_OUT = exu.OutputVariableType
_CURRENT = exu.ConfigurationType.Current


@dataclass
class SolverOptions:
    """Time integration: generalized-alpha with ``spectral_radius`` (1: no numerical
    damping), Newton ``relative_tolerance``; macro steps longer than ``max_step`` (s) are
    split into equal solver steps; ``sparse`` selects the sparse linear solver.
    ``solution_file``: write Exudyn's coordinates file every ``solution_period`` (s) for
    its SolutionViewer (``exudyn.interactive.SolutionViewer(model.mbs)`` where a display
    exists); None writes nothing."""

    spectral_radius: float = 0.9
    relative_tolerance: float = 1e-8
    max_step: float = 2.5e-3
    sparse: bool = True
    solution_file: str | None = None
    solution_period: float = 0.02


def _axes_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector along ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class BodyState:
    """Current state of one body: ``p`` centre of mass (m), ``R`` rotation (body to world),
    ``v`` (m/s), ``w`` angular velocity (rad/s, world)."""

    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    w: np.ndarray

    def point(self, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and velocity (m/s) of a body point given in the node frame."""
        r = self.R @ local
        w = self.w
        return self.p + r, self.v + np.array([w[1] * r[2] - w[2] * r[1],
                                              w[2] * r[0] - w[0] * r[2],
                                              w[0] * r[1] - w[1] * r[0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (stacked over leading axes); np.cross is slow for small arrays."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


_SKEW_ROWS, _SKEW_COLS = np.array([2, 1, 0, 2, 1, 0]), np.array([1, 2, 2, 0, 0, 1])
_SKEW_COMP, _SKEW_SIGN = np.array([0, 0, 1, 1, 2, 2]), np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def _euler_parameters_to_rotation(e: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) from unit Euler parameters (n, 4) = (e0, e1, e2, e3):
    R = (2 e0^2 - 1) I + 2 ev ev^T + 2 e0 skew(ev)."""
    e0, ev = e[:, 0], e[:, 1:]
    R = 2.0 * ev[:, :, None] * ev[:, None, :]
    R[:, _SKEW_ROWS, _SKEW_COLS] += 2.0 * e0[:, None] * ev[:, _SKEW_COMP] * _SKEW_SIGN
    R[:, [0, 1, 2], [0, 1, 2]] += (2.0 * e0 * e0 - 1.0)[:, None]
    return R


def _angular_velocity(e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
    """World angular velocities (n, 3) from Euler parameters and their rates (n, 4):
    omega = 2 (e0 ev' - e0' ev + ev x ev')."""
    ev, dv = e[:, 1:], e_dot[:, 1:]
    return 2.0 * (e[:, :1] * dv - e_dot[:, :1] * ev + _cross(ev, dv))


_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]] = 1.0
_LEVI_CIVITA[[0, 2, 1], [2, 1, 0], [1, 0, 2]] = -1.0


def _rotation_form(local: np.ndarray) -> np.ndarray:
    """Symmetric B (16, 3) with R(e) @ local = (e e^T).ravel() @ B - local for unit Euler
    parameters e (R as in :func:`_euler_parameters_to_rotation`, quadratic in e); its rate is
    (2 e' e^T).ravel() @ B."""
    B = np.zeros((4, 4, 3))
    B[0, 0] = 2.0 * local
    B[1:, 1:] = 2.0 * np.eye(3)[:, None, :] * local[None, :, None]
    B[0, 1:] = 2.0 * np.einsum("cij,j->ic", _LEVI_CIVITA, local)
    return (0.5 * (B + B.transpose(1, 0, 2))).reshape(16, 3)


#: W (16, 3) with the world angular velocity of :func:`_angular_velocity` = (2 e' e^T).ravel() @ W
_OMEGA_FORM = np.zeros((4, 4, 3))
_OMEGA_FORM[1:, 0], _OMEGA_FORM[0, 1:] = np.eye(3), -np.eye(3)
_OMEGA_FORM[1:, 1:] = np.einsum("cij->jic", _LEVI_CIVITA)
_OMEGA_FORM = _OMEGA_FORM.reshape(16, 3)


def _skew(a: np.ndarray) -> np.ndarray:
    """The matrix of a x (.)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class Snapshot:
    """States of all bodies (world frame) as arrays: ``p`` centres of mass (n, 3) (m), ``R``
    rotations (n, 3, 3), ``v`` (m/s), ``w`` angular velocities (rad/s); the chassis is the
    last row (at rest at the origin)."""

    def __init__(self, index: dict[str, int], p: np.ndarray, R: np.ndarray, v: np.ndarray,
                 w: np.ndarray) -> None:
        self.index = index
        self.p = np.vstack([p, np.zeros(3)])
        self.R = np.concatenate([R, np.eye(3)[None]])
        self.v = np.vstack([v, np.zeros(3)])
        self.w = np.vstack([w, np.zeros(3)])

    def __getitem__(self, name: str) -> BodyState:
        i = self.index[name]
        return BodyState(self.p[i], self.R[i], self.v[i], self.w[i])


class BoomModel:
    """The boom as an Exudyn system, assembled at joint pose ``q0`` (rad, rad, rad, rad, m).

    The reference configuration of every body is its pose at ``q0``; the head hangs
    vertically below the tool point. Actuators start force-free; see :meth:`hold` for the
    static initialisation. Time stepping keeps one initialised implicit solver.
    """

    def __init__(self, kin: BoomKinematics, mech: MechanicsData, q0: np.ndarray,
                 options: SolverOptions | None = None) -> None:
        self.kin, self.mech = kin, mech
        self.options = options or SolverOptions()
        self.q0 = kin.check_joints(np.asarray(q0, dtype=float)).copy()
        g = np.asarray(mech.gravity, dtype=float)
        if np.linalg.norm(g) <= 0.0:
            raise ModelError(f"{mech.source} [mechanics].gravity must not be zero (the head "
                             "needs a direction to hang)")
        self.gravity = g
        self.up = -g / np.linalg.norm(g)
        self._frames0 = kin.body_frames(self.q0)
        self._points0 = kin.points_world(self.q0)
        self._axes0 = kin.joint_axes_world(self.q0)
        self._check_closure()
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.body: dict[str, exu.ObjectIndex] = {"chassis": self.mbs.CreateGround(name="chassis")}
        self.node: dict[str, exu.NodeIndex] = {}
        self.data: dict[str, BodyData] = {}
        self.rot0: dict[str, np.ndarray] = {}
        self.pos0: dict[str, np.ndarray] = {}
        self._build_boom()
        self._build_head()
        self._build_actuators()
        self._build_friction()
        self.mbs.Assemble()
        self._index_nodes()
        self._pin_local = self.rot0["extension"].T @ self.head_axes["shackle"]
        self._up_local = self.rot0["head"].T @ self.up
        self._prepare_readout()
        self._tool_local = self.kin.tool[:3, 3] - self.mech.bodies["extension"].com
        self.settings = self._make_settings()
        self._solver: exu.MainSolverImplicitSecondOrder | None = None
        self._q_last = self.q0.copy()
        #: counts the changes of the state (solver steps, restored states, statics): the
        #: actuators' read-out is reused while it stands (the force laws' first call in a
        #: macro step reads the state the component's read-out has just read)
        self._moves = 0
        self._act_read: tuple[int, np.ndarray] = (-1, np.zeros(10))
        self._laws = ForceLaws()  # see set_force_law
        #: whether the coming macro step follows the force laws: only with more than one
        #: solver step (its first takes the laws' values at the step's start as they are)
        self._follow_laws = False
        self._stiffness = np.zeros(2 * len(ACTUATORS))  # interface stiffness and damping
        self._jacobian_h = 0.0
        #: k + 2 d / h of the interface when the Newton matrix was made, and 5 % of it
        self._jacobian_iteration = self._jacobian_tolerance = np.zeros(len(ACTUATORS))
        self._jacobian_stale = True
        self._keep_jacobian = False
        #: called with the end time of every coming solver step (s): prescribed motion,
        #: e.g. the chassis acceleration (cosim.mechanics.chassis)
        self.pre_step_hooks: list[Callable[[float], None]] = []
        self._hook = PreStepGuard(self._pre_step)
        self.mbs.SetPreStepUserFunction(self._hook)

    # ------------------------------------------------------------------ building
    def _check_closure(self) -> None:
        """Each link must reach its pins: a linkage that cannot close is a model error."""
        for link, (p0, p1, key) in _LINK_ENDS.items():
            T = self._frames0[link]
            length = self.kin.link_lengths[key]
            for pin, local in ((p0, np.zeros(3)), (p1, np.array([length, 0.0, 0.0]))):
                gap = np.linalg.norm(T[:3, :3] @ local + T[:3, 3] - self._points0[pin])
                if gap > _CLOSURE_TOL:
                    raise ModelError(
                        f"jib linkage G-J-K-O4 cannot close at pin {pin}: {link} ({key} = "
                        f"{length} m) misses it by {gap:.3g} m at q = {self.q0.tolist()}; "
                        f"fix [linkage] {key} or the points {p0}, {p1}")

    def _add_body(self, name: str, data: BodyData, T: np.ndarray, graphics: list) -> None:
        R = T[:3, :3]
        com_world = R @ data.com + T[:3, 3]
        inertia = RigidBodyInertia(mass=data.mass, inertiaTensor=data.inertia,
                                   com=np.zeros(3), inertiaTensorAtCOM=True)
        body = self.mbs.CreateRigidBody(
            name=name, inertia=inertia, referencePosition=com_world,
            referenceRotationMatrix=R, gravity=self.gravity, graphicsDataList=graphics,
            nodeType=exu.NodeType.RotationEulerParameters)
        self.body[name] = body
        self.node[name] = self.mbs.GetObject(body)["nodeNumber"]
        self.data[name] = data
        self.rot0[name] = R.copy()
        self.pos0[name] = com_world

    def local(self, body: str, p_world: np.ndarray) -> np.ndarray:
        """A world point (m) at the reference pose, in the node frame of ``body`` (origin at
        its centre of mass; the chassis frame is the world)."""
        if body == "chassis":
            return np.asarray(p_world, dtype=float)
        return self.rot0[body].T @ (np.asarray(p_world, dtype=float) - self.pos0[body])

    def _boom_graphics(self, body: str, T: np.ndarray, com: np.ndarray) -> list:
        """Tubes through the frame origin and the linkage points of ``body``."""
        pts = [-com] + [T[:3, :3].T @ (self._points0[n] - T[:3, 3]) - com
                        for n, b in self.kin.point_body.items() if b == body]
        color = gfx.color.orange if body in ("main", "jib", "extension") else gfx.color.grey
        out = [gfx.Sphere(point=p, radius=0.06, color=gfx.color.darkgrey) for p in pts]
        out += [gfx.Cylinder(pAxis=a, vAxis=b - a, radius=0.05, color=color)
                for a, b in zip(pts[:-1], pts[1:], strict=True) if np.linalg.norm(b - a) > 1e-6]
        return out

    def _build_boom(self) -> None:
        for name in MOVING_BODIES:
            data = self.mech.bodies[name]
            T = self._frames0[name]
            self._add_body(name, data, T, self._boom_graphics(name, T, data.com))
        # spanning tree of the pins from the chassis; a pin that closes a cycle is planar
        parent = {b: b for b in self.body}

        def root(b: str) -> str:
            while parent[b] != b:
                b = parent[b]
            return b

        for pin, (a, b) in PINS.items():
            pos, axis = self._points0[pin], self._axes0[pin]
            items = [self.body[a], self.body[b]]
            if root(a) != root(b):
                parent[root(b)] = root(a)
                self.mbs.CreateRevoluteJoint(name=f"pin_{pin}", itemNumbers=items,
                                             position=pos, axis=axis)
            else:
                self.mbs.CreateGenericJoint(name=f"loop_{pin}", itemNumbers=items,
                                            position=pos, rotationMatrixAxes=_axes_frame(axis),
                                            constrainedAxes=[1, 1, 0, 0, 0, 0])
        self.mbs.CreatePrismaticJoint(
            name="slide", itemNumbers=[self.body["jib"], self.body["extension"]],
            position=self._frames0["extension"][:3, 3], axis=self._axes0["extension"])

    def _build_head(self) -> None:
        """Shackle pin parallel to the boom pins, a perpendicular pin, the rotator pin."""
        tip = self.kin.forward(self.q0)[:3, 3]
        a1 = self._axes0["O4"]
        ex = a1 - (a1 @ self.up) * self.up
        if np.linalg.norm(ex) < 1e-6:
            raise ModelError("the shackle pin at the extension tip is vertical at this pose; "
                             "the head cannot hang (check the pose and [kinematics].tool)")
        ex /= np.linalg.norm(ex)
        self.R_hang = np.column_stack([ex, np.cross(self.up, ex), self.up])
        self.head_axes = {"shackle": a1, "rotator": self.R_hang[:, 1], "head": self.up}
        self.head_upper = {"shackle": "extension", "rotator": "shackle", "head": "rotator"}
        self.head_joint_points: dict[str, np.ndarray] = {}
        joint_point = tip.copy()
        for name in HEAD_BODIES:
            hb = self.mech.head[name]
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = self.R_hang, joint_point
            shape = ([gfx.Brick(size=[0.7, 0.5, 1.0], color=gfx.color.green)] if name == "head"
                     else [gfx.Cylinder(pAxis=[0.0, 0.0, hb.com_below],
                                        vAxis=[0.0, 0.0, -max(hb.length, 0.1)], radius=0.07,
                                        color=gfx.color.darkgrey)])
            self._add_body(name, hb.body, T, shape)
            self.mbs.CreateRevoluteJoint(
                name=f"pin_{name}", itemNumbers=[self.body[self.head_upper[name]],
                                                 self.body[name]],
                position=joint_point, axis=self.head_axes[name])
            self.head_joint_points[name] = joint_point.copy()
            joint_point = joint_point - hb.length * self.up
        self.head_data = self.data["head"]

    def _build_actuators(self) -> None:
        mbs, p = self.mbs, self._points0
        self.springs: dict[int, exu.ObjectIndex] = {}
        self.locks: dict[int, exu.ObjectIndex] = {}
        self.cyl_ends: dict[int, tuple[str, np.ndarray, str, np.ndarray]] = {}
        pa, pb = CYLINDER_POINTS["L_HI"]
        hi = p[pb] - p[pa]
        if np.linalg.norm(np.cross(hi, self._axes0["extension"])) > 1e-6 * np.linalg.norm(hi):
            raise ModelError("[linkage.points] H, I: the extension cylinder H-I must be "
                             "parallel to the slide (z of D-H frame 4); move H or I")
        self.hi_offset = float(np.linalg.norm(hi) - self.q0[4])
        for i, cyl in LINEAR_CYLINDERS.items():
            pa, pb = CYLINDER_POINTS[cyl]
            ba, bb = self.kin.point_body[pa], self.kin.point_body[pb]
            la, lb = self.local(ba, p[pa]), self.local(bb, p[pb])
            length = float(np.linalg.norm(p[pb] - p[pa]))
            items = [self.body[ba], self.body[bb]]
            self.cyl_ends[i] = (ba, la, bb, lb)
            self.springs[i] = mbs.CreateSpringDamper(
                name=f"cyl_{cyl}", itemNumbers=items, localPosition0=la, localPosition1=lb,
                referenceLength=length, stiffness=0.0, damping=0.0, force=0.0)
        items = [self.body["pitch"], self.body["column"]]
        self.springs[1] = mbs.CreateTorsionalSpringDamper(
            name="slew_drive", itemNumbers=items, position=p["O2"], axis=self._axes0["O2"],
            stiffness=0.0, damping=0.0, show=False)
        # the slew lock's frames (see _add_locks); on the column it is turned by -(theta2 -
        # theta2_build) to lock at another angle
        axes = _axes_frame(self._axes0["O2"])
        self._slew_lock_frames = [(b, self.rot0[b].T @ axes, self.local(b, p["O2"]))
                                  for b in ("pitch", "column")]  # fmt: skip
        self._slew_lock_frame = self._slew_lock_frames[1][1:]
        # set_actuators: (item, parameter) of the stiffness and damping of each, and of the
        # force, which _pre_step ramps over a macro step; the springs keep their built
        # reference (length, angle 0) and the force carries the shift to s0
        names = {i: ("stiffness", "damping", "force") for i in LINEAR_CYLINDERS}
        names[1] = ("stiffness", "damping", "torque")
        n = len(ACTUATORS)
        self._actuator_parameters = [(self.springs[i], names[i][k]) for k in range(2)
                                     for i in range(n)]  # fmt: skip
        self._force_parameters = [(self.springs[i], names[i][2]) for i in range(n)]
        self._actuator_values = np.full(len(self._actuator_parameters), np.nan)
        self._force_values = [math.nan] * n  # as set (N, N m; Exudyn's sign)
        self._push, self._push_rate = [0.0] * n, [0.0] * n  # lists: 5 floats are faster
        self._ramping = False
        self._t_macro = 0.0
        spring_ref = np.array([0.0 if i == 1 else self.mbs.GetObjectParameter(
            self.springs[i], "referenceLength") for i in range(n)])
        #: s0 + this: the spring's s0 from its built reference (m, rad)
        self._s0_shift = np.array([0.0, -self.q0[1], 0.0, 0.0, self.hi_offset]) - spring_ref

    def _build_friction(self) -> None:
        """Viscous joint friction as rotary / linear dampers (only where non-zero)."""
        m = self.mech
        pins = [(f"pin_{p}", a, b, self._points0[p], self._axes0[p], m.joint_damping)
                for p, (a, b) in PINS.items() if p != "O2"]
        pins += [(f"pin_{n}", self.head_upper[n], n, self.head_joint_points[n],
                  self.head_axes[n], m.rotator_damping if n == "head" else m.shackle_damping)
                 for n in HEAD_BODIES]
        self.dampers: dict[str, exu.ObjectIndex] = {}
        self._head_pins = [f"pin_{n}" for n in HEAD_BODIES]
        for name, a, b, pos, axis, d in pins:
            if d > 0.0 or name in self._head_pins:  # head pins: also a static stiffness
                self.dampers[name] = self.mbs.CreateTorsionalSpringDamper(
                    name=f"damper_{name}", itemNumbers=[self.body[a], self.body[b]],
                    position=pos, axis=axis, damping=d, show=False)
        if m.slide_damping > 0.0:
            o5, z4 = self._frames0["extension"][:3, 3], self._axes0["extension"]
            self.dampers["slide"] = self.mbs.CreateSpringDamper(
                name="damper_slide", itemNumbers=[self.body["jib"], self.body["extension"]],
                localPosition0=self.local("jib", o5 - z4),
                localPosition1=self.local("extension", o5), referenceLength=1.0,
                damping=m.slide_damping, show=False)

    def _make_settings(self) -> exu.SimulationSettings:
        o = self.options
        ss = exu.SimulationSettings()
        ss.solution.file.write = o.solution_file is not None
        if o.solution_file is not None:
            ss.solution.file.name = o.solution_file
            ss.solution.file.writePeriod = o.solution_period
        ss.solution.sensors.writeHeader = False
        ss.timeIntegration.verboseMode = 0
        ss.timeIntegration.generalizedAlpha.spectralRadius = o.spectral_radius
        ss.timeIntegration.newton.useModifiedNewton = True
        ss.timeIntegration.newton.relativeTolerance = o.relative_tolerance
        ss.staticSolver.verboseMode = 0
        ss.staticSolver.stabilizerODE2term = 1.0
        ss.staticSolver.newton.relativeTolerance = 1e-8
        ss.staticSolver.newton.absoluteTolerance = 1e-4
        if o.sparse:
            ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
            ss.linearSolver.reuseAnalyzedPattern = True
        return ss

    # ------------------------------------------------------------------ state read-out
    def _index_nodes(self) -> None:
        """Coordinate indices and reference coordinates of all body nodes (after Assemble)."""
        self._names = list(self.node)
        self._ltg = np.array([self.mbs.GetNodeODE2Index(self.node[n]) + np.arange(7)
                              for n in self._names])
        self._ref = np.array([self.mbs.GetNodeParameter(self.node[n], "referenceCoordinates")
                              for n in self._names])

    def snapshot(self) -> Snapshot:
        """Current state of every body (world frame), read in one pass."""
        sd = self.mbs.systemData
        c = self._ref + sd.GetODE2Coordinates(_CURRENT)[self._ltg]
        c_t = sd.GetODE2Coordinates_t(_CURRENT)[self._ltg]
        return Snapshot(self._index, c[:, :3], _euler_parameters_to_rotation(c[:, 3:]),
                        c_t[:, :3], _angular_velocity(c[:, 3:], c_t[:, 3:]))

    def _prepare_readout(self) -> None:
        """The read-out as one linear map (after the bodies exist): every measured vector
        (cylinder spans, body axes, angular velocity, head point) is ``z @ map`` with
        z = (e_b e_b^T of every body b, centres of mass, 1), and its rate is ``z' @ map`` with
        z' = (2 e_b' e_b^T, velocities of the centres, 0)."""
        self._index = {n: i for i, n in enumerate(self._names)} | {"chassis": len(self._names)}
        nb, n2 = len(self._names), self.mbs.systemData.ODE2Size()
        self._nquad = 16 * nb
        # gathers from (coordinates, velocities): Euler parameters and their rates; positions
        # and velocities of the centres of mass
        self._gather_e = np.stack((self._ltg[:, 3:], n2 + self._ltg[:, 3:]))
        self._gather_p = np.stack((self._ltg[:, :3].ravel(), n2 + self._ltg[:, :3].ravel()))
        self._ref_e = np.stack((self._ref[:, 3:], np.zeros((nb, 4))))
        self._z = np.zeros((2, 19 * nb + 1))
        self._z[0, -1] = 1.0

        def const(v: np.ndarray) -> np.ndarray:
            m = np.zeros((self._z.shape[1], 3))
            m[-1] = v
            return m

        def rot(body: str, local: np.ndarray) -> np.ndarray:
            """The body-fixed vector ``local`` in the world frame."""
            if body == "chassis":
                return const(local)
            m, i = const(-local), self._index[body]
            m[16 * i:16 * i + 16] = _rotation_form(np.asarray(local, dtype=float))
            return m

        def point(body: str, local: np.ndarray) -> np.ndarray:
            """The body point ``local`` (node frame) in the world frame."""
            m = rot(body, local)
            if body != "chassis":
                i = self._index[body]
                m[self._nquad + 3 * i:self._nquad + 3 * i + 3] = np.eye(3)
                m[-1] += self._ref[i, :3]
            return m

        def omega(body: str) -> np.ndarray:
            """Angular velocity (in the rate row only)."""
            m, i = const(np.zeros(3)), self._index[body]
            m[16 * i:16 * i + 16] = _OMEGA_FORM
            return m

        ex, ey, ez = np.eye(3)
        chain = ["pitch", "column", "main", "jib"]
        base = self.kin.base[:3, :3]
        perp = np.eye(3) - np.outer(self.up, self.up)
        com = {n: self.mech.bodies[n].com for n in ("jib", "extension")}
        pin = rot("extension", self._pin_local)
        vectors = {
            "cyl": [point(b, lb) - point(a, la)
                    for a, la, b, lb in (self.cyl_ends[i] for i in sorted(self.cyl_ends))],
            "x_child": [rot(b, ex) for b in chain],
            "x_parent": [const(base[:, 0])] + [rot(b, ex) for b in chain[:3]],
            "y_parent": [const(base[:, 1])] + [rot(b, ey) for b in chain[:3]],
            "z_jib": [rot("jib", ez)],
            "o45": [point("extension", -com["extension"]) - point("jib", -com["jib"])],
            "z_pitch": [rot("pitch", ez)],
            "w_slew": [omega("column") - omega("pitch")],
            "ex": [pin @ perp],
            "ey": [pin @ (_skew(self.up) @ perp).T],
            "u": [rot("head", self._up_local)],
            "up": [const(self.up)],
            "head": [point("head", np.zeros(3))],
        }
        first, k = {}, 0
        for name, vs in vectors.items():
            first[name], k = k, k + len(vs)
        self._map = np.hstack([m for vs in vectors.values() for m in vs])
        self._head_row, self._head_rate_row = first["head"], k + first["head"]

        def pairs(a: str, b: str, n: int = 1, rate: bool = False) -> list[tuple[int, int]]:
            """Dot products of vectors ``a`` with vectors (or rates) ``b``."""
            return [(first[a] + j, first[b] + j + (k if rate else 0)) for j in range(n)]

        dots = (pairs("cyl", "cyl", 4) + pairs("cyl", "cyl", 4, rate=True)
                + pairs("x_parent", "x_child", 4) + pairs("y_parent", "x_child", 4)
                + pairs("z_jib", "o45") + pairs("z_pitch", "w_slew", rate=True)
                + pairs("ex", "ex") + pairs("u", "ex") + pairs("u", "ey") + pairs("u", "up"))
        self._dot_a, self._dot_b = np.array(dots).T
        self._cyl_slot = np.array(sorted(self.cyl_ends))
        self._cyl_rate_slot = 5 + self._cyl_slot
        # the actuators alone (the force laws' s, s_dot at every solver step): cylinder
        # spans and rates, the slew angle from the column's x axis, the slew rate
        act = [first["cyl"] + j for j in range(4)] + [
            first["x_child"] + 1, first["x_parent"] + 1, first["y_parent"] + 1,
            first["z_pitch"], first["w_slew"]]
        self._map_act = self._map[:, [3 * v + c for v in act for c in range(3)]]
        n_act = len(act)
        self._dot_act_a, self._dot_act_b = np.array(
            [(j, j) for j in range(4)] + [(j, n_act + j) for j in range(4)]
            + [(5, 4), (6, 4), (7, n_act + 8)]).T

    def _quadratic_coordinates(self) -> np.ndarray:
        """z (2, 19 bodies + 1) of :meth:`_prepare_readout` at the current state."""
        sd = self.mbs.systemData
        xv = np.concatenate((sd.GetODE2Coordinates(_CURRENT), sd.GetODE2Coordinates_t(_CURRENT)))
        e = xv[self._gather_e] + self._ref_e  # (e, e'), (2, bodies, 4)
        e[1] -= e[0] * np.einsum("ij,ij->i", e[0], e[1])[:, None]  # tangent part, as in omega
        e[1] *= 2.0
        z, nq = self._z, self._nquad
        z[:, :nq] = (e[..., None] * e[0][:, None, :]).reshape(2, nq)
        z[:, nq:-1] = xv[self._gather_p]
        return z

    def readout(self) -> np.ndarray:
        """All measurements at once (23,): actuator values s (L_AB, theta2, L_CM, L_DE, d5;
        m, rad) from the attachment points, their rates s_dot, joint encoders q (theta1..
        theta4 rad, d5 m), head centre of mass (m), swing angles (rad), head velocity (m/s).

        Joint angles from R_prev^T R_i = Rz(theta_i + offset) Rx(alpha_i), whose first column
        is R_prev^T (x axis of body i); the slew rate is the relative angular velocity about
        the slew axis; swing angles of the head's rotator axis u against the vertical."""
        y = (self._quadratic_coordinates() @ self._map).reshape(-1, 3)
        d = np.einsum("ij,ij->i", y[self._dot_a], y[self._dot_b])
        out = np.empty(23)
        length = np.sqrt(d[:4])
        out[self._cyl_slot], out[self._cyl_rate_slot] = length, d[4:8] / length
        dh = self.kin.dh
        out[10:14] = wrap_near(np.arctan2(d[12:16], d[8:12]) - dh[:4, 0], self._q_last[:4])
        out[14] = d[16] - dh[4, 1]
        out[4] -= self.hi_offset
        out[1], out[6] = out[11], d[17]
        n_ex = math.sqrt(d[18])
        out[18] = math.atan2(-d[20] / n_ex, d[21])
        out[19] = math.atan2(d[19] / n_ex, d[21])
        out[15:18], out[20:23] = y[self._head_row], y[self._head_rate_row]
        self._q_last = out[10:15].copy()
        self._act_read = (self._moves, out[:10].copy())
        return out

    def joints(self) -> np.ndarray:
        """Joint encoders (theta1..theta4 rad, d5 m) measured from the body poses."""
        return self.readout()[10:15]

    def actuators(self) -> tuple[np.ndarray, np.ndarray]:
        """Actuator values s (m, rad) and rates s_dot (m/s, rad/s) as in :meth:`readout`,
        computing only these (a third of its cost), or the last read-out's while the state
        has not moved since."""
        moves, read = self._act_read
        if moves == self._moves:
            return read[:5].copy(), read[5:].copy()
        y = (self._quadratic_coordinates() @ self._map_act).reshape(-1, 3)
        d = np.einsum("ij,ij->i", y[self._dot_act_a], y[self._dot_act_b])
        s, s_dot = np.empty(5), np.empty(5)
        length = np.sqrt(d[:4])
        s[self._cyl_slot], s_dot[self._cyl_slot] = length, d[4:8] / length
        s[4] -= self.hi_offset
        s[1] = wrap_near(math.atan2(d[9], d[8]) - self.kin.dh[1, 0], self._q_last[1])
        s_dot[1] = d[10]
        return s, s_dot

    def head(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Head centre of mass (m), swing angles (rad) and head velocity (m/s), world frame.

        Swing angles of the head's rotator axis against the vertical: ``swing_pin`` is the
        rotation about the horizontal direction of the tip pin (swinging in the boom plane),
        ``swing_side`` the rotation about the horizontal normal to it (sideways swing).
        """
        r = self.readout()
        return r[15:18], r[18:20], r[20:23]

    def tool_point(self) -> np.ndarray:
        """World position (m) of the head's hanging point, from the extension body."""
        ext = self.snapshot()["extension"]
        return ext.point(self._tool_local)[0]

    def mechanical_energy(self) -> float:
        """Kinetic plus gravitational potential energy of all bodies (J), zero level at z=0
        of the world frame."""
        energy = 0.0
        snap = self.snapshot()
        for name, data in self.data.items():
            st = snap[name]
            shift = data.com - self.head_data.com if name == "head" else np.zeros(3)
            p, v = st.point(shift)
            w_local = st.R.T @ st.w
            energy += 0.5 * data.mass * v @ v + 0.5 * w_local @ data.inertia @ w_local
            energy -= data.mass * self.gravity @ p
        return energy

    # ------------------------------------------------------------------ actuation and locks
    def set_actuators(self, force: np.ndarray, stiffness: np.ndarray, s0: np.ndarray,
                      damping: np.ndarray | None = None, s_dot0: np.ndarray | None = None,
                      force_rate: np.ndarray | None = None) -> None:  # fmt: skip
        """Over the coming macro step (from its start, tau = 0) actuator i pushes with
        ``force[i] + force_rate[i] tau - stiffness[i] (s_i - s0[i]) - damping[i] (s_dot_i -
        s_dot0[i])`` (N or N m; rate in N/s or N m/s; stiffness in N/m or N m/rad, damping in
        N s/m or N m s/rad; s0 in m or rad, s_dot0 in m/s or rad/s); spring and damper are
        implicit in the solver, the force follows the ramp at the end of every solver step,
        so it does not jump between macro steps (a jump would reach the first solver step a
        step late through the carried accelerations: first order in the solver step)."""
        n = len(ACTUATORS)
        k = np.asarray(stiffness, dtype=float)
        d = np.zeros(n) if damping is None else np.asarray(damping, dtype=float)
        # k (s - s0) = k (s - s_ref) - k (s0 - s_ref): the spring stays at its reference
        push = np.asarray(force, dtype=float) + k * (s0 + self._s0_shift)
        if s_dot0 is not None:
            push += d * s_dot0
        rate = np.zeros(n) if force_rate is None else np.asarray(force_rate, dtype=float)
        self._push, self._push_rate = push.tolist(), rate.tolist()
        self._ramping = bool(rate.any()) or bool(self._laws)
        self._laws.start(push, d, np.zeros(n) if s_dot0 is None else np.asarray(s_dot0, float))
        if not self._ramping or self._solver is None:  # else _pre_step sets them at each step
            self._set_forces(0.0)
        d_slew = d.copy()
        d_slew[1] += self.mech.joint_damping  # the slew drive's damper is also its friction
        values = np.concatenate((k, d_slew))
        changed = np.flatnonzero(values != self._actuator_values).tolist()
        set_par, floats = self.mbs.SetObjectParameter, values.tolist()
        for j in changed:
            set_par(*self._actuator_parameters[j], floats[j])
        self._actuator_values = values
        if changed:
            self._stiffness = np.concatenate((k, d))
            if self._interface_moved():
                self._jacobian_stale = True

    def set_force_law(self, i: int, law: Callable[[float, float], float] | None) -> None:
        """Actuator ``i``'s force F(s, s_dot) (N or N m) from its hydraulics at their state
        of the macro step's start, followed before every solver step
        (:mod:`cosim.mechanics.force_laws`); None: the linear interface model alone."""
        self._laws.set(i, law)

    def _set_forces(self, tau: float) -> None:
        """The actuators' forces at ``tau`` (s) into the macro step (the changed ones)."""
        set_par, last = self.mbs.SetObjectParameter, self._force_values
        for j, (push, rate, (item, name)) in enumerate(zip(
                self._push, self._push_rate, self._force_parameters, strict=True)):
            force = -(push + rate * tau)
            if force != last[j]:
                set_par(item, name, force)
                last[j] = force

    def _interface_moved(self) -> bool:
        """Whether the interface stiffness or damping in the iteration matrix, k + 2 d / h,
        moved by more than 5 % since the Newton matrix was made."""
        now = self._iteration_stiffness()
        return bool((np.abs(now - self._jacobian_iteration) > self._jacobian_tolerance).any())

    def _iteration_stiffness(self) -> np.ndarray:
        """k + 2 d / h of the interface (h: the solver step of the Newton matrix)."""
        n = len(ACTUATORS)
        return self._stiffness[:n] + 2.0 * self._stiffness[n:] / max(self._jacobian_h, 1e-12)

    def _add_locks(self) -> None:
        """The lock constraints, the last objects of the system (so that deleting them
        renumbers nothing else): a distance constraint per cylinder and, for the slew, a
        joint constraining only the rotation about the slew axis. They exist only while
        locked: switched off they would still be 10 of the 146 unknowns of every Newton
        step (5 % of the mission's instructions at 10 ms)."""
        mbs = self.mbs
        for i, (ba, la, bb, lb) in self.cyl_ends.items():
            items = [self.body[ba], self.body[bb]]
            self.locks[i] = mbs.CreateDistanceConstraint(
                name=f"lock_{LINEAR_CYLINDERS[i]}", itemNumbers=items, localPosition0=la,
                localPosition1=lb, distance=1.0, show=False)  # (lock sets the distance)
        markers = [mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=self.body[b],
                                                     localHT=exu.HT(rotation=R, translation=t)))
                   for b, R, t in self._slew_lock_frames]
        self._slew_lock_marker = markers[1]
        self.locks[1] = mbs.AddObject(eii.ObjectJointGeneric(
            name="lock_slew", markerNumbers=markers, constrainedAxes=[0, 0, 0, 0, 0, 1],
            visualization=eii.VObjectJointGeneric(show=False)))

    def _reassemble(self) -> None:
        """Assemble the changed system, keeping the bodies' state (coordinates, velocities,
        time); the solver starts anew at the next step."""
        sd, cur, ini = self.mbs.systemData, _CURRENT, exu.ConfigurationType.Initial
        x, v, t = sd.GetODE2Coordinates(cur), sd.GetODE2Coordinates_t(cur), sd.GetTime(cur)
        self.finish()
        self.mbs.Assemble()
        for config in (ini, cur):
            sd.SetODE2Coordinates(x, config)
            sd.SetODE2Coordinates_t(v, config)
        sd.SetTime(t, cur)
        self._moves += 1
        self._jacobian_stale = True

    def lock(self, c: np.ndarray) -> None:
        """Hold every actuator at ``c`` (L_AB, theta2, L_CM, L_DE, d5) by constraints (added
        to the system at the first call)."""
        c = np.asarray(c, dtype=float)
        if not self.locks:
            self._add_locks()
            self._reassemble()
        set_par = self.mbs.SetObjectParameter
        for i in LINEAR_CYLINDERS:
            set_par(self.locks[i], "distance", float(c[i] + (self.hi_offset if i == 4 else 0.0)))
        R, t = self._slew_lock_frame
        self.mbs.SetMarkerParameter(self._slew_lock_marker, "localHT", exu.HT(
            rotation=R @ _rot_z(-(c[1] - self.q0[1])), translation=t))
        self._jacobian_stale = True

    def unlock(self) -> None:
        """Release the actuator locks (the actuators are then force elements only): the
        lock constraints leave the system."""
        if not self.locks:
            return
        for obj in sorted(self.locks.values(), key=int, reverse=True):
            self.mbs.DeleteObject(obj, deleteDependentItems=True, suppressWarnings=True)
        self.locks = {}
        self._reassemble()

    def _static_lock_forces(self) -> np.ndarray:
        """Actuator forces / torque (N, N m; pushing positive) that the locks exert after a
        static solution (the static solver's multipliers are positive in compression)."""
        out = np.empty(5)
        for i in LINEAR_CYLINDERS:
            out[i] = float(self.mbs.GetObjectOutput(self.locks[i], _OUT.Force))
        out[1] = -float(self.mbs.GetObjectOutput(self.locks[1], _OUT.TorqueLocal)[2])
        return out

    def solve_static(self, head_swing: tuple[float, float] = (0.0, 0.0)) -> None:
        """Static equilibrium from the current state; it becomes the initial state, at rest.

        The static solver sees no stiffness in the head's pins (gravity acts at the nodes;
        the pendulum stiffness comes from constraint curvature, which its Jacobian omits, and
        nothing resists the rotator), so stiff springs hold the shackle pin and the
        perpendicular pin at their build-pose angles plus ``head_swing`` (rad), the rotator
        at its build angle. At the build pose with zero swing the head hangs freely at rest
        and the springs carry no moment.
        """
        self.finish()
        offsets = dict(zip(self._head_pins, (*head_swing, 0.0), strict=True))
        set_par = self.mbs.SetObjectParameter
        for pin in self._head_pins:
            set_par(self.dampers[pin], "stiffness", _HEAD_STATIC_STIFFNESS)
            set_par(self.dampers[pin], "offset", offsets[pin])
        try:
            ok = exu.SolveStatic(self.mbs, self.settings, updateInitialValues=True)
        except exu.SolverError:
            ok = False
        finally:
            for pin in self._head_pins:
                set_par(self.dampers[pin], "stiffness", 0.0)
                set_par(self.dampers[pin], "offset", 0.0)
        if not ok:
            raise SimulationError("static solution of the boom failed (a pose outside the "
                                  "linkage's range, or unbalanced actuators)")
        n = self.mbs.systemData.ODE2Size()
        self.mbs.systemData.SetODE2Coordinates_t(np.zeros(n), exu.ConfigurationType.Initial)
        self._moves += 1

    def hold(self) -> np.ndarray:
        """Static initialisation at the build pose, the head hanging at rest: returns the
        holding forces (N, N m; from the lock constraints' reactions) and applies them."""
        c = self.kin.to_cylinders(self.q0)
        self.set_actuators(np.zeros(5), np.zeros(5), c)
        self.lock(c)
        self.solve_static()
        forces = self._static_lock_forces()
        self.unlock()
        self.set_actuators(forces, np.zeros(5), c)
        return forces

    def attach_payload(self, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
        """Rigidly add a gripped trunk to the head: ``mass`` (kg), ``com`` (m) and ``inertia``
        (3, 3) (kg m^2 about its centre of mass) in the head frame (x along the tip pin, z up,
        origin at the head's centre of mass). Takes effect at the next step."""
        if mass <= 0.0:
            raise ModelError(f"trunk mass {mass} kg must be > 0")
        self._set_head_inertia(self.head_data.with_payload(mass, np.asarray(com, float)
                                                           + self.head_data.com, inertia))

    def detach_payload(self) -> None:
        """Release the gripped trunk (the head alone again)."""
        self._set_head_inertia(self.head_data)

    def _set_head_inertia(self, data: BodyData) -> None:
        shift = data.com - self.head_data.com
        rbi = RigidBodyInertia(mass=data.mass, inertiaTensor=data.inertia, com=shift,
                               inertiaTensorAtCOM=True)
        body = self.body["head"]
        self.mbs.SetObjectParameter(body, "mass", data.mass)
        self.mbs.SetObjectParameter(body, "inertia", rbi.GetInertia6D())
        self.mbs.SetObjectParameter(body, "centerOfMass", shift)
        self.data["head"] = data
        self._jacobian_stale = True

    # ------------------------------------------------------------------ time stepping
    def start(self, t0: float, h: float) -> None:
        """Initialise the implicit solver at time ``t0`` (s) for steps of ``h`` (s)."""
        ss = self.settings.timeIntegration
        ss.startTime, ss.endTime, ss.numberOfSteps = t0, t0 + h, 1
        self._solver = exu.MainSolverImplicitSecondOrder()
        self._moves += 1  # the solver starts from the initial state
        if not self._solver.InitializeSolver(self.mbs, self.settings):
            raise SimulationError(f"Exudyn solver initialisation failed: "
                                  f"{self._solver.GetErrorString()}")
        self._it, self._conv = self._solver.it, self._solver.conv
        self._jacobian_stale = True

    def finish(self) -> None:
        """Finalise the solver (closes the solution file); safe to call more than once."""
        if self._solver is not None:
            self._solver.FinalizeSolver(self.mbs, self.settings)
            self._solver = None

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` (s) without re-initialising the solver.

        SolveSteps computes and factorises a new Newton matrix at its first step, which costs
        more than the rest of a step; :meth:`_pre_step` keeps the previous one (modified
        Newton across macro steps, the same tolerance) unless the solver step size or the
        mass changed, an interface stiffness moved by more than 5 %, or the previous step
        converged slowly. Exudyn still renews it within a step that converges badly."""
        if self._solver is None:
            self.start(t, min(h, self.options.max_step))
        n = max(1, int(np.ceil(h / self.options.max_step - 1e-9)))
        self._follow_laws = n > 1 and bool(self._laws)
        it, h_step = self._it, h / n
        self._keep_jacobian = (not self._jacobian_stale and h_step == self._jacobian_h
                               and it.newtonSteps <= _JACOBIAN_MAX_ITERATIONS)
        jacobians = it.newtonJacobiCount
        # each macro step starts exactly at the master's time: Exudyn's accumulated time
        # drifts (1e-10 s after 1e5 steps) and it would then add a garbage remainder step
        it.currentTime = it.startTime = self._t_macro = t
        self.mbs.systemData.SetTime(t, _CURRENT)
        it.endTime = t + h
        it.currentStepSize = it.maxStepSize = it.initialStepSize = h_step
        try:
            ok = self._solver.SolveSteps(self.mbs, self.settings)
        except Exception as exc:  # noqa: BLE001 - Exudyn raises its own InternalError
            ok, self._failure = False, str(exc)
        else:
            self._failure = ""
        self._hook.reraise()  # Ctrl-C in the pre-step hook: not a failed step
        self._keep_jacobian = False
        if it.newtonJacobiCount != jacobians:
            self._jacobian_h, self._jacobian_stale = h_step, False
            self._jacobian_iteration = self._iteration_stiffness()
            self._jacobian_tolerance = _JACOBIAN_STIFFNESS_CHANGE * np.abs(self._jacobian_iteration)
        if not ok:
            raise SimulationError(f"Exudyn step at t = {t:.9g} s, h = {h:g} s failed: "
                                  f"{self._failure or self._solver.GetErrorString()}")

    def solver_counts(self) -> tuple[int, int]:
        """Newton iterations and Newton-matrix factorisations since the solver started."""
        if self._solver is None:
            return 0, 0
        return self._it.newtonStepsCount, self._it.newtonJacobiCount

    def _pre_step(self, mbs: exu.MainSystem, t: float) -> bool:
        """Exudyn pre-step hook (``t``: the end of the coming solver step): the forces of
        the ramp there; keep the Newton matrix at the first step of :meth:`step`."""
        if self._follow_laws:
            for i, push in self._laws.pushes(*self.actuators()).items():
                self._push[i] = push
        if self._ramping:
            self._set_forces(t - self._t_macro)
        self._moves += 1  # the coming solver step moves the state
        for hook in self.pre_step_hooks:
            hook(t)
        if self._keep_jacobian:
            self._conv.jacobianUpdateRequested = False
            self._keep_jacobian = False
        return True

    def get_state(self) -> tuple:
        """Snapshot of all system coordinates and velocities, the time and the head's mass."""
        sd = self.mbs.systemData
        return sd.GetTime(), sd.GetSystemState(), self._q_last.copy(), self.data["head"]

    def set_state(self, state: tuple) -> None:
        """Restore a :meth:`get_state` snapshot; the solver restarts there at the next step
        (consistent accelerations are recomputed)."""
        t, system, q_last, head = state
        sd = self.mbs.systemData
        sd.SetSystemState(system, exu.ConfigurationType.Initial)
        sd.SetSystemState(system, _CURRENT)
        self._moves += 1
        self._q_last = q_last.copy()
        if head is not self.data["head"]:
            self._set_head_inertia(head)
        self.finish()
