"""A reduced-fidelity boom for fast mission runs: ideal valve-controlled actuators.

Each actuator's variable c (L_AB, theta2, L_CM, L_DE, d5) moves at ``K_v * x_v``, where the
spool position ``x_v`` follows the valve command ``u`` with a first-order lag ``tau_v`` (s);
joints follow from the exact linkage inverse, the hanging head is plumb under the tip. No
loads, no pressures: the hydraulic co-simulation (Exudyn boom + FMUs) is the full-fidelity
plant; this one checks planners and missions in seconds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cosim.control.controller import ACTUATOR_UNITS, ACTUATORS, JOINT_UNITS
from cosim.kinematics import BoomKinematics
from cosim.master.component import Component, Port
from cosim.mission.plant_kernel import plant_step


class KinematicBoom(Component):
    """Ideal actuators + exact kinematics; outputs joints ``q1..q5``, cylinder variables
    ``s_<actuator>`` and the head's position ``head_x/y/z`` (m), plumb under the tip."""

    can_get_set_state = True

    def __init__(self, name: str, kin: BoomKinematics, q0: np.ndarray, K_v: np.ndarray,
                 tau_v: float = 0.03, hang_length: float = 1.25) -> None:
        super().__init__(name)
        self.kin, self.K_v, self.tau_v, self.hang = kin, np.asarray(K_v, float), tau_v, hang_length
        #: the cylinder variables c (m; the slew rad) and the spools x_v (1), as rows
        self._state = np.zeros((2, 5))
        self._state[0] = kin.to_cylinders(np.asarray(q0, float))
        self.u = np.zeros(5)
        self.inputs = [Port(f"u_{a}", "input", "1") for a in ACTUATORS]
        self.outputs = [Port(f"q{i + 1}", "output", JOINT_UNITS[i], depends_on=())
                        for i in range(5)]
        self.outputs += [Port(f"s_{a}", "output", ACTUATOR_UNITS[i], depends_on=())
                         for i, a in enumerate(ACTUATORS)]
        self.outputs += [Port(f"head_{c}", "output", "m", depends_on=()) for c in "xyz"]
        #: the compiled step's parameters (:func:`~cosim.mission.plant_kernel.plant_step`)
        self._par = np.array([self.K_v, *kin.cylinder_limits.T, *kin.joint_limits.T,
                              kin._theta0, kin._revolute], dtype=float)
        #: the kernel's arrays: the state, the commands, the parameters, the linkages, their
        #: branches, the D-H chain and a scratch for its frames
        self._args = (self._state, self.u, self._par, kin._linkage, kin._mid, kin._psi_mid,
                      *kin._chain[1:], np.empty((7, 4, 4)))
        self._h, self._a = math.nan, math.nan  # the last step (s) and its spool decay
        self._y = self.get_outputs()  # (and the kernel loaded before the run)

    @property
    def c(self) -> np.ndarray:
        """The cylinder variables (m; the slew rad)."""
        return self._state[0]

    @property
    def x_v(self) -> np.ndarray:
        """The spool positions (1)."""
        return self._state[1]

    def set_inputs(self, values: np.ndarray) -> None:
        self.u[:] = values

    def do_step(self, t: float, h: float) -> bool:
        self._step(h, True, self._y)
        return True

    def _step(self, h: float, advance: bool, out: np.ndarray) -> None:
        """With ``advance`` one step ``h`` (s) of the actuators; the outputs into ``out``."""
        if h != self._h and advance:
            self._h, self._a = h, math.exp(-h / self.tau_v)
        if not plant_step(*self._args, self._a, self.tau_v, h, self.hang, advance, out):
            self.kin.to_joints(self.c)  # raises, naming the cylinder

    def get_outputs(self) -> np.ndarray:
        out = np.empty(len(self.outputs))
        self._step(0.0, False, out)
        return out

    def fast_step(self, y: np.ndarray, off: int) -> tuple[Any, np.ndarray]:
        """The master's zero-copy path: the valve commands read from the returned array
        (no set_inputs), the outputs written into ``y[off:off + 13]``."""
        out = y[off : off + len(self.outputs)]

        def step(t: float, h: float) -> bool:
            self._step(h, True, out)
            return True

        return step, self.u

    def get_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.c.copy(), self.x_v.copy()

    def set_state(self, state: tuple[np.ndarray, np.ndarray]) -> None:
        self._state[0], self._state[1] = state
