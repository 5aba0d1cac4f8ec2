"""Ctrl-C (SIGINT), SIGTERM and SIGHUP as one interruption of a run.

``timeout``, a batch scheduler, a plain ``kill`` (SIGTERM) and a closed terminal (SIGHUP)
end a run as Ctrl-C does: :func:`handled` turns the first of them into
:class:`Interrupted`, a :class:`KeyboardInterrupt` carrying the signal, so every place
that keeps a run's results on Ctrl-C (the recorder, the mission, the sweep) keeps them on
the other two. A second signal while those results are written is ignored (SIGKILL still
ends the process at once). The command line exits with ``128 + signal``: 130 for Ctrl-C,
143 for SIGTERM, 129 for SIGHUP.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """A run stopped by signal ``signum`` (SIGINT, SIGTERM or SIGHUP)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def signal_of(exc: BaseException) -> int:
    """The signal that raised ``exc``: its own, SIGINT for a plain KeyboardInterrupt."""
    return int(getattr(exc, "signum", signal.SIGINT))


def describe(exc: BaseException) -> str:
    """How the run was stopped, for run.json and messages: "Ctrl-C", "SIGTERM", "SIGHUP"."""
    signum = signal_of(exc)
    return "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name


def exit_code(exc: BaseException) -> int:
    """The shell's code of a process ended by the signal of ``exc``: 128 + signal."""
    return 128 + signal_of(exc)


@contextmanager
def handled() -> Iterator[None]:
    """Within the block, the first SIGINT, SIGTERM or SIGHUP raises :class:`Interrupted` in
    the main thread and later ones are ignored; the previous handlers come back after it.
    A signal the process was started ignoring (``nohup``'s SIGHUP, SIGINT of a background
    job) stays ignored. Outside the main thread (where no handler can be set) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def on_signal(signum: int, frame: FrameType | None) -> None:
        if not received:
            received.append(signum)
            raise Interrupted(signum)

    before = {s: signal.signal(s, on_signal) for s in SIGNALS
              if signal.getsignal(s) is not signal.SIG_IGN}  # (nohup's SIGHUP stays ignored)
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)
