"""FMU adapter: an FMI 1.0, 2.0 or 3.0 FMU as a cosim component, through fmpy: its
co-simulation interface, or its Model Exchange one integrated over each macro step
(:mod:`cosim.fmi.model_exchange`; ``interface`` chooses where an FMU has both).

- Value references are resolved once; the step loop calls the FMU's C functions
  (fmi2SetReal/fmi2DoStep/fmi2GetReal or the fmi3 Float64 ones) directly through ctypes on
  preallocated arguments (:mod:`cosim.fmi.access`), not through fmpy's wrappers; the
  set-back after :meth:`FMUComponent.evaluate_outputs` waits for the next call that needs it.
- ``port_map`` maps our port and parameter names to a vendor FMU's variables
  (``{ours: theirs}``), each entry a name or a table ``{name, unit, scale, offset}``:
  ``ours = scale * SI(theirs) + offset`` (``offset`` in our SI unit), so
  ``s = {name = "rodPosition", unit = "mm", scale = -1, offset = 0.9}`` is
  ``s = 0.9 m - rodPosition`` and ``F = {name = "rodForce", unit = "kN", scale = -1}`` a
  force in kN positive pulling.
- Units: a variable whose unit (declared, or given in ``units`` as ``{ours: unit}`` or in its
  ``port_map`` entry) is a known non-SI unit (bar, mm, l/min, ...) is exposed in SI; values
  are scaled both ways. A unit given by the user must be known (:data:`UNITS`).
- ``parameters``: under our (mapped) names in SI; under an FMU's own unmapped name in that
  variable's unit (declared or given), as its vendor documents it; a string ``"210 bar"``
  gives the unit explicitly.
- The zip is unpacked into a private folder (:mod:`cosim.fmi.files`); a missing file or a
  corrupt zip is a :class:`cosim.errors.ModelError`. Port maps: :mod:`cosim.fmi.portmap`.
- Rollback (get/set state) when the FMU declares ``canGetAndSetFMUstate``.
- ``start`` gives start values of inputs (``{ours: SI value}``), kept while unconnected.

One idea: the adapter, one class whose methods the master calls per step (its ports, port
maps and units applied on the way in and out, the step loop); about 500 lines because
those calls share its compiled state. Its ports are read by :mod:`cosim.fmi.ports`, its variable
access and ctypes set-up are :mod:`cosim.fmi.access`, instantiation
:mod:`cosim.fmi.instances`, Model Exchange :mod:`cosim.fmi.model_exchange`, the
finite-difference slope output :mod:`cosim.fmi.slope` and the hold phase before the start
:mod:`cosim.fmi.settle`.
"""

from __future__ import annotations

import collections
import ctypes
import dataclasses
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from cosim.errors import ModelError, SimulationError, TerminationRequested
from cosim.fmi import instances
from cosim.fmi.access import VariableAccess
from cosim.fmi.files import (
    check_fmu_zip,
    check_platform,
    file_sha256,
    remove_stale_folders,
    resolve_fmu,
    safe_extract,
)
from cosim.fmi.portmap import parse_quantity
from cosim.fmi.ports import port_table, si_unit
from cosim.fmi.settle import HoldPhase
from cosim.fmi.slope import SlopeOutput
from cosim.fmi.tolerance import relative_tolerance
from cosim.master.component import Component, Port
from cosim.master.units import UNITS, conversion_factor

_DISCARD = 2


#: how many of an FMU's last warnings and errors a failure message quotes
_MESSAGES_KEPT = 3


