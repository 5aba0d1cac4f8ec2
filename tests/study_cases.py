"""Case functions for the study tests that run in other processes (importable by name)."""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

from cosim.studies.mission import mission_case


def _note(log: str, text: str) -> None:
    """Append one line to ``log`` (O_APPEND: lines of concurrent writers do not mix)."""
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        os.write(fd, (text + "\n").encode())
    finally:
        os.close(fd)


def logged_mission(case: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """:func:`mission_case`, noting "start <folder>" and "end <folder>" in the file that
    ``COSIM_TEST_LOG`` names."""
    log = os.environ["COSIM_TEST_LOG"]
    _note(log, f"start {Path(out_dir).name}")
    out = mission_case(case, out_dir)
    _note(log, f"end {Path(out_dir).name}")
    return out


def crashing(case: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """y = 2 x; x < 0 kills its own process (SIGKILL, as the OOM killer would); notes each
    attempt in ``COSIM_TEST_LOG``."""
    _note(os.environ["COSIM_TEST_LOG"], f"start {case['x']}")
    if case["x"] < 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": 2 * case["x"]}
