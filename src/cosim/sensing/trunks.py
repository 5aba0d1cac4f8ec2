"""Trunk extraction from a laser scan: segmentation, circle fit per layer, axis fit.

Per scan layer, consecutive returns closer than ``gap`` (m) form a cluster; each cluster,
less its edge returns (a diverging beam partly on the stem reports the stem's range off
its silhouette: the returns within half the beam's footprint of either end), is fitted
with a circle (algebraic Kasa fit refined by Gauss-Newton on the geometric distance) in
the plane normal to the trunk axis guess (vertical), then refined on the ranges along the
beams (:func:`fit_circle_ranges`), whose covariance gives the centre's uncertainty.
Circles from several layers that belong to one trunk are joined and a line fit gives the trunk axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.sensing.laser import Scan
from cosim.sensing.layer_fit import CIRCLE_COLUMNS, layer_circles
from cosim.sensing.range_fit import circle_fit, range_fit


@dataclass(frozen=True)
class TrunkEstimate:
    """An extracted trunk: ``centre`` (m, {0}) on the axis at the mean scan height,
    unit ``axis``, ``radius`` (m), fit ``rms`` (m), the number of points used, the
    centre's standard uncertainty ``sigma`` (m, along its worst direction) and ``t_beam``
    (s), the mean time of its returns before the end of the scan."""

    centre: np.ndarray
    axis: np.ndarray
    radius: float
    rms: float
    n_points: int
    sigma: float = 0.0
    t_beam: float = 0.0

    @property
    def diameter(self) -> float:
        """Trunk diameter (m)."""
        return 2.0 * self.radius


def fit_circle(xy: np.ndarray, iterations: int = 10) -> tuple[np.ndarray, float, float]:
    """Least-squares circle through points ``xy`` (n, 2): centre (m), radius (m), rms (m).

    The algebraic (Kasa) fit starts ``iterations`` Gauss-Newton steps on the geometric
    distance, which stop once a step is below 1e-10 (m). Both work about the points' mean,
    each solving its normal equations from the 4 x 4 Gram matrix of one (n, 4) array.
    Points for which the Kasa fit is singular (all on one spot) give an infinite radius."""
    n = len(xy)
    if n < 3:
        raise ValueError(f"a circle fit needs at least 3 points, got {n}")
    cx, cy, r, rms = circle_fit(np.ascontiguousarray(xy, dtype=float), iterations)
    return np.array([cx, cy]), r, rms


def fit_circle_ranges(xy: np.ndarray, origin: np.ndarray, centre: np.ndarray,
                      radius: float, iterations: int = 3, min_cos: float = 0.3,
                      ) -> tuple[np.ndarray, float, float]:
    """A circle fit refined on the ranges: Gauss-Newton on the measured range of each
    return ``xy`` (n, 2; m) from the scanner at ``origin`` (x, y; m) against the range along
    its beam to the circle, from ``centre`` (m) and ``radius`` (m). A range scanner's noise
    is along its beams, not normal to the stem: the geometric fit weighs it wrongly where
    the beams graze the stem and, at a short range, puts the centre millimetres toward the
    scanner; this fit does not. Returns where the model circle meets the beam at less than
    ``min_cos`` (cosine of incidence) are left out. Returns centre (m), radius (m) and the
    centre's standard uncertainty (m, worst direction: the fit's covariance with the range
    residual's variance); the start unchanged with an infinite uncertainty if the fit
    cannot be made."""
    o = np.asarray(origin, float)
    c = np.asarray(centre, float)
    cx, cy, r, sigma = range_fit(np.ascontiguousarray(xy, float), float(o[0]), float(o[1]),
                                 float(c[0]), float(c[1]), float(radius), iterations, min_cos)
    return np.array([cx, cy]), r, sigma


#: a circle fitted in one scan layer: centre x, y, z (m), radius (m), rms (m), points,
#: centre uncertainty (m), mean beam time (s)
_Circle = tuple[float, float, float, float, float, int, float, float]


def extract_trunks(scan: Scan, gap: float = 0.08, min_points: int = 6,
                   radius_range: tuple[float, float] = (0.02, 0.75), max_rms: float = 0.03,
                   ground_z: float = 0.0, ground_clearance: float = 0.05,
                   join_distance: float = 0.3) -> list[TrunkEstimate]:
    """Trunks seen in ``scan``, nearest first. Returns less than ``ground_clearance`` (m)
    above the ground plane ``z = ground_z`` count as ground and are dropped."""
    pts_all = scan.points_world.T  # (3, n)
    keep = np.flatnonzero(scan.valid & (pts_all[2] > ground_z + ground_clearance))
    points, elevation = pts_all.take(keep, axis=1), scan.elevation.take(keep)
    t_beam = scan.t_beam.take(keep)
    if len(keep) == 0:
        return []
    single = elevation.min() == elevation.max()
    circles: list[_Circle] = []
    az_step = float(scan.azimuth[1] - scan.azimuth[0]) if len(scan.azimuth) > 1 else 0.0
    sensor = np.ascontiguousarray(scan.sensor_pose[:3, 3], dtype=float)
    rows = np.empty((len(keep) // max(min_points, 3) + 1, CIRCLE_COLUMNS))
    for el in elevation[:1] if single else np.unique(elevation):
        layer = slice(None) if single else elevation == el
        count = layer_circles(np.ascontiguousarray(points[:, layer]),
                              np.ascontiguousarray(t_beam[layer]), sensor, az_step,
                              *scan.footprint, gap, max(min_points, 3), *radius_range,
                              max_rms, rows)
        circles.extend((x, y, z, r, rms, int(n), sigma, tb)
                       for x, y, z, r, rms, n, sigma, tb in rows[:count].tolist())
    groups: list[list[_Circle]] = []  # circles of one trunk: near the first one's centre
    for circ in circles:
        for group in groups:
            if math.hypot(group[0][0] - circ[0], group[0][1] - circ[1]) < join_distance:
                group.append(circ)
                break
        else:
            groups.append([circ])
    out = [_combine(g) for g in groups]
    ox, oy = scan.sensor_pose[:2, 3].tolist()
    out.sort(key=lambda t: math.hypot(t.centre[0] - ox, t.centre[1] - oy))
    return out


def _combine(group: list[_Circle]) -> TrunkEstimate:
    """One trunk from its layers' circles, each weighted by its number of points."""
    if len(group) == 1:
        x, y, z, radius, rms, n, sigma, t_beam = group[0]
        return TrunkEstimate(np.array([x, y, z]), np.array([0.0, 0.0, 1.0]), radius, rms, n,
                             sigma, t_beam)
    n = sum(g[5] for g in group)
    centre = np.array([sum(g[k] * g[5] for g in group) / n for k in range(3)])
    axis = np.array([0.0, 0.0, 1.0])
    if max(g[2] for g in group) - min(g[2] for g in group) > 0.05:
        _, _, vt = np.linalg.svd(np.array([g[:3] for g in group]) - centre)
        axis = vt[0] if vt[0][2] > 0 else -vt[0]
    radius = sum(g[3] * g[5] for g in group) / n
    rms = math.sqrt(sum(g[4] ** 2 * g[5] for g in group) / n)
    weight = sum(1.0 / max(g[6], 1e-12) ** 2 for g in group)  # 0: none fixes its centre
    sigma = 1.0 / math.sqrt(weight) if weight > 0 else math.inf
    return TrunkEstimate(centre, axis, radius, rms, n, sigma,
                         sum(g[7] * g[5] for g in group) / n)
