"""The boom's (Exudyn's) clock follows the master's: each macro step starts at the time the
master gives, so Exudyn's own sum of its steps never drifts from the master's time (a drift
once made a 120 s run fail at 106.9 s: a garbage remainder step), and a step that starts
where the previous one did not end is one step of its own length."""

from __future__ import annotations

import numpy as np

from cosim.master import MasterOptions, simulate
from cosim.mechanics import BoomMechanics
from cosim.system import System

H = 1e-3  # s, macro step


def _pushed_boom() -> BoomMechanics:
    """The boom at its default pose, the main cylinder pushing 5 % above its holding force
    (the boom moves: a step's length shows in its outputs)."""
    boom = BoomMechanics()
    u = np.array([p.start for p in boom.inputs])
    u[2] *= 1.05
    boom.set_inputs(u)
    return boom


def test_exudyn_time_is_the_masters_after_every_step_of_a_long_run() -> None:
    """3 s of 1 ms macro steps (3,000) through the master: after every step Exudyn's time
    is exactly the step's start (the master's time) plus its length, so it is the master's
    new time within one rounding, never further (without the per-step reset Exudyn's own
    sum drifts by 2e-13 s within 3,000 steps)."""
    boom = BoomMechanics()
    system = System("clock")
    system.add(boom)
    clock = boom.model.mbs.systemData
    start = [0.0]
    worst = [0.0]
    steps = [0]

    class Watch:
        def record(self, t: float, y: np.ndarray) -> None:
            if t > 0.0:  # (the first record is the start, t = 0)
                assert clock.GetTime() == start[0] + H, (start[0], clock.GetTime())
                worst[0] = max(worst[0], abs(clock.GetTime() - t) / np.spacing(t))
                steps[0] += 1
            start[0] = t

    res = simulate(system, MasterOptions(step=H), stop=3.0, signals=["boom.q1"],
                   watchdog=False, observer=Watch())
    assert res.status == "completed" and res.stats.steps == 3_000
    assert steps[0] == 3_000 and start[0] == 3.0 and worst[0] <= 1.0


def test_a_step_that_does_not_start_at_the_previous_end_is_one_step_from_there() -> None:
    """Two identical booms take 20 steps; then one steps on from 0.02 s, the other from a
    time 2 s later (and another from 15 ms earlier): each ends exactly at its start + h with
    outputs bit-identical to the contiguous step (the forces do not depend on time), not
    after integrating the gap."""
    results = []
    for jump in (0.0, 2.0, -0.015):
        boom = _pushed_boom()
        boom.setup(0.0)
        for k in range(20):
            boom.do_step(k * H, H)
        t = 20 * H + jump
        boom.do_step(t, H)
        assert boom.model.mbs.systemData.GetTime() == t + H, jump
        results.append(boom.get_outputs())
    assert np.ptp(results[0][:5]) > 0
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])
