"""The whole boom on its five hydraulic FMUs through the master (cosim.mission.crane_demo):
stable at 2 ms and 5 ms macro steps, joints tracking smooth setpoints with a simple PI per
actuator while the head swings freely, and little energy created by the coupling."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.mission import crane_demo


@pytest.mark.parametrize("step", [2e-3, 5e-3])
def test_hydraulic_boom_tracks_setpoints_and_the_coupling_conserves_energy(step: float) -> None:
    out = crane_demo.run(step)
    assert out.result.failure is None
    assert out.result.recorder.time[-1] == pytest.approx(crane_demo.STOP)
    # the moves are real: each moving joint travels its stroke and the head swings
    swing = np.abs(out.result.recorder["boom.swing_side"]).max()
    assert swing > 0.01
    # tracking in steady motion and holds: within 0.5 deg (theta1..4) and 5 mm (d5)
    assert np.all(out.tracking_error[:4] < np.radians(0.5)), np.degrees(out.tracking_error)
    assert out.tracking_error[4] < 5e-3
    # the work through the bonds is converged: within 5 % of a 1 ms run's 352.2 J (the
    # mechanics' forces ramp over a macro step; with a force staircase it was first order
    # in the solver step and above 500 J)
    work = sum(abs(b["hydraulics_work_J"]) for b in out.energy)
    assert work == pytest.approx(352.2, rel=0.05), out.energy
    # energy the coupling creates or destroys: net below 1 % of the work through the bonds,
    # and summed step by step below 5 % of each bond's own work
    residual = sum(abs(b["residual_J"]) for b in out.energy)
    assert residual < 0.01 * work, out.energy
    for b in out.energy:
        assert b["residual_abs_J"] < 0.05 * abs(b["hydraulics_work_J"]), b
