"""A 2D (optionally multi-layer) laser scanner on the harvesting head, by ray casting.

Beams fan out in the sensor's x-y plane (x forward) from ``-fov/2`` to ``+fov/2``; extra
layers tilt the fan by elevation angles about the sensor's y axis. Trunks are finite
cylinders (see :mod:`cosim.sensing.stand`); the ground is the plane ``z = ground_z``.
Ranges carry Gaussian noise and random drop-outs, as a real scanner's do; returns nearer
than ``min_range`` are none (the receiver is blind there). A beam is a cone of full angle
``divergence`` from an exit spot ``spot`` wide, cast as its centre ray and its two edge
rays: the range reported along the centre direction is the mean range of those of the
three that hit what the nearest hit (the echo's energy centroid; a beam partly on a stem
reports the stem's range off its silhouette, the mixed edge pixels of a real scan). A
scan takes ``scan_time``: the beams sweep from the first azimuth to the last while the
sensor moves at the ``velocity`` given to
:meth:`LaserScanner.scan`, and the points are placed from the pose at the end of the scan
(``Scan.t_beam``: each beam's time before that end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cosim.sensing.raycast import cast_scan, place_returns
from cosim.sensing.stand import Stand

_NONE = np.empty(0)  # no noise or drop-outs drawn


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
    t_beam: np.ndarray
    #: the beam's footprint: full divergence (rad) and exit spot diameter (m)
    footprint: tuple[float, float] = (0.0, 0.0)

    @property
    def valid(self) -> np.ndarray:
        """Mask of beams that returned."""
        return np.isfinite(self.range)


@dataclass
class LaserScanner:
    """Scanner parameters: field of view ``fov`` (rad), angular ``resolution`` (rad),
    ``max_range`` and ``min_range`` (m), range noise ``sigma`` (m), ``dropout``
    probability, layer ``elevations`` (rad), beam ``divergence`` (rad, full angle), exit
    ``spot`` diameter (m) and ``scan_time`` (s, first to last beam)."""

    fov: float = np.deg2rad(180.0)
    resolution: float = np.deg2rad(0.25)
    max_range: float = 15.0
    sigma: float = 0.01
    dropout: float = 0.01
    elevations: tuple[float, ...] = (0.0,)
    seed: int = 0
    min_range: float = 0.05
    divergence: float = 0.0
    spot: float = 0.0
    scan_time: float = 0.0
    _rng: np.random.Generator = field(init=False, repr=False)
    _trunks_key: tuple | None = field(default=None, init=False, repr=False)
    _trunks_arrays: tuple = field(default=(), init=False, repr=False)

    def __post_init__(self) -> None:
        for name, lo, hi in (("fov", 1e-3, 2 * np.pi), ("resolution", 1e-5, 0.5),
                             ("max_range", 0.1, 200.0), ("sigma", 0.0, 1.0),
                             ("dropout", 0.0, 0.99), ("min_range", 0.0, 10.0),
                             ("divergence", 0.0, 0.1), ("spot", 0.0, 0.1),
                             ("scan_time", 0.0, 1.0)):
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
        # the beams in sweep order (azimuth within each layer): their times before the end
        frac = (self._az + self.fov / 2) / self.fov
        self._t_beam = (frac - 1.0) * self.scan_time
        # the beam cone's edge rays (azimuth +- divergence / 2, exit spot +- spot / 2): their
        # directions and exit offsets (2, 3, n) in the sensor frame; (0, 3, n) for a thin beam
        half = self.divergence / 2
        sides = () if half == 0 and self.spot == 0 else (-1.0, 1.0)
        self._edge_rays = tuple(np.array(rays, float).reshape(-1, 3, len(self._el)) for rays in (
            [np.stack([np.cos(self._el) * np.cos(self._az + s * half),
                       np.cos(self._el) * np.sin(self._az + s * half), np.sin(self._el)])
             for s in sides],
            [s * self.spot / 2 * np.stack([-np.sin(self._az), np.cos(self._az),
                                           np.zeros_like(self._az)]) for s in sides]))

    @classmethod
    def from_table(cls, sens: dict) -> LaserScanner:
        """The scanner of a scenario's ``[sensing]`` table (SI units; defaults: a SICK
        LMS1xx-class 2D scanner, see docs/sensing.md)."""
        return cls(fov=float(sens.get("fov", np.pi)),
                   resolution=float(sens.get("resolution", np.deg2rad(0.25))),
                   max_range=float(sens.get("max_range", 15.0)),
                   min_range=float(sens.get("min_range", 0.05)),
                   sigma=float(sens.get("sigma", 0.012)),
                   divergence=float(sens.get("divergence", 0.015)),
                   spot=float(sens.get("spot", 0.008)),
                   scan_time=float(sens.get("scan_time", 0.02)),
                   seed=int(sens.get("seed", 0)))

    def scan(self, sensor_pose: np.ndarray, stand: Stand, ground_z: float = 0.0,
             exclude: set[str] | frozenset[str] = frozenset(),
             velocity: np.ndarray | None = None) -> Scan:
        """Cast all beams from ``sensor_pose`` (4x4 in {0}, at the end of the scan) against
        ``stand`` (trees named in ``exclude`` are skipped, e.g. felled ones); the sensor
        moved at ``velocity`` (m/s, {0}; default still) while the beams swept."""
        R, o = sensor_pose[:3, :3], np.ascontiguousarray(sensor_pose[:3, 3])
        n = self._dirs_sensor.shape[1]
        moving = velocity is not None and self.scan_time > 0
        rng, hit, d = np.empty(n), np.empty(n, np.int64), np.empty((3, n))
        cast_scan(np.ascontiguousarray(R), o,
                  np.asarray(velocity, float) if moving else np.zeros(3), self._dirs_sensor,
                  self._t_beam, *self._edge_rays, *self._trunks(stand, exclude),
                  float(ground_z), self.max_range, rng, hit, d)
        # the noise drawn as NumPy draws it (the same generator calls, in the same order)
        noise = self._rng.normal(0.0, self.sigma, n) if self.sigma > 0 else _NONE
        drop = self._rng.random(n) if self.dropout > 0 else _NONE
        place_returns(rng, hit, d, o, self.min_range, self.max_range, noise, drop,
                      self.dropout)  # placed from the pose at the end of the scan
        return Scan(self._el, self._az, rng, hit, d.T, sensor_pose.copy(), self._t_beam,
                    (self.divergence, self.spot))

    def _trunks(self, stand: Stand, exclude: set[str] | frozenset[str],
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`cast_scan`'s trunks of ``stand`` less those named in ``exclude``: their
        cylinders (k, 8), indexes in the stand (k,) and lean reach (k,; m), made again only
        when the stand's trees or ``exclude`` change."""
        key = (id(stand.trees), len(stand.trees), frozenset(exclude))
        if self._trunks_key != key:
            trees = [(k, t) for k, t in enumerate(stand.trees) if t.name not in exclude]
            self._trunks_key, self._trunks_arrays = key, (
                np.array([t.cylinder for _, t in trees], float).reshape(-1, 8),
                np.array([k for k, _ in trees], np.int64),
                np.array([t.height * math.sin(t.lean) for _, t in trees], float))
        return self._trunks_arrays

