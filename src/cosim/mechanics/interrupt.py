"""Ctrl-C through Exudyn's user functions.

Exudyn reports any exception raised in a Python user function as a failed solver step, so a
KeyboardInterrupt that lands in the pre-step hook (where a mission spends much of its Python
time) would end the run as ``unstable``. :class:`PreStepGuard` holds it instead: the hook
returns False (the step stops) and :meth:`PreStepGuard.reraise` raises it again once
``SolveSteps`` has returned, so the run ends ``interrupted`` with its results written.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


class PreStepGuard:
    """An Exudyn pre-step user function ``hook(mbs, t) -> bool`` that lets Ctrl-C through."""

    def __init__(self, hook: Callable[[Any, float], bool]) -> None:
        self.hook = hook
        self.interrupted: KeyboardInterrupt | None = None

    def __call__(self, mbs: Any, t: float) -> bool:
        try:
            return self.hook(mbs, t)
        except KeyboardInterrupt as exc:  # (SIGTERM, SIGHUP too: cosim.termination)
            self.interrupted = exc
            return False

    def reraise(self) -> None:
        """Raise the KeyboardInterrupt the hook held, if any (call after SolveSteps)."""
        held, self.interrupted = self.interrupted, None
        if held is not None:
            raise held
