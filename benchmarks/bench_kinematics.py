"""Benchmark of the boom kinematics: cost of one outer-loop control period (paper steps 3-8).

Prints microseconds per call of forward, Jacobian, joint rates and cylinder transforms, the
cost of one control period (forward + Jacobian + pseudo-inverse rates + limiting), and ratios:
against a plain per-row D-H product and against the control period's real-time budget.

    python benchmarks/bench_kinematics.py [--period 0.02]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from cosim.kinematics import BoomKinematics
from cosim.kinematics.dh import dh_transform


def per_call_us(fn: Callable[[], object], min_time: float = 0.3) -> float:
    """Best-of-5 mean wall time of ``fn`` in microseconds."""
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        if time.perf_counter() - t0 > min_time / 5:
            break
        n *= 2
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def plain_forward(boom: BoomKinematics, q: np.ndarray) -> np.ndarray:
    """Reference: one dh_transform per row, no precomputed constants, no input checks."""
    T = boom.base.copy()
    for (theta0, d0, a, alpha), kind, qi in zip(boom.dh, boom.joint_types, q, strict=True):
        T = T @ dh_transform(theta0 + qi * (kind == "R"), d0 + qi * (kind == "P"), a, alpha)
    return T @ boom.tool


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--period", type=float, default=0.02, help="control period dt (s)")
    args = parser.parse_args()

    boom = BoomKinematics.from_toml("harvester.toml")
    q = boom.joint_limits.mean(axis=1)
    target = boom.forward(q)[:3, 3] + np.array([0.8, -0.5, -0.3])
    vel = 0.5  # m/s, head speed (paper step 6)

    def control_period() -> np.ndarray:
        p = boom.forward(q)[:3, 3]  # step 3
        e = target - p  # step 5
        v = vel * e / np.linalg.norm(e)  # step 6
        return boom.joint_step(q, v, args.period, locked=(0,))[0]  # steps 6-8

    c = boom.to_cylinders(q)
    v6, v3 = np.array([0.3, -0.2, 0.1, 0.0, 0.0, 0.05]), np.array([0.3, -0.2, 0.1])
    rows = [
        ("forward", lambda: boom.forward(q)),
        ("forward, plain per-row D-H product", lambda: plain_forward(boom, q)),
        ("jacobian (6x5)", lambda: boom.jacobian(q)),
        ("rates, pseudo-inverse 6x5 (eq. 15)", lambda: boom.rates(q, v6)),
        ("rates, position-only 3x5", lambda: boom.rates(q, v3)),
        ("rates, damped least squares 3x5", lambda: boom.rates(q, v3, damping=0.05)),
        ("limit_rates", lambda: boom.limit_rates(np.array([0.1, 0.9, 0.2, 0.3, 0.1]))),
        ("to_cylinders", lambda: boom.to_cylinders(q)),
        ("to_joints", lambda: boom.to_joints(c)),
        ("cylinder_jacobian", lambda: boom.cylinder_jacobian(q)),
        ("points_world (15 points)", lambda: boom.points_world(q)),
        ("control period (forward+jacobian+rates+limit)", control_period),
    ]
    results = {}
    print(f"{'operation':48s} {'us/call':>9s} {'calls/s':>10s}")
    for name, fn in rows:
        us = per_call_us(fn)
        results[name] = us
        print(f"{name:48s} {us:9.2f} {1e6 / us:10.0f}")
    batch = np.tile(q, (10_000, 1))
    us = per_call_us(lambda: boom.to_cylinders(batch)) / len(batch)
    print(f"{'to_cylinders, batch of 10000 (per config)':48s} {us:9.3f} {1e6 / us:10.0f}")
    ratio = results["forward, plain per-row D-H product"] / results["forward"]
    print(f"\nratio plain / lean forward: {ratio:.2f}")
    period_us = results["control period (forward+jacobian+rates+limit)"]
    print(f"control period uses {period_us / (args.period * 1e6):.2e} of its {args.period} s "
          f"budget ({args.period * 1e6 / period_us:.0f}x faster than real time)")


if __name__ == "__main__":
    main()
