"""The mission's laser targets and its joint-rate limiting (issue 15: a 5 cm bias in the
laser target was caught only by chance, and the mission never engages the rate limiter:
its peak rate over limit is 0.36 at most, so disabling the limiter went unnoticed).

Both at the kinematic fidelity (the same supervisor, planner, controller and laser as the
full co-simulation, ideal actuators; about 4 s a run).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from cosim.mission import run_mission
from cosim.paths import model_file


def _mission(out: Path, **overrides):
    return run_mission(out_dir=out, fidelity="kinematic", overrides=overrides or None,
                       plots=False)  # fmt: skip


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    return _mission(tmp_path_factory.mktemp("mission"))


def _laser_targets(run) -> dict[str, np.ndarray]:
    """Per captured tree, (target - truth) of every recorded row of its capture phase where
    the supervisor's target came from the laser (rows x, y, z, r of the recorded trunks).
    Truth: the stand's tree axis at the grip height, raised by the head's hang length."""
    rec, sup = run.result.recorder, run.supervisor
    c = sup.control
    phase = rec["ctrl.phase"]
    out: dict[str, list[np.ndarray]] = {}
    for k in range(rec.time.size):
        ph = int(phase[k])
        if ph >= len(sup.phases) or sup.phases[ph]["kind"] != "capture":
            continue
        name = sup.phases[ph]["tree"]
        tree = sup.stand.by_name(name)
        z_grip = tree.ground_z + float(c["grip_height"])
        truth = tree.point_at_height(z_grip) + np.array([0.0, 0.0, float(c["hang_length"])])
        trunks = np.array([[rec[f"laser.trunk{j}_{a}"][k] for a in "xyzr"] for j in range(3)])
        trunks = trunks[trunks[:, 3] > 0]  # detected trunks (radius > 0)
        guess = sup.capture_target(name, np.zeros((0, 4)))  # without the laser: the stand
        target = sup.capture_target(name, trunks)
        if not np.array_equal(target, guess):
            out.setdefault(name, []).append(target - truth)
    return {k: np.array(v) for k, v in out.items()}


def test_laser_target_of_a_plumb_tree_is_unbiased(mission) -> None:
    """aspen1 stands plumb (no lean), so the laser's trunk centre at the scan height is the
    target at the grip height. Over the capture's 255 laser rows the mean target error is
    5.7 mm and the median 4.9 mm (range noise 1 cm, circle fits on the visible half of a
    26 cm trunk): asserted at 1.5 cm for the mean (2.5x the achieved; a partial arc of a
    noisy scan biases a fit by millimetres, not centimetres) and 1.5 cm for the median
    error. A 5 cm bias in the target moves both to 5 cm."""
    errs = _laser_targets(mission)
    assert mission.supervisor.stand.by_name("aspen1").lean == 0.0
    e = errs["aspen1"][:, :2]
    assert len(e) > 100  # the laser guided most of the capture
    assert np.linalg.norm(e.mean(axis=0)) < 0.015, e.mean(axis=0)
    assert np.median(np.linalg.norm(e, axis=1)) < 0.015
    assert np.all(errs["aspen1"][:, 2] == 0.0)  # the height is the grip height, exactly


def test_laser_target_of_a_leaning_tree_is_its_axis_at_scan_height(mission) -> None:
    """aspen2 leans 0.04 rad: the laser measures its centre at the scan height, above the
    grip height, and the target keeps that centre (the supervisor does not follow the lean
    down to the grip height). So target - truth is the axis offset between the two heights,
    lean x height difference (up to 3.4 cm here, falling as the head descends), plus the
    laser's error. With the offset taken out, mean and median error are asserted below
    1.5 cm as for the plumb tree (achieved: 3.8 mm and 4.6 mm)."""
    run = mission
    rec, sup = run.result.recorder, run.supervisor
    tree = sup.stand.by_name("aspen2")
    assert tree.lean > 0.0
    errs = _laser_targets(run)["aspen2"][:, :2]
    # the scan heights of the rows behind those errors: the recorded trunk z of aspen2
    phase = rec["ctrl.phase"]
    cap = [i for i, p in enumerate(sup.phases) if p.get("tree") == "aspen2"][0]
    z_grip = tree.ground_z + float(sup.control["grip_height"])
    offsets = []
    for k in np.flatnonzero(phase == cap):
        tr = np.array([[rec[f"laser.trunk{j}_{a}"][k] for a in "xyzr"] for j in range(3)])
        tr = tr[tr[:, 3] > 0]
        if len(tr):
            d = np.linalg.norm(tr[:, :2] - tree.point_at_height(z_grip)[:2], axis=1)
            if d.min() < 1.0:
                z_scan = tr[int(np.argmin(d)), 2]
                offsets.append(tree.point_at_height(z_scan)[:2] - tree.point_at_height(z_grip)[:2])
    offsets = np.array(offsets)
    assert offsets.shape == errs.shape
    residual = errs - offsets
    assert np.linalg.norm(residual.mean(axis=0)) < 0.015, residual.mean(axis=0)
    assert np.median(np.linalg.norm(residual, axis=1)) < 0.015


# ---- rate limiting ---------------------------------------------------------------------

LIMIT_SCALE = 0.25  # the machine's joint-rate limits scaled by this: the limiter engages


@pytest.fixture(scope="module")
def limited(tmp_path_factory):
    """The mission with every joint-rate limit at a quarter of harvester.toml's: the
    planner's peak rates over the new limits are 0.75 (slew), 0.94 (main) and 1.37 (jib,
    unlimited), so the limiter must scale the jib's and the others with it."""
    folder = tmp_path_factory.mktemp("limited")
    text = model_file("harvester.toml").read_text()
    a = text.index("joint_rate_limits = [")
    b = text.index("]", a)
    block, n = re.subn(r"^(\s+)([0-9.]+)", lambda m: f"{m[1]}{float(m[2]) * LIMIT_SCALE!r}",
                       text[a:b], flags=re.M)  # fmt: skip
    assert n == 5, "harvester.toml's joint_rate_limits are no longer one value a line"
    machine = folder / "harvester.toml"
    machine.write_text(text[:a] + block + text[b:])
    return _mission(folder / "run", **{"machine.kinematics": str(machine)})


