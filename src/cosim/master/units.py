"""Unit strings and their conversion to SI, for checking and scaling connections.

Units are UCUM-like strings ("m", "mm", "m/s", "N", "kN", "Pa", "bar", "MPa", "m3/s",
"l/min", "rad", "deg"). A unit is known when it is in :data:`UNITS`; a connection between
two known units of the same dimension is scaled, between different dimensions it is an
error, and between unknown units it must match literally.
"""

from __future__ import annotations

import math

from cosim.errors import ModelError

# unit -> (dimension, factor to the SI unit of that dimension)
UNITS: dict[str, tuple[str, float]] = {
    "1": ("1", 1.0),
    "": ("1", 1.0),
    "-": ("1", 1.0),  # dimensionless as SimulationX and 20-sim write it
    "%": ("1", 0.01),
    "s": ("s", 1.0),
    "ms": ("s", 1e-3),
    "kg": ("kg", 1.0),
    "t": ("kg", 1e3),
    "m": ("m", 1.0),
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    "km": ("m", 1e3),
    "m/s": ("m/s", 1.0),
    "mm/s": ("m/s", 1e-3),
    "m/s2": ("m/s2", 1.0),
    "rad": ("rad", 1.0),
    "deg": ("rad", math.pi / 180.0),
    "rad/s": ("rad/s", 1.0),
    "deg/s": ("rad/s", math.pi / 180.0),
    "rpm": ("rad/s", 2.0 * math.pi / 60.0),
    "N": ("N", 1.0),
    "kN": ("N", 1e3),
    "N.m": ("N.m", 1.0),
    "Nm": ("N.m", 1.0),
    "kN.m": ("N.m", 1e3),
    "N/m": ("N/m", 1.0),
    "N/mm": ("N/m", 1e3),
    "kN/m": ("N/m", 1e3),
    "N.s/m": ("N.s/m", 1.0),
    "Pa": ("Pa", 1.0),
    "kPa": ("Pa", 1e3),
    "MPa": ("Pa", 1e6),
    "bar": ("Pa", 1e5),
    "m3": ("m3", 1.0),
    "l": ("m3", 1e-3),
    "L": ("m3", 1e-3),
    "cm3": ("m3", 1e-6),
    "m3/s": ("m3/s", 1.0),
    "l/min": ("m3/s", 1e-3 / 60.0),
    "L/min": ("m3/s", 1e-3 / 60.0),
    "W": ("W", 1.0),
    "kW": ("W", 1e3),
    "J": ("J", 1.0),
    "kJ": ("J", 1e3),
}


def is_known(unit: str) -> bool:
    """True if ``unit`` is in the conversion table."""
    return unit in UNITS


def si_factor(unit: str) -> float:
    """Factor that converts a value in ``unit`` to SI (1.0 for unknown units)."""
    return UNITS[unit][1] if unit in UNITS else 1.0


def conversion_factor(src: str, dst: str, what: str) -> float:
    """Factor c with value_dst = c * value_src; ``what`` names the connection for errors."""
    if src == dst:
        return 1.0
    if src in UNITS and dst in UNITS:
        (dim_s, f_s), (dim_d, f_d) = UNITS[src], UNITS[dst]
        if dim_s != dim_d:
            raise ModelError(
                f"unit mismatch in {what}: {src!r} cannot be converted to {dst!r} "
                "(different dimensions); connect ports of the same quantity"
            )
        return f_s / f_d
    unknown = src if src not in UNITS else dst
    raise ModelError(
        f"unit mismatch in {what}: {src!r} vs {dst!r} and {unknown!r} is not a known unit; "
        "declare matching units or use one of " + ", ".join(sorted(u for u in UNITS if u))
    )
