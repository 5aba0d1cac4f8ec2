"""The master's adaptive macro step: steps tried from ``h`` down until the error ratio
accepts one, the components rolled back to their saved state between tries, and no step
across a component's scheduled event."""

from __future__ import annotations

import math

import numpy as np

from cosim.errors import SimulationError
from cosim.master.unit import Reject


class AdaptiveStep:
    """The adaptive step with rollback of :class:`~cosim.master.algorithm.Master`."""

    def _adaptive_step(self, t: float, h: float) -> float:
        """Try steps from ``h`` down until one is accepted; returns the next step."""
        opt = self.options
        expo = -1.0 / (opt.extrapolation + 1.0)
        states = [u.comp.get_state() for u in self.units]
        everyone = list(range(len(self.units)))
        while True:
            try:
                y_new, err = self._attempt(t, h)
                failure = None
            except Reject as exc:
                err, failure = float("inf"), exc.message
            if err <= 1.0 or h <= opt.step_min * (1 + 1e-9):
                self._free(everyone, states)
                if failure is not None:
                    raise SimulationError(f"{failure} (at the minimum step {h:g} s)")
                self.stats.forced += err > 1.0
                self._accept(t, h, y_new)
                factor = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**expo))
                return float(np.clip(h * factor, opt.step_min, opt.step_max))
            self.stats.rejected += 1
            for u, s in zip(self.units, states, strict=True):
                u.comp.set_state(s)
            factor = 0.25 if failure else min(0.9, max(0.2, 0.9 * err**expo))
            h = max(opt.step_min, h * factor)

    def _to_event(self, t: float) -> float:
        """Adaptive step: the time (s) from ``t`` to the next scheduled event of any
        component (a valve switch), so that no step straddles one; inf if none."""
        t_ev = min(u.comp.next_event_time(t) for u in self.units)
        return t_ev - t if t_ev - t > 1e-12 * max(1.0, abs(t)) else math.inf
