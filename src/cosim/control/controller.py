"""The supervisory controller as a co-simulation component.

Inputs: joint encoders ``q1..q5`` (rad, m) and up to ``N_TRUNKS`` (the laser's slots,
:mod:`cosim.sensing.component`) trunk estimates from
the laser (``trunk{k}_x/_y/_z/_r/_u/_v/_s/_t``, :data:`~cosim.sensing.component.SLOT`;
``r = 0`` marks an empty slot). Outputs: valve commands
``u_pitch .. u_ext`` (1, -1..1), desired joints ``q_des1..5``, the phase index and the mass
held by the head ``m_load`` (kg). Inner loop: one discrete PID per actuator on the cylinder
variable (L_AB, theta2, L_CM, L_DE, d5) computed from joint feedback, with velocity
feedforward ``dc/dq q_dot``, each command clamped at the no-load speed of its joint's rate
limit (:func:`cosim.control.inner_loop.inner_loop`). With ``force_feedback`` the controller also
reads each actuator's force ``F_x`` (N; N m), locked stiffness ``k_x`` (N/m; N m/rad) and the
head's swing angles ``swing_pin, swing_side`` (rad, for the supervisor's swing damping) and adds
high-pass filtered force feedback ``u -= omega_h / (K_v k_x) (F_x - F_x,lowpass)``: the
valve then yields to force changes like a dashpot of ``k_x / omega_h`` in series with the
oil column, which damps the lightly damped hydraulic-mechanical mode (dynamic pressure
feedback, standard on crane valves) while the PID holds the position.
Outer loop and phases: :class:`MissionSupervisor`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.control.inner_loop import force_feedback, inner_loop, measure_joints
from cosim.control.pid import DiscretePID, PIDGains, tune_pid
from cosim.control.supervisor import MissionSupervisor
from cosim.errors import TerminationRequested
from cosim.master.component import Component, Port
from cosim.sensing.component import N_TRUNKS, SLOT

ACTUATORS = ("pitch", "slew", "main", "jib", "ext")
ACTUATOR_UNITS = ("m", "rad", "m", "m", "m")
JOINT_UNITS = ("rad", "rad", "rad", "rad", "m")
F_UNITS = ("N", "N.m", "N", "N", "N")
K_UNITS = ("N/m", "N.m/rad", "N/m", "N/m", "N/m")


@dataclass(frozen=True)
class ActuatorModel:
    """What the inner loop knows of one actuator: no-load speed at full command ``K_v``
    (m/s or rad/s), hydraulic natural frequency ``omega_h`` (rad/s), damping ``zeta_h``;
    ``force_feedback``: whether its valve takes the force feedback (off for a mode the
    sampled valve loop cannot reach: lagging more than 90 degrees there, the feedback
    feeds the mode instead of damping it)."""

    K_v: float
    omega_h: float
    zeta_h: float = 0.2
    force_feedback: bool = True


class BoomController(Component):
    """Inner PID loops + mission supervisor, stepped at the control period; ``q0`` are the
    initial joints (rad, m); ``tau_hp`` (s) the high-pass time constant of force feedback;
    ``end_after_stop`` (s): when the supervisor stops the mission (a missed capture, the
    head below ground) the boom holds that long, then the run ends (TerminationRequested)."""

    def __init__(self, name: str, supervisor: MissionSupervisor,
                 actuators: dict[str, ActuatorModel], q0: np.ndarray,
                 force_feedback: bool = False, tau_hp: float = 0.5,
                 end_after_stop: float = 2.0) -> None:
        super().__init__(name)
        self.end_after_stop = end_after_stop
        self.supervisor = supervisor
        self.kin = supervisor.kin
        self.dt = supervisor.dt
        self.inputs = [Port(f"q{i + 1}", "input", JOINT_UNITS[i], f"joint {i + 1} encoder")
                       for i in range(5)]
        for k in range(N_TRUNKS):
            self.inputs += [Port(f"trunk{k}_{c}", "input", "s" if c == "t" else "m",
                                 f"laser trunk {k} {c}") for c in SLOT]
        self.force_feedback, self.tau_hp = force_feedback, tau_hp
        if force_feedback:
            self.inputs += [Port(f"F_{a}", "input", F_UNITS[i], f"{a} actuator force")
                            for i, a in enumerate(ACTUATORS)]
            self.inputs += [Port(f"k_{a}", "input", K_UNITS[i], f"{a} locked stiffness")
                            for i, a in enumerate(ACTUATORS)]
            # the head's swing sensor (its link's angles, cosim.control.servo.swing_velocity)
            self.inputs += [Port(f"swing_{c}", "input", "rad", f"head swing, {c}")
                            for c in ("pin", "side")]
        self.outputs = [Port(f"u_{a}", "output", "1", f"valve command, {a}", depends_on=())
                        for a in ACTUATORS]
        self.outputs += [Port(f"q_des{i + 1}", "output", JOINT_UNITS[i], depends_on=())
                         for i in range(5)]
        self.outputs += [Port("phase", "output", "1", "mission phase index", depends_on=()),
                         Port("m_load", "output", "kg", "mass held by the head", depends_on=())]
        self.gains: list[PIDGains] = [
            tune_pid(actuators[a].K_v, actuators[a].omega_h, actuators[a].zeta_h, self.dt)
            for a in ACTUATORS]
        self._K_v = np.array([actuators[a].K_v for a in ACTUATORS])
        self._lag = np.array([2 * actuators[a].zeta_h / actuators[a].omega_h for a in ACTUATORS])
        #: the force feedback's corner (rad/s) per actuator, 0 where it takes none
        self._omega_h = np.array([actuators[a].omega_h if actuators[a].force_feedback else 0.0
                                  for a in ACTUATORS])
        self._loop = self._loop_kinematics()
        self._u_max = np.empty(5)  # the commands' bounds (1) of the last period
        self._frames, self._work = np.empty((7, 4, 4)), np.empty((8, 5))  # the kernels' scratch
        self._F_lp = np.zeros(5)  # low-passed actuator forces (N; N m)
        self._F_started = False  # whether _F_lp holds them
        self._trunk_key: bytes | None = None
        self._trunk_rows = np.zeros((0, len(SLOT)))
        ff = 1.0 / self._K_v
        self.pid = DiscretePID(self.gains, feedforward=ff)
        self._in = np.array([p.start for p in self.inputs])
        n_tr = 5 + len(SLOT) * N_TRUNKS
        self._slots = self._in[5:n_tr]  # the laser's (a view)
        # the actuators' forces and locked stiffnesses, the head's swing (views; with
        # force feedback)
        self._F, self._k = self._in[n_tr:n_tr + 5], self._in[n_tr + 5:n_tr + 10]
        self._swing = self._in[n_tr + 10:n_tr + 12]
        self._out = np.zeros(len(self.outputs))
        self._out[5:10] = q0  # desired = initial joints until the first control period

    def setup(self, t0: float) -> None:
        self.pid.reset()
        self._F_started = False
        self._t = t0
        self._loop = self._loop_kinematics()  # (the kinematics as they are at the start)
        # the kernels loaded before the run, on scratch arrays (nothing kept)
        q = self._out[5:10].copy()
        measure_joints(q, self.kin.joint_limits, *self.kin._chain, self._frames, np.empty(5),
                       np.empty(3))
        inner_loop(q, q, np.zeros(5), self.dt, *self._loop, self.pid.gains_array,
                   self.pid.state_array.copy(), False, self._work, np.empty(5), np.empty(12))
        if self.force_feedback:
            force_feedback(np.zeros(5), np.ones(5), self.dt, self.tau_hp, self._omega_h,
                           self._K_v, False, np.empty(5), np.ones(5), np.zeros(12))

    def _loop_kinematics(self) -> tuple[np.ndarray, ...]:
        """The inner loop's kinematics (:func:`~cosim.control.inner_loop.inner_loop`): the
        joints' rate limits, the actuators' lags 2 zeta_h / omega_h (s) and K_v; the joints'
        checked range (2, 5), the linkages and the joints' range."""
        return (np.array([self.kin.joint_rate_limits, self._lag, self._K_v]),
                np.array(self.kin._joint_bounds), self.kin._linkage, self.kin.joint_limits)

    def set_inputs(self, values: np.ndarray) -> None:
        self._in[:] = values

    def do_step(self, t: float, h: float) -> bool:
        q, tip = np.empty(5), np.empty(3)  # (new: the supervisor may keep them)
        sup = self.supervisor
        ok = measure_joints(self._in, self.kin.joint_limits, *self.kin._chain, self._frames, q,
                            tip)
        sup.measured = (q, tip) if ok else None
        trunks = self._trunks(self._slots)
        if sup.t_aborted is not None and t >= sup.t_aborted + self.end_after_stop:
            raise TerminationRequested(f"{self.name}: the mission stopped at t = "
                                       f"{sup.t_aborted:.2f} s ({sup.aborted}); the run ends "
                                       f"{self.end_after_stop:g} s later", t)  # fmt: skip
        if self.force_feedback:
            sup.swing = self._swing.tolist()
        q_des, qdot = sup.update(t, q, trunks)
        q_des, qdot, out, pid = np.asarray(q_des, float), np.asarray(qdot, float), \
            self._out, self.pid
        if not inner_loop(q, q_des, qdot, h, *self._loop, pid.gains_array, pid.state_array,
                          pid.started, self._work, self._u_max, out):
            self.kin.check_joints(q_des)  # raises, naming the joint
            self.kin.check_joints(q)
        pid.started = True
        if self.force_feedback:
            force_feedback(self._F, self._k, h, self.tau_hp, self._omega_h, self._K_v,
                           self._F_started, self._F_lp, self._u_max, out)
            self._F_started = True
        out[10], out[11] = sup.index, sup.load_mass
        return True

    def _trunks(self, values: np.ndarray) -> np.ndarray:
        """The detected trunks (rows of :data:`SLOT`) among the laser's slots ``values``: the
        same (read-only) array while the laser holds its output."""
        key = values.tobytes()
        if key != self._trunk_key:
            slots = values.reshape(N_TRUNKS, len(SLOT))
            self._trunk_rows = slots[slots[:, 3] > 0.0]
            self._trunk_rows.flags.writeable = False
            self._trunk_key = key
        return self._trunk_rows

    def get_outputs(self) -> np.ndarray:
        return self._out.copy()

    def fast_step(self, y: np.ndarray, off: int) -> tuple[Any, np.ndarray]:
        """The master's zero-copy path: the inputs read from the returned array (no
        set_inputs), the outputs written straight into ``y[off:off + 12]`` by
        :meth:`do_step`."""
        out = y[off : off + len(self.outputs)]
        out[:] = self._out
        self._out = out  # (do_step writes the outputs there; get_outputs copies them)
        return self.do_step, self._in

    def metadata(self) -> dict[str, Any]:
        return {"pid_gains": {a: g.__dict__ for a, g in zip(ACTUATORS, self.gains, strict=True)},
                "events": [e.__dict__ for e in self.supervisor.events]}
