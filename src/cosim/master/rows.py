"""Where a recorder's rows go: memory, or a run folder's ``signals.csv`` and
``signals.parquet``, streamed while the run goes on.

:class:`StreamedRows` writes each block of rows to ``signals.csv`` as it is made (straight to
the file, no buffer held back), so a process that dies (a segfault in an FMU, the OOM
killer) leaves every row up to the last block; it collects the rows into row groups of
``signals.parquet`` (the same columns, float64; written to ``signals.parquet.part`` and
renamed when the run ends, so a ``signals.parquet`` is always whole). It holds at most one
row group, however long the run; columns read back after the run come from the Parquet
file. A write the file system refuses (a full disk: ENOSPC, EDQUOT, EFBIG) raises
:class:`WriteFailed`; ``signals.csv`` then ends at its last whole row. A reserve of
:data:`RESERVE` bytes taken when the folder is opened is given back before the run's
final ``run.json`` is written, so that even a full disk gets its ``run.json``.
"""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import RunError

NO_ROOM = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})  # a full disk, quota, size limit
RESERVE = 1 << 18  # bytes kept free for run.json by a placeholder file
FORMAT = "%.12g"  # signals.csv's number format
CACHE_BYTES = 64 << 20  # columns read back from signals.parquet and kept (bytes)


class WriteFailed(RunError):
    """The run folder refused a write (a full disk, a quota, a file-size limit): the run
    ended ``failed`` with what was written kept."""

    def __init__(self, what: Path, exc: OSError) -> None:
        super().__init__(f"cannot write {what.name} in {what.parent} ({exc.strerror or exc}); "
                         "free some space there or give --out on another disk", "failed")


class MemoryRows:
    """Rows kept in memory (a run without a folder): blocks of (n, columns) arrays."""

    def __init__(self, columns: list[str]) -> None:
        self.columns = columns
        self._blocks: list[np.ndarray] = []
        self.n = 0

    def append(self, rows: np.ndarray) -> None:
        """Add ``rows`` (n, columns)."""
        self._blocks.append(rows)
        self.n += len(rows)

    def close(self) -> None:
        """Nothing to finish in memory."""

    def column(self, j: int) -> np.ndarray:
        """Column ``j`` of every row so far."""
        return np.concatenate([b[:, j] for b in self._blocks]) if self._blocks else np.empty(0)


