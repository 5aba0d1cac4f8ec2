"""A 2D (optionally multi-layer) laser scanner on the harvesting head, by ray casting.

Beams fan out in the sensor's x-y plane (x forward) from ``-fov/2`` to ``+fov/2``; extra
layers tilt the fan by elevation angles about the sensor's y axis. Trunks are finite
cylinders (see :mod:`cosim.sensing.stand`); the ground is the plane ``z = ground_z``.
Ranges carry Gaussian noise and random drop-outs, as a real scanner's do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cosim.sensing.stand import Stand


@dataclass
class Scan:
    """One scan: per beam the layer elevation (rad), azimuth (rad), range (m, NaN = no
    return), the hit id (-1 ground, -2 none, else tree index) and the points in {0} (m)."""

    elevation: np.ndarray
    azimuth: np.ndarray
    range: np.ndarray
    hit: np.ndarray
    points_world: np.ndarray
    sensor_pose: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Mask of beams that returned."""
        return np.isfinite(self.range)


@dataclass
class LaserScanner:
    """Scanner parameters: field of view ``fov`` (rad), angular ``resolution`` (rad),
    ``max_range`` (m), range noise ``sigma`` (m), ``dropout`` probability, layer
    ``elevations`` (rad)."""

    fov: float = np.deg2rad(180.0)
    resolution: float = np.deg2rad(0.25)
    max_range: float = 15.0
    sigma: float = 0.01
    dropout: float = 0.01
    elevations: tuple[float, ...] = (0.0,)
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name, lo, hi in (("fov", 1e-3, 2 * np.pi), ("resolution", 1e-5, 0.5),
                             ("max_range", 0.1, 200.0), ("sigma", 0.0, 1.0),
                             ("dropout", 0.0, 0.99)):
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise ValueError(f"laser scanner {name}={v} outside [{lo}, {hi}] (SI units)")
        self._rng = np.random.default_rng(self.seed)
        n = int(round(self.fov / self.resolution)) + 1
        az = np.linspace(-self.fov / 2, self.fov / 2, n)
        el = np.asarray(self.elevations, dtype=float)
        self._el, self._az = (a.ravel() for a in np.meshgrid(el, az, indexing="ij"))
        # beam directions in the sensor frame
        self._dirs_sensor = np.stack(
            [np.cos(self._el) * np.cos(self._az), np.cos(self._el) * np.sin(self._az),
             np.sin(self._el)], axis=1)

    def scan(self, sensor_pose: np.ndarray, stand: Stand, ground_z: float = 0.0,
             exclude: set[str] | frozenset[str] = frozenset()) -> Scan:
        """Cast all beams from ``sensor_pose`` (4x4 in {0}) against ``stand`` (trees named in
        ``exclude`` are skipped, e.g. felled ones)."""
        R, o = sensor_pose[:3, :3], sensor_pose[:3, 3]
        d = self._dirs_sensor @ R.T
        t_best = np.full(len(d), np.inf)
        hit = np.full(len(d), -2, dtype=int)
        # ground plane
        with np.errstate(divide="ignore", invalid="ignore"):
            tg = (ground_z - o[2]) / d[:, 2]
        ok = (tg > 0) & np.isfinite(tg)
        t_best[ok], hit[ok] = tg[ok], -1
        for k, tree in enumerate(stand.trees):
            if tree.name in exclude:
                continue
            # no beam reaches a trunk whose nearest point is beyond max_range
            reach = self.max_range + tree.radius + tree.height * math.sin(tree.lean)
            if abs(tree.x - o[0]) > reach or abs(tree.y - o[1]) > reach:
                continue
            t = _ray_cylinder(o, d, tree.base, tree.axis, tree.radius, tree.height)
            closer = t < t_best
            t_best[closer], hit[closer] = t[closer], k
        rng = t_best.copy()
        rng[rng > self.max_range] = np.nan
        hit[~np.isfinite(rng)] = -2
        if self.sigma > 0:
            rng = rng + self._rng.normal(0.0, self.sigma, len(rng))
        if self.dropout > 0:
            rng[self._rng.random(len(rng)) < self.dropout] = np.nan
        pts = o + d * rng[:, None]
        return Scan(self._el, self._az, rng, hit, pts, sensor_pose.copy())


def _ray_cylinder(o: np.ndarray, d: np.ndarray, base: np.ndarray, axis: np.ndarray,
                  radius: float, height: float) -> np.ndarray:
    """Distance along unit rays ``o + t d`` to the first hit of a finite cylinder (inf if none)."""
    w = o - base
    dp = d - np.outer(d @ axis, axis)
    wp = w - (w @ axis) * axis
    A = np.einsum("ij,ij->i", dp, dp)
    B = 2.0 * dp @ wp
    C = wp @ wp - radius**2
    disc = B * B - 4 * A * C
    t = np.full(len(d), np.inf)
    ok = (disc >= 0) & (A > 1e-12)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (-B - sq) / (2 * A)
    h = w @ axis + t0 * (d @ axis)
    good = ok & (t0 > 0) & (h >= 0) & (h <= height)
    t[good] = t0[good]
    return t
