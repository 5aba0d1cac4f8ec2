"""The outer loop without a plant (fast): the capture planner's straight approach (paper
steps 5-9), the path follower, and the paths' speed profiles, against geometry.

From the mission's initial joints (models/mission.toml) at the mission's vel = acc = 0.5,
tol 0.02 m, dt 10 ms; the pitch joint held.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cosim.control.paths import ArcPath, StraightPath  # noqa: E402
from cosim.control.planner import (  # noqa: E402
    CapturePlanner,
    LimitError,
    PathFollower,
    RateResolver,
)
from cosim.kinematics import BoomKinematics  # noqa: E402

KIN = BoomKinematics.from_toml("harvester.toml")
Q0 = np.array([0.0, 0.0, 0.55, -1.55, 0.1])
P0 = KIN.forward(Q0)[:3, 3]
VEL = ACC = 0.5
TOL, DT = 0.02, 0.01


def _approach(kin: BoomKinematics, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Desired joints and tip positions of every period until the planner arrives."""
    pl = CapturePlanner(RateResolver(kin, held=(0,)), vel=VEL, acc=ACC, tol=TOL, dt=DT)
    pl.begin(Q0)
    qs = [Q0]
    for _ in range(5000):
        q, qdot, arrived = pl.step(target)
        if arrived:
            break
        qs.append(q)
    assert arrived, "the planner did not arrive within 50 s"
    np.testing.assert_array_equal(qdot, np.zeros(5))  # arrived: at rest
    # a new target 1 m on: from rest again, the first period at acc
    pl.step(target + np.array([1.0, 0.0, 0.0]))
    assert pl.speed == pytest.approx(ACC * DT)
    qs = np.array(qs)
    return qs, np.array([kin.forward(q)[:3, 3] for q in qs])


TARGETS = ([1.0, 1.5, -0.5], [-1.0, 0.5, 0.3], [2.0, -1.0, -1.0])  # m from the initial tip


@pytest.mark.parametrize("offset", TARGETS, ids=["out-left-down", "in-left-up", "out-right-down"])
def test_capture_approach_is_straight_at_the_set_speed_and_ends_within_tol(offset) -> None:
    """The tip goes along the straight line to the target (step 6: velocity along the error
    vector): off the line by 0.18-0.34 mm achieved over 1.2-2.4 m, asserted below 1 mm
    (the joints follow the Jacobian to first order per period; each period re-aims at the
    target). Its speed stays at or under vel (the first-order step overshoots by 1e-4
    relative at most: 1e-3 allowed) and ramps from rest at acc (within 2 %: the first-order
    step; 1.7 % achieved); it ends within tol; the held pitch joint does not move."""
    target = P0 + np.array(offset)
    qs, tips = _approach(KIN, target)
    line = (target - P0) / np.linalg.norm(target - P0)
    assert np.linalg.norm(np.cross(tips - P0, line), axis=1).max() < 1e-3
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) / DT
    assert speed.max() <= VEL * (1 + 1e-3) and speed.max() > 0.99 * VEL
    assert np.abs(np.diff(speed, prepend=0.0)).max() / DT <= ACC * 1.02  # from rest
    # and it brakes: at every period the tip can still stop at acc within the distance left
    left = np.linalg.norm(target - tips[:-1], axis=1)
    assert np.all(speed <= np.sqrt(2 * ACC * left) * (1 + 1e-3))
    assert np.linalg.norm(tips[-1] - target) < TOL
    np.testing.assert_array_equal(qs[:, 0], Q0[0])
    rates = np.abs(np.diff(qs, axis=0)) / DT
    assert np.all(rates <= KIN.joint_rate_limits * (1 + 1e-12))


def test_rate_limited_approach_keeps_every_joint_at_or_under_its_limit() -> None:
    """With the joint-rate limits at a tenth, the limiter (step 7) scales the rates by one
    factor: every joint at or under its limit, the fastest at it (within 1e-9), and the tip
    slower than vel, still on the straight line (1 mm) and arriving."""
    slow = copy.copy(KIN)
    early = RateResolver(slow, held=(0,))  # made and used before the limits change
    np.testing.assert_array_equal(early.kernel_args[2][2], KIN.joint_rate_limits)
    slow.joint_rate_limits = KIN.joint_rate_limits * 0.1  # (the compiled steps' too)
    np.testing.assert_array_equal(early.kernel_args[2][2], slow.joint_rate_limits)
    with pytest.raises(ValueError, match="read-only"):  # changed in place: refused
        slow.joint_rate_limits[0] = 1.0
    target = P0 + np.array(TARGETS[0])
    qs, tips = _approach(slow, target)
    ratio = np.abs(np.diff(qs, axis=0)) / DT / slow.joint_rate_limits
    assert ratio.max() <= 1 + 1e-9 and ratio.max() > 1 - 1e-9
    assert np.linalg.norm(np.diff(tips, axis=0), axis=1).max() / DT < 0.9 * VEL
    line = (target - P0) / np.linalg.norm(target - P0)
    assert np.linalg.norm(np.cross(tips - P0, line), axis=1).max() < 1e-3
    assert np.linalg.norm(tips[-1] - target) < TOL


def test_target_out_of_reach_is_a_limit_error_naming_the_joint() -> None:
    pl = CapturePlanner(RateResolver(KIN, held=(0,)), vel=VEL, acc=ACC, tol=TOL, dt=DT)
    pl.begin(Q0)
    with pytest.raises(LimitError, match="joint .* would leave its range"):
        for _ in range(10000):
            pl.step(P0 + np.array([30.0, 0.0, 0.0]))


