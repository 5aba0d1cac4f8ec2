"""The operator's chassis (:mod:`cosim.control.operator`): its speed along its heading follows
the drive lever within its acceleration, and the work-point button drives it to a point along
its heading (:mod:`cosim.control.work_point`)."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from cosim.mechanics.chassis import Chassis, Drive, Pose


@dataclass
class DrivenChassis(Chassis):
    """A chassis whose speed (m/s) along its heading follows the operator's command, with
    acceleration at most ``acc``: constant-acceleration pieces (start time s, distance m,
    speed m/s, acceleration m/s^2), one more whenever the acceleration changes; and drives
    to a point along the heading (:meth:`drive_along`, :class:`Drive`'s smooth profile),
    each until the next piece (an operator's lever) starts."""

    pieces: list[tuple[float, float, float, float]] = field(default_factory=list)
    #: (drive, distance at its start m, direction +-1) of each :meth:`drive_along`
    goes: list[tuple[Drive, float, float]] = field(default_factory=list)

    def command(self, t: float, v_cmd: float, dt: float) -> None:
        """Speed ``v_cmd`` (m/s, |v| <= ``speed``) asked for the period [t, t + dt]."""
        s, v, a = self._along(t)
        a_new = min(max((v_cmd - v) / dt, -self.acc), self.acc)
        if a_new != a:
            self.pieces.append((t, s, v, a_new))

    def drive_along(self, t: float, d: float) -> Drive:
        """Drive ``d`` m along the heading (back if negative) from rest at ``t`` (s), at
        ``speed`` with peak acceleration ``acc``; stopped early by the next command."""
        s0 = self._along(t)[0]
        p = self.state(t)[0]
        u = np.array([math.cos(p.heading), math.sin(p.heading)])
        end = Pose(p.x + d * u[0], p.y + d * u[1], p.heading)
        drive = Drive(t, p, end, self.speed, self.acc)
        self.goes.append((drive, s0, math.copysign(1.0, d)))
        return drive

    def _along(self, t: float) -> tuple[float, float, float]:
        k = bisect.bisect_right(self.pieces, (t, math.inf))
        go = next((g for g in reversed(self.goes) if g[0].t0 <= t), None)
        if go is not None and (not k or self.pieces[k - 1][0] < go[0].t0):
            s, v, a = go[0].along(t)
            return go[1] + go[2] * s, go[2] * v, go[2] * a
        if not k:
            return 0.0, 0.0, 0.0
        t0, s0, v0, a = self.pieces[k - 1]
        tau = t - t0
        return s0 + v0 * tau + 0.5 * a * tau * tau, v0 + a * tau, a

    def state(self, t: float) -> tuple[Pose, np.ndarray, np.ndarray]:
        s, v, a = self._along(t)
        p = self.pose0
        u = np.array([math.cos(p.heading), math.sin(p.heading)])
        return Pose(p.x + s * u[0], p.y + s * u[1], p.heading), v * u, a * u

    def moving(self, t: float) -> bool:
        return abs(self._along(t)[1]) > 1e-6

    def distance(self, t: float | None = None) -> float:
        """Distance driven (m) up to ``t`` (s; default: the last piece's start or drive's
        end), both ways: each piece or drive until the next one starts."""
        segs = sorted([(g[0].t0, 0, g) for g in self.goes] + [(p[0], 1, p) for p in self.pieces],
                      key=lambda x: x[:2])
        ends = [x[0] for x in segs] + [g[0].t1 for g in self.goes]
        end = (max(ends) if ends else 0.0) if t is None else t
        total = 0.0
        for i, (t0, kind, seg) in enumerate(segs):
            t1 = min(segs[i + 1][0] if i + 1 < len(segs) else end, end)
            if t1 <= t0:
                continue
            if kind == 0:
                total += seg[0].along(t1)[0]
                continue
            _, _, v0, a = seg
            tau = t1 - t0
            stop = -v0 / a if a != 0.0 and 0.0 < -v0 / a < tau else None
            if stop is None:
                total += abs(v0 * tau + 0.5 * a * tau * tau)
            else:
                total += abs(v0 * stop + 0.5 * a * stop * stop) + abs(0.5 * a * (tau - stop) ** 2)
        return total
