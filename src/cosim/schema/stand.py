"""The stand file (``models/stand.toml``; a CSV stand has the same columns): trees in the
world frame and, optionally, the strip road."""

from __future__ import annotations

import math
from typing import Any

from cosim.schema.core import Kind, Where, boolean, number, string, table, vector

TREE = table({
    "name": string("unique name (default tree<k>)"),
    "species": string("species (free text; pine, spruce, birch for generated stands)"),
    "x": number("m", "base point x in {0}", ge=-1e4, le=1e4),
    "y": number("m", "base point y in {0}", ge=-1e4, le=1e4),
    "dbh": number("m", "diameter at breast height (1.3 m)", ge=0.03, le=1.5),
    "height": number("m", "tree height", ge=1.0, le=50.0),
    "lean": number("rad", "lean from vertical", ge=0.0, le=0.5, default=0.0),
    "lean_azimuth": number("rad", "direction of the lean", ge=-2 * math.pi, le=2 * math.pi,
                           default=0.0),
    "marked": boolean("to be felled by a harvest", True),
}, "one tree", required=["x", "y", "dbh", "height"])

SCHEMA = table({
    "ground_z": number("m", "ground height", ge=-1e3, le=1e4, default=0.0),
    "tree": {"type": "array", "items": TREE, "minItems": 1,
             "description": "the trees ([[tree]] tables)"},
    "road": table({"start": vector(2, "m", "road start [x, y]"),
                   "end": vector(2, "m", "road end [x, y]"),
                   "width": number("m", "road width", gt=0.0, le=100.0, default=4.0)},
                  "the strip road", required=["start", "end"]),
}, "a tree stand", required=["tree"])


def overlaps(trees: list[dict[str, Any]]) -> list[tuple[int, int]]:
    """Index pairs of trees whose stems (discs of diameter dbh at their base points)
    overlap; by a sweep along x."""
    order = sorted(range(len(trees)), key=lambda k: trees[k]["x"])
    widest = max((t["dbh"] for t in trees), default=0.0)
    pairs = []
    for a, i in enumerate(order):
        for j in order[a + 1:]:
            if trees[j]["x"] - trees[i]["x"] > widest:
                break
            gap = math.dist((trees[i]["x"], trees[i]["y"]), (trees[j]["x"], trees[j]["y"]))
            if gap < 0.5 * (trees[i]["dbh"] + trees[j]["dbh"]):
                pairs.append((min(i, j), max(i, j)))
    return sorted(pairs)


def trees_apart(data: dict[str, Any], where: Where) -> list[str]:
    """Trees stand apart: no two stems (discs of their dbh at the base points) overlap."""
    trees = data["tree"]
    out = []
    for i, j in overlaps(trees):
        a, b = (trees[k].get("name", f"tree{k + 1}") for k in (i, j))
        gap = math.dist(*((trees[k]["x"], trees[k]["y"]) for k in (i, j)))
        out.append(f"{where('')}: trees {a!r} (#{i + 1}) and {b!r} (#{j + 1}) overlap: stems "
                   f"of {trees[i]['dbh']:g} m and {trees[j]['dbh']:g} m stand {gap:.3g} m "
                   "apart; move one or remove it")
    return out


def _names_unique(data: dict[str, Any], where: Where) -> list[str]:
    """Tree names are unique."""
    names = [t.get("name", f"tree{k + 1}") for k, t in enumerate(data["tree"])]
    dup = sorted({n for n in names if names.count(n) > 1})
    return [f"{where('')}: tree names must be unique; repeated: {', '.join(dup)}"] if dup else []


def _road(data: dict[str, Any], where: Where) -> list[str]:
    """The road's start and end differ."""
    road = data.get("road")
    if road and math.dist(road["start"], road["end"]) <= 0:
        return [f"{where('road.end')}: the road's end equals its start; give two distinct "
                "points"]
    return []


KIND = Kind("stand", "stand file", SCHEMA, (_names_unique, trees_apart, _road),
            example="models/stand.toml")
