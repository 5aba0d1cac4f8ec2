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

Cost (benchmarks/bench_boom.py, on a shared core): about 0.2-0.3 ms per 1 ms solver step,
about 3 Newton iterations (residual, constraint reactions, sparse solve; 136 unknowns). A
new Newton matrix (Jacobian and sparse LU) is made only when needed (about once in 40 steps
at 1 ms), see :meth:`step`; Exudyn's SolveSteps alone would make one at every call. The
read-out of all outputs is one matrix product (about 1 us). The minimal-coordinate
ObjectKinematicTree with markers for the cylinders and the loop closure measured 8-10x
slower on the same chain with a new Newton matrix at every call and about 4x with it kept,
so the redundant formulation is kept. A Newton ``relative_tolerance`` of 1e-6 saves one
iteration.

This module holds :class:`BoomModel`'s actuation, payload and time stepping; building the
Exudyn system (:mod:`cosim.mechanics.building`), reading it out
(:mod:`cosim.mechanics.readout`) and the joint locks (:mod:`cosim.mechanics.locks`) are their
own modules, mixed into it; the body kinematics in numpy are :mod:`cosim.mechanics.rigid_body`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import exudyn as exu
import numpy as np
from exudyn.rigidBodyUtilities import RigidBodyInertia

from cosim.errors import ModelError, SimulationError
from cosim.kinematics.boom import BoomKinematics
from cosim.mechanics.building import ModelBuilder
from cosim.mechanics.data import BodyData, MechanicsData
from cosim.mechanics.force_laws import ForceLaws
from cosim.mechanics.interrupt import PreStepGuard
from cosim.mechanics.layout import ACTUATORS
from cosim.mechanics.locks import JointLocks
from cosim.mechanics.readout import Readout

#: a new Newton matrix when an interface stiffness moved by this fraction since the last one
_JACOBIAN_STIFFNESS_CHANGE = 0.05
#: ... or when the previous step needed more Newton iterations than this
_JACOBIAN_MAX_ITERATIONS = 3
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


class BoomModel(ModelBuilder, Readout, JointLocks):
    """The boom as an Exudyn system, assembled at joint pose ``q0`` (rad, rad, rad, rad, m).

    The reference configuration of every body is its pose at ``q0``; the head hangs
    vertically below the tool point. Actuators start force-free; see :meth:`hold` for the
    static initialisation. Time stepping keeps one initialised implicit solver.
    """

    #: a new Newton matrix when an interface stiffness moved by this fraction since the last
    jacobian_stiffness_change = _JACOBIAN_STIFFNESS_CHANGE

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
        self._act_read: tuple[int, list[float]] = (-1, [0.0] * 10)
        self._laws = ForceLaws()  # see set_force_law
        #: whether the coming macro step follows the force laws: only with more than one
        #: solver step (its first takes the laws' values at the step's start as they are)
        self._follow_laws = False
        self._stiffness = [0.0] * (2 * len(ACTUATORS))  # interface stiffness and damping
        self._jacobian_h = 0.0
        #: k + 2 d / h of the interface when the Newton matrix was made, and 5 % of it
        self._jacobian_iteration = self._jacobian_tolerance = [0.0] * len(ACTUATORS)
        self._jacobian_stale = True
        self._keep_jacobian = False
        #: called with the end time of every coming solver step (s): prescribed motion,
        #: e.g. the chassis acceleration (cosim.mechanics.chassis)
        self.pre_step_hooks: list[Callable[[float], None]] = []
        self._hook = PreStepGuard(self._pre_step)
        self.mbs.SetPreStepUserFunction(self._hook)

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
        n = len(ACTUATORS)  # in plain floats, the same arithmetic as on arrays
        k = np.asarray(stiffness, dtype=float).tolist()
        d = [0.0] * n if damping is None else np.asarray(damping, dtype=float).tolist()
        # k (s - s0) = k (s - s_ref) - k (s0 - s_ref): the spring stays at its reference
        f0, s_0 = np.asarray(force, dtype=float).tolist(), np.asarray(s0, dtype=float).tolist()
        push = [f + k_i * (s + shift)
                for f, k_i, s, shift in zip(f0, k, s_0, self._s0_shift, strict=True)]
        v0 = [0.0] * n if s_dot0 is None else np.asarray(s_dot0, dtype=float).tolist()
        if s_dot0 is not None:
            push = [p + d_i * v for p, d_i, v in zip(push, d, v0, strict=True)]
        rate = [0.0] * n if force_rate is None else np.asarray(force_rate, dtype=float).tolist()
        self._push, self._push_rate = push, rate
        self._ramping = any(rate) or bool(self._laws)
        self._laws.start(push, d, v0)
        if not self._ramping or self._solver is None:  # else _pre_step sets them at each step
            self._set_forces(0.0)
        values = [*k, *d]
        values[n + 1] += self.mech.joint_damping  # the slew drive's damper is its friction
        set_par, last = self.mbs.SetObjectParameter, self._actuator_values
        changed = [j for j, value in enumerate(values) if value != last[j]]
        for j in changed:
            set_par(*self._actuator_parameters[j], values[j])
        self._actuator_values = values
        if changed:
            self._stiffness = [*k, *d]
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
        return any(abs(now - then) > tol for now, then, tol in zip(
            self._iteration_stiffness(), self._jacobian_iteration, self._jacobian_tolerance,
            strict=True))

    def _iteration_stiffness(self) -> list[float]:
        """k + 2 d / h of the interface (h: the solver step of the Newton matrix; plain
        floats)."""
        n, h = len(ACTUATORS), max(self._jacobian_h, 1e-12)
        return [k + 2.0 * d / h for k, d in zip(self._stiffness[:n], self._stiffness[n:],
                                                strict=True)]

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
        n = max(1, math.ceil(h / self.options.max_step - 1e-9))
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
            change = self.jacobian_stiffness_change
            self._jacobian_tolerance = [change * abs(x) for x in self._jacobian_iteration]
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
            self._laws.follow(*self._law_inputs(), self._push)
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
