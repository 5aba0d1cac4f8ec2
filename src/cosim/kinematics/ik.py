"""Inverse position kinematics of the boom and the reachability test.

The hanging point's position (3 equations) is solved for the free joints (5 unknowns,
redundant) by bounded nonlinear least squares (Levenberg-Marquardt on the joints not held
at a limit, steps projected on the joint box, exact position Jacobian), from a few seeds.
Bounds are the joint limits; the model check at load guarantees that every cylinder stays
within its stroke inside them, so a blocking joint limit is also where the cylinder's
usable stroke ends. An unreachable target is reported with the limits in the way, never
silently clipped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cosim.kinematics.names import (
    CYLINDER_NAMES,
    CYLINDER_UNITS,
    JOINT_NAMES,
    JOINT_SYMBOLS,
    JOINT_UNITS,
)


class Arm(Protocol):
    """What the solver needs of a boom (:class:`~cosim.kinematics.boom.BoomKinematics`):
    joint limits (5, 2; rad or m), the hanging point's pose and position Jacobian, the joint
    frames, the joint check and the cylinder lengths (m)."""

    joint_limits: np.ndarray

    def forward(self, q: np.ndarray) -> np.ndarray: ...
    def jacobian(self, q: np.ndarray) -> np.ndarray: ...
    def frames(self, q: np.ndarray) -> np.ndarray: ...
    def check_joints(self, q: np.ndarray) -> np.ndarray: ...
    def to_cylinders(self, q: np.ndarray) -> np.ndarray: ...

#: a joint closer than this to a limit counts as "at the limit" (rad or m)
_AT_LIMIT = 1e-6


@dataclass(frozen=True)
class Reach:
    """Result of a reachability test.

    ``reachable``: the hanging point reaches ``target`` within ``tol`` with all joints and
    cylinders in range; ``q``: the joint vector found (closest to the target if unreachable);
    ``error``: distance hanging point -> target at ``q`` (m); ``blocking``: descriptions of the
    joint/cylinder limits that stop the hanging point from getting closer (empty if reachable).
    """

    reachable: bool
    q: np.ndarray
    error: float
    blocking: tuple[str, ...]

    def __bool__(self) -> bool:
        return self.reachable


def free_joints(locked: tuple[int, ...]) -> np.ndarray:
    """Boolean mask (5,) of the joints not in ``locked`` (joint indices 0..4)."""
    free = np.ones(5, dtype=bool)
    for i in locked:
        if i not in range(5):
            raise ValueError(f"locked joint index {i!r} must be in 0..4")
        free[i] = False
    return free


def _check_target(target: np.ndarray) -> np.ndarray:
    t = np.asarray(target, dtype=float)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f"target must be a finite point (x, y, z) in m in frame {{0}}, got {t!r}")
    return t


def _seeds(boom: Arm, target: np.ndarray, q0: np.ndarray, free: np.ndarray):
    """Start points: q0, and q0 with the slew turned towards the target, several d5/theta4."""
    yield q0
    frames = boom.frames(q0)
    local = np.linalg.solve(frames[1], np.append(target, 1.0))  # target in the pitch frame
    aimed = q0.copy()
    if free[1]:
        aimed[1] = np.clip(np.arctan2(local[1], local[0]), *boom.joint_limits[1])
    lo, hi = boom.joint_limits.T
    for frac_jib, frac_ext in ((0.5, 0.5), (0.8, 1.0), (0.2, 0.0), (0.95, 0.1)):
        s = aimed.copy()
        s[3] = lo[3] + frac_jib * (hi[3] - lo[3]) if free[3] else s[3]
        s[4] = lo[4] + frac_ext * (hi[4] - lo[4]) if free[4] else s[4]
        yield s


def solve_position(
    boom: Arm,
    target: np.ndarray,
    q0: np.ndarray | None = None,
    locked: tuple[int, ...] = (),
    tol: float = 1e-6,
) -> Reach:
    """Joint vector placing the hanging point at ``target`` (m, frame {0}); see :class:`Reach`.

    ``q0``: start configuration (default: middle of every joint range); joints listed in
    ``locked`` (indices 0..4, e.g. (0,) to hold the pitch as in the paper) keep their q0 value.
    """
    target = _check_target(target)
    q0 = boom.check_joints(boom.joint_limits.mean(axis=1) if q0 is None else q0).copy()
    free = free_joints(locked)
    if not free.any():
        raise ValueError("locked: at least one joint must be free")
    lo, hi = boom.joint_limits[free].T
    span = hi - lo

    def full(x: np.ndarray) -> np.ndarray:
        q = q0.copy()
        q[free] = np.clip(x, lo, hi)
        return q

    def residual(x: np.ndarray) -> np.ndarray:
        return boom.forward(full(x))[:3, 3] - target

    def jac(x: np.ndarray) -> np.ndarray:
        return boom.jacobian(full(x))[:3, free]

    best = None
    for seed in _seeds(boom, target, q0, free):
        x0 = np.clip(seed[free], lo + 1e-9 * span, hi - 1e-9 * span)
        x, r = bounded_least_squares(residual, jac, x0, lo, hi)
        err = float(np.linalg.norm(r))
        if best is None or err < best[1]:
            best = (full(x), err)
        if err <= tol:
            return Reach(True, best[0], err, ())
    q, err = best
    return Reach(False, q, err, _blocking(boom, q, target, free))


def bounded_least_squares(
    residual: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    max_iter: int = 200,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimise ``|residual(x)|^2`` over ``lo <= x <= hi``; returns ``x`` and its residual.

    Levenberg-Marquardt (damping scaled by the normal matrix's diagonal, so joints in rad and
    m mix) on the variables not held at a bound by the gradient, each step projected on the
    box; stops when the cost no longer falls (relative 1e-15) or the projected gradient
    vanishes. A few variables and residuals: a dense solve per trial.
    """
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    r = residual(x)
    cost = float(r @ r)
    damping = 1e-3
    for _ in range(max_iter):
        J = jac(x)
        g = J.T @ r
        held = ((x <= lo) & (g > 0.0)) | ((x >= hi) & (g < 0.0))
        free = ~held
        if cost == 0.0 or not free.any() or np.max(np.abs(g[free])) <= 1e-15 * (1.0 + cost):
            break
        Jf = J[:, free]
        A = Jf.T @ Jf
        scale = np.diag(A) + 1e-9 * float(np.max(np.diag(A))) + 1e-300
        while True:
            dx = -np.linalg.solve(A + damping * np.diag(scale), g[free])
            x_new = x.copy()
            x_new[free] = np.clip(x[free] + dx, lo[free], hi[free])
            r_new = residual(x_new)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                break
            damping *= 4.0
            if damping > 1e12:
                return x, r
        converged = cost - cost_new <= 1e-15 * cost
        x, r, cost = x_new, r_new, cost_new
        damping = max(damping / 3.0, 1e-12)
        if converged:
            break
    return x, r


def _blocking(boom: Arm, q: np.ndarray, target: np.ndarray, free: np.ndarray):
    """The joint limits at which moving further inwards would bring the point closer."""
    r = boom.forward(q)[:3, 3] - target
    grad = boom.jacobian(q)[:3].T @ r  # d(|r|^2 / 2)/dq
    c = boom.to_cylinders(q)
    out = []
    for i in np.nonzero(free)[0]:
        lo, hi = boom.joint_limits[i]
        side = "upper" if q[i] >= hi - _AT_LIMIT else "lower" if q[i] <= lo + _AT_LIMIT else ""
        if (side == "upper" and grad[i] < 0.0) or (side == "lower" and grad[i] > 0.0):
            value = hi if side == "upper" else lo
            out.append(
                f"{JOINT_SYMBOLS[i]} ({JOINT_NAMES[i]}) at its {side} limit {value} "
                f"{JOINT_UNITS[i]} (cylinder {CYLINDER_NAMES[i]} = {c[i]:.4f} {CYLINDER_UNITS[i]})"
            )
    if not out:
        out.append(
            "no free joint at a limit: a local minimum of the distance; "
            "try another start configuration q0"
        )
    return tuple(out)
