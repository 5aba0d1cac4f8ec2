"""Drawing a run's figures, in forked processes where that is safe and pays.

The mission's five figures take about 1 s to draw and save (savefig 0.15-0.25 s each), a
second of the run's wall time after its results are written. :func:`draw` runs the figure
tasks in up to as many forked processes as there are cores (the parent draws its own share),
so on two cores the figures take about half that. The parent imports matplotlib first, so
the children inherit it. Forking is skipped where it is unsafe or useless: one core, no
``fork`` start method, or a process with other threads running (the live view's server; a
forked child could inherit a lock another thread holds). A child that fails is redrawn in
the parent, where an error then raises with its traceback: no figure is lost silently.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence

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


def draw(tasks: Sequence[Task]) -> None:
    """Run the figure ``tasks`` (each draws and saves its figures), spread over forked
    processes as :func:`workers` allows; returns when all are written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401 - imported once here, inherited by the children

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
