"""Parameter sweeps for design studies: many runs, locally in processes or on Dask.

A :class:`Sweep` expands parameter values into cases (full grid or zipped lists); a case
is a dict of dotted override names (``"hydraulics.main.p_S"``) to values. :func:`run_sweep`
calls a picklable ``run_case(case, out_dir) -> dict[str, float]`` for each case and writes
one row per finished case to ``results.csv`` at once, so a sweep that fails half-way keeps
every result it has. A case that raises is recorded with its error and does not stop the
sweep.
"""

from __future__ import annotations

import csv
import itertools
import json
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import CosimError, ModelError
from cosim.paths import load_toml
from cosim.status import COMPLETED, FAILED, STATUSES, UNSTABLE, worst

RunCase = Callable[[dict[str, Any], Path], dict[str, Any]]


@dataclass
class Sweep:
    """Parameter values to combine: ``mode`` "grid" (all combinations) or "zip"."""

    parameters: dict[str, list[Any]]
    mode: str = "grid"
    fixed: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in ("grid", "zip"):
            raise ModelError(f"sweep mode {self.mode!r} unknown (use 'grid' or 'zip')")
        if not self.parameters:
            raise ModelError("sweep has no parameters (add [parameters] name = [values])")
        for name, values in self.parameters.items():
            if not isinstance(values, list) or not values:
                raise ModelError(f"sweep parameter {name!r} needs a non-empty list of values")
        if self.mode == "zip" and len({len(v) for v in self.parameters.values()}) != 1:
            lens = {k: len(v) for k, v in self.parameters.items()}
            raise ModelError(f"sweep mode 'zip' needs equally long value lists, got {lens}")

    def cases(self) -> list[dict[str, Any]]:
        """All cases, each the fixed values updated by one combination."""
        names = list(self.parameters)
        combos: Iterator[tuple[Any, ...]] = (
            itertools.product(*self.parameters.values()) if self.mode == "grid"
            else zip(*self.parameters.values(), strict=True))
        return [{**self.fixed, **dict(zip(names, c, strict=True))} for c in combos]

    @classmethod
    def from_toml(cls, path: str | Path) -> Sweep:
        """Read ``[sweep] mode``, ``[parameters]`` and ``[fixed]`` from a TOML file."""
        data, _ = load_toml(path, "sweep file")
        return cls(parameters=data.get("parameters", {}),
                   mode=data.get("sweep", {}).get("mode", "grid"),
                   fixed=data.get("fixed", {}))


@dataclass
class SweepResult:
    """Rows of the results table (case values, metrics, ``status``, ``error``, ``wall_s``)."""

    rows: list[dict[str, Any]]
    path: Path

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Rows of the cases without a trustworthy result (status unstable or failed)."""
        return [r for r in self.rows if r["status"] in (UNSTABLE, FAILED)]

    @property
    def status(self) -> str:
        """The worst status of the cases (the sweep's exit code is its code)."""
        return worst([r["status"] for r in self.rows])

    def counts(self) -> dict[str, int]:
        """How many cases ended with each status."""
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out


def _run_one(run_case: RunCase, index: int, case: dict[str, Any], out_dir: str,
             ) -> dict[str, Any]:
    case_dir = Path(out_dir) / f"case{index:04d}"
    case_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    row: dict[str, Any] = {"case": index, **case}
    try:
        result = dict(run_case(case, case_dir))
        status = str(result.pop("status", COMPLETED))
        row.update(result)
        row.update(status=status, error="")
    except Exception as exc:  # noqa: BLE001 - a failing case is data, not a crash
        status = getattr(exc, "status", FAILED)
        row.update(status=status if status in STATUSES else FAILED,
                   error=f"{type(exc).__name__}: {exc}")
    row["wall_s"] = time.perf_counter() - t0
    (case_dir / "case.json").write_text(json.dumps(row, indent=1, default=str))
    return row


def run_sweep(run_case: RunCase, sweep: Sweep, out_dir: str | Path, workers: int | None = None,
              executor: str = "process", dask_address: str | None = None,
              on_row: Callable[[dict[str, Any], int], None] | None = None) -> SweepResult:
    """Run every case of ``sweep``; ``executor`` is "process" (default), "thread", "serial"
    or "dask" (``dask_address`` of a scheduler, or a local cluster when None).
    ``on_row(row, n_cases)`` (if given) sees each finished case's row."""
    if workers is not None and workers < 1:
        raise ModelError(f"sweep workers = {workers}: give at least 1 (--workers 2), or none "
                         "for one per core")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ModelError(f"sweep folder {out} is a file, not a folder; name a new one (--out)")
    out.mkdir(parents=True, exist_ok=True)
    cases = sweep.cases()
    rows: list[dict[str, Any]] = []
    table = out / "results.csv"
    columns = ["case", *sweep.fixed, *sweep.parameters]

    def record(row: dict[str, Any]) -> None:
        rows.append(row)
        _write_table(table, rows, columns)
        if on_row is not None:
            on_row(row, len(cases))

    if executor == "serial":
        for i, c in enumerate(cases):
            record(_run_one(run_case, i, c, str(out)))
    elif executor in ("process", "thread"):
        pool_cls = ProcessPoolExecutor if executor == "process" else ThreadPoolExecutor
        with pool_cls(max_workers=workers) as pool:
            futs: list[Future] = [pool.submit(_run_one, run_case, i, c, str(out))
                                  for i, c in enumerate(cases)]
            for f in as_completed(futs):
                record(f.result())
    elif executor == "dask":
        for row in _run_dask(run_case, cases, str(out), workers, dask_address):
            record(row)
    else:
        raise ModelError(f"sweep executor {executor!r} unknown (process, thread, serial, dask)")
    rows.sort(key=lambda r: r["case"])
    _write_table(table, rows, columns)
    return SweepResult(rows, table)


def check_dask(address: str, timeout: float = 5.0) -> None:
    """:class:`CosimError` naming ``address`` unless a Dask scheduler answers there within
    ``timeout`` (s)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise CosimError("--dask needs dask: pip install 'cosim[dask]'") from None
    import logging

    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.comm", "tornado")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL)
    try:
        with Client(address, timeout=timeout):
            pass
    except Exception as exc:  # noqa: BLE001 - any failure to connect is the same to a user
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise CosimError(f"--dask {address}: no Dask scheduler answers there ({reason[:120]}); "
                         "start one with 'dask scheduler' and give its tcp://host:port, or "
                         "give --dask without an address for a local cluster") from None
    finally:
        for lg, lv in zip(quiet, levels, strict=True):
            lg.setLevel(lv)


def _run_dask(run_case: RunCase, cases: list[dict[str, Any]], out: str, workers: int | None,
              address: str | None) -> Iterator[dict[str, Any]]:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise CosimError("the dask executor needs dask: pip install 'cosim[dask]'") from None
    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    try:
        with Client(address or cluster) as client:
            futs = [client.submit(_run_one, run_case, i, c, out, pure=False)
                    for i, c in enumerate(cases)]
            for f in dask_completed(futs):
                yield f.result()
    finally:
        if cluster is not None:
            cluster.close()


def _write_table(path: Path, rows: list[dict[str, Any]], first: list[str]) -> None:
    cols = list(dict.fromkeys(first + [k for r in rows for k in r]))
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)
