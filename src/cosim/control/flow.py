"""What the supply can give the joint rates: the planner's flow budget.

On a load-sensing pump the sections together cannot draw more than the pump's flow
``Q_pump`` (displacement x speed, m^3/s). A planner that asks for more gets it scaled by the
flow-sharing valve block anyway, but behind its desired joints, so the inner loop winds up
and the tip leaves its path. :class:`FlowBudget` lets the planner ask for no more: the flow
a vector of joint rates needs is ``sum_i a_in,i |c_dot_i|``, with ``c_dot_i = dc_i/dq_i
q_dot_i`` the actuator rate (m/s; rad/s for the slew) and ``a_in,i`` the area the inlet
feeds (chamber A, the piston, when extending; chamber B, the annulus, when retracting; m^2
or m^3/rad); when it exceeds ``share x Q_pump`` every rate is scaled by one factor, so the
tip keeps its direction and path and only the speed along it drops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.kinematics import BoomKinematics


@dataclass(frozen=True)
class FlowBudget:
    """Flow budget of the joint rates: inlet areas per actuator (5,) for extending
    (``a_A``) and retracting (``a_B``) in m^2 (m^3/rad for the slew), the pump's flow limit
    ``Q_pump`` (m^3/s) and the ``share`` of it the planner may plan for (below 1: the rest
    is left to the inner loop's corrections and to leakage; above 1 the planner asks for
    more than there is and the valve block shares what the pump gives)."""

    a_A: np.ndarray
    a_B: np.ndarray
    Q_pump: float
    share: float = 0.9

    def __post_init__(self) -> None:
        if not (self.Q_pump > 0 and 0 < self.share <= 10):
            raise ValueError(f"FlowBudget needs Q_pump > 0 m^3/s and 0 < share <= 10, got "
                             f"{self.Q_pump}, {self.share}")

    @property
    def Q_avail(self) -> float:
        """The flow the planner may ask for (m^3/s)."""
        return self.share * self.Q_pump

    def demand(self, kin: BoomKinematics, q: np.ndarray, q_dot: np.ndarray) -> float:
        """Flow (m^3/s) the joint rates ``q_dot`` (rad/s, m/s) need at joints ``q``."""
        c_dot = kin.cylinder_rates(q) * np.asarray(q_dot, float)
        return float(np.sum(np.where(c_dot > 0.0, self.a_A * c_dot, -self.a_B * c_dot)))

    def scale(self, kin: BoomKinematics, q: np.ndarray, q_dot: np.ndarray) -> float:
        """The factor (0..1] that brings ``q_dot``'s flow within :attr:`Q_avail`."""
        need = self.demand(kin, q, q_dot)
        return 1.0 if need <= self.Q_avail else self.Q_avail / need
