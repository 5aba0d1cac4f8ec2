"""An FMU's variables as the adapter reads and writes them: fmpy's typed accessors for
parameters and the variables of any numeric type (grouped by FMU variable, array elements
together, scaled and offset to our SI values), and the ctypes arguments compiled once for
the step loop's Set/GetReal (Float64), derivative and doStep calls. A mixin of
:class:`cosim.fmi.fmu.FMUComponent`, whose attributes it uses."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np

from cosim.fmi import instances
from cosim.fmi.variables import INT_RANGE, kind_of


class VariableAccess:
    """Reading and writing an FMU's variables (see the module docstring)."""

    # set by FMUComponent before these are used
    fmu: Any
    fmi3: bool
    major: int
    _vars: dict[str, Any]
    _factor: dict[str, float]
    _offset: dict[str, float]

    def _groups(self, names: list[str]) -> list[tuple[Any, list[str]]]:
        """``names`` grouped by FMU variable (the elements of an array together)."""
        out: list[tuple[Any, list[str]]] = []
        for n in names:
            v = self._vars[n]
            if out and out[-1][0] is v:
                out[-1][1].append(n)
            else:
                out.append((v, [n]))
        return out

    def _accessor(self, v: Any, op: str) -> Any:
        t = v.type
        if not self.fmi3:
            t = {"Enumeration": "Integer"}.get(t, t)
        else:
            t = {"Enumeration": "Int64"}.get(t, t)
        return getattr(self.fmu, f"{op}{t}")

    def _to_raw(self, v: Any, name: str, value: float) -> Any:
        raw = (value - self._offset[name]) / self._factor[name]
        kind = kind_of(v.type)
        if kind == "int":  # rounded and held within the type's range (64-bit: as floats go)
            lo, hi = INT_RANGE.get(v.type, INT_RANGE["Int32"])
            return min(max(int(round(raw)), lo), hi)
        return bool(raw) if kind == "bool" else raw

    def _set_values(self, names: list[str], values: list[float]) -> None:
        """Set variables of any numeric type (SI, ours) through fmpy (the slow path)."""
        value = dict(zip(names, values, strict=True))
        for v, els in self._groups(names):
            self._accessor(v, "set")([v.valueReference],
                                     [self._to_raw(v, n, value[n]) for n in els])

    def _get_values(self, names: list[str]) -> list[float]:
        """Values (SI, ours) of variables of any numeric type through fmpy."""
        out: list[float] = []
        for v, els in self._groups(names):
            get = self._accessor(v, "get")
            raw = get([v.valueReference], len(els)) if self.fmi3 else get([v.valueReference])
            out += [float(r) * self._factor[n] + self._offset[n]
                    for n, r in zip(els, raw, strict=True)]  # fmt: skip
        return out

    def _write_parameters(self) -> None:
        changed = {self._vars[k].name for k, v in self.parameters.items()
                   if v != self._param0.get(k)}  # fmt: skip
        names = [k for k in self.parameters if self._vars[k].name in changed]  # whole arrays
        self._set_values(names, [self.parameters[k] for k in names])
        for k, text in self.text_parameters.items():
            v = self._vars[k]
            if text != (v.start or ""):
                if v.type == "Binary":
                    self.fmu.setBinary([v.valueReference], [bytes.fromhex(text)])
                else:
                    self.fmu.setString([v.valueReference], [text])

    def _compile(self) -> None:
        """Preallocated ctypes arrays and the C functions for the step loop: Set/GetReal
        (Float64) and the derivative functions as fresh function objects of the FMU's
        library without ``argtypes``, called with ready ctypes objects only (no argument
        conversion per call) and holding the GIL (:class:`ctypes.PyDLL`: these calls are
        short; the GIL's release and return would cost more); doStep likewise, on the times
        written into its ``c_double`` arguments, but releasing the GIL (the FMU's solver)."""
        fmi3 = self.fmi3
        dll = ctypes.PyDLL(self.fmu.dll._name, handle=self.fmu.dll._handle)

        def fn(name: str) -> str:
            return instances.c_function(self.fmu, self.major, name)

        self._set, self._get = dll[fn("SetReal")], dll[fn("GetReal")]
        self._step = self._me.c_step if self.model_exchange else self.fmu.dll[fn("DoStep")]
        c = self._c = ctypes.c_void_p(self.fmu.component)
        self._eval_args: dict[tuple[tuple[int, ...], tuple[int, ...]], Any] = {}
        self._trial = None
        real_in = [q.name for q in self.inputs if kind_of(self._vars[q.name].type) == "real"]
        n_all_out = len(self.outputs) - (self._slope is not None)
        real_out = [q.name for q in self.outputs[:n_all_out]
                    if kind_of(self._vars[q.name].type) == "real"]  # fmt: skip
        n_in, n_out = len(real_in), len(real_out)
        self._typed_in = [q.name for q in self.inputs[n_in:]]
        self._typed_out = [q.name for q in self.outputs[n_out:n_all_out]]
        vr_in, vr_out = self._unique_vrs(real_in), self._unique_vrs(real_out)
        self._vr_in = (ctypes.c_uint32 * len(vr_in))(*vr_in)
        self._vr_out = (ctypes.c_uint32 * len(vr_out))(*vr_out)
        self._buf_in = (ctypes.c_double * n_in)()
        self._buf_out = (ctypes.c_double * n_out)()
        self._np_in = np.ctypeslib.as_array(self._buf_in) if n_in else np.zeros(0)
        self._np_out = np.ctypeslib.as_array(self._buf_out) if n_out else np.zeros(0)
        self._f_in = np.array([self._factor[q] for q in real_in])
        self._f_out = np.array([self._factor[q] for q in real_out])
        self._o_in = np.array([self._offset[q] for q in real_in])
        self._o_out = np.array([self._offset[q] for q in real_out])
        self._scaled = bool(np.any(self._f_in != 1.0) or np.any(self._f_out != 1.0)
                            or np.any(self._o_in != 0.0) or np.any(self._o_out != 0.0))
        # derivatives take the factors only (x / 1.0 is x: skipped when all are 1)
        self._der_scaled = bool(np.any(self._f_in != 1.0) or np.any(self._f_out != 1.0))
        self._n_in, self._n_out = n_in, n_out
        self._eval_ok = (self._slope is None and not self._typed_in and not self._typed_out
                         and len(vr_in) == n_in)  # fmt: skip
        if self.can_interpolate_inputs and not self.model_exchange:
            self._set_der = dll[fn("SetRealInputDerivatives")]
            orders = [(ctypes.c_int * n_in)(*([k] * n_in)) for k in (1, 2)]
            self._buf_der = (ctypes.c_double * n_in)()
            self._np_der = np.ctypeslib.as_array(self._buf_der)
            self._der_in_args = [(c, self._vr_in, ctypes.c_size_t(n_in), o, self._buf_der)
                                 for o in orders]  # fmt: skip
        if self.can_get_output_rates and not self.model_exchange:  # ME: by the stepper
            self._get_der = dll[fn("GetRealOutputDerivatives")]
            self._der_args: dict[tuple[int, ...], Any] = {}
            if self.can_interpolate_inputs:
                self._zero_der_args = (c, self._vr_in, ctypes.c_size_t(n_in), orders[0],
                                       (ctypes.c_double * n_in)())  # fmt: skip
        self._set_args = self._value_args(self._vr_in, self._buf_in)
        self._get_args = self._value_args(self._vr_out, self._buf_out)
        self._u_typed = [q.start for q in self.inputs[n_in:]]
        self._t_c, self._h_c = ctypes.c_double(), ctypes.c_double()  # doStep's t and h
        if self.model_exchange:  # ModelExchangeStepper.c_step(c, t, h)
            self._step_args: tuple[Any, ...] = (c, self._t_c, self._h_c)
        elif fmi3:  # noSetFMUStatePriorToCurrentPoint, then the flags and lastSuccessfulTime
            self._flags = [ctypes.c_bool() for _ in range(3)]
            self._last = ctypes.c_double()
            self._step_args = (
                c, self._t_c, self._h_c, ctypes.c_bool(True),
                *[ctypes.byref(b) for b in self._flags], ctypes.byref(self._last))  # fmt: skip
        else:  # fmi2DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint), fmiDoStep's newStep
            self._step_args = (c, self._t_c, self._h_c,
                               ctypes.c_int(1) if self.major == 2 else ctypes.c_ubyte(1))

    def _value_args(self, vr: Any, buf: Any) -> tuple[Any, ...]:
        """The arguments of fmi2Set/GetReal (c, vr, nvr, values) or fmi3Set/GetFloat64
        (instance, vr, nvr, values, nValues) for the ctypes arrays ``vr`` and ``buf``."""
        tail = (ctypes.c_size_t(len(buf)),) if self.fmi3 else ()
        return (self._c, vr, ctypes.c_size_t(len(vr)), buf, *tail)

    def _eval_arguments(self, inputs: tuple[int, ...], outputs: tuple[int, ...]) -> tuple:
        """The trial set and get of the inputs and outputs at these indexes (ctypes
        arguments, their buffers as arrays, the ports' factors and offsets), made once per
        set of ports."""
        args = self._eval_args.get((inputs, outputs))
        if args is None:
            buf_i, buf_o = (ctypes.c_double * len(inputs))(), (ctypes.c_double * len(outputs))()
            args = self._eval_args[inputs, outputs] = (
                self._value_args((ctypes.c_uint32 * len(inputs))(
                    *(self._vr_in[i] for i in inputs)), buf_i),
                self._value_args((ctypes.c_uint32 * len(outputs))(
                    *(self._vr_out[i] for i in outputs)), buf_o),
                np.ctypeslib.as_array(buf_i), np.ctypeslib.as_array(buf_o),
                self._f_in[list(inputs)], self._o_in[list(inputs)],
                self._f_out[list(outputs)], self._o_out[list(outputs)])  # fmt: skip
        return args

    def trial_output(self, inputs: tuple[int, int], output: int,
                     ) -> Callable[[float, float], float]:
        """:meth:`evaluate_outputs` of one output at two inputs on plain floats (see
        :meth:`cosim.master.component.Component.trial_output`): the ctypes buffers set and
        read directly."""
        if not self._eval_ok:
            return super().trial_output(inputs, output)
        args = self._eval_arguments(tuple(inputs), (output,))
        (_, _, _, buf_i, *_), (_, _, _, buf_o, *_) = args[:2]
        set_real, get_real, set_args, get_args = self._set, self._get, args[0], args[1]
        (fi0, fi1), (oi0, oi1) = args[4].tolist(), args[5].tolist()
        fo, oo = float(args[6][0]), float(args[7][0])
        scaled = self._scaled

        def value(a: float, b: float) -> float:  # evaluate_outputs on plain floats
            if self._trial is not args:
                if self._trial is not None:
                    self._restore()
                self._trial = args
            buf_i[0], buf_i[1] = ((a - oi0) / fi0, (b - oi1) / fi1) if scaled else (a, b)
            s_set, s_get = set_real(*set_args), get_real(*get_args)
            if s_set > 1 or s_get > 1:
                self._fail("evaluate outputs at trial inputs", max(s_set, s_get), self._t)
            return buf_o[0] * fo + oo if scaled else buf_o[0]
        return value

    def _der_arguments(self, outputs: tuple[int, ...]) -> tuple:
        """The output derivatives' get at these indexes (its ctypes arguments, the values'
        buffer as an array, the ports' factors), made once per set of outputs."""
        args = self._der_args.get(outputs)
        if args is None:
            n = len(outputs)
            out = (ctypes.c_double * n)()
            tail = (ctypes.c_size_t(n),) if self.fmi3 else ()
            args = self._der_args[outputs] = (
                (self._c, (ctypes.c_uint32 * n)(*(self._vr_out[i] for i in outputs)),
                 ctypes.c_size_t(n), (ctypes.c_int * n)(*([1] * n)), out, *tail),
                np.ctypeslib.as_array(out), self._f_out[list(outputs)])  # fmt: skip
        return args

    def output_rate(self, output: int) -> Callable[[], float]:
        """:meth:`output_rates` of one output on plain floats (see
        :meth:`cosim.master.component.Component.output_rate`)."""
        if getattr(self, "_der_args", None) is None:  # none, by the stepper (ME) or in a worker
            return super().output_rate(output)  # type: ignore[misc]
        get_args, _, factors = self._der_arguments((output,))
        buf, factor = get_args[4], float(factors[0])
        zero = self._zero_der_args if self.can_interpolate_inputs else None
        set_der, get_der, scaled = getattr(self, "_set_der", None), self._get_der, self._der_scaled

        def rate() -> float:
            if self._trial is not None:
                self._restore()
            if zero is not None and (status := set_der(*zero)) > 1:
                self._fail("set input derivatives", status, self._t)
            if (status := get_der(*get_args)) > 1:
                self._fail("get output derivatives", status, self._t)
            return buf[0] * factor if scaled else buf[0]
        return rate

    def _unique_vrs(self, names: list[str]) -> list[int]:
        """Value references of ``names``, one per variable (FMI 3 arrays: all elements)."""
        return [v.valueReference for v, _ in self._groups(names)]
