"""A one-cylinder lift boom in Exudyn: as a co-simulation component, and the same machine
built monolithically with Exudyn's HydraulicActuatorSimple as a reference.

The boom is a planar rigid body pinned to the ground at the origin, lifted by a cylinder
from the ground point A to the boom point B (at ``b_mount`` along the boom). Gravity acts
in -y. The cylinder length is L = |B - A| = offset + s, with the piston position s (m).

Component ports (convention of all mechanics components, actuator name ``lift``):
inputs ``F_lift`` (N, pushing positive), ``k_lift`` (N/m) and ``d_lift`` (N s/m); outputs
``s_lift`` (m), ``s_dot_lift`` (m/s) and the boom angle ``theta`` (rad). Over a macro step the
boom feels F_lift - k_lift (s - s_start) - d_lift (s_dot - s_dot_start), both terms
implicit in its solver (interface model of the bond, cosim.master.algorithm).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from cosim.errors import ModelError, SimulationError
from cosim.master.component import Component, Port
from cosim.mechanics.force_laws import ForceLaws
from cosim.mechanics.interrupt import PreStepGuard


@dataclass(frozen=True)
class LiftBoomParameters:
    """Geometry and inertia of the lift boom (SI: m, kg, rad)."""

    mass: float = 2000.0  # boom with load, kg
    length: float = 3.0  # m
    com: float = 1.5  # centre of mass along the boom from the pivot, m
    inertia: float = 1500.0  # about the centre of mass, kg.m2 (m L^2 / 12)
    base_x: float = 0.6  # cylinder base A on the ground, m
    base_y: float = -0.8
    b_mount: float = 1.0  # cylinder rod eye B along the boom from the pivot, m
    offset: float = 0.8  # cylinder length at s = 0, m
    theta0: float = np.deg2rad(20.0)  # initial boom angle above horizontal, rad
    gravity: float = 9.81  # m/s2

    def check(self) -> None:
        """Raise :class:`ModelError` on a non-physical value."""
        for k in ("mass", "length", "inertia", "b_mount", "offset"):
            if not getattr(self, k) > 0.0:
                raise ModelError(f"lift boom parameter {k} must be > 0, got {getattr(self, k)}")
        if not 0.0 < self.com <= self.length:
            raise ModelError(f"lift boom com must lie on the boom (0, {self.length}] m")

    def cylinder(self, theta: float) -> tuple[float, float]:
        """Cylinder length L (m) and lever arm (m, d L / d theta) at boom angle theta."""
        b = self.b_mount * np.array([np.cos(theta), np.sin(theta)])
        d = b - np.array([self.base_x, self.base_y])
        length = float(np.hypot(*d))
        db = self.b_mount * np.array([-np.sin(theta), np.cos(theta)])
        return length, float(d @ db / length)

    def holding_force(self, theta: float | None = None) -> float:
        """Cylinder force (N) that holds the boom still at angle theta (default theta0)."""
        theta = self.theta0 if theta is None else theta
        _, arm = self.cylinder(theta)
        return self.mass * self.gravity * self.com * np.cos(theta) / arm

    def s0(self) -> float:
        """Initial piston position (m)."""
        return self.cylinder(self.theta0)[0] - self.offset


def _build(mbs: Any, p: LiftBoomParameters) -> tuple[int, int, int]:
    """Add ground, boom, pivot joint and gravity to ``mbs``; returns the ground marker of
    the cylinder base A, the boom marker of the rod eye B and the boom's node number."""
    import exudyn as exu
    from exudyn.itemInterface import (
        LoadMassProportional,
        MarkerBodyMass,
        MarkerBodyPosition,
        NodeRigidBody2D,
        ObjectGround,
        ObjectJointRevolute2D,
        ObjectRigidBody2D,  # fmt: skip
    )

    del exu
    th = p.theta0
    ground = mbs.AddObject(ObjectGround())
    node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[p.com * np.cos(th),
                                                             p.com * np.sin(th), th]))
    body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=p.mass, inertia=p.inertia))
    m_pivot_g = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground, localPosition=[0, 0, 0]))
    m_pivot_b = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=[-p.com, 0, 0]))
    mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_pivot_g, m_pivot_b]))
    m_a = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground,
                                           localPosition=[p.base_x, p.base_y, 0]))
    m_b = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body,
                                           localPosition=[p.b_mount - p.com, 0, 0]))
    m_mass = mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
    mbs.AddLoad(LoadMassProportional(markerNumber=m_mass, loadVector=[0, -p.gravity, 0]))
    return m_a, m_b, node


