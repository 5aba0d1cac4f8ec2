"""Cartesian paths of the boom tip: straight lines and circular arcs about a vertical axis;
and :class:`JointMove`, a smooth move in joint space through waypoints.

A path is traversed at speed ``vel`` (m/s) with a trapezoidal speed profile (acceleration
``acc``, m/s^2) so the boom starts and stops without a velocity jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np


class Path:
    """Base of paths parametrised by arc length ``l`` in [0, length] (m), traversed at
    speed ``vel`` (m/s) with acceleration ``acc`` (m/s^2)."""

    vel: float
    acc: float

    @property
    def length(self) -> float:
        """Arc length (m)."""
        raise NotImplementedError

    def point(self, l: float) -> np.ndarray:
        """Point at arc length ``l`` (m), in {0}."""
        raise NotImplementedError

    def tangent(self, l: float) -> np.ndarray:
        """Unit tangent at arc length ``l``."""
        raise NotImplementedError

    @cached_property
    def duration(self) -> float:
        """Traversal time (s) of the trapezoidal speed profile."""
        L, v, a = self.length, self.vel, self.acc
        if L <= v * v / a:  # triangular profile
            return 2.0 * math.sqrt(L / a)
        return L / v + v / a

    def arc_length(self, t: float) -> tuple[float, float]:
        """Arc length (m) and speed (m/s) at time ``t`` (s) from the start."""
        L, v, a, T = self.length, self.vel, self.acc, self.duration
        vmax = min(v, math.sqrt(L * a))
        ta = vmax / a
        if t <= 0:
            return 0.0, 0.0
        if t >= T:
            return L, 0.0
        if t < ta:
            return 0.5 * a * t * t, a * t
        if t > T - ta:
            r = T - t
            return L - 0.5 * a * r * r, a * r
        return 0.5 * a * ta * ta + vmax * (t - ta), vmax

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) at time ``t`` (s)."""
        l, sp = self.arc_length(t)
        return self.point(l), sp * self.tangent(l)

    @property
    def kernel_params(self) -> np.ndarray | None:
        """The path as :func:`cosim.control.path_kernel.path_sample` takes it; None where it
        has no compiled sample."""
        return None


@dataclass(frozen=True)
class StraightPath(Path):
    """Straight line from ``start`` to ``end`` (m, {0})."""

    start: np.ndarray
    end: np.ndarray
    vel: float = 0.5
    acc: float = 0.5

    @cached_property
    def length(self) -> float:
        return float(np.linalg.norm(self._delta))

    @cached_property
    def _delta(self) -> np.ndarray:
        """end - start (m)."""
        return self.end - self.start

    @cached_property
    def _tangent(self) -> np.ndarray:
        """The unit tangent (read-only)."""
        L = self.length
        out = self._delta / L if L > 0 else np.zeros(3)
        out.flags.writeable = False
        return out

    def point(self, l: float) -> np.ndarray:
        L = self.length
        return self.start + self._delta * (l / L if L > 0 else 0.0)

    def tangent(self, l: float) -> np.ndarray:
        return self._tangent.copy()

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        l, sp = self.arc_length(t)
        return self.point(l), sp * self._tangent

    @cached_property
    def kernel_params(self) -> np.ndarray:
        return np.array([0.0, self.length, self.vel, self.acc, self.duration, *self.start,
                         *self._delta, *self._tangent], dtype=float)


@dataclass(frozen=True)
class ArcPath(Path):
    """Circular arc about the vertical axis through ``centre`` (m) from ``start``, sweeping
    ``angle`` (rad, positive counter-clockwise seen from above) at the start's radius and
    a height that changes linearly by ``dz`` (m)."""

    centre: np.ndarray
    start: np.ndarray
    angle: float
    dz: float = 0.0
    vel: float = 0.5
    acc: float = 0.5

    @cached_property
    def radius(self) -> float:
        """Horizontal radius (m)."""
        return float(np.linalg.norm((self.start - self.centre)[:2]))

    @cached_property
    def length(self) -> float:
        return math.hypot(self.radius * self.angle, self.dz)

    @cached_property
    def _start(self) -> tuple[float, float, float, float, float]:
        """The start's azimuth about the centre (rad), height (m), the centre's x, y (m)
        and the radius (m)."""
        r0 = self.start - self.centre
        return (math.atan2(r0[1], r0[0]), float(self.start[2]), float(self.centre[0]),
                float(self.centre[1]), self.radius)

    @cached_property
    def kernel_params(self) -> np.ndarray:
        return np.array([1.0, self.length, self.vel, self.acc, self.duration, *self._start,
                         self.angle, self.dz], dtype=float)

    def _phi(self, l: float) -> float:
        return self.angle * (l / self.length if self.length > 0 else 0.0)

    def point(self, l: float) -> np.ndarray:
        phi0, z0, cx, cy, r = self._start
        phi = phi0 + self._phi(l)
        z = z0 + self.dz * (l / self.length if self.length > 0 else 0.0)
        return np.array([cx + r * math.cos(phi), cy + r * math.sin(phi), z])

    def tangent(self, l: float) -> np.ndarray:
        phi = self._start[0] + self._phi(l)
        r, a = self.radius, self.angle
        tx, ty, tz = -math.sin(phi) * r * a, math.cos(phi) * r * a, self.dz
        n = math.sqrt(tx * tx + ty * ty + tz * tz)  # (np.linalg.norm's sum, in order)
        return np.array([tx / n, ty / n, tz / n]) if n > 0 else np.zeros(3)


@dataclass
class JointMove:
    """A smooth joint-space move through ``waypoints`` (rows q): each segment
    ``q = a + (b - a) (1 - cos(pi tau / T)) / 2``, ``T`` so that no joint exceeds
    ``rate_fraction`` of its rate limit ``rate_limits``."""

    waypoints: np.ndarray
    rate_limits: np.ndarray
    dt: float
    rate_fraction: float = 0.5
    _k: int = 0
    _tau: float = 0.0

    def _duration(self, k: int) -> float:
        dq = np.abs(self.waypoints[k + 1] - self.waypoints[k])
        return max(0.2, float(np.max(dq * math.pi / (2 * self.rate_fraction
                                                     * self.rate_limits))))

    def step(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """One control period: (q_des, q_dot, finished)."""
        if self._k >= len(self.waypoints) - 1:
            return self.waypoints[-1].copy(), np.zeros(5), True
        self._tau += self.dt
        a, b, T = self.waypoints[self._k], self.waypoints[self._k + 1], self._duration(self._k)
        x = min(self._tau / T, 1.0)
        q = a + (b - a) * 0.5 * (1.0 - math.cos(math.pi * x))
        qdot = (b - a) * 0.5 * math.pi / T * math.sin(math.pi * x)
        if x >= 1.0:
            self._k, self._tau = self._k + 1, 0.0
        return q, qdot, False
