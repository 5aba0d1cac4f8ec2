"""Before a run: the macro steps, recorded rows, disk and memory it will need, and a warning
for each past its threshold (a mistyped stop time or step shows before hours are spent).

The disk is what signals.csv (about :data:`CSV_BYTES` a value) and signals.parquet (8 bytes
a value, before compression) take; the memory is the recorder's: its block and one Parquet
row group when it streams to a run folder (flat, however long the run), every row when it
keeps them in memory.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

STEPS_WARN = 10_000_000  # macro steps
DISK_WARN = 10e9  # bytes, or more than the free space of the run folder's disk
MEMORY_SHARE = 0.25  # of the physical memory
CSV_BYTES = 16  # bytes a value in signals.csv ("%.12g" and a comma, typically)


@dataclass(frozen=True)
class Preflight:
    """What a run will need: ``steps`` macro steps, ``rows`` recorded rows of ``columns``
    values, ``disk_bytes`` in the run folder (``free_bytes`` free there; None: no folder)
    and ``memory_bytes`` for the recorder."""

    steps: int
    rows: int
    columns: int
    disk_bytes: int
    memory_bytes: int
    free_bytes: int | None

    def warnings(self) -> list[str]:
        """One line per need past its threshold, naming the fix."""
        out = []
        if self.steps > STEPS_WARN:
            out.append(f"this run takes {self.steps:.3g} macro steps; check the stop time and "
                       "the step (simulation.stop_time and simulation.step; cosim run: --set "
                       "simulation.stop_time=..., --step; cosim simulate: --stop, --step) if "
                       "that is not meant")
        if self.free_bytes is not None and self.disk_bytes > self.free_bytes:
            out.append(f"the results need about {_size(self.disk_bytes)} and the run folder's "
                       f"disk has {_size(self.free_bytes)} free; the run will end 'failed' "
                       "when it fills: free space, give --out on another disk, or record "
                       "fewer signals or a longer [recorder] interval")
        elif self.disk_bytes > DISK_WARN:
            out.append(f"the results will take about {_size(self.disk_bytes)} of disk; record "
                       "fewer signals or a longer [recorder] interval if that is too much")
        total = _physical_memory()
        if total and self.memory_bytes > MEMORY_SHARE * total:
            out.append(f"the recorder will hold about {_size(self.memory_bytes)} in memory "
                       f"({_size(total)} installed); give the run a folder (--out)")
        return out

    def as_dict(self) -> dict[str, int | None]:
        """For run.json."""
        return asdict(self)


def preflight(t0: float, stop: float, step: float, columns: int, interval: float | None,
              folder: Path | None, buffer_rows: int = 0) -> Preflight:
    """The needs of a run from ``t0`` to ``stop`` (s) at macro step ``step`` (s) recording
    ``columns`` values a row (time included) every ``interval`` s (None: every step) into
    ``folder`` (None: in memory); ``buffer_rows``: the rows the recorder holds when it
    streams (its block and a Parquet row group)."""
    span = max(0.0, stop - t0)
    steps = math.ceil(span / step - 1e-9) if step > 0 else 0
    rows = steps + 1 if interval is None else min(steps, math.ceil(span / interval - 1e-9)) + 1
    values = rows * columns
    free = None
    if folder is not None:
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            free = None
    memory = (buffer_rows if folder is not None else rows) * columns * 8
    return Preflight(steps, rows, columns, values * (CSV_BYTES + 8) if folder else 0, memory,
                     free)


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB"):
        if n < 1000:
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} GB"
