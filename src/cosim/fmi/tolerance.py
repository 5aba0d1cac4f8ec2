"""An FMU's relative integration tolerance, as the files and the adapter take it."""

from __future__ import annotations

import math
from typing import Any

from cosim.errors import ModelError


def relative_tolerance(name: str, value: Any) -> float | None:
    """``value`` as an FMU's relative integration tolerance (0 < value < 1), or None;
    ``name`` (a component, a file's table) heads the error message."""
    if value is None:
        return None
    try:
        tol = float(value)
    except (TypeError, ValueError):
        tol = math.nan
    if not 0.0 < tol < 1.0:
        raise ModelError(f"{name}: tolerance = {value!r} must be a relative tolerance between 0 "
                         "and 1 (e.g. 1e-4), or left out for the FMU's default")
    return tol
