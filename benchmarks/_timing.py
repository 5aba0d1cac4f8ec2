"""Timing discipline shared by the benchmarks: warm up, repeat, interleave the
compared variants (A B C A B C ... so a slow spell of a shared machine hits all of them),
report the median with the min-max range, and take every figure of a row from one run
(the run whose headline figure is the median), never the minimum of each column.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass
class Runs:
    """The repeated runs of one variant: ``values`` the headline figure of each run,
    ``details`` whatever else each run returned (same order)."""

    values: list[float]
    details: list[Any]

    @property
    def median(self) -> float:
        return statistics.median(self.values)

    @property
    def low(self) -> float:
        return min(self.values)

    @property
    def high(self) -> float:
        return max(self.values)

    @property
    def median_run(self) -> Any:
        """The details of the run whose headline figure is the median (the lower middle
        one for an even count), so a row's figures all come from one run."""
        order = sorted(range(len(self.values)), key=self.values.__getitem__)
        return self.details[order[(len(order) - 1) // 2]]

    def fmt(self, unit: str = "", digits: int = 1) -> str:
        return (f"{self.median:.{digits}f}{unit} [{self.low:.{digits}f}-"
                f"{self.high:.{digits}f}]")  # fmt: skip


def interleaved(variants: dict[str, Callable[[], Any]], repeats: int, warmup: int = 1,
                key: Callable[[Any], float] | None = None) -> dict[str, Runs]:
    """Run each variant ``warmup`` times (discarded), then ``repeats`` rounds of all
    variants in turn. A variant returns its headline figure, or details from which ``key``
    takes it."""
    key = key or (lambda r: float(r))
    for _ in range(warmup):
        for fn in variants.values():
            fn()
    out = {name: Runs([], []) for name in variants}
    for _ in range(repeats):
        for name, fn in variants.items():
            r = fn()
            out[name].values.append(key(r))
            out[name].details.append(r)
    return out


def header(repeats: int, warmup: int) -> str:
    return (f"median [min-max] of {repeats} interleaved runs after {warmup} warm-up "
            "run(s); every figure of a row from the median run")

