"""The hold phase of an FMU before the run's start (``settle`` of an FMU component): a
proportional loop on one input drives one output to a target (a vendor FMU's chamber
pressures to their load, say), then holds the input at its start value; what it reached is
reported in ``run.json``, with a hint where the loop drove the output away from its target
(the FMU's sign is the opposite of ours). A mixin of :class:`cosim.fmi.fmu.FMUComponent`.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from cosim.errors import SimulationError


class HoldPhase:
    """:meth:`_settle`, the hold phase, for :class:`cosim.fmi.fmu.FMUComponent`."""

    settle: dict[str, Any]
    settle_report: dict[str, Any]

    def _settle(self, t0: float, t1: float) -> None:
        """Hold phase from ``t0`` to ``t1`` (s): input ``input`` by a proportional loop
        ``u = clip(gain (target - y) / scale, lo, hi)`` drives output ``output`` to
        ``target``, then ``hold`` s (default 0.1) at the input's start value; the other
        inputs at their start values. Reached values in :attr:`settle_report`."""
        st = self.settle
        i_u, i_y = self.input_index(st["input"]), self.output_index(st["output"])
        target, scale = float(st["target"]), float(st.get("scale", 1.0))
        gain, h = float(st.get("gain", 2.0)), float(st.get("step", 1e-3))
        lo, hi = st.get("limits", (-1.0, 1.0))
        hold = float(st.get("hold", 0.1))
        x = np.array([q.start for q in self.inputs], dtype=float)
        n = max(1, int(round((t1 - t0) / h)))
        n_hold = min(n - 1, int(round(hold / h)))
        y = self.get_outputs()
        y0 = float(y[i_y])
        for k in range(n):
            t = t0 + (t1 - t0) * k / n
            x[i_u] = (self.inputs[i_u].start if k >= n - n_hold else
                      float(np.clip(gain * (target - y[i_y]) / scale, lo, hi)))  # fmt: skip
            self.set_inputs(x)
            if not self._do_step(t, (t1 - t0) / n):
                raise SimulationError(f"{self.name}: FMU {self.path.name} discarded a step "
                                      f"of its hold phase at t = {t:.6g} s")
            y = self.get_outputs()
        self._t = t1
        err = float(y[i_y] - target)
        self.settle_report = {"output": st["output"], "target": target, "reached": float(y[i_y]),
                              "error": err, "time_s": t1 - t0}  # fmt: skip
        if abs(err) > 0.01 * max(abs(target), scale * 1e-3):
            away = abs(err) > abs(y0 - target)  # the loop drove it the wrong way
            self.settle_report["sign_reversed"] = away
            print(f"warning: {self.name}: the hold phase of FMU {self.path.name} brought "
                  f"{st['output']} to {y[i_y]:.6g}, not {target:.6g}" + (
                      f"; it moved away from the target as {st['input']} opened towards it: "
                      f"the FMU's {st['output']} or {st['input']} has the opposite sign to "
                      f"ours ({st['output']}: scale = -1 or {st['input']}: scale = -1 in its "
                      "port map; 'cosim fmus check' tests both)" if away else ""),
                  file=sys.stderr)  # fmt: skip
