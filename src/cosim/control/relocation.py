"""Paper step 8: where the chassis should stand so that the boom reaches its targets.

:class:`ReachMap` is the boom's reachable region for capture points at one height, from
the inverse kinematics with the joint and cylinder limits (cosim.kinematics): with the
pitch held and the slew axis vertical, an annulus ``r_min .. r_max`` (m) about the slew
axis over the slew range ``theta2`` limits, each shrunk by a ``margin`` (m; along the arc
at the radius for the slew). :class:`WorkPointPlanner` chooses the chassis' next work
point: the candidate from which the target is reachable with margin and, among those, the
most remaining targets, ties broken by the shortest drive. Candidates are the strip road's
centre line every ``spacing`` m, or the operator's listed work points (their order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import ModelError
from cosim.kinematics import BoomKinematics
from cosim.mechanics.chassis import Pose
from cosim.sensing.stand import Stand, StripRoad

#: height band (m) about the capture height whose grid points bound the reach
_BAND = 0.02


@dataclass(frozen=True)
class ReachMap:
    """The region (in {0}) where the hanging point reaches capture points at height ``z``
    (m): radius ``r_min .. r_max`` (m) about the slew axis at ``axis`` (x, y) and azimuth
    ``az_lo .. az_hi`` (rad, about z of {0})."""

    axis: tuple[float, float]
    r_min: float
    r_max: float
    az_lo: float
    az_hi: float
    z: float

    @classmethod
    def build(cls, kin: BoomKinematics, q_ref: np.ndarray, held: tuple[int, ...],
              z: float) -> ReachMap:
        """The map of ``kin`` with the joints in ``held`` at their ``q_ref`` values: the
        smallest and largest radius of the hanging point within 2 cm of height ``z`` over a
        grid of the main, jib and extension joints in their limits (40 x 60 x 7; the
        cylinders are within their strokes there, checked when the machine file loads),
        in the slew plane at theta2 = 0; the slew range from the theta2 limits."""
        q = np.array(q_ref, float)
        q[1] = 0.0
        frames = kin.frames(q)
        axis_dir = frames[1][:3, 2]
        if abs(axis_dir[2]) < 1.0 - 1e-9:
            raise ModelError("relocation: the slew axis is not vertical with the held joints "
                             f"at {q_ref}; hold the pitch level (theta1 = 0)")
        o = frames[1][:3, 3]
        u = kin.forward(q)[:3, 3] - o  # the slew plane's direction at theta2 = 0
        u[2] = 0.0
        u /= np.linalg.norm(u)
        az0 = math.atan2(u[1], u[0])

        lo_q, hi_q = kin.joint_limits.T
        free = [i for i in (2, 3, 4) if i not in held]
        axes = [np.linspace(lo_q[i], hi_q[i], n) for i, n in zip(free, (40, 60, 7),
                                                                   strict=False)]
        r, zs = [], []
        for combo in np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(free)):
            q[free] = combo
            p = kin.forward(q)[:3, 3] - o
            r.append(p @ u)
            zs.append(p[2] + o[2])
        r, zs = np.array(r), np.array(zs)
        band = np.abs(zs - z) < _BAND
        if not band.any():
            raise ModelError(f"relocation: the boom reaches no point at height z = {z:.2f} m "
                             "(check control.grip_height and hang_length)")
        r_min, r_max = float(r[band].min()), float(r[band].max())
        lo, hi = kin.joint_limits[1]
        return cls((float(o[0]), float(o[1])), max(r_min, 0.0), r_max,
                   az0 + float(lo), az0 + float(hi), z)

    def reachable(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Mask of the points (n, 2 or 3; m, {0}) inside the region shrunk by ``margin`` (m)."""
        p = np.atleast_2d(np.asarray(points, float))
        dx, dy = p[:, 0] - self.axis[0], p[:, 1] - self.axis[1]
        r = np.hypot(dx, dy)
        az = np.arctan2(dy, dx)
        mid = 0.5 * (self.az_lo + self.az_hi)
        az = mid + np.remainder(az - mid + math.pi, 2 * math.pi) - math.pi
        slack = margin / np.maximum(r, 1e-9)
        return ((r >= self.r_min + margin) & (r <= self.r_max - margin)
                & (az >= self.az_lo + slack) & (az <= self.az_hi - slack))


