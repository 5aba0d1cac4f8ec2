"""Port maps: a vendor FMU's variables as our ports and parameters, each entry a name or a
table ``{name, unit, scale, offset}`` meaning ``ours = scale * SI(theirs) + offset``; and
parameter values given as a number or ``"210 bar"``."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.master.units import UNITS

MAP_KEYS = ("name", "unit", "scale", "offset")
SLOPE_UNITS = {("N", "m/s"): "N/m", ("N.m", "rad/s"): "N.m/rad"}


@dataclasses.dataclass(frozen=True)
class PortMap:
    """One ``port_map`` entry: our port or parameter is ``scale * SI(name) + offset``."""

    name: str
    unit: str | None = None
    scale: float = 1.0
    offset: float = 0.0


def known_unit(unit: Any, where: str) -> str:
    if not isinstance(unit, str) or unit not in UNITS:
        raise ModelError(f"{where}: unknown unit {unit!r}; use one of "
                         + ", ".join(sorted(u for u in UNITS if u)))
    return unit


def parse_port_map(comp: str, port_map: dict[str, Any]) -> dict[str, PortMap]:
    """``port_map`` entries (a name, or a table with ``name``, ``unit``, ``scale``,
    ``offset``) as :class:`PortMap`; bad entries raise one :class:`ModelError` each."""
    out = {}
    for ours, entry in port_map.items():
        where = f"{comp}: port_map entry {ours!r}"
        if isinstance(entry, PortMap):
            out[ours] = entry
            continue
        if isinstance(entry, str):
            entry = {"name": entry}
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise ModelError(f"{where} must be the FMU's variable name or a table "
                             '{name = "theirs", unit = "mm", scale = -1, offset = 0.9}')
        bad = [k for k in entry if k not in MAP_KEYS]
        if bad:
            raise ModelError(f"{where}: unknown key {bad[0]!r} (keys: {', '.join(MAP_KEYS)})")
        unit = entry.get("unit")
        if unit is not None:
            known_unit(unit, where)
        try:
            scale, offset = float(entry.get("scale", 1.0)), float(entry.get("offset", 0.0))
        except (TypeError, ValueError, OverflowError):
            scale = offset = math.nan
        if not (math.isfinite(scale) and math.isfinite(offset) and scale != 0.0):
            raise ModelError(f"{where}: scale and offset must be finite numbers, the scale "
                             f"not 0 (got scale = {entry.get('scale', 1.0)!r}, offset = "
                             f"{entry.get('offset', 0.0)!r})")
        if scale == 0.0 or not np.isfinite(scale) or not np.isfinite(offset):
            raise ModelError(f"{where}: scale must be a finite non-zero number, offset finite")
        out[ours] = PortMap(entry["name"], unit, scale, offset)
    return out


def parse_quantity(value: Any, where: str) -> tuple[float, str | None]:
    """A number, or a string ``"210 bar"``: (value, unit or None); :class:`ModelError`
    naming ``where`` unless the number is finite."""
    if isinstance(value, bool):
        return float(value), None
    unit = None
    try:
        if isinstance(value, int | float):
            x = float(value)
        elif isinstance(value, str):
            num, _, unit = value.strip().partition(" ")
            x = float(num)
        else:
            raise ValueError(value)
    except (ValueError, OverflowError):  # OverflowError: an integer beyond every float
        raise ModelError(f"{where}: {value!r} is not a number or 'number unit' "
                         "(e.g. '210 bar')") from None
    if not math.isfinite(x):
        raise ModelError(f"{where}: {value!r} is not a finite number; give its value")
    return x, (known_unit(unit.strip(), where) if unit and unit.strip() else None)
