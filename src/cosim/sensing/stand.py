"""Tree stands: trunks as (possibly leaning) cylinders, loaded from TOML or CSV files.

A stand file lists trees in the chassis frame {0} (m): base point ``x``, ``y`` (ground at
``z = ground_z``), breast-height diameter ``dbh`` (m), ``height`` (m), optional lean
(``lean`` rad from vertical, ``lean_azimuth`` rad) and ``species``.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.errors import ModelError
from cosim.paths import model_file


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

    def point_at_height(self, z: float) -> np.ndarray:
        """The trunk's axis point at height ``z`` (m) in {0}."""
        a = self.axis
        return self.base + a * (z - self.ground_z) / a[2]

    def volume(self) -> float:
        """Stem volume (m^3) by a form factor 0.45 on the cylinder (a common taper value)."""
        return 0.45 * math.pi * self.radius**2 * self.height

    def mass(self, density: float = 800.0) -> float:
        """Stem mass (kg) at green-wood ``density`` (kg/m^3; 700-900 for birch/pine/aspen)."""
        return density * self.volume()


@dataclass
class Stand:
    """A tree stand: the trees the harvester works on, in the chassis frame {0}."""

    trees: list[Tree] = field(default_factory=list)
    source: str = ""

    def __len__(self) -> int:
        return len(self.trees)

    def standing(self, felled: set[str]) -> list[Tree]:
        """Trees not yet felled."""
        return [t for t in self.trees if t.name not in felled]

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
    return Tree(name=name, species=str(rec.get("species", "")), ground_z=ground_z, **vals)


def load_stand(path: str | Path) -> Stand:
    """Load a stand from a ``.toml`` (``[[tree]]`` tables) or ``.csv`` (header row) file."""
    p = model_file(str(path))
    try:
        if p.suffix == ".csv":
            with p.open(newline="") as f:
                records = list(csv.DictReader(f))
            ground_z = 0.0
        else:
            data = tomllib.loads(p.read_text())
            records = data.get("tree", [])
            ground_z = float(data.get("ground_z", 0.0))
    except (tomllib.TOMLDecodeError, csv.Error, UnicodeDecodeError) as exc:
        raise ModelError(f"stand file {p} is not valid: {exc}") from None
    if not records:
        raise ModelError(f"stand file {p} holds no trees (add [[tree]] tables or CSV rows)")
    trees = [_tree_from_record(r, i, p.name, ground_z) for i, r in enumerate(records)]
    names = [t.name for t in trees]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ModelError(f"stand file {p}: tree names must be unique, repeated: {sorted(dup)}")
    return Stand(trees=trees, source=str(p))