def _settings(endtime: float, steps: int) -> Any:
    """Implicit trapezoidal rule (Newmark beta 1/4, gamma 1/2), no files, quiet."""
    import exudyn as exu

    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.endTime = endtime
    ti.numberOfSteps = steps
    ti.verboseMode = 0
    ti.generalizedAlpha.useNewmark = True
    ti.generalizedAlpha.useIndex2Constraints = True
    ti.generalizedAlpha.newmarkBeta = 0.25
    ti.generalizedAlpha.newmarkGamma = 0.5
    ti.newton.relativeTolerance = 1e-10
    ti.newton.absoluteTolerance = 1e-10
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        ss.solutionSettings.writeSolutionToFile = False
        ss.solutionSettings.sensorsWritePeriod = 1e30
    return ss


class ExudynLiftBoom(Component):
    """The lift boom as a co-simulation component (see the module docstring).

    ``max_substep`` (s) bounds Exudyn's step inside a macro step. The Exudyn solver is
    initialised once in :meth:`setup` and advanced step by step; state save/restore
    (rollback) covers coordinates, velocities and time; each macro step starts from
    accelerations consistent with its force.
    """

    can_get_set_state = True
    can_interpolate_inputs = True
    can_take_force_laws = True  # friction and end stops followed at every Exudyn step

    def __init__(self, name: str, max_substep: float = 5e-4, **params: float) -> None:
        super().__init__(name)
        try:
            self.geometry = LiftBoomParameters(**params)
        except TypeError as exc:
            raise ModelError(f"{name}: {exc}; parameters are "
                             f"{', '.join(asdict(LiftBoomParameters()))}") from None
        self.geometry.check()
        if not max_substep > 0.0:
            raise ModelError(f"{name}: max_substep must be > 0 s, got {max_substep}")
        self.max_substep = max_substep
        self.parameters = {k: float(v) for k, v in asdict(self.geometry).items()}
        s0 = self.geometry.s0()
        self.inputs = [Port("F_lift", "input", "N", "cylinder force, pushing positive",
                            self.geometry.holding_force()),
                       Port("k_lift", "input", "N/m", "interface stiffness of the cylinder"),
                       Port("d_lift", "input", "N.s/m", "interface damping of the cylinder")]
        self.outputs = [Port("s_lift", "output", "m", "piston position", s0, ()),
                        Port("s_dot_lift", "output", "m/s", "piston velocity", 0.0, ()),
                        Port("theta", "output", "rad", "boom angle", self.geometry.theta0, ())]
        self._u = np.array([p.start for p in self.inputs])
        self._du = np.zeros(3)  # input rates over the macro step (N/s, ...)
        self._push = self._t0 = 0.0  # the macro step's push (N) and start (s)
        self._y = np.array([p.start for p in self.outputs])  # fmt: skip
        self._sc: Any = None
        self._laws = ForceLaws()  # of actuator 0, the cylinder

    def set_force_law(self, actuator: str,
                      law: Callable[[float, float], float] | None) -> None:
        if actuator != "lift":
            raise ModelError(f"{self.name}: has one actuator, 'lift', not {actuator!r}")
        self._laws.set(0, law)

    def setup(self, t0: float) -> None:
        import exudyn as exu
        from exudyn.itemInterface import ObjectConnectorSpringDamper

        self.geometry = LiftBoomParameters(**self.parameters)
        self.geometry.check()
        self._sc = exu.SystemContainer()
        mbs = self._sc.AddSystem()
        m_a, m_b, self._node = _build(mbs, self.geometry)
        self._spring = mbs.AddObject(ObjectConnectorSpringDamper(
            markerNumbers=[m_a, m_b], stiffness=0.0, referenceLength=1.0, force=0.0))
        mbs.Assemble()
        self._hook = PreStepGuard(self._pre_step)
        mbs.SetPreStepUserFunction(self._hook)
        self._mbs = mbs
        self._ss = _settings(t0 + 1.0, 1)
        self._solver = exu.MainSolverImplicitSecondOrder()
        self._started = False
        self._t = t0
        self._update_outputs()

    def _piston(self) -> tuple[float, float]:
        """Piston position (m) and velocity (m/s) now."""
        import exudyn as exu

        d = np.asarray(self._mbs.GetObjectOutput(self._spring, exu.OutputVariableType.Displacement))
        v = np.asarray(self._mbs.GetObjectOutput(self._spring, exu.OutputVariableType.Velocity))
        length = float(np.linalg.norm(d))
        return length - self.geometry.offset, float(d @ v) / length

    def _update_outputs(self) -> None:
        import exudyn as exu

        q = self._mbs.GetNodeOutput(self._node, exu.OutputVariableType.Rotation)
        self._y[:] = (*self._piston(), q[2])

    def _pre_step(self, mbs: Any, t: float) -> bool:
        """Before each Exudyn step to ``t`` (s): the push ramped with the bond force's rate
        to ``t`` (the trapezoidal rule's force at the step's end), with the force law's
        change since the macro step's start (:mod:`cosim.mechanics.force_laws`)."""
        push = self._push
        if self._laws:
            s, v = self._piston()
            push = self._laws.pushes((s,), (v,)).get(0, push)
        mbs.SetObjectParameter(self._spring, "force",
                               -(push + self._du[0] * (t - self._t0)))
        return True

    def set_inputs(self, values: np.ndarray) -> None:
        self._u[:] = values
        self._du[:] = 0.0

    def set_input_derivatives(self, values: np.ndarray, order: int = 1) -> None:
        if order == 1:
            self._du[:] = values

    def do_step(self, t: float, h: float) -> bool:
        force, k, d = (float(x) for x in self._u)
        if k < 0.0 or d < 0.0:
            raise SimulationError(f"{self.name}: k_lift = {k} N/m and d_lift = {d} N s/m must "
                                  f"be >= 0 at t = {t:.9g} s")  # fmt: skip
        mbs = self._mbs
        mbs.SetObjectParameter(self._spring, "stiffness", k)
        mbs.SetObjectParameter(self._spring, "damping", d)
        mbs.SetObjectParameter(self._spring, "referenceLength", self._y[0] + self.geometry.offset)
        push = force + d * self._y[1]
        self._push, self._t0 = push, t
        mbs.SetObjectParameter(self._spring, "force", -push)  # at t: consistent accelerations
        self._laws.start(np.array([push]), np.array([d]), self._y[1:2].copy())
        self._consistent_start(t)
        n = max(1, int(np.ceil(h / self.max_substep - 1e-9)))
        it = self._solver.it
        it.startTime = it.currentTime = t
        it.endTime = t + h
        it.numberOfSteps = n
        it.initialStepSize = it.currentStepSize = it.maxStepSize = h / n
        try:
            ok = self._solver.SolveSteps(mbs, self._ss)
        except RuntimeError as exc:
            self._hook.reraise()  # Ctrl-C in the pre-step hook: not a failed step
            raise SimulationError(f"{self.name}: Exudyn failed at t = {t:.9g} s ({exc})") from None
        self._hook.reraise()
        if ok is False:
            return False
        self._t = t + h
        self._update_outputs()
        return bool(np.all(np.isfinite(self._y)))

    def _consistent_start(self, t: float) -> None:
        """Accelerations consistent with the force of the coming step: the trapezoidal rule
        would otherwise carry the previous step's acceleration (a force delay)."""
        import exudyn as exu

        if not self._started:
            self._solver.InitializeSolver(self._mbs, self._ss)
            self._started = True
            return
        sd = self._mbs.systemData
        ini = exu.ConfigurationType.Initial
        sd.SetODE2Coordinates(sd.GetODE2Coordinates(), configuration=ini)
        sd.SetODE2Coordinates_t(sd.GetODE2Coordinates_t(), configuration=ini)
        sd.SetAECoordinates(sd.GetAECoordinates(), configuration=ini)
        self._solver.it.startTime = t
        self._solver.InitializeSolverInitialConditions(self._mbs, self._ss)

    def get_outputs(self) -> np.ndarray:
        return self._y.copy()

    def get_state(self) -> tuple[float, Any, np.ndarray]:
        return (self._t, self._mbs.systemData.GetSystemState(), self._y.copy())

    def set_state(self, state: tuple[float, Any, np.ndarray]) -> None:
        self._t, sys_state, y = state
        self._mbs.systemData.SetSystemState(sys_state)
        self._y[:] = y

    def terminate(self) -> None:
        self._sc = None


