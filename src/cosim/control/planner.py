"""The paper's outer loop: the boom tip's path to a trunk, resolved into joint rates.

Per control period ``dt`` (s), following the paper's steps 5-9:

5. error vector from the tip (forward kinematics of the desired joints) to the target;
6. Cartesian velocity of magnitude ``vel`` (m/s) along it (eq. 17), here ramped by ``acc``
   (m/s^2) at start and arrival so the hanging head is not jerked;
   joint rates from the pseudo-inverse of the position Jacobian (eq. 15);
7. if any joint rate exceeds its limit, all rates are scaled by one factor (eq. 20);
8. desired joints at the end of the period, ``q_des + q_dot dt``;
9. stop when the error is below ``tol`` (m).

With a :class:`~cosim.control.flow.FlowBudget` (``RateResolver.flow``, a load-sensing
pump), rates whose flow exceeds what the pump gives are scaled by one more factor: the tip
slows along its line, and a :class:`PathFollower` advances its path's clock by that factor,
so the tip stays on the path and arrives later.

Joints named in ``held`` (the paper holds the pitch joint) get zero rate. The target is
refreshed every period from the laser, so the loop closes on the measured trunk. A
:class:`PathFollower` tracks a prescribed :class:`~cosim.control.paths.Path` the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from cosim.control.crane_load import CraneLoad
from cosim.control.flow import FlowBudget
from cosim.control.path_kernel import follow_step, load_follow_step
from cosim.control.paths import Path
from cosim.errors import SimulationError
from cosim.kinematics import BoomKinematics
from cosim.kinematics.ik import free_joints
from cosim.kinematics.names import JOINT_NAMES
from cosim.kinematics.step_kernel import ARRIVED, OK, capture_step, load_capture_step, pose_rates


class LimitError(SimulationError):
    """A target is out of reach, or a desired joint or cylinder variable would leave its
    range: the chassis must be moved (paper step 8)."""


@dataclass
class RateResolver:
    """Tip velocity (m/s) -> joint rates with held joints, damping, rate limiting, the
    supply's flow budget (``flow``) and the crane's speeds with a ``payload`` (kg) in the head
    (``load``); ``flow_scale`` is the factor the last two took last (1 without)."""

    kin: BoomKinematics
    held: tuple[int, ...] = (0,)
    damping: float = 0.01
    flow: FlowBudget | None = None
    flow_scale: float = 1.0
    load: CraneLoad | None = None
    payload: float = 0.0

    @property
    def compiled(self) -> bool:
        """Whether a period can be stepped by the compiled kernels
        (:mod:`cosim.kinematics.step_kernel`): no flow budget and no payload's speeds."""
        return self.flow is None and (self.load is None or not self.payload > 0.0)

    def __post_init__(self) -> None:
        load_capture_step(*self.kin._chain, self.kin._linkage)  # (before a run)
        load_follow_step(*self.kin._chain, self.kin._linkage)

    @cached_property
    def _kernel_own(self) -> tuple[np.ndarray, float, np.ndarray]:
        """The free joints' indices, the damping (m) and a scratch for the frames."""
        return np.flatnonzero(free_joints(self.held)), float(self.damping), np.empty((7, 4, 4))

    @property
    def kernel_args(self) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray,
                                   np.ndarray]:
        """The kernels' kinematics: the free joints' indices, the damping (m), the
        parameters and chain of :func:`~cosim.kinematics.step_kernel.step_params` (the
        kinematics' present ones: new rate limits renew them), a scratch for the frames and
        the linkages."""
        free, damping, frames = self._kernel_own
        return free, damping, *self.kin._chain, frames, self.kin._linkage

    def rates(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint rates (rad/s, m/s) realising tip velocity ``v`` (m/s) at joints ``q``:
        damped least squares (``damping`` m) on the position Jacobian, then limited by the
        joints' rate limits, the flow budget and, with a ``payload`` (kg) in the head, the
        actuator speeds the ``load`` model leaves (:mod:`cosim.control.crane_load`)."""
        if self.compiled and len(v) == 3 and self.damping > 0.0:
            free, damping, par, chain, frames, _ = self.kernel_args
            qdot = np.empty(5)
            if pose_rates(np.asarray(q, float), np.asarray(v, float), free, damping, par,
                          chain, frames, qdot) == OK:
                self.flow_scale = 1.0
                return qdot
        qdot = self.kin.rates(q, v, damping=self.damping, locked=self.held)
        qdot = self.kin.limit_rates(qdot)[0]
        self.flow_scale = 1.0 if self.flow is None else self.flow.scale(self.kin, q, qdot)
        if self.load is not None and self.payload > 0.0:
            self.flow_scale *= self.load.rate_scale(q, qdot * self.flow_scale, self.payload)
        return qdot * self.flow_scale if self.flow_scale < 1.0 else qdot


@dataclass
class CapturePlanner:
    """Straight-line approach of the tip to a (laser-measured) target point."""

    resolver: RateResolver
    vel: float = 0.5
    acc: float = 0.5
    tol: float = 0.02
    dt: float = 0.01
    q_des: np.ndarray = field(default_factory=lambda: np.zeros(5))
    speed: float = 0.0

    def begin(self, q: np.ndarray) -> None:
        """Start from the measured joints ``q``."""
        self.q_des = np.array(q, dtype=float)
        self.speed = 0.0

    def step(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """One control period towards ``target`` (m, {0}): (q_des, q_dot, arrived)."""
        resolver = self.resolver
        if resolver.compiled:
            free, damping, par, chain, frames, linkage = resolver.kernel_args
            qdot, q_new = np.empty(5), np.empty(5)
            done, speed = capture_step(self.q_des, np.asarray(target, float), self.speed,
                                       self.vel, self.acc, self.tol, self.dt, free, damping,
                                       par, chain, frames, linkage, qdot, q_new)
            if done == ARRIVED:
                self.speed = 0.0
                return self.q_des.copy(), np.zeros(5), True
            if done == OK:
                self.speed, resolver.flow_scale, self.q_des = speed, 1.0, q_new
                return q_new.copy(), qdot, False
        kin = resolver.kin
        e = target - kin.forward(self.q_des)[:3, 3]
        dist = math.sqrt(e.dot(e))  # np.linalg.norm(e), without its overhead
        if dist < self.tol:
            self.speed = 0.0
            return self.q_des.copy(), np.zeros(5), True
        # speed: ramp up by acc, and down so that the tip can stop within dist
        self.speed = min(self.vel, self.speed + self.acc * self.dt,
                         math.sqrt(2.0 * self.acc * dist), dist / self.dt)
        qdot = self.resolver.rates(self.q_des, self.speed * e / dist)
        self.speed *= self.resolver.flow_scale  # the speed the supply allows
        self._advance(qdot)
        return self.q_des.copy(), qdot, False

    def _advance(self, qdot: np.ndarray) -> None:
        q_new = self.q_des + qdot * self.dt
        kin = self.resolver.kin
        for i, (x, (lo, hi)) in enumerate(zip(q_new.tolist(), kin.joint_limits.tolist(),
                                              strict=True)):  # fmt: skip
            if x < lo or x > hi:
                raise LimitError(
                    f"joint {JOINT_NAMES[i]} would leave its range [{lo:.3f}, {hi:.3f}] "
                    f"(desired {x:.3f}): the target is out of reach from here; move the "
                    f"chassis closer (paper step 8)")
        kin.check_cylinders(kin.to_cylinders(q_new))
        self.q_des = q_new


@dataclass
class PathFollower(CapturePlanner):
    """Tracks a prescribed tip path: feedforward path velocity plus position correction
    with gain ``k_p`` (1/s)."""

    path: Path | None = None
    k_p: float = 2.0
    t: float = 0.0

    def begin_path(self, q: np.ndarray, path: Path) -> None:
        """Start following ``path`` from measured joints ``q``."""
        self.begin(q)
        self.path, self.t = path, 0.0

    def step_path(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """One control period along the path: (q_des, q_dot, finished)."""
        assert self.path is not None, "begin_path first"
        self.t += self.dt
        resolver, path = self.resolver, self.path.kernel_params
        if resolver.compiled and path is not None:
            free, damping, par, chain, frames, linkage = resolver.kernel_args
            qdot, q_new = np.empty(5), np.empty(5)
            done, dist = follow_step(path, self.t, self.q_des, self.k_p, self.dt, free,
                                     damping, par, chain, frames, linkage, qdot, q_new)
            if done == OK:
                resolver.flow_scale, self.q_des = 1.0, q_new
                return q_new.copy(), qdot, self.t >= self.path.duration and dist < self.tol
        p_ref, v_ref = self.path.sample(self.t)
        p = self.resolver.kin.forward(self.q_des)[:3, 3]
        qdot = self.resolver.rates(self.q_des, v_ref + self.k_p * (p_ref - p))
        f = self.resolver.flow_scale
        if f < 1.0:  # the supply is short: the path's clock runs at the speed it allows
            self.t -= (1.0 - f) * self.dt
            p_ref, v_ref = self.path.sample(self.t)
            qdot = self.resolver.rates(self.q_des, f * v_ref + self.k_p * (p_ref - p))
        self._advance(qdot)
        done = self.t >= self.path.duration and float(np.linalg.norm(p_ref - p)) < self.tol
        return self.q_des.copy(), qdot, done
