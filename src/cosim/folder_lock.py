"""One run per folder: an exclusive lock on ``<folder>/.cosim.lock`` (``fcntl.flock``).

:func:`hold` takes the lock for the rest of the command (:func:`release_all` at its end;
the system drops it when the process ends, however it ends), and refuses a folder another
run holds, naming the folder, that run's process and the fix. A forked child (a sweep's
case) shares its parent's lock.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from cosim.errors import CosimError

LOCK_FILE = ".cosim.lock"

_held: dict[Path, int] = {}  # folder -> the lock file's descriptor


class FolderBusy(CosimError):
    """Another run is writing into the folder."""


def hold(folder: Path, option: str = "--out") -> None:
    """Lock ``folder`` for this process; :class:`FolderBusy` if another process holds it."""
    key = folder.resolve()
    if key in _held:
        return
    fd = os.open(folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        owner = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise FolderBusy(f"{option} {folder}: another cosim run is writing there (process "
                         f"{owner}); wait for it to end, or give another {option}") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _held[key] = fd


def release_all() -> None:
    """Give back every lock this process holds."""
    while _held:
        os.close(_held.popitem()[1])
