"""Forward kinematics, Jacobian, joint rates and rate limiting of the boom (cosim.kinematics)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.kinematics import BoomKinematics


@pytest.fixture(scope="module")
def boom() -> BoomKinematics:
    return BoomKinematics.from_toml("harvester.toml")


def random_q(boom: BoomKinematics, n: int, seed: int) -> np.ndarray:
    lo, hi = boom.joint_limits.T
    return lo + np.random.default_rng(seed).random((n, 5)) * (hi - lo)


def dh_product(dh: np.ndarray, types: str, q: np.ndarray) -> np.ndarray:
    """T1 ... T5 from elementary rotations and translations, written out independently."""

    def rz(t):
        return np.array(
            [
                [np.cos(t), -np.sin(t), 0, 0],
                [np.sin(t), np.cos(t), 0, 0],
                [0, 0, 1, 0],
                [0, 0, 0, 1],
            ]
        )

    def rx(t):
        return np.array(
            [
                [1, 0, 0, 0],
                [0, np.cos(t), -np.sin(t), 0],
                [0, np.sin(t), np.cos(t), 0],
                [0, 0, 0, 1],
            ]
        )

    def trans(x, z):
        T = np.eye(4)
        T[0, 3], T[2, 3] = x, z
        return T

    T = np.eye(4)
    for (theta0, d0, a, alpha), kind, qi in zip(dh, types, q, strict=True):
        theta = theta0 + qi if kind == "R" else theta0
        d = d0 + qi if kind == "P" else d0
        T = T @ rz(theta) @ trans(0, d) @ trans(a, 0) @ rx(alpha)
    return T


def test_model_tables(boom):
    assert boom.dh.shape == (5, 4) and boom.joint_types == "RRRRP"
    assert boom.joint_limits.shape == (5, 2) and boom.cylinder_limits.shape == (5, 2)
    assert boom.joint_rate_limits.shape == (5,) and np.all(boom.joint_rate_limits > 0)
    for T in (boom.base, boom.tool):
        assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3)) and np.allclose(T[3], [0, 0, 0, 1])


def test_forward_equals_independent_dh_product(boom):
    for q in random_q(boom, 200, 1):
        expected = boom.base @ dh_product(boom.dh, "RRRRP", q) @ boom.tool
        assert np.allclose(boom.forward(q), expected, atol=1e-12)
        F = boom.frames(q)
        assert np.allclose(F[0], boom.base) and np.allclose(F[6], boom.forward(q))
        assert np.allclose(F[5], boom.base @ dh_product(boom.dh, "RRRRP", q), atol=1e-12)


def test_forward_stretched_boom_reaches_along_x(boom):
    """Pitch, slew, main and jib at 0: the boom lies straight along chassis x."""
    for d5 in (0.0, 0.9, 1.8):
        p = boom.forward(np.array([0.0, 0.0, 0.0, 0.0, d5]))[:3, 3]
        reach = boom.dh[1, 2] + boom.dh[2, 2] + boom.dh[4, 1] + d5 + boom.tool[2, 3]
        height = boom.base[2, 3] + boom.dh[1, 1] + boom.tool[0, 3]
        assert p == pytest.approx([reach, 0.0, height], abs=1e-12)
    assert 9.5 < boom.forward(np.array([0, 0, 0, 0, 1.8]))[0, 3] < 11.0  # medium crane reach


def test_jacobian_equals_central_differences(boom):
    lo, hi = boom.joint_limits.T
    h = 1e-6
    for q in random_q(boom, 500, 2):
        J = boom.jacobian(q)
        R = boom.forward(q)[:3, :3]
        for i in range(5):
            qp, qm = q.copy(), q.copy()
            qp[i] = min(q[i] + h, hi[i])
            qm[i] = max(q[i] - h, lo[i])
            Tp, Tm = boom.forward(qp), boom.forward(qm)
            step = qp[i] - qm[i]
            assert np.allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / step, atol=1e-6)
            W = (Tp[:3, :3] - Tm[:3, :3]) / step @ R.T  # skew(omega)
            assert np.allclose(J[3:, i], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-6)


def test_pseudo_inverse_rates_are_least_squares(boom):
    rng = np.random.default_rng(3)
    for q in random_q(boom, 100, 4):
        J = boom.jacobian(q)
        v = rng.normal(size=6)
        q_dot = boom.rates(q, v)
        ref = np.linalg.lstsq(J, v, rcond=None)[0]
        assert np.allclose(q_dot, ref, atol=1e-9)
        assert np.allclose(J.T @ (J @ q_dot - v), 0.0, atol=1e-9)  # normal equations
        v3 = rng.normal(size=3)
        q_dot3 = boom.rates(q, v3)
        assert np.allclose(J[:3] @ q_dot3, v3, atol=1e-9)  # 3x5: velocity met exactly
        assert np.allclose(q_dot3, np.linalg.lstsq(J[:3], v3, rcond=None)[0], atol=1e-9)


def test_damped_rates(boom):
    rng = np.random.default_rng(5)
    lam = 0.05
    for q in random_q(boom, 50, 6):
        J = boom.jacobian(q)[:3]
        v = rng.normal(size=3)
        q_dot = boom.rates(q, v, damping=lam)
        # minimiser of |J q_dot - v|^2 + lam^2 |q_dot|^2 and its bound |q_dot| <= |v| / (2 lam)
        assert np.allclose((J.T @ J + lam**2 * np.eye(5)) @ q_dot, J.T @ v, atol=1e-9)
        assert np.linalg.norm(q_dot) <= np.linalg.norm(v) / (2 * lam) + 1e-12
        assert np.allclose(boom.rates(q, v, damping=1e-9), boom.rates(q, v), atol=1e-6)


def test_locked_joints_stay_still(boom):
    rng = np.random.default_rng(7)
    for q in random_q(boom, 30, 8):
        v = rng.normal(size=3)
        q_dot = boom.rates(q, v, locked=(0,))
        assert q_dot[0] == 0.0
        J = boom.jacobian(q)[:3, 1:]
        assert np.allclose(q_dot[1:], np.linalg.lstsq(J, v, rcond=None)[0], atol=1e-9)


def test_rate_limiting_keeps_direction_and_limits(boom):
    rng = np.random.default_rng(9)
    limits = boom.joint_rate_limits
    for _ in range(200):
        q_dot = rng.normal(size=5) * limits * rng.uniform(0.1, 5.0)
        scaled, factor = boom.limit_rates(q_dot)
        assert np.all(np.abs(scaled) <= limits * (1 + 1e-12))
        assert np.allclose(scaled, factor * q_dot) and 0 < factor <= 1
        if np.any(np.abs(q_dot) > limits):
            assert np.max(np.abs(scaled) / limits) == pytest.approx(1.0)  # one joint at limit
        else:
            assert factor == 1.0


def test_joint_step_moves_along_commanded_direction(boom):
    q = boom.joint_limits.mean(axis=1)
    v = np.array([2.0, -1.0, 0.5])  # fast: must be limited
    dt = 0.02
    q_next, q_dot, factor = boom.joint_step(q, v, dt, locked=(0,))
    assert factor < 1.0 and np.all(np.abs(q_dot) <= boom.joint_rate_limits * (1 + 1e-12))
    assert np.allclose(q_next, q + q_dot * dt)
    assert np.allclose(boom.jacobian(q)[:3] @ q_dot, factor * v, atol=1e-9)


@pytest.mark.parametrize(
    ("q", "match"),
    [
        ([0, 0, 0, 0], r"shape \(5,\)"),
        ([0, 0, 0, 0, np.nan], r"d5 \(extension\) = nan m .*\[0.0, 1.8\]"),
        ([0, 0, 0, -3.0, 0], r"theta4 \(jib\) = -3.0 rad .*\[-2.6, 0.1\]"),
        ([0.5, 0, 0, 0, 0], r"theta1 \(pitch\)"),
    ],
)
def test_bad_joint_input(boom, q, match):
    with pytest.raises(ValueError, match=match):
        boom.forward(np.array(q, dtype=float))
    with pytest.raises(ValueError, match=match):
        boom.jacobian(np.array(q, dtype=float))


def test_a_batch_names_its_first_joint_out_of_range(boom):
    q = np.tile(boom.joint_limits.mean(axis=1), (4, 1))
    q[2, 3] = -3.0
    with pytest.raises(ValueError, match=r"theta4 \(jib\) = -3.0 rad .*\[-2.6, 0.1\]"):
        boom.forward(q)


def test_bad_rate_input(boom):
    q = boom.joint_limits.mean(axis=1)
    with pytest.raises(ValueError, match="twist"):
        boom.rates(q, np.zeros(4))
    with pytest.raises(ValueError, match="damping"):
        boom.rates(q, np.zeros(3), damping=-1.0)
    with pytest.raises(ValueError, match="locked"):
        boom.rates(q, np.zeros(3), locked=(7,))
    with pytest.raises(ValueError, match="q_dot"):
        boom.limit_rates(np.array([1.0, np.inf, 0, 0, 0]))
    with pytest.raises(ValueError, match="dt"):
        boom.joint_step(q, np.zeros(3), 0.0)
