"""The planner within the pump's flow (cosim.control.flow): joint rates that would need
more flow than the pump gives are scaled by one factor, the tip keeps its line and path
and arrives later; the whole mission on a short pump is slower, not missed."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.control.flow import FlowBudget
from cosim.control.paths import StraightPath
from cosim.control.planner import CapturePlanner, PathFollower, RateResolver
from cosim.hydraulics.supply import inlet_areas
from cosim.kinematics import BoomKinematics
from cosim.paths import load_toml

KIN = BoomKinematics.from_toml("harvester.toml")
Q0 = np.array([0.0, 0.0, 0.55, -1.55, 0.1])
P0 = KIN.forward(Q0)[:3, 3]
ACTUATORS = ("pitch", "slew", "main", "jib", "ext")
DT = 0.01


def _budget(Q_pump: float) -> FlowBudget:
    hyd, _ = load_toml("hydraulics.toml")
    return FlowBudget(*inlet_areas(hyd, ACTUATORS), Q_pump, share=0.9)


def _flow(budget: FlowBudget, q: np.ndarray, qdot: np.ndarray) -> float:
    """The flow the rates need, summed from each actuator's rate and inlet area here."""
    hyd, _ = load_toml("hydraulics.toml")
    total = 0.0
    rates = KIN.cylinder_rates(q) * qdot
    for i, a in enumerate(ACTUATORS):
        t = hyd["actuator"][a]
        A_A = np.pi / 4 * t["D_piston"] ** 2 * (t["r_pinion"] if a == "slew" else 1.0)
        A_B = A_A if a == "slew" else A_A - np.pi / 4 * t["D_rod"] ** 2
        total += A_A * rates[i] if rates[i] > 0 else -A_B * rates[i]
    return total


def _follow(budget: FlowBudget | None) -> tuple[int, np.ndarray, list[float]]:
    path = StraightPath(P0, P0 + np.array([1.5, 1.0, -0.6]), vel=0.9, acc=0.5)
    f = PathFollower(RateResolver(KIN, held=(0,), flow=budget), vel=0.9, acc=0.5, tol=0.02,
                     dt=DT)
    f.begin_path(Q0, path)
    tips, flows = [], []
    for n in range(1, 5000):
        q_prev = f.q_des.copy()
        q, qdot, done = f.step_path()
        tips.append(KIN.forward(q)[:3, 3])
        if budget is not None:
            flows.append(_flow(budget, q_prev, qdot))
        if done:
            return n, np.array(tips), flows
    raise AssertionError("the path did not end within 50 s")


def test_a_short_pump_slows_the_path_and_keeps_the_tip_on_it() -> None:
    """A 1.5 m x 1.0 m x 0.6 m straight path at 0.9 m/s: with a 0.6 l/s pump (0.54 l/s for
    the planner) no period asks for more flow than that (summed here from the actuators'
    areas), the desired tip stays within 1 mm of the line (as without the budget) and the
    path takes longer than without it."""
    n_free, tips_free, _ = _follow(None)
    budget = _budget(6.0e-4)
    n, tips, flows = _follow(budget)
    assert max(flows) <= budget.Q_avail * (1 + 1e-9)
    assert max(flows) > 0.99 * budget.Q_avail  # the budget was what limited it
    end = P0 + np.array([1.5, 1.0, -0.6])
    u = (end - P0) / np.linalg.norm(end - P0)
    off = tips - P0 - np.outer((tips - P0) @ u, u)
    assert np.linalg.norm(off, axis=1).max() < 1e-3
    assert n > 1.3 * n_free, (n, n_free)
    assert np.linalg.norm(tips[-1] - end) < 0.02


def test_a_pump_large_enough_changes_nothing() -> None:
    """The budget of a 10 l/s pump never binds: the same joints as without it."""
    n_free, tips_free, _ = _follow(None)
    n, tips, _ = _follow(_budget(1.0e-2))
    assert n == n_free and np.array_equal(tips, tips_free)


def test_capture_approach_within_the_budget_keeps_its_line() -> None:
    """The capture planner's straight approach on the short pump: within the flow budget
    every period, on the line to the target within 1 mm, and slower than without."""
    target = P0 + np.array([1.0, 1.5, -0.5])
    counts = []
    for budget in (None, _budget(6.0e-4)):
        pl = CapturePlanner(RateResolver(KIN, held=(0,), flow=budget), vel=0.9, acc=0.5,
                            tol=0.02, dt=DT)
        pl.begin(Q0)
        u = (target - P0) / np.linalg.norm(target - P0)
        periods, arrived = 0, False
        while not arrived and periods < 5000:
            periods += 1
            q_prev = pl.q_des.copy()
            q, qdot, arrived = pl.step(target)
            if arrived:
                break
            d = KIN.forward(q)[:3, 3] - P0
            assert np.linalg.norm(d - (d @ u) * u) < 1e-3
            if budget is not None:
                assert _flow(budget, q_prev, qdot) <= budget.Q_avail * (1 + 1e-9)
        assert arrived
        counts.append(periods)
    assert counts[1] > 1.3 * counts[0], counts


def test_flow_budget_needs_a_pump_and_a_share() -> None:
    with pytest.raises(ValueError, match="Q_pump > 0"):
        FlowBudget(np.ones(5), np.ones(5), 0.0)
    with pytest.raises(ValueError, match="share <= 10"):
        FlowBudget(np.ones(5), np.ones(5), 1e-3, share=0.0)

