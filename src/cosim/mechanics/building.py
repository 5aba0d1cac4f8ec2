"""Building the boom's Exudyn model: the bodies at their pose at ``q0``, the pins, the
jib linkage and its loop closure, the hanging head, the actuators' force elements, the joint
friction and the solver settings (mixed into :class:`cosim.mechanics.model.BoomModel`)."""

from __future__ import annotations

import math

import exudyn as exu
import exudyn.graphics as gfx
import numpy as np
from exudyn.rigidBodyUtilities import RigidBodyInertia

from cosim.errors import ModelError
from cosim.kinematics.layout import CYLINDER_POINTS, PINS
from cosim.mechanics.data import HEAD_BODIES, MOVING_BODIES, BodyData
from cosim.mechanics.layout import ACTUATORS, LINEAR_CYLINDERS
from cosim.mechanics.rigid_body import axes_frame

#: the links of the jib linkage: pin at the origin, far pin at [length, 0, 0]
_LINK_ENDS = {"link_GJ": ("G", "J", "l_GJ"), "link_JK": ("J", "K", "l_JK")}
_CLOSURE_TOL = 1e-6


class ModelBuilder:
    """Building the Exudyn system of :class:`~cosim.mechanics.model.BoomModel`."""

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
                                            position=pos, rotationMatrixAxes=axes_frame(axis),
                                            constrainedAxes=[1, 1, 0, 0, 0, 0])
        self.mbs.CreatePrismaticJoint(
            name="slide", itemNumbers=[self.body["jib"], self.body["extension"]],
            position=self._frames0["extension"][:3, 3], axis=self._axes0["extension"])

    def _hang_frame(self) -> np.ndarray:
        """The hanging head's frame at the build pose (columns: the shackle pin made
        horizontal, the perpendicular pin, up), kept as ``R_hang``."""
        a1 = self._axes0["O4"]
        ex = a1 - (a1 @ self.up) * self.up
        if np.linalg.norm(ex) < 1e-6:
            raise ModelError("the shackle pin at the extension tip is vertical at this pose; "
                             "the head cannot hang (check the pose and [kinematics].tool)")
        ex /= np.linalg.norm(ex)
        self.R_hang = np.column_stack([ex, np.cross(self.up, ex), self.up])
        return self.R_hang

    def _build_head(self) -> None:
        """Shackle pin parallel to the boom pins, a perpendicular pin, the rotator pin."""
        tip = self.kin.forward(self.q0)[:3, 3]
        a1 = self._axes0["O4"]
        self._hang_frame()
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
        axes = axes_frame(self._axes0["O2"])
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
        self._actuator_values = [math.nan] * len(self._actuator_parameters)
        self._force_values = [math.nan] * n  # as set (N, N m; Exudyn's sign)
        self._push, self._push_rate = [0.0] * n, [0.0] * n  # lists: 5 floats are faster
        self._ramping = False
        self._t_macro = 0.0
        spring_ref = np.array([0.0 if i == 1 else self.mbs.GetObjectParameter(
            self.springs[i], "referenceLength") for i in range(n)])
        #: s0 + this: the spring's s0 from its built reference (m, rad)
        self._s0_shift = (np.array([0.0, -self.q0[1], 0.0, 0.0, self.hi_offset])
                          - spring_ref).tolist()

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