class FMUComponent(SlopeOutput, HoldPhase, VariableAccess, Component):
    """An FMU (FMI 1.0, 2.0, 3.0; co-simulation or Model Exchange) as a component. See the
    module docstring."""

    def __init__(
        self,
        name: str,
        path: str | Path,
        parameters: dict[str, float] | None = None,
        port_map: dict[str, str] | None = None,
        units: dict[str, str] | None = None,
        start: dict[str, float] | None = None,
        slope: dict[str, Any] | None = None,
        settle: dict[str, Any] | None = None,
        tolerance: float | None = None,
        interface: str | None = None,
        binary: bool = True,
    ) -> None:
        """``slope = {output = "k_h", of = "F", by = "s_dot", dv = 1e-3}`` adds an output
        ``k_h = -d(F)/d(x)`` (the locked stiffness of a cylinder without one) measured at every
        step by a second, rolled-back step with the input ``by`` raised by ``dv``:
        ``-(F(by + dv) - F) / (dv h)``; needs ``canGetAndSetFMUstate``. Negative values
        are passed on as 0 and reported (:meth:`metadata`, ``slope_negative``).
        ``settle = {input, output, target, scale, gain, time, hold}``: a hold phase of
        ``time`` s before the start that drives an output to a target (see :meth:`_settle`),
        for an FMU that cannot take a consistent initial state as parameters.
        ``tolerance``: the relative tolerance the FMU's own integrator is asked for
        (``fmi2SetupExperiment`` / ``fmi3EnterInitializationMode``; None: its default), or
        of the integrator of a Model Exchange FMU. ``interface``: "co-simulation" or
        "model-exchange" (None: co-simulation where the FMU has it). ``binary`` False:
        the FMU only described (``cosim fmus info``), a binary for this platform not needed."""
        super().__init__(name)
        self.tolerance = relative_tolerance(name, tolerance)
        self._messages: collections.deque[str] = collections.deque(maxlen=_MESSAGES_KEPT)
        self.settle = dict(settle or {})
        self.settle_report: dict[str, Any] = {}
        self._me: Any = None  # a Model Exchange FMU's integrator
        self._me_report: dict[str, Any] = {}  # what it did, kept after terminate
        self.path = resolve_fmu(path)
        check_fmu_zip(self.path)
        try:
            md = read_model_description(str(self.path), validate=False)
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions on bad XML
            raise ModelError(f"FMU {self.path}: cannot read modelDescription.xml ({exc})") from None
        self.md = md
        self.major = instances.fmi_major(md, self.path)
        if self.major == 1:
            instances.fmi1_capabilities(md, self.path)
        self.fmi3 = self.major == 3
        self.interface = instances.choose_interface(md, self.path, interface)
        self.model_exchange = self.interface == instances.MODEL_EXCHANGE
        caps = instances.interface_of(md, self.interface)
        if binary:
            check_platform(self.path, self.major, caps.modelIdentifier)
        self.can_get_set_state = bool(getattr(caps, "canGetAndSetFMUstate", False))
        cs = None if self.model_exchange else caps
        self.can_interpolate_inputs = self.model_exchange or (  # ME: by the stepper
            self.major < 3 and bool(cs and cs.canInterpolateInputs))
        self.can_get_output_rates = self.model_exchange or int(
            getattr(cs, "maxOutputDerivativeOrder", 0) or 0) >= 1  # ME: by the stepper
        self.can_vary_step = self.model_exchange or bool(
            getattr(cs, "canHandleVariableCommunicationStepSize", False))
        ports = port_table(name, self.path, md, port_map, units, start)
        self.port_map, self._ours = ports.maps, ports.ours
        self._vars, self._unit = ports.vars, ports.unit
        self._factor, self._offset = ports.factor, ports.offset
        self.text_parameters = ports.text_parameters  # String (and Binary, hex) parameters
        self.skipped = ports.skipped  # FMU variables that are no port, and why
        self.parameters.update(ports.parameters)
        self._param0 = dict(self.parameters)
        self.outputs.extend(ports.outputs)
        self.inputs = ports.inputs
        self._slope: tuple[int, int, float] | None = None
        self.slope_report: dict[str, Any] = {}
        if slope:
            self._setup_slope(dict(slope))
        for key, value in (parameters or {}).items():
            if self._ours.get(key, key) in self.text_parameters:
                self.text_parameters[self._ours.get(key, key)] = str(value)
                continue
            if key not in self.parameters and self._ours.get(key) in self.parameters:
                ours = self._ours[key]  # a mapped parameter under the FMU's name: its unit
                x, unit = parse_quantity(value, f"{name}: parameter {key!r}")
                self.parameters[ours] = (self._parameter_si(ours, value) if unit else
                                         x * self._factor[ours] + self._offset[ours])
                continue
            if key not in self.parameters:
                known = ", ".join(self.parameters) or "none"
                raise ModelError(f"{name}: FMU {self.path.name} has no parameter {key!r} "
                                 f"(its parameters: {known})")  # fmt: skip
            self.parameters[key] = self._parameter_si(key, value)
        self.fmu: Any = None
        self._tmp: Path | None = None
        self._states: list[Any] = []
        self._t = 0.0
        self._eval_ok = False  # evaluate_outputs: set in _compile (an FMU in this process)
        self._trial: Any = None  # the evaluate_outputs arguments whose trial inputs are set
        self._end_at: float | None = None  # an FMU asked to end at the end of its last step

    # names and units ----------------------------------------------------
    def _parameter_si(self, key: str, value: Any) -> float:
        """A given parameter value in SI: see the module docstring for its unit."""
        x, unit = parse_quantity(value, f"{self.name}: parameter {key!r}")
        if unit is not None:
            own = self._unit[key]
            return conversion_factor(unit, si_unit(own) if own in UNITS else own,
                                     f"{self.name}: parameter {key!r}") * x  # fmt: skip
        if key in self.port_map:  # our name: SI
            return x
        return x * self._factor[key] + self._offset[key]  # the FMU's own name: its unit

    def fmu_name(self, port: str) -> str:
        """The FMU's own name of our port or parameter ``port``."""
        return self._vars[port].name

    def si_scale(self, port: str) -> float:
        """Factor from the FMU's unit of ``port`` to SI (ours = factor * theirs + offset)."""
        return self._factor[port]

    def si_offset(self, port: str) -> float:
        """Offset (SI) of ``port``'s map: ours = factor * theirs + offset."""
        return self._offset[port]

    def changed_parameters(self) -> dict[str, float]:
        """Parameters that differ from the FMU's start values, by FMU name, in FMU units."""
        return {self._vars[k].name: (v - self._offset[k]) / self._factor[k]
                for k, v in self.parameters.items() if v != self._param0.get(k)}  # fmt: skip

    # set-up -------------------------------------------------------------
    def _said(self) -> str:
        """What the FMU logged (warnings, errors) since set-up, as a message suffix."""
        return f"; the FMU said: {' / '.join(self._messages)}" if self._messages else ""

    def setup(self, t0: float) -> None:
        t_user = t0
        if self.settle:
            t0 = t0 - float(self.settle.get("time", 1.0))  # the hold phase runs before t0
        self.terminate()
        remove_stale_folders()
        self._tmp = Path(tempfile.mkdtemp(prefix=f"cosim_{os.getpid()}_{self.name}_"))
        safe_extract(self.path, self._tmp)
        common = {"unzipDirectory": str(self._tmp), "instanceName": self.name,
                  "modelIdentifier": instances.interface_of(self.md, self.interface)
                  .modelIdentifier}  # fmt: skip
        self._messages.clear()
        try:
            self.fmu = instances.instantiate(self.md, self.major, self.interface, common,
                                             self._messages)  # fmt: skip
            info = instances.initialize(
                self.fmu, self.major, self.interface, self.tolerance, t0,
                self._write_parameters,
                lambda: self._set_values([p.name for p in self.inputs],
                                         [p.start for p in self.inputs]))  # fmt: skip
            if self.model_exchange:
                from cosim.fmi.model_exchange import ModelExchangeStepper

                self._me = ModelExchangeStepper(self.fmu, self.md, self.major, self.tolerance,
                                                t0, f"{self.name}: FMU {self.path.name}", info,
                                                self._messages, bool(self.inputs))  # fmt: skip
        except TerminationRequested:
            raise
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions here
            raise SimulationError(f"{self.name}: FMU {self.path.name} failed to initialise at "
                                  f"t = {t0:g} s ({exc}){self._said()}") from None
        self._compile()
        if self._n_in:  # the start values, as set_inputs would have left them
            x0 = np.array([q.start for q in self.inputs[:self._n_in]])
            self._np_in[:] = (x0 - self._o_in) / self._f_in
        self._t, self._end_at = t0, None
        if self.settle:
            self._settle(t0, t_user)

    def _fail(self, what: str, status: int, t: float) -> None:
        label = {1: "warning", 2: "discard", 3: "error", 4: "fatal"}.get(status, str(status))
        raise SimulationError(f"{self.name}: FMU {self.path.name} returned {label} from "
                              f"{what} at t = {t:.9g} s{self._said()}")  # fmt: skip

    def _signals(self, ports: list[Port], values: np.ndarray) -> str:
        bad = [p.name for p, v in zip(ports, values, strict=True) if not np.isfinite(v)]
        return f" (non-finite {', '.join(bad)})" if bad else ""

    # step loop ----------------------------------------------------------
    def set_inputs(self, values: np.ndarray) -> None:
        if self._typed_in:
            self._u_typed = list(values[self._n_in:])
            try:
                self._set_values(self._typed_in, self._u_typed)
            except FMICallException as exc:
                raise SimulationError(f"{self.name}: FMU {self.path.name}: set inputs "
                                      f"{', '.join(self._typed_in)} failed at t = "
                                      f"{self._t:.9g} s ({exc})") from None  # fmt: skip
            values = values[:self._n_in]
        if self._n_in:
            self._np_in[...] = (values - self._o_in) / self._f_in if self._scaled else values
            self._trial = None
            status = self._set(*self._set_args)
            if status > 1:
                self._fail("set inputs" + self._signals(self.inputs, values), status, self._t)

    def set_input_derivatives(self, values: np.ndarray, order: int = 1) -> None:
        if not self.can_interpolate_inputs:
            super().set_input_derivatives(values, order)
        if order not in (1, 2):
            raise ModelError(f"{self.name}: input derivative order {order} not supported")
        if self._trial is not None:
            self._restore()
        if self._typed_in:
            values = values[:self._n_in]
        if self.model_exchange:  # the stepper moves them along during its steps
            if order != 1:
                raise ModelError(f"{self.name}: a Model Exchange FMU takes first input "
                                 "derivatives only")  # fmt: skip
            self._me.interpolate_inputs(self._vr_in, self._np_in,
                                        values / self._f_in if self._der_scaled else values)
            return
        self._np_der[...] = values / self._f_in if self._der_scaled else values
        status = self._set_der(*self._der_in_args[order - 1])
        if status > 1:
            self._fail("set input derivatives", status, self._t)

    @property
    def can_evaluate_outputs(self) -> bool:  # type: ignore[override]
        """In this process, with Real inputs and outputs only (no typed ports, no measured
        slope output)."""
        return self._eval_ok

    def evaluate_outputs(self, inputs: np.ndarray, values: np.ndarray,
                         outputs: np.ndarray) -> np.ndarray:
        if not self._eval_ok:
            return super().evaluate_outputs(inputs, values, outputs)
        args = self._eval_arguments(tuple(np.asarray(inputs).tolist()),
                                    tuple(np.asarray(outputs).tolist()))
        if self._trial is not None and self._trial is not args:
            self._restore()  # other inputs tried before: back to those last set first
        set_args, get_args, np_i, np_o, f_i, o_i, f_o, o_o = args
        np_i[...] = (values - o_i) / f_i if self._scaled else values
        self._trial = args
        s_set, s_get = self._set(*set_args), self._get(*get_args)
        if s_set > 1 or s_get > 1:
            self._fail("evaluate outputs at trial inputs", max(s_set, s_get), self._t)
        return np_o * f_o + o_o if self._scaled else np_o.copy()

    def _restore(self) -> None:
        """The inputs last set back in the FMU after :meth:`evaluate_outputs` (deferred to
        the next call that needs them, so that the trials of a solver step and the next
        :meth:`set_inputs` cost no set-back each)."""
        self._trial = None
        status = self._set(*self._set_args)
        if status > 1:
            self._fail("evaluate outputs at trial inputs (setting the inputs back)", status,
                       self._t)  # fmt: skip

    def output_rates(self, indices: np.ndarray) -> np.ndarray:
        if not self.can_get_output_rates:
            return super().output_rates(indices)
        if self._trial is not None:
            self._restore()
        if self.model_exchange:
            idx = [int(i) for i in indices]
            rates = self._me.output_rates([self._vr_out[i] for i in idx])
            return rates * self._f_out[idx] if self._der_scaled else rates
        if self.can_interpolate_inputs:  # the inputs held: no input derivatives
            status = self._set_der(*self._zero_der_args)
            if status > 1:
                self._fail("set input derivatives", status, self._t)
        args = self._der_arguments(tuple(np.asarray(indices).tolist()))
        status = self._get_der(*args[0])
        if status > 1:
            self._fail("get output derivatives", status, self._t)
        return args[1] * args[2] if self._der_scaled else args[1].copy()

    def do_step(self, t: float, h: float) -> bool:
        if self._slope is not None:
            return self._slope_step(t, h)
        return self._do_step(t, h)

    def _do_step(self, t: float, h: float) -> bool:
        if self._end_at is not None:
            self._terminated(self._end_at)
        if self._trial is not None:
            self._restore()
        self._t_c.value, self._h_c.value = t, h
        status = self._step(*self._step_args)
        if status == _DISCARD:
            return self._check_terminated(t, h)
        if status > 1:
            self._fail("doStep", status, t)
        if self.fmi3 and not self.model_exchange and self._flags[1].value:
            self._end_at = t + h  # this step's outputs stand: the run ends at the next step
        self._t = t + h
        return True

    def _check_terminated(self, t: float, h: float) -> bool:
        """FMI 2: a discarded step of an FMU that asks to end the run (fmi2Terminated).
        True if it still reached t + h (its outputs stand; the run ends at the next step)."""
        if not self.fmi3:
            try:
                done = self.fmu.getBooleanStatus(3)  # fmi2Terminated
                last = self.fmu.getRealStatus(2)  # fmi2LastSuccessfulTime
            except Exception:  # noqa: BLE001 - optional in FMI 2, many FMUs return an error
                return False
            if done and last >= t + h - 1e-12 * max(1.0, abs(t + h)):
                self._t = self._end_at = t + h
                return True
            if done:
                self._terminated(last if last >= t else t)
        return False

    def _terminated(self, t: float) -> None:
        self._t = t
        raise TerminationRequested(f"{self.name}: FMU {self.path.name} requested to end the "
                                   f"simulation at t = {t:.9g} s", t)

    def get_outputs(self) -> np.ndarray:
        if self._trial is not None:
            self._restore()
        status = self._get(*self._get_args)
        if status > 1:
            self._fail("get outputs", status, self._t)
        y = self._np_out * self._f_out + self._o_out if self._scaled else self._np_out.copy()
        if self._typed_out:
            try:
                y = np.concatenate([y, self._get_values(self._typed_out)])
            except FMICallException as exc:
                raise SimulationError(f"{self.name}: FMU {self.path.name}: get outputs "
                                      f"{', '.join(self._typed_out)} failed at t = "
                                      f"{self._t:.9g} s ({exc})") from None  # fmt: skip
        return y if self._slope is None else np.append(y, self._k)

    def fast_step(self, y: np.ndarray, off: int) -> tuple[Any, np.ndarray] | None:
        """Zero-copy fast path for the master: the FMU writes its outputs straight into
        ``y[off:off + n_outputs]``; returns ``(step(t, h) -> bool, input array)``, where
        ``step`` sets the inputs, steps and gets the outputs. None if units are scaled."""
        if (self._scaled or not self._n_out or self._slope is not None or self._typed_in
                or self._typed_out or len(self._vr_in) != self._n_in
                or len(self._vr_out) != self._n_out):
            return None
        buf_out = (ctypes.c_double * self._n_out).from_address(y.ctypes.data + 8 * off)
        self._buf_out = buf_out
        self._np_out = y[off : off + self._n_out]
        self._get_args = (*self._get_args[:3], buf_out, *self._get_args[4:])
        set_real, do_step, get_real = self._set, self._step, self._get
        set_args, get_args, step_args = self._set_args, self._get_args, self._step_args
        t_c, h_c = self._t_c, self._h_c
        has_inputs = self._n_in > 0
        fmi3, flags = self.fmi3 and not self.model_exchange, getattr(self, "_flags", None)

        def step(t: float, h: float) -> bool:
            if self._end_at is not None:
                self._terminated(self._end_at)
            if has_inputs and set_real(*set_args) > 1:
                self._fail("set inputs" + self._signals(self.inputs, self._np_in), 3, t)
            t_c.value, h_c.value = t, h
            status = do_step(*step_args)
            if status:
                if status == _DISCARD:
                    if not self._check_terminated(t, h):
                        return False
                elif status > 1:
                    self._fail("doStep", status, t)
            elif fmi3 and flags[1].value:
                self._end_at = t + h
            if get_real(*get_args) > 1:
                self._fail("get outputs", 3, t + h)
            self._t = t + h
            return True

        return step, self._np_in

    # rollback -----------------------------------------------------------
    def get_state(self) -> Any:
        if not self.can_get_set_state:
            return super().get_state()
        if self._trial is not None:
            self._restore()
        state = self.fmu.getFMUState()
        self._states.append(state)
        return state, self._t

    def set_state(self, state: Any) -> None:
        if not self.can_get_set_state:
            super().set_state(state)
        if self._trial is not None:
            self._restore()
        self.fmu.setFMUState(state[0])
        self._t = state[1]

    def free_state(self, state: Any) -> None:
        if any(s is state[0] for s in self._states):
            self._states = [s for s in self._states if s is not state[0]]
            self.fmu.freeFMUState(state[0])

    def terminate(self) -> None:
        if self.fmu is not None:
            fmu, self.fmu = self.fmu, None
            try:
                for s in self._states:
                    fmu.freeFMUState(s)
                fmu.terminate()
            except FMICallException:
                pass
            finally:
                self._states = []
                if self._me is not None:
                    self._me_report = self._me.report()
                    self._me.free()
                    self._me = None
                fmu.freeInstance()
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def metadata(self) -> dict[str, Any]:
        md = self.md
        return {
            "fmu": str(self.path),
            "sha256": file_sha256(self.path),
            "guid": md.instantiationToken if self.fmi3 else md.guid,
            "fmi_version": md.fmiVersion,
            "interface": self.interface,
            **({"integrator": self._me.report() if self._me is not None
                else self._me_report} if self.model_exchange else {}),
            "model_name": md.modelName,
            "generation_tool": md.generationTool,
            **({"tolerance": self.tolerance} if self.tolerance is not None else {}),
            **({"messages": list(self._messages)} if self._messages else {}),
            **({"slope": dict(self.slope_report)} if self._slope is not None else {}),
            **({"skipped_variables": dict(self.skipped)} if self.skipped else {}),
            **({"port_map": {k: dataclasses.asdict(m) for k, m in self.port_map.items()}}
               if self.port_map else {}),
            **({"settle": dict(self.settle_report)} if self.settle_report else {}),
            **({"text_parameters": dict(self.text_parameters)} if self.text_parameters else {}),
        }
