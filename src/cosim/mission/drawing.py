"""Drawing a run's figures, in forked processes where that is safe and pays.

The mission's five figures take about 1 s to draw and save (savefig 0.15-0.25 s each), a
second of the run's wall time after its results are written. :func:`draw` runs the figure
tasks in up to as many forked processes as there are cores (the parent draws its own share),
so on two cores the figures take about half that. The parent imports matplotlib first, so
the children inherit it. Forking is skipped where it is unsafe or useless: one core, no
``fork`` start method, or a process with other threads running (the live view's server; a
forked child could inherit a lock another thread holds). A child that fails is redrawn in
the parent, where an error then raises with its traceback: no figure is lost silently.

:class:`Drawer` takes matplotlib's import (about 0.3 s) off the run's wall time: a process
forked before the run imports it on another core while the run goes on, then draws the
figures it is sent (picklable: a module-level function and its arguments) by :func:`draw`.
Where it cannot fork, where sending fails, or where it fails to draw, the parent draws.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import threading
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

from cosim.termination import SIGNALS

Task = Callable[[], None]


def _child(group: Sequence[Task]) -> None:
    """Draw ``group`` in a forked child; any error only sets the exit code (the parent
    redraws the group and reports the error itself)."""
    try:
        for task in group:
            task()
    except BaseException:  # noqa: BLE001 - reported by the parent's redraw
        os._exit(1)


def workers(n_tasks: int) -> int:
    """How many processes :func:`draw` uses for ``n_tasks`` tasks (1: the parent alone)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if ("fork" not in multiprocessing.get_all_start_methods()
            or threading.active_count() > 1):  # fmt: skip
        return 1
    return max(1, min(n_tasks, cores or 1))


def _import_pyplot() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401 - imported once here, inherited by the children


def draw(tasks: Sequence[Task]) -> None:
    """Run the figure ``tasks`` (each draws and saves its figures), spread over forked
    processes as :func:`workers` allows; returns when all are written."""
    _import_pyplot()

    n = workers(len(tasks))
    groups = [list(tasks[i::n]) for i in range(n)]
    ctx = multiprocessing.get_context("fork") if n > 1 else None
    children = [ctx.Process(target=_child, args=(g,), daemon=True) for g in groups[1:]] \
        if ctx is not None else []
    for child in children:
        child.start()
    for task in groups[0]:
        task()
    for child, group in zip(children, groups[1:], strict=True):
        child.join()
        if child.exitcode != 0:
            for task in group:
                task()


MakeTasks = Callable[..., Sequence[Task]]


def _serve(conn: Connection, parent_end: Connection) -> None:
    """The drawer process: import matplotlib, wait for ``(make_tasks, args)`` (None or a
    closed pipe: nothing to draw), draw ``make_tasks(*args)``, answer whether all went."""
    parent_end.close()  # inherited: only the parent's copy may hold the pipe open
    for s in SIGNALS:  # Ctrl-C, SIGTERM, SIGHUP are the parent's; it closes the pipe
        signal.signal(s, signal.SIG_IGN)
    _import_pyplot()
    try:
        job = conn.recv()
    except EOFError:
        job = None
    if job is not None:
        make_tasks, args = job
        try:
            draw(make_tasks(*args))
            ok = True
        except BaseException:  # noqa: BLE001 - the parent redraws and reports the error
            ok = False
        conn.send(ok)
    conn.close()


class Drawer:
    """A process forked on entry that imports matplotlib while the caller runs, and draws
    the figures :meth:`draw` sends it; as a context manager, it ends on exit."""

    def __init__(self, enabled: bool = True) -> None:
        """``enabled``: False (e.g. no plots wanted) forks nothing."""
        self.enabled = enabled
        self._conn: Connection | None = None
        self._process: Any = None

    def __enter__(self) -> Drawer:
        if self.enabled and workers(2) > 1:
            ctx = multiprocessing.get_context("fork")
            self._conn, child = ctx.Pipe()
            self._process = ctx.Process(target=_serve, args=(child, self._conn),
                                        name="cosim-drawer")
            self._process.start()
            child.close()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def forked(self) -> bool:
        """Whether a drawer process is waiting for figures."""
        return self._process is not None

    def close(self) -> None:
        """End the drawer process (nothing more is drawn by it)."""
        if self._process is None:
            return
        self._conn.close()  # the drawer's recv ends: it leaves without drawing
        self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._process = self._conn = None

    def draw(self, make_tasks: MakeTasks, *args: Any) -> None:
        """Draw the figure tasks ``make_tasks(*args)`` returns, in the drawer process if
        there is one (``make_tasks`` a module-level function, ``args`` picklable), else
        here; a drawer that cannot take them or fails leaves them to this process, where
        an error raises with its traceback. Returns when all are written."""
        if self._process is not None:
            try:
                self._conn.send((make_tasks, args))
                ok = self._conn.recv()
            except (OSError, EOFError, pickle.PicklingError, AttributeError, TypeError):
                ok = False
            self.close()
            if ok:
                return
        draw(make_tasks(*args))
