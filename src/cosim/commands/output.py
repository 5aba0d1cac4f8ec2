"""What the commands show and where they write: the run folder of ``--out`` (a new
``-2``, ``-3`` folder beside an earlier run, locked), the progress bar on stderr, the
violations and warnings, and an error on one line."""

from __future__ import annotations

import errno
import os
import sys
from pathlib import Path
from typing import Any

from cosim.errors import CosimError


def out_folder(arg: str, overwrite: bool) -> Path:
    """The run folder for ``--out arg``: ``arg`` itself if new, empty, or ``overwrite``;
    else (it holds an earlier run, or one going on) the first free ``arg-2``, ``arg-3``
    ...; created, checked to be writable and locked (:mod:`cosim.folder_lock`) before
    anything runs. With ``overwrite``, a folder another run is writing into is refused."""
    from cosim.folder_lock import FolderBusy, hold
    from cosim.mission.run import prepare_out

    out = Path(arg)
    if out.exists() and not out.is_dir():
        raise CosimError(f"--out {arg}: is a file, not a folder; name a new folder, e.g. "
                         f"--out {arg}-run")
    k, folder = 1, out
    while True:
        if overwrite or not (_holds_run(folder) or folder.is_file()):
            missing = [p for p in (folder, *folder.parents) if not p.exists()]
            try:
                prepare_out(folder)
            except CosimError as exc:
                raise CosimError(f"--out {arg}: {exc}".replace(" (--out)", "")) from None
            try:
                hold(folder)
                _made[folder] = missing
                break
            except FolderBusy:
                if overwrite:
                    raise
        k += 1
        folder = out.with_name(f"{out.name}-{k}")
    if k > 1:
        print(f"cosim: {arg} holds an earlier run or one going on; writing to {folder} "
              f"(--overwrite to reuse {arg})", file=sys.stderr)
    return folder


_made: dict[Path, list[Path]] = {}  # a run folder -> the folders out_folder made for it


def discard_unused(folder: Path) -> None:
    """Remove the run folder ``folder`` of :func:`out_folder` if it holds nothing but its
    lock (the command ended on bad input before writing anything): the lock file, and the
    folder and its parents where out_folder made them."""
    from cosim.folder_lock import LOCK_FILE

    if [p.name for p in folder.iterdir()] != [LOCK_FILE]:
        return
    (folder / LOCK_FILE).unlink()
    for p in _made.pop(folder, []):  # the deepest first
        try:
            p.rmdir()
        except OSError:  # not empty (another run's folder beside it), or gone
            return


def _holds_run(p: Path) -> bool:
    return p.is_dir() and any((p / n).exists() for n in ("run.json", "results.csv",
                                                         "signals.csv"))


def progress_bar(quiet: bool, count: str = "{n:.1f}/{total:g}", **kwargs: object) -> Any:
    """A tqdm progress bar on stderr; silent with ``--quiet`` or when stderr is no terminal.

    Without tqdm's monitor thread (it only corrects a bar's refresh rate): a thread in the
    process keeps the figures from being drawn in forked processes (cosim.mission.drawing)."""
    from tqdm import tqdm

    tqdm.monitor_interval = 0
    return tqdm(disable=quiet or not sys.stderr.isatty(), leave=False, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| " + count + " {unit} "
                           "[{elapsed}<{remaining}{postfix}]", **kwargs)


def print_findings(violations: list[str], warnings: list[str]) -> None:
    for v in violations:
        print(f"cosim: violation: {v}", file=sys.stderr)
    for w in warnings:
        print(f"cosim: warning: {w}", file=sys.stderr)


def one_line(exc: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split("\n")[0].split()) if str(exc).strip() else type(exc).__name__


#: the exit code when stdout's reader went away (``cosim ... | head``): 128 + SIGPIPE
PIPE_CLOSED_EXIT = 141


def stdout_closed() -> bool:
    """Whether stdout is a pipe whose reader has gone (``cosim fmus info X | head``); if so
    stdout is sent to the null device, so that nothing fails again at the exit."""
    import select
    import stat

    try:
        fd = sys.stdout.fileno()
        if not stat.S_ISFIFO(os.fstat(fd).st_mode):
            return False
        poll = select.poll()
        poll.register(fd, select.POLLOUT)
        if not any(ev & select.POLLERR for _, ev in poll.poll(0)):
            return False
        os.dup2(os.open(os.devnull, os.O_WRONLY), fd)
    except (OSError, ValueError):  # no stdout at all
        return False
    return True


#: errors of a path the user gave that no run can use: too long, on a read-only disk, a
#: folder where a file goes, a loop of links (bad input, exit 2)
BAD_PATH = frozenset({errno.ENAMETOOLONG, errno.EROFS, errno.EISDIR, errno.ELOOP})


def bad_path(exc: OSError) -> str:
    """The one line for an :data:`BAD_PATH` error: the path, what is wrong, the fix."""
    name = str(exc.filename)
    shown = name if len(name) <= 80 else f"{name[:40]}...{name[-20:]} ({len(name)} characters)"
    return f"{shown}: {exc.strerror}; give another path"
