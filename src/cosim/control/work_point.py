"""The operator's drive to the next work point (the paper's steps 1 and 8 as an assist): the
next marked tree out of reach by the order along the strip road, its work point from the
planner (:class:`~cosim.control.relocation.WorkPointPlanner`, as the autonomous harvest
chooses it), the boom to the transport pose, then the chassis along its heading to the
work point, stopping there (:meth:`~cosim.control.driven_chassis.DrivenChassis.drive_along`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.control.paths import JointMove
from cosim.control.planner import LimitError
from cosim.mechanics.chassis import Drive, Pose

#: m, the largest distance of a work point beside the chassis' line of travel
OFF_LINE_TOL = 0.05


def next_work_point(sup: Any, t: float) -> tuple[str, Pose] | str:
    """(tree, work point) of the next drive of supervisor ``sup`` at ``t`` (s), or why
    there is none (a sentence)."""
    if sup.work_points is None:
        return "the scenario gives no strip road or [chassis] work_points"
    if sup.chassis.moving(t):
        return "the chassis is moving; stop it first"
    names = sup.remaining()
    if not names:
        return "no marked tree is left standing"
    far = [n for n, ok in zip(names, sup.in_reach(names, sup._pose), strict=True) if not ok]
    if not far:
        return "every marked tree left is within reach from here"
    road = sup.work_points.road
    name = far[0] if road is None else min(far, key=lambda n: (
        road.station(sup._grip_point(n)), abs(road.offset(sup._grip_point(n)))))
    try:
        pose = sup._choose_work_point(name)
    except LimitError as exc:
        return str(exc)
    p = sup.chassis.pose(t)
    if abs(-math.sin(p.heading) * (pose.x - p.x) + math.cos(p.heading) * (pose.y - p.y)) \
            > OFF_LINE_TOL:
        return (f"the work point for {name}, ({pose.x:.2f}, {pose.y:.2f}) m, is off the "
                "chassis' line of travel; drive back onto the strip road")
    return name, pose


@dataclass
class WorkPointGo:
    """A drive to work point ``pose`` for tree ``tree``: the boom's ``move`` to the
    transport pose, then the chassis along its heading (``drive`` once under way)."""

    tree: str
    pose: Pose
    move: JointMove
    drive: Drive | None = field(default=None)

    def step(self, sup: Any, t: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """One control period at ``t`` (s): (q_des, q_dot, arrived)."""
        if self.drive is None:
            q_des, qdot, stowed = self.move.step()
            if stowed:
                p = sup.chassis.pose(t)
                u = np.array([math.cos(p.heading), math.sin(p.heading)])
                dxy = np.array([self.pose.x - p.x, self.pose.y - p.y])
                self.drive = sup.chassis.drive_along(t, float(dxy @ u))
            return q_des, qdot, False
        q_hold = self.move.waypoints[-1].copy()
        return q_hold, np.zeros(5), t >= self.drive.t1 - 1e-9
