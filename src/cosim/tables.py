"""Reading numbers out of model-file tables, with errors that name the table and key."""

from __future__ import annotations

import numpy as np

from cosim.errors import ModelError


def number_array(table: dict, key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    """``table[key]`` as a finite float array of ``shape``; :class:`ModelError` naming
    ``where.key`` when it is missing, not numeric, of another shape or not finite."""
    if key not in table:
        raise ModelError(f"{where}: missing key {key!r}; add numbers of shape {shape} "
                         "(see models/harvester.toml)")
    try:
        arr = np.asarray(table[key], dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{where}.{key}: expected numbers of shape {shape}, "
                         f"got {table[key]!r}") from exc
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ModelError(f"{where}.{key}: expected finite numbers of shape {shape}, "
                         f"got {table[key]!r}")
    return arr
