"""The whole boom on its five hydraulic FMUs through the master (cosim.mission.crane_demo):
stable at 2 ms and 5 ms macro steps, joints tracking smooth setpoints with a simple PI per
actuator while the head swings freely, and little energy created by the coupling."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.control.servo import swing_offset
from cosim.kinematics import BoomKinematics
from cosim.mechanics.data import MechanicsData
from cosim.mission import crane_demo


@pytest.mark.parametrize("step", [2e-3, 5e-3])
def test_hydraulic_boom_tracks_setpoints_and_the_coupling_conserves_energy(step: float) -> None:
    out = crane_demo.run(step)
    assert out.result.failure is None
    assert out.result.recorder.time[-1] == pytest.approx(crane_demo.STOP)
    # the moves are real: each moving joint travels its stroke and the head swings
    rec = out.result.recorder
    swing = np.abs(rec["boom.swing_side"]).max()
    assert swing > 0.01
    # the swing sensor places the head: its centre of mass off the plumb line below the
    # hanging point (the kinematics' tool point) as swing_offset says, to 0.1 mm, where it
    # swings by up to centimetres (the servo's head estimate and the damping's direction)
    kin, arms = BoomKinematics.from_toml(), MechanicsData.from_toml().swing_arms
    off = []
    for k in range(0, len(rec.time), 10):
        q = np.array([rec[f"boom.q{i}"][k] for i in range(1, 6)])
        est = kin.forward(q)[:2, 3] + swing_offset(
            (rec["boom.swing_pin"][k], rec["boom.swing_side"][k]), q[1], arms)[:2]
        off.append([rec["boom.head_x"][k] - est[0], rec["boom.head_y"][k] - est[1]])
    assert np.abs(off).max() < 1e-4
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
