"""Property-based tests (hypothesis) where the inputs are a space, not a point:
the kinematics over the whole joint ranges, unit conversions, the rate limiter.

Tolerances: the round trips are exact inverses in closed form (cosine law, four-bar), so
what is left is floating-point rounding through a few trigonometric functions: 1e-9 rad /
1e-9 m (about 1e6 ulp of the values, O(1)). The Jacobian is checked against central
differences of ``forward`` with step 1e-6: truncation error |f'''| h^2 / 6 ~ 1e-12 times the
boom's reach (~10 m) plus rounding 1e-16 x 10 m / 1e-6 = 1e-9: 1e-7 allowed.
"""

from __future__ import annotations

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cosim.kinematics import BoomKinematics  # noqa: E402
from cosim.master.units import UNITS, conversion_factor  # noqa: E402

KIN = BoomKinematics.from_toml("harvester.toml")
LIMITS = KIN.joint_limits
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None)


def joint_vectors():
    """Joint vectors drawn uniformly over each joint's range (limits included)."""
    return st.tuples(*(st.floats(float(lo), float(hi), allow_nan=False)
                       for lo, hi in LIMITS)).map(np.array)  # fmt: skip


@SETTINGS
@given(joint_vectors())
def test_joints_cylinders_round_trip_over_the_ranges(q) -> None:
    c = KIN.to_cylinders(q)
    lo, hi = KIN.cylinder_limits[:, 0], KIN.cylinder_limits[:, 1]
    assert np.all(c >= lo - 1e-9) and np.all(c <= hi + 1e-9), (q, c)
    np.testing.assert_allclose(KIN.to_joints(c), q, rtol=0, atol=1e-9)


@SETTINGS
@given(joint_vectors())
def test_cylinder_jacobian_is_the_derivative_of_to_cylinders(q) -> None:
    """dc/dq against central differences (step 1e-6 inside the range; second-order
    truncation on lengths of ~1 m: 1e-9 allowed after the 1e-12 truncation and 1e-10
    rounding over 2e-6)."""
    h = 1e-6
    qc = np.clip(q, LIMITS[:, 0] + h, LIMITS[:, 1] - h)
    jd = np.diag(KIN.cylinder_jacobian(qc))
    for i in range(5):
        e = np.zeros(5)
        e[i] = h
        fd = (KIN.to_cylinders(qc + e)[i] - KIN.to_cylinders(qc - e)[i]) / (2 * h)
        assert jd[i] == pytest.approx(fd, abs=1e-7), (i, qc)


@SETTINGS
@given(joint_vectors())
def test_jacobian_is_the_derivative_of_forward(q) -> None:
    h = 1e-6
    qc = np.clip(q, LIMITS[:, 0] + h, LIMITS[:, 1] - h)
    J = KIN.jacobian(qc)
    for i in range(5):
        e = np.zeros(5)
        e[i] = h
        fd = (KIN.forward(qc + e)[:3, 3] - KIN.forward(qc - e)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(J[:3, i], fd, rtol=0, atol=1e-7)


@SETTINGS
@given(joint_vectors())
def test_hanging_point_pose_is_a_rigid_transform(q) -> None:
    T = KIN.forward(q)
    R = T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])


@SETTINGS
@given(st.lists(st.floats(-10.0, 10.0, allow_nan=False), min_size=5, max_size=5))
def test_rate_limiter_keeps_direction_and_binds_exactly_one_limit(rates) -> None:
    qd = np.array(rates)
    lim = KIN.joint_rate_limits
    out, factor = KIN.limit_rates(qd)
    assert 0.0 < factor <= 1.0
    np.testing.assert_allclose(out, qd * factor, rtol=1e-15)
    assert np.all(np.abs(out) <= lim * (1 + 1e-12))
    ratio = np.max(np.abs(qd) / lim)
    if ratio > 1.0:  # the limiter engaged: the fastest joint sits at its limit
        assert np.max(np.abs(out) / lim) == pytest.approx(1.0, rel=1e-12)
    else:
        assert factor == 1.0


UNIT_PAIRS = [(a, b) for a in UNITS for b in UNITS if a and b and UNITS[a][0] == UNITS[b][0]]


@SETTINGS
@given(st.sampled_from(UNIT_PAIRS), st.sampled_from(UNIT_PAIRS))
def test_unit_conversions_compose_and_invert(p, q) -> None:
    a, b = p
    f_ab, f_ba = conversion_factor(a, b, "t"), conversion_factor(b, a, "t")
    assert f_ab * f_ba == pytest.approx(1.0, rel=1e-14)
    c = q[1]
    if UNITS[c][0] == UNITS[a][0]:  # a -> b -> c equals a -> c
        assert f_ab * conversion_factor(b, c, "t") == pytest.approx(
            conversion_factor(a, c, "t"), rel=1e-14)


@SETTINGS
@given(joint_vectors(), st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_resolved_rates_realise_the_tip_velocity_with_least_norm(q, v) -> None:
    """Paper eq. 15 with the pitch held: the pseudo-inverse rates give the tip velocity
    exactly (to 1e-9 m/s, rounding through the normal equations of a Jacobian whose
    smallest singular value is kept above 0.05 m) with the least norm (nothing in the null
    space of the 3x4 Jacobian of the free joints, 1e-9), the held joint at 0; damped least
    squares (lambda = 0.01 m, the planner's) is never longer and misses v by at most
    lambda^2 / sigma_min^2 of it."""
    v = np.array(v)
    J = KIN.jacobian(q)[:3, 1:]
    sv = np.linalg.svd(J, compute_uv=False)
    hypothesis.assume(sv[-1] > 0.05)
    qd = KIN.rates(q, v, locked=(0,))
    assert qd[0] == 0.0
    np.testing.assert_allclose(J @ qd[1:], v, rtol=0, atol=1e-9)
    null = np.linalg.svd(J)[2][-1]  # the free joints' motion that does not move the tip
    assert abs(null @ qd[1:]) <= 1e-9 * max(1.0, float(np.linalg.norm(qd)))
    damped = KIN.rates(q, v, damping=0.01, locked=(0,))
    assert np.linalg.norm(damped) <= np.linalg.norm(qd) * (1 + 1e-12) + 1e-15
    miss = np.linalg.norm(J @ damped[1:] - v)
    assert miss <= (0.01 / sv[-1]) ** 2 * np.linalg.norm(v) * (1 + 1e-9) + 1e-15
