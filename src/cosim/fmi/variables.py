"""FMU variables by type: which FMI types are ports (real, float, int, bool, text), the
ranges integers are held within, the sizes of FMI 3 arrays and start values as numbers."""

from __future__ import annotations

from typing import Any

from cosim.errors import ModelError

KINDS = {"Real": "real", "Float64": "real", "Float32": "float", "Integer": "int",
         "Enumeration": "int", **{t: "int" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32",
         "UInt32", "Int64", "UInt64")}, "Boolean": "bool", "String": "text",
         "Binary": "text"}  # fmt: skip


INT_RANGE = {t: ((-(2 ** (b - 1)), 2 ** (b - 1) - 1) if t[0] == "I" else (0, 2**b - 1))
             for t, b in (("Int8", 8), ("UInt8", 8), ("Int16", 16), ("UInt16", 16),
                          ("Int32", 32), ("UInt32", 32), ("Int64", 64), ("UInt64", 64))}
INT_RANGE["Integer"] = INT_RANGE["Enumeration"] = INT_RANGE["Int32"]


def kind_of(fmi_type: str) -> str | None:
    """real (the Float64 fast path), float, int, bool, text or None (not supported)."""
    return KINDS.get(fmi_type)


def array_size(v: Any, theirs: dict[str, Any]) -> int | None:
    """Number of elements of an FMI 3 array variable (None: a scalar)."""
    dims = getattr(v, "dimensions", None) or []
    if not dims:
        return None
    n = 1
    for d in dims:
        if d.start is not None:
            n *= int(d.start)
        else:
            ref = d.variable if d.variable is not None else next(
                (w for w in theirs.values() if w.valueReference == d.valueReference), None)
            if ref is None or ref.start is None:
                raise ModelError(f"array variable {v.name!r}: dimension without a size "
                                 "(structural parameter without start)")
            n *= int(ref.start)
    return n


def start_values(v: Any, n: int) -> list[float]:
    """Start values of a variable's elements as numbers (0 where none)."""
    if v.start is None or v.start == "":
        return [0.0] * n
    parts = str(v.start).split()
    if v.type == "Boolean":
        vals = [1.0 if x in ("true", "1") else 0.0 for x in parts]
    else:
        try:
            vals = [float(x) for x in parts]
        except ValueError:
            raise ModelError(f"variable {v.name!r}: start {v.start!r} is not numeric") from None
    if len(vals) == 1 and n > 1:
        vals *= n
    if len(vals) != n:
        raise ModelError(f"variable {v.name!r}: {len(vals)} start values for {n} elements")
    return vals