@dataclass(frozen=True)
class CylinderParameters:
    """Cylinder and valve of the monolithic reference (SI); names as the HydraulicCylinder
    FMU's parameters."""

    D_piston: float = 0.11
    D_rod: float = 0.063
    stroke: float = 1.0
    V_dead_A: float = 4e-4
    V_dead_B: float = 4e-4
    beta: float = 1.2e9
    p_S: float = 21e6
    p_T: float = 0.0
    Q_nom: float = 80e-3 / 60.0
    dp_nom: float = 35e5
    p_B0: float = 2e6

    @property
    def areas(self) -> tuple[float, float]:
        """Piston-side and rod-side areas (m2)."""
        a_a = np.pi / 4 * self.D_piston**2
        return a_a, a_a - np.pi / 4 * self.D_rod**2

    def p_A0(self, force: float) -> float:
        """Piston-side pressure (Pa) that, with p_B0, gives the force ``force`` (N)."""
        a_a, a_b = self.areas
        return (force + self.p_B0 * a_b) / a_a


def monolithic_reference(
    boom: LiftBoomParameters,
    cyl: CylinderParameters,
    times: np.ndarray,
    valve: np.ndarray,
    t_end: float,
    step: float = 1e-4,
) -> dict[str, np.ndarray]:
    """The lift boom with Exudyn's HydraulicActuatorSimple (chamber pressures integrated
    inside the multibody solver; a critically lapped 4/3 valve: opening u on the piston
    side, -u on the rod side), the valve command ``valve[i]`` from ``times[i]``.

    Returns time (s), s (m), s_dot (m/s), p_A, p_B (Pa) at every ``step`` (s).
    """
    import exudyn as exu
    from exudyn.itemInterface import NodeGenericODE1, ObjectConnectorHydraulicActuatorSimple

    boom.check()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    m_a, m_b, _ = _build(mbs, boom)
    a_a, a_b = cyl.areas
    p_a0 = cyl.p_A0(boom.holding_force())
    n_p = mbs.AddNode(NodeGenericODE1(referenceCoordinates=[0.0, 0.0], numberOfODE1Coordinates=2,
                                      initialCoordinates=[p_a0, cyl.p_B0]))
    big = 1e30  # cylinder and hose walls rigid: the effective bulk modulus is the oil's
    act = mbs.AddObject(ObjectConnectorHydraulicActuatorSimple(
        markerNumbers=[m_a, m_b], nodeNumbers=[n_p], offsetLength=boom.offset,
        strokeLength=cyl.stroke, chamberCrossSection0=a_a, chamberCrossSection1=a_b,
        hoseVolume0=cyl.V_dead_A, hoseVolume1=cyl.V_dead_B, valveOpening0=0.0,
        valveOpening1=0.0, actuatorDamping=0.0, oilBulkModulus=cyl.beta,
        cylinderBulkModulus=big, hoseBulkModulus=big,
        nominalFlow=cyl.Q_nom / np.sqrt(cyl.dp_nom), systemPressure=cyl.p_S,
        tankPressure=cyl.p_T, useChamberVolumeChange=True))  # fmt: skip
    times = np.asarray(times, dtype=float)
    valve = np.asarray(valve, dtype=float)
    n = int(round(t_end / step))
    rows = np.zeros((n + 1, 5))

    def pre_step(mbs_: Any, t: float) -> bool:
        i = max(int(np.searchsorted(times, t + 0.5 * step, side="right")) - 1, 0)
        u = float(valve[i])
        mbs_.SetObjectParameter(act, "valveOpening0", u)
        mbs_.SetObjectParameter(act, "valveOpening1", -u)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    mbs.Assemble()
    ss = _settings(t_end, n)
    solver = exu.MainSolverImplicitSecondOrder()
    solver.InitializeSolver(mbs, ss)

    def sample(k: int) -> None:
        d = np.asarray(mbs.GetObjectOutput(act, exu.OutputVariableType.Displacement))
        v = np.asarray(mbs.GetObjectOutput(act, exu.OutputVariableType.Velocity))
        length = float(np.linalg.norm(d))
        p = mbs.GetNodeOutput(n_p, exu.OutputVariableType.Coordinates)
        rows[k] = (k * step, length - boom.offset, float(d @ v) / length, p[0], p[1])

    sample(0)
    it = solver.it
    for k in range(n):
        it.startTime = it.currentTime = k * step
        it.endTime = (k + 1) * step
        it.numberOfSteps = 1
        it.initialStepSize = it.currentStepSize = step
        solver.SolveSteps(mbs, ss)
        sample(k + 1)
    return {"time": rows[:, 0], "s": rows[:, 1], "s_dot": rows[:, 2], "p_A": rows[:, 3],
            "p_B": rows[:, 4]}  # fmt: skip
