"""Figures drawn in forked processes (cosim.mission.drawing): all written, none lost."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from cosim.mission import drawing


def _writer(path: Path, fail_in_child: bool = False, fail: bool = False,
            parent: int = 0) -> drawing.Task:
    def task() -> None:
        if fail or (fail_in_child and os.getpid() != parent):
            raise RuntimeError(f"cannot draw {path.name}")
        path.write_text(str(os.getpid()))
    return task


def test_every_figure_is_written_and_spread_over_processes(tmp_path: Path) -> None:
    files = [tmp_path / f"fig{i}.txt" for i in range(4)]
    drawing.draw([_writer(f) for f in files])
    pids = {int(f.read_text()) for f in files}
    assert all(f.is_file() for f in files)
    if drawing.workers(len(files)) > 1:  # forked: the parent and at least one child drew
        assert os.getpid() in pids and len(pids) == drawing.workers(len(files))
    else:
        assert pids == {os.getpid()}


def test_a_figure_a_child_fails_to_draw_is_redrawn_by_the_parent(tmp_path: Path) -> None:
    if drawing.workers(2) < 2:
        pytest.skip("one core or no fork: nothing is drawn in a child")
    files = [tmp_path / "a.txt", tmp_path / "b.txt"]
    drawing.draw([_writer(f, fail_in_child=True, parent=os.getpid()) for f in files])
    assert [int(f.read_text()) for f in files] == [os.getpid()] * 2


def test_an_error_in_a_figure_reaches_the_caller(tmp_path: Path) -> None:
    tasks = [_writer(tmp_path / "ok.txt"), _writer(tmp_path / "bad.txt", fail=True)]
    with pytest.raises(RuntimeError, match="cannot draw bad.txt"):
        drawing.draw(tasks)
    assert (tmp_path / "ok.txt").is_file()


def test_no_fork_while_other_threads_run() -> None:
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert drawing.workers(5) == 1
    finally:
        stop.set()
        thread.join()