@dataclass
class WorkPointPlanner:
    """Chooses work points (chassis poses) for targets given in the world frame.

    ``road``: the strip road (candidates every ``spacing`` m along its centre line, the
    heading along it), or ``work_points``: the operator's list (x, y, heading), used in its
    order. ``margin`` (m): how far inside the reach map a target must be."""

    reach: ReachMap
    road: StripRoad | None = None
    work_points: list[Pose] = field(default_factory=list)
    spacing: float = 0.25
    margin: float = 0.3

    def __post_init__(self) -> None:
        if self.road is None and not self.work_points:
            raise ModelError("relocation needs a strip road (the stand's [road]) or a list "
                             "of work points ([chassis] work_points)")

    def candidates(self) -> list[Pose]:
        """The poses the chassis may take."""
        if self.work_points:
            return list(self.work_points)
        road = self.road
        n = max(1, int(math.floor(road.length / self.spacing)))
        return [Pose(*road.point(k * self.spacing), road.heading) for k in range(n + 1)]

    def reachable_from(self, pose: Pose, points: np.ndarray) -> np.ndarray:
        """Mask of world ``points`` (n, 3) within reach with margin from ``pose``."""
        if len(points) == 0:
            return np.zeros(0, bool)
        return self.reach.reachable(pose.to_base(points), self.margin)

    def choose(self, target: np.ndarray, others: np.ndarray, current: Pose) -> Pose | None:
        """The work point for ``target`` (world, m) that also reaches the most of ``others``
        (n, 3), then the nearest to ``current``; None if no candidate reaches the target.
        Listed work points: the first in the list after ``current`` that reaches it."""
        cands = self.candidates()
        if self.work_points:
            k0 = next((i for i, p in enumerate(cands)
                       if math.hypot(p.x - current.x, p.y - current.y) < 1e-6), -1)
            for p in cands[k0 + 1:] + cands[:k0 + 1]:
                if self.reachable_from(p, target[None])[0]:
                    return p
            return None
        best, key = None, None
        for p in cands:
            if not self.reachable_from(p, target[None])[0]:
                continue
            k = (int(self.reachable_from(p, others).sum()),
                 -math.hypot(p.x - current.x, p.y - current.y))
            if key is None or k > key:
                best, key = p, k
        return best


def check_work_points(points: list[Pose], stand: Stand, reach: ReachMap, grip: float,
                      margin: float, clearance: float, where: str) -> None:
    """:class:`ModelError` naming the first listed work point that stands within
    ``clearance`` (m) of a stem or from which no marked tree's capture point (``grip`` m
    above its base) is reachable with ``margin`` (m)."""
    marked = stand.marked()
    pts = np.array([t.point_at_height(t.ground_z + grip) for t in marked]).reshape(-1, 3)
    for i, p in enumerate(points):
        for t in stand.trees:
            d = math.hypot(t.x - p.x, t.y - p.y)
            if d < t.radius + clearance:
                raise ModelError(f"{where}: work point #{i + 1} ({p.x:.2f}, {p.y:.2f}) m is "
                                 f"{d:.2f} m from the stem of {t.name} (the chassis needs "
                                 f"{clearance:g} m); move it onto the strip road")
        cap = pts.copy()
        cap[:, 2] = reach.z
        if not reach.reachable(p.to_base(cap), margin).any():
            raise ModelError(f"{where}: from work point #{i + 1} ({p.x:.2f}, {p.y:.2f}) m no "
                             "marked tree is within reach; move it or drop it")
