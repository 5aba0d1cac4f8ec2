"""The slope output of an FMU (``slope`` of an FMU component): for a vendor FMU without an
interface stiffness output, ``k = -dF/d(integral of s_dot)`` from a perturbed step rolled
back (``canGetAndSetFMUstate``) and the nominal step, an extra output the bond's stiffness
reads; negative values are taken as 0, counted and reported in ``run.json``. A mixin of
:class:`cosim.fmi.fmu.FMUComponent`.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.fmi.portmap import SLOPE_UNITS
from cosim.master.component import Port


class SlopeOutput:
    """:meth:`_setup_slope` and :meth:`_slope_step` for
    :class:`cosim.fmi.fmu.FMUComponent`."""

    _slope: tuple[int, int, float] | None
    slope_report: dict[str, Any]

    def _setup_slope(self, slope: dict[str, Any]) -> None:
        where = f"{self.name}: slope {slope}"
        out, of, by = slope.get("output", "k_h"), slope.get("of", "F"), slope.get("by", "s_dot")
        i_of = next((i for i, q in enumerate(self.outputs) if q.name == of), None)
        i_by = next((i for i, q in enumerate(self.inputs) if q.name == by), None)
        if i_of is None or i_by is None:
            raise ModelError(f"{where}: needs output {of!r} and input {by!r} of FMU "
                             f"{self.path.name}; map them in port_map")  # fmt: skip
        if any(q.name == out for q in self.outputs):
            raise ModelError(f"{where}: FMU {self.path.name} already has an output {out!r}")
        if not self.can_get_set_state:
            raise ModelError(f"{where}: FMU {self.path.name} cannot save its state "
                             "(canGetAndSetFMUstate); the slope needs a rolled-back step")
        dv = float(slope.get("dv", 1e-3))
        if not dv > 0:
            raise ModelError(f"{where}: dv must be > 0")
        f_unit = self.outputs[i_of].unit
        v_unit = self.inputs[i_by].unit
        self._slope = (i_of, i_by, dv)
        unit = SLOPE_UNITS.get((f_unit, v_unit), f"{f_unit}/({v_unit}.s)")
        self.outputs.append(Port(out, "output", unit,
                                 f"-d{of}/d(integral {by}) by a rolled-back step"))  # fmt: skip
        self.slope_report = {"output": out, "of": of, "by": by, "dv": dv, "negative": 0,
                             "min": None, "first_negative_t": None}  # fmt: skip
        self._k = 0.0

    def _slope_step(self, t: float, h: float) -> bool:
        """The step with the slope output: a perturbed step, rollback, the nominal step."""
        i_of, i_by, dv = self._slope
        u = np.concatenate([self._np_in * self._f_in + self._o_in, self._u_typed])  # SI
        state = self.fmu.getFMUState()
        try:
            u_pert = u.copy()
            u_pert[i_by] += dv
            self.set_inputs(u_pert)
            if not self._do_step(t, h):
                return False
            f_pert = float(self.get_outputs()[i_of])
            self.fmu.setFMUState(state)
            self._t = t
            self.set_inputs(u)
        finally:
            self.fmu.freeFMUState(state)
        if not self._do_step(t, h):
            return False
        k = -(f_pert - float(self.get_outputs()[i_of])) / (dv * h)
        if not k >= 0.0:
            r = self.slope_report
            if r["negative"] == 0:
                r["first_negative_t"] = t
                print(f"warning: {self.name}: finite-difference {r['output']} of FMU "
                      f"{self.path.name} is negative ({k:.4g}) at t = {t:.6g} s; the "
                      "interface takes 0 there (count and minimum in run.json); negative "
                      f"from the start, {r['of']} or {r['by']} has the opposite sign to ours "
                      f"(scale = -1 in its port map; cosim fmus check tests the map)",
                      file=sys.stderr)  # fmt: skip
            r["negative"] += 1
            r["min"] = k if r["min"] is None or not k >= r["min"] else r["min"]
            k = 0.0
        self._k = k
        return True
