"""The mission's laser targets and its joint-rate limiting (a 5 cm bias in the
laser target was once caught only by chance, and the mission never engages the rate limiter:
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


def _laser_targets(run, at_ground: bool = False) -> dict[str, np.ndarray]:
    """Per captured tree, (estimate - truth) in x, y (m) of the laser's trunk nearest the
    designated one (within 1 m; the recorded trunk slots x, y, z, r) in every recorded row of
    its capture phase; truth: the stand's tree axis at the estimate's scan height z (with
    ``at_ground``, at the ground: what a laser that ignores the lean would take)."""
    rec, sup = run.result.recorder, run.supervisor
    phase = rec["ctrl.phase"]
    out: dict[str, list[np.ndarray]] = {}
    for k in range(rec.time.size):
        ph = int(phase[k])
        if ph >= len(sup.phases) or sup.phases[ph]["kind"] != "capture":
            continue
        name = sup.phases[ph]["tree"]
        tree = sup.stand.by_name(name)
        trunks = np.array([[rec[f"laser.trunk{j}_{a}"][k] for a in "xyzr"] for j in range(3)])
        trunks = trunks[trunks[:, 3] > 0]  # detected trunks (radius > 0)
        if not len(trunks):
            continue
        d = np.linalg.norm(trunks[:, :2] - tree.point_at_height(trunks[0, 2])[:2], axis=1)
        j = int(np.argmin(d))
        if d[j] < 1.0:
            z = 0.0 if at_ground else trunks[j, 2]
            out.setdefault(name, []).append(trunks[j, :2] - tree.point_at_height(z)[:2])
    return {k: np.array(v) for k, v in out.items()}


def test_laser_target_of_a_plumb_tree_is_unbiased(mission) -> None:
    """aspen1 stands plumb (no lean): the laser's trunk centre is its axis at any height.
    Over the capture's laser rows the mean error is asserted at 1.5 cm and the median at
    1.5 cm (range noise 12 mm, circle fits along the beams on the visible half of a 26 cm
    trunk: a partial arc of a noisy scan biases a fit by millimetres, not centimetres).
    A 5 cm bias in the estimate moves both to 5 cm."""
    errs = _laser_targets(mission)
    assert mission.supervisor.stand.by_name("aspen1").lean == 0.0
    e = errs["aspen1"]
    assert len(e) > 100  # the laser saw the trunk through most of the capture
    assert np.linalg.norm(e.mean(axis=0)) < 0.015, e.mean(axis=0)
    assert np.median(np.linalg.norm(e, axis=1)) < 0.015


def test_laser_target_of_a_leaning_tree_is_its_axis_at_scan_height(mission) -> None:
    """aspen2 leans 0.04 rad: the laser measures its centre at the scan height, where the
    axis is up to 3.4 cm from its place at the grip height. Against the axis at the scan
    height the mean error is below 1.5 cm (0.9 cm) and the median of the scans' errors
    below 2 cm (1.6 cm: the single scans from up to 5 m on the approach); against the axis
    at the ground the mean is above 3 cm (4.8 cm), so a laser that ignores the lean fails."""
    tree = mission.supervisor.stand.by_name("aspen2")
    assert tree.lean > 0.0
    residual = _laser_targets(mission)["aspen2"]
    assert len(residual) > 50
    assert np.linalg.norm(residual.mean(axis=0)) < 0.015, residual.mean(axis=0)
    assert np.median(np.linalg.norm(residual, axis=1)) < 0.02
    ground = _laser_targets(mission, at_ground=True)["aspen2"]
    assert np.linalg.norm(ground.mean(axis=0)) > 0.03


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