def _peak_rates(rec, prefix: str) -> np.ndarray:
    q = np.array([rec[f"{prefix}{i}"] for i in range(1, 6)])
    return np.max(np.abs(np.diff(q, axis=1)) / np.diff(rec.time), axis=1)


def test_rate_limiter_engages_and_holds_the_planned_rates(limited, mission) -> None:
    """The desired joints (the planner's output: q_des + limited q_dot dt every 10 ms,
    recorded every 20 ms) move at most at the limit, to rounding (1e-9 relative); and the
    limiter is what holds them: the jib reaches its limit (within 0.1 %), which the default
    mission stays far from."""
    lim = limited.kin.joint_rate_limits
    np.testing.assert_allclose(lim, mission.kin.joint_rate_limits * LIMIT_SCALE, rtol=1e-12)
    peak = _peak_rates(limited.result.recorder, "ctrl.q_des")
    assert np.all(peak <= lim * (1 + 1e-9)), peak / lim
    assert np.max(peak / lim) > 0.999, peak / lim
    free = _peak_rates(mission.result.recorder, "ctrl.q_des")
    assert np.max(free / lim) > 1.2  # at the default limits the planner wants more
    # the mission still ends: every phase done, only slower
    assert limited.supervisor.finished


def test_rate_limited_mission_keeps_measured_rates_at_or_under_the_limits(limited) -> None:
    """The measured joints (the boom, recorded every 20 ms) at or under their limits, and
    the run completed without violations (the mission's own check). The controller clamps
    each valve command at the no-load speed of the joint's rate limit (the smallest dc/dq
    within the travel over a period and the actuator's lag): without it the PID's integral,
    holding the spool lag it learnt while the planner accelerated, drove the jib 2.5 % past
    its limit once the planner's rate levelled off. The jib still runs at its limit
    (0.9993 of it achieved; asserted above 0.99), so the bound is met by the clamp, not by
    a slow run."""
    lim = limited.kin.joint_rate_limits
    peak = _peak_rates(limited.result.recorder, "boom.q")
    assert limited.result.status == "completed", limited.result.status
    assert np.all(peak <= lim), peak / lim
    assert np.max(peak / lim) > 0.99, peak / lim
