"""Trunk extraction from a laser scan: segmentation, circle fit per layer, axis fit.

Per scan layer, consecutive returns closer than ``gap`` (m) form a cluster; each cluster is
fitted with a circle (algebraic Kasa fit refined by Gauss-Newton on the geometric
distance) in the plane normal to the trunk axis guess (vertical). Circles from several
layers that belong to one trunk are joined and a line fit gives the trunk axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.sensing.laser import Scan


@dataclass(frozen=True)
class TrunkEstimate:
    """An extracted trunk: ``centre`` (m, {0}) on the axis at the mean scan height,
    unit ``axis``, ``radius`` (m), fit ``rms`` (m) and the number of points used."""

    centre: np.ndarray
    axis: np.ndarray
    radius: float
    rms: float
    n_points: int

    @property
    def diameter(self) -> float:
        """Trunk diameter (m)."""
        return 2.0 * self.radius


def fit_circle(xy: np.ndarray, iterations: int = 10) -> tuple[np.ndarray, float, float]:
    """Least-squares circle through points ``xy`` (n, 2): centre (m), radius (m), rms (m)."""
    if len(xy) < 3:
        raise ValueError(f"a circle fit needs at least 3 points, got {len(xy)}")
    x, y = xy[:, 0], xy[:, 1]
    A = np.column_stack([x, y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    c = 0.5 * sol[:2]
    r = float(np.sqrt(max(sol[2] + c @ c, 0.0)))
    J = np.empty((len(xy), 3))
    J[:, 2] = -1.0
    for _ in range(iterations):  # Gauss-Newton on the normal equations (3 x 3)
        dv = xy - c
        dist = np.sqrt(np.einsum("ij,ij->i", dv, dv))
        dist[dist == 0] = 1e-12
        J[:, :2] = dv / -dist[:, None]
        try:
            step = np.linalg.solve(J.T @ J, J.T @ (r - dist))
        except np.linalg.LinAlgError:  # all points on one spot: keep the algebraic fit
            break
        c, r = c + step[:2], r + step[2]
        if step @ step < 1e-20:
            break
    dv = xy - c
    rms = float(np.sqrt(np.mean((np.sqrt(np.einsum("ij,ij->i", dv, dv)) - r) ** 2)))
    return c, float(r), rms


def _clusters(points: np.ndarray, gap: float) -> list[np.ndarray]:
    """Split an ordered sequence of points into runs whose neighbours are closer than gap."""
    if len(points) == 0:
        return []
    jumps = np.linalg.norm(np.diff(points, axis=0), axis=1) > gap
    return np.split(points, np.nonzero(jumps)[0] + 1)


def extract_trunks(scan: Scan, gap: float = 0.08, min_points: int = 6,
                   radius_range: tuple[float, float] = (0.02, 0.75), max_rms: float = 0.03,
                   ground_z: float = 0.0, ground_clearance: float = 0.05,
                   join_distance: float = 0.3) -> list[TrunkEstimate]:
    """Trunks seen in ``scan``, nearest first. Returns less than ``ground_clearance`` (m)
    above the ground plane ``z = ground_z`` count as ground and are dropped."""
    circles: list[tuple[np.ndarray, float, float, int]] = []  # (centre xyz, r, rms, n)
    valid = scan.valid
    for el in np.unique(scan.elevation):
        m = valid & (scan.elevation == el)
        pts = scan.points_world[m]
        pts = pts[pts[:, 2] > ground_z + ground_clearance]
        for cl in _clusters(pts, gap):
            if len(cl) < min_points:
                continue
            c, r, rms = fit_circle(cl[:, :2])
            if radius_range[0] <= r <= radius_range[1] and rms <= max_rms:
                circles.append((np.array([c[0], c[1], cl[:, 2].mean()]), r, rms, len(cl)))
    trunks: list[list[tuple[np.ndarray, float, float, int]]] = []
    for circ in circles:
        for group in trunks:
            if np.linalg.norm(group[0][0][:2] - circ[0][:2]) < join_distance:
                group.append(circ)
                break
        else:
            trunks.append([circ])
    out = [_combine(g) for g in trunks]
    origin = scan.sensor_pose[:3, 3]
    out.sort(key=lambda t: float(np.linalg.norm(t.centre[:2] - origin[:2])))
    return out


def _combine(group: list[tuple[np.ndarray, float, float, int]]) -> TrunkEstimate:
    centres = np.array([g[0] for g in group])
    n = np.array([g[3] for g in group], dtype=float)
    centre = (centres * n[:, None]).sum(axis=0) / n.sum()
    axis = np.array([0.0, 0.0, 1.0])
    if len(group) >= 2 and np.ptp(centres[:, 2]) > 0.05:
        _, _, vt = np.linalg.svd(centres - centre)
        axis = vt[0] if vt[0][2] > 0 else -vt[0]
    radius = float((np.array([g[1] for g in group]) * n).sum() / n.sum())
    rms = float(np.sqrt((np.array([g[2] for g in group]) ** 2 * n).sum() / n.sum()))
    return TrunkEstimate(centre, axis, radius, rms, int(n.sum()))
