"""A test source: one output that is a function of time, its value at the end of each step
(no inputs, rollback of its clock)."""

from __future__ import annotations

import numpy as np

from cosim.master.component import Component, Port


class ClockSource(Component):
    """Output ``port`` (``unit``) = :meth:`value` at the component's time (s)."""

    can_get_set_state = True

    def __init__(self, name: str, port: str, unit: str) -> None:
        super().__init__(name)
        self.outputs = [Port(port, "output", unit, depends_on=())]
        self.t = 0.0

    def value(self, t: float) -> float:
        """The output at time ``t`` (s)."""
        raise NotImplementedError

    def setup(self, t0: float) -> None:
        self.t = t0

    def set_inputs(self, values: np.ndarray) -> None:
        """No inputs."""

    def do_step(self, t: float, h: float) -> bool:
        self.t = t + h
        return True

    def get_outputs(self) -> np.ndarray:
        return np.array([self.value(self.t)])

    def get_state(self) -> float:
        return self.t

    def set_state(self, state: float) -> None:
        self.t = state
