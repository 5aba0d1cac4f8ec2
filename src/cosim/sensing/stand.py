"""Tree stands: trunks as (possibly leaning) cylinders, loaded from TOML or CSV files.

A stand file lists trees in the world frame (m; it is the chassis frame {0} while the
chassis stands at its start pose at the origin, as in the paper's mission): base point
``x``, ``y`` (ground at ``z = ground_z``), breast-height diameter ``dbh`` (m), ``height``
(m), optional lean (``lean`` rad from vertical, ``lean_azimuth`` rad), ``species`` and
``marked`` (true / false: to be felled by a harvest; default true). A TOML stand may give
its strip road, ``[road] start = [x, y], end = [x, y], width`` (m). Generated stands:
:mod:`cosim.sensing.standgen`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from cosim.errors import ModelError
from cosim.paths import load_toml, model_file
from cosim.schema.stand import trees_apart
from cosim.sensing.volume import stem_volume


@dataclass(frozen=True)
class Tree:
    """One standing trunk, approximated by a cylinder of diameter ``dbh`` (m)."""

    name: str
    x: float
    y: float
    dbh: float
    height: float
    lean: float = 0.0
    lean_azimuth: float = 0.0
    species: str = ""
    ground_z: float = 0.0
    marked: bool = True  # to be felled by a harvest

    @property
    def base(self) -> np.ndarray:
        """Trunk base point in {0} (m)."""
        return np.array([self.x, self.y, self.ground_z])

    @property
    def axis(self) -> np.ndarray:
        """Unit vector along the trunk axis, base to top."""
        sl = math.sin(self.lean)
        az = self.lean_azimuth
        return np.array([sl * math.cos(az), sl * math.sin(az), math.cos(self.lean)])

    @property
    def radius(self) -> float:
        """Trunk radius (m)."""
        return 0.5 * self.dbh

    @cached_property
    def cylinder(self) -> tuple[float, ...]:
        """The trunk's cylinder as floats, computed once: base point x, y, z (m), radius
        (m), height (m) and the unit :attr:`axis` x, y, z (for the laser's ray casting)."""
        return (self.x, self.y, self.ground_z, self.radius, self.height,
                *(float(v) for v in self.axis))

    def point_at_height(self, z: float) -> np.ndarray:
        """The trunk's axis point at height ``z`` (m) in {0}."""
        a = self.axis
        return self.base + a * (z - self.ground_z) / a[2]

    def volume(self) -> float:
        """Stem volume (m^3) from diameter and height, :func:`cosim.sensing.volume.stem_volume`
        (Laasasenaho 1982 for pine, spruce, birch; a form factor 0.45 otherwise)."""
        return stem_volume(self.dbh, self.height, self.species)

    def mass(self, density: float = 800.0) -> float:
        """Stem mass (kg) at green-wood ``density`` (kg/m^3; 700-900 for birch/pine/aspen)."""
        return density * self.volume()


@dataclass(frozen=True)
class StripRoad:
    """A straight strip road (m, world frame) from ``start`` to ``end`` (x, y), ``width``
    wide: the machine drives along its centre line, no stem stands on it."""

    start: tuple[float, float]
    end: tuple[float, float]
    width: float = 4.0

    @property
    def length(self) -> float:
        """Length of the centre line (m)."""
        return math.dist(self.start, self.end)

    @property
    def heading(self) -> float:
        """Direction start -> end (rad from the world x axis)."""
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    def point(self, station: float) -> np.ndarray:
        """The centre-line point (x, y) at ``station`` (m from the start)."""
        a = self.heading
        return np.array(self.start) + station * np.array([math.cos(a), math.sin(a)])

    def station(self, xy: np.ndarray) -> float:
        """Station (m) of the centre-line point nearest ``xy`` (not clipped to the road)."""
        a = self.heading
        return float((np.asarray(xy)[:2] - self.start) @ [math.cos(a), math.sin(a)])

    def offset(self, xy: np.ndarray) -> float:
        """Signed distance (m) of ``xy`` from the centre line, positive on the left."""
        a = self.heading
        return float((np.asarray(xy)[:2] - self.start) @ [-math.sin(a), math.cos(a)])


@dataclass
class Stand:
    """A tree stand: the trees the harvester works on, in the world frame, and the strip
    road it is opened by (None: the machine stands still)."""

    trees: list[Tree] = field(default_factory=list)
    source: str = ""
    road: StripRoad | None = None

    def __len__(self) -> int:
        return len(self.trees)

    def standing(self, felled: set[str]) -> list[Tree]:
        """Trees not yet felled."""
        return [t for t in self.trees if t.name not in felled]

    def marked(self) -> list[Tree]:
        """Trees marked for felling."""
        return [t for t in self.trees if t.marked]

    def by_name(self, name: str) -> Tree:
        """The tree called ``name``."""
        for t in self.trees:
            if t.name == name:
                return t
        known = ", ".join(t.name for t in self.trees)
        raise ModelError(f"stand {self.source!r} has no tree {name!r} (trees: {known})")


_REQUIRED = ("x", "y", "dbh", "height")
_LIMITS = {"dbh": (0.03, 1.5), "height": (1.0, 50.0), "lean": (0.0, 0.5)}


def _tree_from_record(rec: dict, index: int, source: str, ground_z: float) -> Tree:
    where = f"{source}: tree #{index + 1}"
    missing = [k for k in _REQUIRED if k not in rec or rec[k] in ("", None)]
    if missing:
        raise ModelError(f"{where} lacks {', '.join(missing)} (each tree needs x, y, dbh, height)")
    vals: dict[str, float] = {}
    for key in ("x", "y", "dbh", "height", "lean", "lean_azimuth"):
        if key in rec and rec[key] not in ("", None):
            try:
                vals[key] = float(rec[key])
            except (TypeError, ValueError):
                raise ModelError(f"{where}: {key}={rec[key]!r} is not a number") from None
            if not math.isfinite(vals[key]):
                raise ModelError(f"{where}: {key} must be finite, got {rec[key]!r}")
    for key, (lo, hi) in _LIMITS.items():
        if key in vals and not lo <= vals[key] <= hi:
            raise ModelError(f"{where}: {key}={vals[key]} outside [{lo}, {hi}] (SI units: m, rad)")
    name = str(rec.get("name") or f"tree{index + 1}")
    marked = rec.get("marked", True)
    if isinstance(marked, str):
        if marked.strip().lower() not in ("", "1", "0", "true", "false", "yes", "no"):
            raise ModelError(f"{where}: marked={marked!r} must be true or false")
        marked = marked.strip().lower() in ("", "1", "true", "yes")
    return Tree(name=name, species=str(rec.get("species", "")), ground_z=ground_z,
                marked=bool(marked), **vals)


def _road(table: dict | None, source: str) -> StripRoad | None:
    """The ``[road]`` table of a stand file, if any."""
    if table is None:
        return None
    try:
        start, end = (tuple(float(v) for v in table[k]) for k in ("start", "end"))
        width = float(table.get("width", 4.0))
    except (KeyError, TypeError, ValueError):
        raise ModelError(f"{source}: [road] needs start = [x, y], end = [x, y] (m) and "
                         "optionally width (m)") from None
    if len(start) != 2 or len(end) != 2 or math.dist(start, end) <= 0 or width <= 0:
        raise ModelError(f"{source}: [road] start and end must be distinct points [x, y] "
                         "(m), width > 0 m")
    return StripRoad(start, end, width)


def load_stand(path: str | Path) -> Stand:
    """Load a stand from a ``.toml`` (``[[tree]]`` tables, checked against
    :mod:`cosim.schema.stand`) or ``.csv`` (header row) file; trees must not overlap."""
    p = model_file(str(path))
    if p.suffix == ".csv":
        try:
            with p.open(newline="") as f:
                records = list(csv.DictReader(f))
        except (csv.Error, UnicodeDecodeError) as exc:
            raise ModelError(f"stand file {p} is not valid: {exc}") from None
        ground_z, road = 0.0, None
    else:
        data = load_toml(p, "stand file")[0]
        records = data["tree"]
        ground_z = float(data.get("ground_z", 0.0))
        road = _road(data.get("road"), p.name)
    if not records:
        raise ModelError(f"stand file {p} holds no trees (add [[tree]] tables or CSV rows)")
    trees = [_tree_from_record(r, i, p.name, ground_z) for i, r in enumerate(records)]
    names = [t.name for t in trees]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ModelError(f"stand file {p}: tree names must be unique, repeated: {sorted(dup)}")
    apart = trees_apart({"tree": [vars(t) for t in trees]}, lambda _key: str(p))
    if apart:
        raise ModelError(apart[0])
    return Stand(trees=trees, source=str(p), road=road)


def save_stand_csv(stand: Stand, path: str | Path) -> Path:
    """Write ``stand``'s trees as a CSV stand file that :func:`load_stand` reads back."""
    p = Path(path)
    keys = ("name", "species", "x", "y", "dbh", "height", "lean", "lean_azimuth", "marked")
    with p.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for t in stand.trees:
            w.writerow([t.name, t.species] + [repr(float(getattr(t, k))) for k in keys[2:8]]
                       + [str(t.marked).lower()])
    return p
