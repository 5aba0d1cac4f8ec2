"""Algebraic loops: a group of components with direct feedthrough in a circle, stepped by
fixed-point iteration from their saved state until the outputs agree."""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.errors import SimulationError


class AlgebraicLoops:
    """The algebraic-loop iteration of :class:`~cosim.master.algorithm.Master`."""

    def _iterate_loop(self, unit: list[int], t: float, h: float,
                      pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None) -> None:
        states = [self.units[i].comp.get_state() for i in unit]
        idx = np.concatenate([np.arange(self.units[i].off, self.units[i].off + self.units[i].n_out)
                              for i in unit])  # fmt: skip
        prev = None
        for it in range(self.options.loop_max_iter):
            self.stats.loop_iterations += 1
            n_pending = len(pending) if pending is not None else 0
            for i in unit:
                self._step_unit(i, t, h, pending)
            cur = self._y_new[idx].copy()
            if prev is not None and np.all(
                np.abs(cur - prev) <= self.options.loop_tol * (1.0 + np.abs(cur))
            ):
                self._free(unit, states)
                return
            prev = cur
            if it < self.options.loop_max_iter - 1:
                if pending is not None:
                    del pending[n_pending:]
                for i, s in zip(unit, states, strict=True):
                    self.units[i].comp.set_state(s)
        self._free(unit, states)
        names = ", ".join(self.units[i].comp.name for i in unit)
        raise SimulationError(f"algebraic loop through {names} did not converge at "
                              f"t = {t:.9g} s in {self.options.loop_max_iter} iterations; "
                              "reduce the step or raise loop_max_iter")  # fmt: skip

    def _free(self, which: list[int], states: list[Any]) -> None:
        for i, s in zip(which, states, strict=True):
            self.units[i].comp.free_state(s)