class StreamedRows:
    """Rows streamed to ``folder/signals.csv`` and ``folder/signals.parquet``."""

    def __init__(self, folder: Path, columns: list[str]) -> None:
        self.columns = columns
        self.csv = folder / "signals.csv"
        self.parquet = folder / "signals.parquet"
        self._part = folder / "signals.parquet.part"
        self._reserve = folder / ".cosim-reserve"
        self._line = ",".join([FORMAT] * len(columns)) + "\n"
        self.group_rows = int(np.clip(2**18 // max(1, len(columns)), 256, 65536))  # 2 MB
        self._group: list[np.ndarray] = []
        self._grouped = 0
        self._writer: Any = None
        self.n = 0
        self.closed = False
        self._cache: dict[int, np.ndarray] = {}  # columns read back, see column()
        self._cached = 0  # bytes in _cache
        self.failed: WriteFailed | None = None
        self._fd = -1
        self._size = 0
        try:
            self._guard(self._reserve, self._take_reserve)
            self._fd = self._guard(self.csv, lambda: os.open(
                self.csv, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644))
            self._write((",".join(columns) + "\n").encode())
        except WriteFailed:
            self.close()
            raise

    def _take_reserve(self) -> None:
        fd = os.open(self._reserve, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            os.posix_fallocate(fd, 0, RESERVE)
        except OSError:  # no room for it either: the run writes without
            os.ftruncate(fd, 0)
        finally:
            os.close(fd)

    def _guard(self, what: Path, write: Any) -> Any:
        """``write()``; an OSError becomes :class:`WriteFailed` (kept in ``failed``)."""
        try:
            return write()
        except OSError as exc:
            self.failed = WriteFailed(what, exc)
            raise self.failed from None

    def _write(self, data: bytes) -> None:
        """Append ``data`` to signals.csv whole; on a failure cut it back to its last row."""
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._fd, view):]
        except OSError as exc:
            os.ftruncate(self._fd, self._size)
            self.failed = WriteFailed(self.csv, exc)
            raise self.failed from None
        self._size += len(data)

    def append(self, rows: np.ndarray) -> None:
        """Add ``rows`` (n, columns): to signals.csv at once, to the Parquet row group."""
        if self.failed is not None:
            return
        self._write("".join(self._line % tuple(r) for r in rows.tolist()).encode())
        self.n += len(rows)
        self._group.append(rows)
        self._grouped += len(rows)
        if self._grouped >= self.group_rows:
            self._guard(self._part, self._write_group)

    def _write_group(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        data = np.concatenate(self._group) if self._group else np.empty((0, len(self.columns)))
        cols = np.ascontiguousarray(data.T)  # (pa.table and pa.array import pandas: 0.35 s)
        table = pa.Table.from_arrays(
            [pa.Array.from_buffers(pa.float64(), len(data), [None, pa.py_buffer(c)])
             for c in cols], names=self.columns)
        if self._writer is None:
            self._writer = pq.ParquetWriter(self._part, table.schema, use_dictionary=False)
        self._writer.write_table(table)
        self._group, self._grouped = [], 0

    def close(self) -> None:
        """End both files (signals.parquet only if every row reached it) and give the
        reserve back."""
        if self.closed:
            return
        self.closed = True
        try:
            if self.failed is None:
                self._guard(self._part, self._finish_parquet)
        finally:
            if self._writer is not None and self.failed is not None:
                with contextlib.suppress(OSError):
                    self._writer.close()
            if self.failed is not None:
                self._part.unlink(missing_ok=True)
            if self._fd >= 0:
                os.close(self._fd)
            self._reserve.unlink(missing_ok=True)

    def _finish_parquet(self) -> None:
        if self._grouped or self._writer is None:
            self._write_group()
        self._writer.close()
        self._writer = None
        os.replace(self._part, self.parquet)

    def column(self, j: int) -> np.ndarray:
        """Column ``j``: from signals.parquet once written (kept, up to :data:`CACHE_BYTES`
        in all, for the next read; a copy each time; the first read reads every column
        where they all fit: a run's results read many), else from signals.csv."""
        name = self.columns[j]
        if self.closed and self.failed is None:
            if j in self._cache:
                return self._cache[j].copy()
            import pyarrow.parquet as pq

            # (ParquetFile, not read_table: that imports pyarrow.dataset and pandas, 0.5 s)
            with pq.ParquetFile(self.parquet) as file:
                meta = file.metadata
                if not self._cache and 8 * meta.num_rows * meta.num_columns <= CACHE_BYTES:
                    for k, col in enumerate(file.read().itercolumns()):
                        self._cache[k] = _float64(col)
                    self._cached = 8 * meta.num_rows * meta.num_columns
                    return self._cache[j].copy()
                col = _float64(file.read(columns=[name]).column(0))
            if self._cached + col.nbytes <= CACHE_BYTES:
                self._cache[j] = col.copy()
                self._cached += col.nbytes
            return col
        import pyarrow.csv as pcsv

        table = pcsv.read_csv(self.csv, convert_options=pcsv.ConvertOptions(
            include_columns=[name]))
        return table.column(0).to_numpy().astype(float)


def _float64(col: Any) -> np.ndarray:
    """A float64 column of signals.parquet (a pyarrow ChunkedArray without nulls) as a new
    NumPy array, from its data buffers (pyarrow's ``to_numpy`` imports pandas: 0.35 s)."""
    if col.null_count or col.type != "double":
        return col.to_numpy(zero_copy_only=False).astype(float)
    parts = [np.frombuffer(c.buffers()[1], np.float64, len(c), 8 * c.offset) for c in col.chunks]
    return np.concatenate(parts) if parts else np.empty(0)
