"""Inverse position kinematics and the reachability test of the boom."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.kinematics import BoomKinematics
from cosim.kinematics.ik import bounded_least_squares


@pytest.fixture(scope="module")
def boom() -> BoomKinematics:
    return BoomKinematics.from_toml("harvester.toml")


def test_inverse_position_reaches_forward_targets(boom):
    lo, hi = boom.joint_limits.T
    rng = np.random.default_rng(21)
    for _ in range(20):
        q_true = lo + rng.random(5) * (hi - lo)
        target = boom.forward(q_true)[:3, 3]
        q = boom.inverse_position(target)
        assert np.linalg.norm(boom.forward(q)[:3, 3] - target) < 1e-6
        assert np.all(q >= lo) and np.all(q <= hi)
        c = boom.to_cylinders(q)
        assert np.all(c >= boom.cylinder_limits[:, 0]) and np.all(c <= boom.cylinder_limits[:, 1])


def test_locked_pitch_is_kept(boom):
    q0 = boom.joint_limits.mean(axis=1)
    q0[0] = 0.1
    target = np.array([6.0, 3.0, 0.5])
    reach = boom.reachability(target, q0, locked=(0,))
    assert reach and reach.q[0] == 0.1 and reach.blocking == ()
    assert np.linalg.norm(boom.forward(reach.q)[:3, 3] - target) < 1e-6


@pytest.mark.parametrize(
    ("target", "blocking"),
    [
        ([14.0, 0.0, 2.0], ["d5 (extension) at its upper limit 1.8 m"]),  # beyond full reach
        ([-5.2, 3.0, 1.0], ["theta2 (slew) at its upper limit"]),  # at 150 deg: slew +-110 deg
        ([0.5, 0.0, 1.0], ["theta3 (main) at its lower limit", "theta4 (jib) at its lower"]),
    ],
)
def test_unreachable_targets_name_the_blocking_limit(boom, target, blocking):
    reach = boom.reachability(np.array(target), locked=(0,))
    assert not reach and reach.error > 0.05
    text = "; ".join(reach.blocking)
    for expected in blocking:
        assert expected in text
    # exactly the free joints held at a limit, those that the target pulls beyond it: a
    # step of 1e-6 back into the range moves the point away at first order (> 1e-3 m per
    # rad or m; a joint the distance is stationary in is not named)
    lo, hi = boom.joint_limits.T
    pushing = []
    for i in range(1, 5):
        inwards = 1.0 if reach.q[i] <= lo[i] + 1e-9 else -1.0 if reach.q[i] >= hi[i] - 1e-9 \
            else 0.0
        step = np.zeros(5)
        step[i] = 1e-6 * inwards
        away = np.linalg.norm(boom.forward(reach.q + step)[:3, 3] - target) - reach.error
        if inwards and away > 1e-3 * 1e-6:
            pushing.append(f"{('theta1', 'theta2', 'theta3', 'theta4', 'd5')[i]} ")
    assert sorted(b.split("(")[0] for b in reach.blocking) == sorted(pushing)
    # the reported configuration is the closest one: the limits stop every improvement
    assert np.linalg.norm(boom.forward(reach.q)[:3, 3] - target) == pytest.approx(reach.error)
    with pytest.raises(ValueError, match="out of reach"):
        boom.inverse_position(np.array(target), locked=(0,))


def test_full_reach_matches_geometry(boom):
    """Out of reach by 1 cm straight ahead of O3: the error is exactly that 1 cm."""
    tool = boom.tool[[0, 2], 3]  # hanging point in the jib's (normal, axial) plane
    jib = np.hypot(boom.dh[4, 1] + boom.joint_limits[4, 1] + tool[1], tool[0])
    reach_max = boom.dh[2, 2] + jib  # main boom in line with O4 -> hanging point
    O3 = boom.frames(np.zeros(5))[2][:3, 3]
    target = O3 + np.array([reach_max + 0.01, 0.0, 0.0])  # ahead, at the height of O3
    reach = boom.reachability(target, locked=(0,))
    assert not reach and reach.error == pytest.approx(0.01, abs=1e-7)
    assert boom.reachability(target - np.array([0.02, 0.0, 0.0]), locked=(0,))


@pytest.mark.parametrize("target", [[1.0, 2.0], [np.nan, 0.0, 0.0], [np.inf, 0.0, 0.0]])
def test_bad_target(boom, target):
    with pytest.raises(ValueError, match="target"):
        boom.reachability(np.array(target))


def test_bounded_least_squares_against_closed_forms():
    """A linear problem's box-constrained minimum is known in closed form; Rosenbrock's
    valley with its minimum cut off by a bound ends on the bound at the valley's foot."""
    rng = np.random.default_rng(5)
    c = rng.normal(size=4) * 3.0
    lo, hi = -np.ones(4), np.ones(4)
    x, r = bounded_least_squares(lambda x: 2.0 * (x - c), lambda x: 2.0 * np.eye(4),
                                 np.zeros(4), lo, hi)
    assert np.allclose(x, np.clip(c, lo, hi), atol=1e-12)
    assert np.linalg.norm(r) == pytest.approx(2.0 * np.linalg.norm(np.clip(c, lo, hi) - c))

    def rosen(x):
        return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])

    def rosen_jac(x):
        return np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])

    # unbounded minimum (1, 1); with x1 <= 0.25 it lies on the bound, where the cost
    # 100 (0.25 - x0^2)^2 + (1 - x0)^2 is stationary: 400 x0^3 - 98 x0 - 2 = 0
    x0_bound = max(z.real for z in np.roots([400.0, 0.0, -98.0, -2.0]) if abs(z.imag) < 1e-12)
    x, _ = bounded_least_squares(rosen, rosen_jac, np.array([-1.2, 0.0]),
                                 np.array([-2.0, -2.0]), np.array([2.0, 0.25]))
    assert x[1] == 0.25 and x[0] == pytest.approx(x0_bound, abs=1e-8)
    assert (rosen_jac(x).T @ rosen(x))[1] < 0.0  # the bound holds x1 against a falling cost
    x, r = bounded_least_squares(rosen, rosen_jac, np.array([-1.2, 1.0]),
                                 np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    assert np.allclose(x, [1.0, 1.0], atol=1e-10) and np.linalg.norm(r) < 1e-12
