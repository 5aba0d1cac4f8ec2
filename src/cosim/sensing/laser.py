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

from cosim.sensing.stand import Stand, Tree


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
        # beam directions in the sensor frame, (3, n)
        self._dirs_sensor = np.stack(
            [np.cos(self._el) * np.cos(self._az), np.cos(self._el) * np.sin(self._az),
             np.sin(self._el)])
        self._no_return = np.full(len(self._el), np.inf), np.full(len(self._el), -2)

    def scan(self, sensor_pose: np.ndarray, stand: Stand, ground_z: float = 0.0,
             exclude: set[str] | frozenset[str] = frozenset()) -> Scan:
        """Cast all beams from ``sensor_pose`` (4x4 in {0}) against ``stand`` (trees named in
        ``exclude`` are skipped, e.g. felled ones)."""
        R, o = sensor_pose[:3, :3], sensor_pose[:3, 3]
        d = R @ self._dirs_sensor  # (3, n) in {0}
        n = d.shape[1]
        rng, hit = (a.copy() for a in self._no_return)  # distance to the first hit (m)
        # ground plane: the beams heading towards it
        down = np.flatnonzero(d[2] * (ground_z - o[2]) > 0)
        if len(down):
            rng[down], hit[down] = (ground_z - o[2]) / d[2, down], -1
        # no beam reaches a trunk whose nearest point is beyond max_range
        ox, oy = float(o[0]), float(o[1])
        near = [k for k, tree in enumerate(stand.trees) if tree.name not in exclude
                and max(abs(tree.x - ox), abs(tree.y - oy))
                <= self.max_range + tree.radius + tree.height * math.sin(tree.lean)]
        if near:
            beam, k, t = _ray_cylinders(o, d, [stand.trees[k] for k in near])
            # each beam's nearest hit, where nearer than the ground (the last of equally
            # near trunks)
            np.minimum.at(rng, beam, t)
            won = t == rng[beam]
            hit[beam[won]] = np.array(near)[k[won]]
        far = np.flatnonzero(rng > self.max_range)
        rng[far], hit[far] = np.nan, -2
        if self.sigma > 0:
            rng += self._rng.normal(0.0, self.sigma, n)
        if self.dropout > 0:
            rng[self._rng.random(n) < self.dropout] = np.nan
        d *= rng
        d += o[:, None]
        return Scan(self._el, self._az, rng, hit, d.T, sensor_pose.copy())


def _ray_cylinders(o: np.ndarray, d: np.ndarray, trees: list[Tree],
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where unit rays ``o + t d`` (``d`` (3, n)) enter the finite cylinders ``trees``:
    ray index, cylinder index (into ``trees``) and distance ``t`` (m) of each entry."""
    g = np.array([tree.cylinder for tree in trees])
    axis, w = g[:, 5:], o - g[:, :3]  # w: base to ray origin
    wa = (w * axis).sum(axis=1)
    wp = w - wa[:, None] * axis  # normal to the axis
    # |d_p|^2 t^2 + 2 (d_p . w_p) t + |w_p|^2 - r^2 = 0 with d_p = d - (d . a) a, where
    # |d_p|^2 = 1 - (d . a)^2 and d_p . w_p = d . w_p (a . w_p = 0); (k, n): a row a trunk
    k, n = len(trees), d.shape[1]
    proj = np.concatenate([axis, wp]) @ d
    da, dw = proj[:k], proj[k:]
    A = 1.0 - da * da
    q = dw * dw - A * ((wp * wp).sum(axis=1) - g[:, 3] ** 2)[:, None]  # discriminant / 4
    pair = np.flatnonzero(q >= 0)  # the rays through the infinite cylinders
    A, da, dw, q = A.take(pair), da.take(pair), dw.take(pair), q.take(pair)
    j, i = np.divmod(pair, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-dw - np.sqrt(q)) / A
    h = wa[j] + t * da  # entry height along the axis
    good = np.flatnonzero((A > 1e-12) & (t > 0) & (h >= 0) & (h <= g[j, 4]))
    return i[good], j[good], t[good]
