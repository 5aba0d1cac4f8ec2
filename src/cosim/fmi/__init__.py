"""FMI import: any FMI 1.0 / 2.0 / 3.0 FMU, co-simulation or Model Exchange (integrated by
CVODE), as a cosim component (fmpy), port maps from our names to a vendor FMU's (units,
signs, offsets), out-of-process workers. Knows nothing of hydraulics."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from cosim.errors import ModelError

ISOLATE_ENV = "COSIM_ISOLATE_FMUS"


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


def make_fmu(name: str, path: str | Path, parameters: dict[str, Any] | None = None, *,
             isolate: bool | None = None, timeout: float | None = None,
             **kwargs: Any) -> Any:
    """An :class:`~cosim.fmi.fmu.FMUComponent`, or with ``isolate`` (default: the
    environment variable ``COSIM_ISOLATE_FMUS`` = 1, the global switch) an
    :class:`~cosim.fmi.worker.IsolatedFMU` in a worker process with a per-call ``timeout``
    (s, default 60)."""
    if isolate is None:
        isolate = os.environ.get(ISOLATE_ENV, "0").strip().lower() in ("1", "true", "yes")
    if not isinstance(isolate, bool):
        raise ModelError(f"{name}: isolate must be true or false, got {isolate!r}")
    if isolate:
        from cosim.fmi.worker import DEFAULT_TIMEOUT, IsolatedFMU

        return IsolatedFMU(name, path, parameters,
                           timeout=DEFAULT_TIMEOUT if timeout is None else timeout, **kwargs)
    if timeout is not None:
        raise ModelError(f"{name}: timeout needs isolate = true (an FMU in this process "
                         "cannot be stopped in a call)")
    from cosim.fmi.fmu import FMUComponent

    return FMUComponent(name, path, parameters, **kwargs)
