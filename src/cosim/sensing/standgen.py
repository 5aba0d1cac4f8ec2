"""Generated tree stands: a seeded forest strip opened by a strip road.

A rectangle ``length`` (m, along the road) by ``width`` (m, across it) with the strip road
along its centre line (world x axis, from x = 0 to x = ``length``, at y = 0). Trees:

- positions: a hard-core Poisson process, the number of stems Poisson-distributed with
  mean ``density`` (stems/ha) times the forest area (the rectangle less the road corridor,
  ``road_width`` wide, which was cut when the road was opened), uniform positions at least
  ``min_spacing`` (m) apart (sequential inhibition);
- breast-height diameters: a two-parameter Weibull distribution of shape ``dbh_shape``
  and mean ``dbh_mean`` (m), the standard model of diameter distributions (R. L. Bailey,
  T. R. Dell (1973), Quantifying diameter distributions with the Weibull function, Forest
  Science 19:97-104); shape 3-4 for even-aged conifer stands; diameters below ``dbh_min``
  (m) are drawn again (saplings are not harvested);
- heights: Naslund's height curve h = 1.3 + d^2 / (a + b d)^2 (h in m, d in cm; M. Naslund
  (1936), Skogsforsoksanstaltens gallringsforsok i tallskog, Meddelanden fran Statens
  Skogsforsoksanstalt 29; the curve used in Nordic stand models, e.g. J. Siipilehto (1999),
  Silva Fennica 33:281-301), with per-species parameters :data:`NASLUND` and a Gaussian
  residual of ``height_sd`` (m);
- ``marked`` (for felling): the trees within ``marked_within`` (m) of the road centre line.

The same ``seed`` gives the same stand. Volumes: :mod:`cosim.sensing.volume`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.errors import ModelError
from cosim.sensing.stand import Stand, StripRoad, Tree

#: Naslund's a, b (d in cm, h in m) per species. ASSUMED values for mature stands in
#: southern Finland (the published fits vary stand by stand): pine h(20 cm) = 18.0 m,
#: asymptote 1.3 + 1/b^2 = 27 m; spruce h(20 cm) = 18.0 m, asymptote 31 m; birch
#: h(20 cm) = 19.2 m, asymptote 26 m.
NASLUND: dict[str, tuple[float, float]] = {
    "pine": (0.95, 0.197),
    "spruce": (1.23, 0.183),
    "birch": (0.71, 0.201),
}


@dataclass(frozen=True)
class StandSpec:
    """Parameters of a generated stand (see the module docstring); lengths in m, density in
    stems/ha."""

    species: str = "pine"
    length: float = 50.0
    width: float = 20.0
    density: float = 800.0
    dbh_mean: float = 0.20
    dbh_shape: float = 3.5
    dbh_min: float = 0.07
    height_sd: float = 1.0
    min_spacing: float = 1.0
    road_width: float = 4.0
    marked_within: float | None = None
    seed: int = 0

    @classmethod
    def from_table(cls, table: dict, where: str) -> StandSpec:
        """A spec from a scenario's ``[stand]`` table; unknown keys are a :class:`ModelError`."""
        known = set(cls.__dataclass_fields__)
        bad = sorted(set(table) - known)
        if bad:
            raise ModelError(f"{where}: [stand] has unknown keys {bad} (keys: "
                             f"{', '.join(sorted(known))})")
        try:
            spec = cls(**table)
        except TypeError as exc:
            raise ModelError(f"{where}: [stand]: {exc}") from None
        spec.check(where)
        return spec

    def check(self, where: str = "stand") -> None:
        """:class:`ModelError` naming the first parameter out of its range."""
        if self.species not in NASLUND:
            raise ModelError(f"{where}: [stand] species = {self.species!r} unknown (one of "
                             f"{', '.join(NASLUND)})")
        checks = (("length", self.length, 1.0, 1e4), ("width", self.width, 1.0, 1e3),
                  ("density", self.density, 1.0, 2e4), ("dbh_mean", self.dbh_mean, 0.03, 1.0),
                  ("dbh_shape", self.dbh_shape, 1.0, 20.0),
                  ("dbh_min", self.dbh_min, 0.03, self.dbh_mean),
                  ("height_sd", self.height_sd, 0.0, 10.0),
                  ("min_spacing", self.min_spacing, 0.0, 20.0),
                  ("road_width", self.road_width, 0.0, self.width))
        for name, v, lo, hi in checks:
            if not (isinstance(v, int | float) and lo <= v <= hi):
                raise ModelError(f"{where}: [stand] {name} = {v!r} outside [{lo:g}, {hi:g}]")
        if self.min_spacing > 0.0 and self.density * self.min_spacing**2 > 5e3:
            raise ModelError(f"{where}: [stand] density {self.density:g} stems/ha cannot keep "
                             f"min_spacing = {self.min_spacing:g} m; lower either")

    @property
    def forest_area(self) -> float:
        """Area (m^2) where trees stand: the rectangle less the road corridor."""
        return self.length * (self.width - self.road_width)


def naslund_height(dbh: float | np.ndarray, species: str) -> float | np.ndarray:
    """Naslund's height (m) at breast-height diameter ``dbh`` (m) for ``species``."""
    a, b = NASLUND[species]
    d = 100.0 * np.asarray(dbh, dtype=float)
    return 1.3 + d * d / (a + b * d) ** 2


def _positions(spec: StandSpec, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points (x, y) in the forest area, at least ``min_spacing`` apart."""
    half, free = 0.5 * spec.width, 0.5 * spec.road_width
    pts: list[np.ndarray] = []
    tries = 0
    while len(pts) < n:
        tries += 1
        if tries > 1000 * (n + 10):
            raise ModelError(f"stand: could not place {n} stems {spec.min_spacing:g} m apart "
                             "in the area; lower density or min_spacing")
        y = rng.uniform(free, half) * rng.choice((-1.0, 1.0))
        p = np.array([rng.uniform(0.0, spec.length), y])
        if spec.min_spacing > 0 and pts and \
                np.min(np.hypot(*(np.array(pts) - p).T)) < spec.min_spacing:
            continue
        pts.append(p)
    return np.array(pts).reshape(-1, 2)


def generate_stand(spec: StandSpec) -> Stand:
    """A seeded stand after ``spec``, trees named ``t001`` ... in order along the road."""
    spec.check()
    rng = np.random.default_rng(spec.seed)
    n = int(rng.poisson(spec.density * spec.forest_area / 1e4))
    xy = _positions(spec, n, rng)
    scale = spec.dbh_mean / math.gamma(1.0 + 1.0 / spec.dbh_shape)
    dbh = scale * rng.weibull(spec.dbh_shape, n)
    while (small := dbh < spec.dbh_min).any():
        dbh[small] = scale * rng.weibull(spec.dbh_shape, int(small.sum()))
    height = naslund_height(dbh, spec.species) + rng.normal(0.0, spec.height_sd, n)
    height = np.maximum(height, 1.5)
    marked_within = 0.5 * spec.width if spec.marked_within is None else spec.marked_within
    order = np.argsort(xy[:, 0], kind="stable")
    trees = [Tree(name=f"t{k + 1:03d}", x=float(xy[i, 0]), y=float(xy[i, 1]),
                  dbh=float(dbh[i]), height=float(height[i]), species=spec.species,
                  marked=bool(abs(xy[i, 1]) <= marked_within))
             for k, i in enumerate(order)]
    road = StripRoad((0.0, 0.0), (spec.length, 0.0), spec.road_width)
    return Stand(trees=trees, source=f"generated (seed {spec.seed})", road=road)
