"""The master's finite-difference interface stiffness (bond mode "finite-difference") for a
hydraulics without a stiffness output: a negative value (a force that grows as the piston
moves in, which no spring in the mechanics can carry) is used as 0 and reported, never
clipped silently."""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.master import Component, MasterOptions, Port, simulate
from cosim.mechanics.lift_boom import ExudynLiftBoom
from cosim.system import System


class PushingDamper(Component):
    """F = F0 + c s_dot (N): pushes harder the faster the piston extends, an anti-damper,
    whose finite-difference stiffness -dF/ds over a step is -c / h."""

    can_get_set_state = True

    def __init__(self, name: str, force: float, c: float) -> None:
        super().__init__(name)
        self.inputs = [Port("s", "input", "m", start=0.5), Port("s_dot", "input", "m/s")]
        self.outputs = [Port("F", "output", "N", start=force, depends_on=("s_dot",))]
        self.force, self.c = force, c
        self._u = np.array([0.5, 0.0])

    def set_inputs(self, values: np.ndarray) -> None:
        self._u = np.array(values, dtype=float)

    def do_step(self, t: float, h: float) -> bool:
        return True

    def get_outputs(self) -> np.ndarray:
        return np.array([self.force + self.c * self._u[1]])

    def get_state(self) -> Any:
        return self._u.copy()

    def set_state(self, state: Any) -> None:
        self._u = state.copy()


def test_negative_finite_difference_stiffness_is_reported() -> None:
    s = System("anti")
    boom = s.add(ExudynLiftBoom("boom"))
    c, h = 50.0, 0.01
    s.add(PushingDamper("hyd", 1.01 * boom.geometry.holding_force(), c))
    s.bond("boom", "lift", "hyd", mode="finite-difference")
    res = simulate(s, MasterOptions(step=h), 0.2, raise_on_failure=False, watchdog=False)
    neg = res.stats.as_dict(0.0)["negative_fd_stiffness"]["boom.lift"]
    # every step's difference is -c / h (the force does not depend on s): all reported
    assert neg["count"] == res.stats.steps
    assert np.isclose(neg["min_N_per_m"], -c / h, rtol=1e-6)
    assert neg["first_t_s"] == 0.0
    assert res.info["step_stats"]["negative_fd_stiffness"] == res.stats.as_dict(0.0)[
        "negative_fd_stiffness"]