@pytest.mark.parametrize("path", [StraightPath(P0, P0 + np.array([1.0, 1.0, -0.5])),
                                  ArcPath(np.array([0.0, 0.0, P0[2]]), P0, 0.6, dz=-0.3)],
                         ids=["straight", "arc"])  # fmt: skip
def test_path_follower_stays_on_the_path(path) -> None:
    """The follower's tip (desired joints) against the path's point at the same time: at
    most one period's travel behind (vel dt = 5 mm; achieved 4.95-5.0 mm), and at the end
    within tol of the path's end (1.0-1.1 mm achieved)."""
    f = PathFollower(RateResolver(KIN, held=(0,)), vel=VEL, acc=ACC, tol=TOL, dt=DT)
    f.begin_path(Q0, path)
    err = []
    for _ in range(int(path.duration / DT) + 200):
        q, _, done = f.step_path()
        err.append(np.linalg.norm(KIN.forward(q)[:3, 3] - path.sample(f.t)[0]))
        if done:
            break
    assert done and f.t < path.duration + 0.5
    assert max(err) <= VEL * DT * 1.01
    assert np.linalg.norm(KIN.forward(q)[:3, 3] - path.point(path.length)) < TOL


def test_paths_end_where_geometry_says_and_a_point_path_stays_put() -> None:
    """A short arc (0.3 m: radius 0.5 m through 0.6 rad) and a long one end at the start
    turned by the angle about the vertical axis, raised by dz; a line of zero length is a
    point: there at every time, at rest, without a direction."""
    for radius, angle, dz in ((0.5, 0.6, 0.1), (4.0, -1.2, -0.5)):
        centre, start = np.array([1.0, -2.0, 0.0]), np.array([1.0 + radius, -2.0, 3.0])
        arc = ArcPath(centre, start, angle, dz=dz)
        end = centre + [radius * np.cos(angle), radius * np.sin(angle), 3.0 + dz]
        np.testing.assert_allclose(arc.point(arc.length), end, atol=1e-12)
        np.testing.assert_allclose(arc.sample(arc.duration)[0], end, atol=1e-12)
    point = StraightPath(P0, P0.copy())
    assert point.length == 0.0 and point.duration == 0.0
    for t in (0.0, 0.5, 3.0):
        p, v = point.sample(t)
        np.testing.assert_array_equal(p, P0)
        np.testing.assert_array_equal(v, np.zeros(3))
    np.testing.assert_array_equal(point.tangent(0.0), np.zeros(3))
    turn = ArcPath(np.zeros(3), P0, 0.0)  # an arc of no angle and no rise: a point too
    assert turn.length == 0.0
    np.testing.assert_allclose(turn.point(0.0), P0, atol=1e-12)
    np.testing.assert_array_equal(turn.tangent(0.0), np.zeros(3))
    small = ArcPath(np.array([1.0, -2.0, 0.0]), np.array([1.2, -2.0, 3.0]), 0.3)  # 6 cm
    assert np.linalg.norm(small.tangent(0.0)) == pytest.approx(1.0)
    np.testing.assert_allclose(small.tangent(0.0), [0.0, 1.0, 0.0], atol=1e-12)


PATH_SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None)


@st.composite
def paths(draw):
    vel, acc = draw(st.floats(0.05, 2.0)), draw(st.floats(0.05, 2.0))
    start = np.array([draw(st.floats(-5, 5)) for _ in range(3)])
    if draw(st.booleans()):
        return StraightPath(start, start + np.array([draw(st.floats(-5, 5)) for _ in range(3)]),
                            vel=vel, acc=acc)  # fmt: skip
    centre = np.array([draw(st.floats(-5, 5)), draw(st.floats(-5, 5)), 0.0])
    return ArcPath(centre, start, draw(st.floats(-3.0, 3.0)), dz=draw(st.floats(-2, 2)),
                   vel=vel, acc=acc)  # fmt: skip


@PATH_SETTINGS
@given(paths())
def test_trapezoidal_profile_over_the_space_of_paths(path) -> None:
    """Any path, speed and acceleration: the sampled velocity is the derivative of the
    sampled position (central differences, 1e-6 of vel after the O(h^2) truncation), speed
    at most vel, the speed's slope at most acc, the whole length covered in ``duration``
    and the speed's integral equal to the length (the trapezoid rule on 2000 intervals dt of a
    piecewise-linear speed is exact but in the <= 4 intervals with a corner, each off by at
    most acc dt^2 / 4: acc dt^2 allowed)."""
    L, T = path.length, path.duration
    hypothesis.assume(L > 1e-3)
    t = np.linspace(0.0, T, 2001)
    sp = np.array([path.arc_length(x)[1] for x in t])
    assert sp.max() <= path.vel * (1 + 1e-12)
    assert np.abs(np.diff(sp)).max() <= path.acc * (t[1] - t[0]) * (1 + 1e-9)
    assert path.arc_length(T)[0] == pytest.approx(L, rel=1e-12)
    assert np.trapezoid(sp, t) == pytest.approx(L, abs=path.acc * (t[1] - t[0]) ** 2)
    h = 1e-5 * T
    for x in t[1:-1:97]:
        p, v = path.sample(x)
        fd = (path.sample(x + h)[0] - path.sample(x - h)[0]) / (2 * h)
        np.testing.assert_allclose(v, fd, atol=1e-6 * path.vel + path.acc * h)
        if isinstance(path, ArcPath):  # on the cylinder of the start's radius
            assert np.linalg.norm((p - path.centre)[:2]) == pytest.approx(path.radius, abs=1e-9)
