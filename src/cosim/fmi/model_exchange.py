"""A Model Exchange FMU (FMI 1.0, 2.0, 3.0) stepped like a co-simulation FMU: its
continuous states integrated over each macro step by CVODE (SUNDIALS, as shipped with fmpy:
BDF, dense Newton), with state events (zero crossings of its event indicators, located by
CVODE's root finding), time events (its next event time, a stop time of the integration) and
step events (``completedIntegratorStep`` after every internal step) handled by an event
iteration, and its inputs held over the step.

Between macro steps the FMU rests in event mode (FMI 2 and 3): inputs of any variability may
be set there, and the next step begins with an event iteration that takes them in, so a
discontinuous input is an input event. The integrator restarts at every macro step from the
FMU's states (a rollback of the FMU's state needs nothing more). The relative tolerance is
the component's ``tolerance`` (default 1e-6); absolute tolerances are that times each
state's nominal value. An FMU that asks to terminate at the end of a step keeps that step
(its outputs are recorded); the run ends at the next step (:class:`TerminationRequested`).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np

from cosim.errors import SimulationError, TerminationRequested
from cosim.fmi.instances import c_function

DEFAULT_RTOL = 1e-6
_MAX_STEPS = 200_000  # internal steps per macro step before the step is refused
_OK, _ERROR = 0, 3
_CV_NORMAL, _CV_ONE_STEP = 1, 2


def _cvode() -> Any:
    """fmpy's SUNDIALS bindings, with the functions it does not bind."""
    from fmpy import sundials as sd
    from fmpy.sundials import libraries as libs

    for lib, name, args in ((libs.sundials_cvode, "CVodeSetStopTime", [ctypes.c_void_p,
                                                                        ctypes.c_double]),
                            (libs.sundials_nvecserial, "N_VDestroy_Serial", [sd.N_Vector]),
                            (libs.sundials_sunmatrixdense, "SUNMatDestroy_Dense",
                             [ctypes.c_void_p]),
                            (libs.sundials_sunlinsoldense, "SUNLinSolFree_Dense",
                             [ctypes.c_void_p]),
                            (libs.sundials_core, "SUNContext_Free",
                             [ctypes.POINTER(ctypes.c_void_p)]),
                            (libs.sundials_cvode, "CVodeGetNumSteps",
                             [ctypes.c_void_p, ctypes.POINTER(ctypes.c_long)])):  # fmt: skip
        if not hasattr(sd, name):
            f = getattr(lib, name)
            f.argtypes, f.restype = args, (None if name.startswith("N_V") else ctypes.c_int)
            setattr(sd, name, f)
    return sd


class ModelExchangeStepper:
    """Steps the instantiated and initialised fmpy Model Exchange FMU ``fmu`` (FMI
    ``major``) from macro step to macro step. ``label`` heads messages (component and
    FMU file); ``init_event``: FMI 1's event info returned by its initialisation; ``said``
    (a list or deque) gets the reason of a failed step; ``has_inputs``: the FMU has inputs
    (which may jump between steps)."""

    def __init__(self, fmu: Any, md: Any, major: int, tolerance: float | None, t0: float,
                 label: str, init_event: Any = None, said: Any = None,
                 has_inputs: bool = True) -> None:
        self.fmu, self.major, self.label = fmu, major, label
        self.said = said if said is not None else []
        #: inputs may jump between steps: CVODE restarts at every step (else only after
        #: events and rollbacks)
        self.restart_each_step = has_inputs
        self.rtol = DEFAULT_RTOL if tolerance is None else tolerance
        self.nx = int(md.numberOfContinuousStates)
        self.nz = int(md.numberOfEventIndicators)
        me = md.modelExchange
        self.needs_completed = major == 1 or bool(getattr(me, "needsCompletedIntegratorStep",
                                                          True))  # fmt: skip
        self.c = ctypes.c_void_p(fmu.component)
        f: Callable[[str], Any] = lambda name: getattr(fmu.dll, c_function(fmu, major, name))  # noqa: E731
        self._set_time = f("SetTime")
        self._set_x = f("SetContinuousStates")
        self._get_x = f("GetContinuousStates")
        self._get_dx = f("GetContinuousStateDerivatives" if major == 3 else "GetDerivatives")
        self._get_z = f("GetEventIndicators")
        self._get_real = f("GetReal")
        self._set_real = f("SetReal")
        self._in: tuple[Any, ...] | None = None  # inputs moving during a step (interpolated)
        self._get_nominal = f("GetNominalContinuousStates" if major == 1
                              else "GetNominalsOfContinuousStates")  # fmt: skip
        self.in_event_mode = major > 1  # FMI 2 / 3 leave initialisation in event mode
        self.next_time: float | None = None
        self.pending_end: float | None = None
        self.t = t0
        self.counts = {"calls": 0, "rhs": 0, "state_events": 0, "time_events": 0,
                       "step_events": 0}  # fmt: skip
        #: one internal step per call where completedIntegratorStep must follow each, else
        #: CVODE runs to the stop time (or a root) in one call
        self.itask = _CV_ONE_STEP if self.needs_completed else _CV_NORMAL
        if major == 1:
            self._fmi1_event_info(init_event, t0)
        else:
            self._iterate(t0)
        self._setup_cvode(t0)

    # CVODE --------------------------------------------------------------
    def _setup_cvode(self, t0: float) -> None:
        sd = self.sd = _cvode()
        n = max(self.nx, 1)  # an FMU without states: one dummy state (root finding only)
        self.ctx = sd.SUNContext()
        self._check(sd.SUNContext_Create(sd.SUN_COMM_NULL, ctypes.byref(self.ctx)), "create")
        self.y = sd.N_VNew_Serial(n, self.ctx)
        self.abstol = sd.N_VNew_Serial(n, self.ctx)
        self.py = sd.NV_DATA_S(self.y)
        self.np_y = np.ctypeslib.as_array(self.py, (n,))
        self.np_abstol = np.ctypeslib.as_array(sd.NV_DATA_S(self.abstol), (n,))
        self.np_y[:] = 0.0
        self.mem = sd.CVodeCreate(sd.CV_BDF, self.ctx)
        # callbacks taking the vectors as addresses (their data pointers cached: CVODE
        # works on a fixed set of vectors), cast to the types fmpy's bindings expect
        self._data: dict[int, Any] = {}
        self._cb = (ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_void_p,
                                     ctypes.c_void_p, ctypes.c_void_p)(self._f),
                    ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_void_p,
                                     ctypes.POINTER(ctypes.c_double), ctypes.c_void_p)(self._g))
        self._rhs = ctypes.cast(self._cb[0], sd.CVRhsFn)  # kept: CVODE holds the pointers
        self._root = ctypes.cast(self._cb[1], sd.CVRootFn)
        self._error: list[str] = []
        self._err_fn = sd.SUNErrHandlerFn(
            lambda line, func, file, msg, code, data, ctx: self._error.append(
                f"{(func or b'').decode()}: {(msg or b'').decode()}"))  # fmt: skip
        self._check(sd.SUNContext_PushErrHandler(self.ctx, self._err_fn, None), "set-up")
        self._check(sd.CVodeInit(self.mem, self._rhs, t0, self.y), "init")
        if self.nz:
            self._check(sd.CVodeRootInit(self.mem, self.nz, self._root), "root init")
            self._check(sd.CVodeSetNoInactiveRootWarn(self.mem), "root init")
        self.A = sd.SUNDenseMatrix(n, n, self.ctx)
        self.LS = sd.SUNLinSol_Dense(self.y, self.A, self.ctx)
        self._check(sd.CVodeSetLinearSolver(self.mem, self.LS, self.A), "linear solver")
        self._check(sd.CVodeSetMaxNumSteps(self.mem, _MAX_STEPS), "step limit")
        self.roots = (ctypes.c_int * max(self.nz, 1))()
        self.py_check = (ctypes.c_double * max(self.nx, 1))()
        self.np_check = np.ctypeslib.as_array(self.py_check)[: self.nx]
        self.cvode_at_t = False  # CVODE's state is at self.t (set by a step)
        self.steps_before = 0  # CVODE's internal steps before its last restart
        self.changed_at_end = False
        self.tret = ctypes.c_double()

    def _check(self, flag: int, what: str) -> None:
        if flag < 0:
            why = f": {self._error[-1]}" if getattr(self, "_error", None) else ""
            raise SimulationError(f"{self.label}: CVODE {what} failed (flag {flag}){why}")

    def _vector(self, address: int) -> Any:
        """The data pointer of the N_Vector at ``address``."""
        data = self._data.get(address)
        if data is None:
            data = self._data[address] = self.sd.NV_DATA_S(
                ctypes.cast(address, self.sd.N_Vector))  # fmt: skip
        return data

    def interpolate_inputs(self, vr: Any, u: np.ndarray, rates: np.ndarray) -> None:
        """The inputs ``vr`` (a ctypes array of value references) move at ``rates`` (FMU
        units per s) during the following steps, from their values at each step's start
        (``u``: a live view of the inputs as last set); zero rates: held."""
        if not np.any(rates):
            self._in = None
            return
        n = len(vr)
        buf = (ctypes.c_double * n)()
        tail = (ctypes.c_size_t(n),) if self.major == 3 else ()
        self._in = (vr, u, np.array(rates, dtype=float), buf, np.ctypeslib.as_array(buf),
                    tail, np.array(u, dtype=float), self.t)  # fmt: skip

    def _move_inputs(self, t: float) -> bool:
        """The interpolated inputs set for time t; False if the FMU refused them."""
        vr, _, rates, buf, np_buf, tail, u0, t0 = self._in  # type: ignore[misc]
        np_buf[...] = u0 + rates * (t - t0)
        return self._set_real(self.c, vr, ctypes.c_size_t(len(vr)), buf, *tail) <= 1

    def _f(self, t: float, y: int, ydot: int, _data: Any) -> int:
        """dx/dt for CVODE: the FMU's derivatives at time t and states y."""
        self.counts["rhs"] += 1
        if self._set_time(self.c, t) > 1 or (self._in is not None and not self._move_inputs(t)):
            return -1
        if not self.nx:
            self._vector(ydot)[0] = 0.0
            return 0
        if self._set_x(self.c, self._vector(y), self.nx) > 1:
            return 1  # recoverable: CVODE retries with a smaller step
        return 0 if self._get_dx(self.c, self._vector(ydot), self.nx) <= 1 else 1

    def _g(self, t: float, y: int, gout: Any, _data: Any) -> int:
        """The FMU's event indicators at time t and states y."""
        if self._set_time(self.c, t) > 1 or (self._in is not None and not self._move_inputs(t)):
            return -1
        if self.nx and self._set_x(self.c, self._vector(y), self.nx) > 1:
            return -1
        return 0 if self._get_z(self.c, gout, self.nz) <= 1 else -1

    def _restart(self, t: float) -> None:
        """CVODE restarted at time t from the FMU's states and nominal values."""
        if self.nx:
            if self._get_x(self.c, self.py, self.nx) > 1:
                raise SimulationError(f"{self.label}: get continuous states failed at t = "
                                      f"{t:.9g} s")
            if self._get_nominal(self.c, self.sd.NV_DATA_S(self.abstol), self.nx) > 1:
                self.np_abstol[:] = 1.0
            self.np_abstol[:] = self.rtol * np.where(self.np_abstol > 0, self.np_abstol, 1.0)
        else:
            self.np_abstol[:] = self.rtol
        self.steps_before += self._steps()  # a restart clears CVODE's counters
        self._check(self.sd.CVodeReInit(self.mem, t, self.y), "restart")
        self._check(self.sd.CVodeSVtolerances(self.mem, self.rtol, self.abstol), "tolerances")

    # events -------------------------------------------------------------
    def _fmi1_event_info(self, info: Any, t: float) -> bool:
        """FMI 1: the event iteration until it converges (``info``: a first result); True
        if the states' values or references changed."""
        changed = False
        while True:
            converged, refs, values, terminate, upcoming, t_next = (info or
                                                                    self.fmu.eventUpdate())
            info, changed = None, changed or refs or values
            if terminate:
                self._terminate(t)
            if converged:
                self.next_time = float(t_next) if upcoming else None
                return changed

    def _iterate(self, t: float) -> bool:
        """An event iteration at time t: FMI 2 / 3 in event mode, FMI 1 by eventUpdate;
        True if the values or nominals of the continuous states changed."""
        if self.major == 1:
            return self._fmi1_event_info(None, t)
        if not self.in_event_mode:
            self.fmu.enterEventMode()
            self.in_event_mode = True
        update = self.fmu.newDiscreteStates if self.major == 2 else self.fmu.updateDiscreteStates
        changed = False
        while True:
            needed, terminate, nominals, values, next_defined, t_next = update()
            changed = changed or nominals or values
            if terminate:
                self._terminate(t)
            if not needed:
                self.next_time = float(t_next) if next_defined else None
                return changed

    def _continuous(self) -> None:
        if self.in_event_mode:
            self.fmu.enterContinuousTimeMode()
            self.in_event_mode = False

    def _terminate(self, t: float) -> None:
        raise TerminationRequested(f"{self.label} requested to end the simulation at "
                                   f"t = {t:.9g} s", t)

    def _completed_step(self, t: float) -> bool:
        """completedIntegratorStep: True for a step event."""
        if self.major == 1:
            return bool(self.fmu.completedIntegratorStep())
        event, terminate = self.fmu.completedIntegratorStep()
        if terminate:
            self._terminate(t)
        return bool(event)

    # the macro step -----------------------------------------------------
    def c_step(self, _c: Any, t_c: ctypes.c_double, h_c: ctypes.c_double, *_: Any) -> int:
        """The step with doStep's arguments (component, t, h): an FMI status."""
        return self.step(t_c.value, h_c.value)

    def step(self, t: float, h: float) -> int:
        """Integrate from t to t + h (s), the inputs as set: 0 (OK) or 3 (error, the reason
        in :attr:`error`). Raises :class:`TerminationRequested` for an FMU that asks to end
        the run (at the end of the step: at the next call)."""
        if self.pending_end is not None:
            self._terminate(self.pending_end)
        sd, t_end = self.sd, t + h
        eps = 1e-12 * max(1.0, abs(t_end))
        if self._in is not None:  # the inputs as set now, at the step's start
            self._in = (*self._in[:6], np.array(self._in[1], dtype=float), t)
        self._set_time(self.c, t)
        changed = self._iterate(t)  # the inputs set since the last step
        self._continuous()
        if changed or self.restart_each_step or not self._continues(t):
            self._restart(t)
        t_cur, n = t, 0
        self.error = ""
        while t_cur < t_end - eps:
            time_event = self.next_time is not None and self.next_time < t_end - eps
            t_stop = max(self.next_time, t_cur) if time_event else t_end  # type: ignore[type-var]
            if t_stop > t_cur + eps:
                self._check(sd.CVodeSetStopTime(self.mem, t_stop), "stop time")
                flag = sd.CVode(self.mem, t_stop, self.y, ctypes.byref(self.tret), self.itask)
                if flag < 0:
                    return self._failed(f"CVODE failed at t = {self.tret.value:.9g} s (flag "
                                        f"{flag})" + (f": {self._error[-1]}" if self._error
                                                      else ""))  # fmt: skip
                n += 1
                if n > _MAX_STEPS:
                    return self._failed(f"more than {_MAX_STEPS} internal steps in one macro "
                                        f"step at t = {t_cur:.9g} s")
                # at the stop time exactly: CV_TSTOP_RETURN, or CV_SUCCESS of a whole CV_NORMAL
                at_stop = flag == 1 or (flag == 0 and self.itask == _CV_NORMAL)
                t_cur = t_stop if at_stop else self.tret.value
                self._set_time(self.c, t_cur)
                if self.nx:
                    self._set_x(self.c, self.py, self.nx)
                event = flag == sd.CV_ROOT_RETURN
                self.counts["state_events"] += event
                if self.needs_completed and self._completed_step(t_cur):
                    self.counts["step_events"] += 1
                    event = True
            else:
                event = False
            at_time_event = time_event and t_cur >= t_stop - eps
            self.counts["time_events"] += at_time_event
            if (event or at_time_event) and t_cur < t_end - eps:
                self._iterate(t_cur)
                self._continuous()
                self._restart(t_cur)
        self.counts["calls"] += n
        self.t, self.cvode_at_t = t_end, True
        self._set_time(self.c, t_end)
        if self._in is not None and not self._move_inputs(t_end):  # as at the end
            return self._failed(f"the FMU refused its interpolated inputs at t = {t_end:.9g} s")
        try:  # an event at the end of the step, then inputs may be set
            self.changed_at_end = self._iterate(t_end)
        except TerminationRequested:
            self.pending_end = t_end  # the step and its outputs stand
        return _OK

    def _continues(self, t: float) -> bool:
        """True if CVODE may go on from where it stopped: at t, at the FMU's states (no
        rollback, no change by the event iteration at the end of the last step)."""
        if self.changed_at_end or self.t != t or not self.cvode_at_t:
            return False
        if self.nx:
            self._get_x(self.c, self.py_check, self.nx)
            return bool(np.array_equal(self.np_check, self.np_y))
        return True

    def output_rates(self, vrs: list[int]) -> np.ndarray:
        """d/dt of the outputs ``vrs`` (FMU units per s) along the trajectory at the end of
        the last step, the inputs held: a central difference of the outputs at the states
        moved by -+ dt along their derivatives (dt = 1e-7 s, wider at late times)."""
        n = len(vrs)
        vr, out = (ctypes.c_uint32 * n)(*vrs), (ctypes.c_double * n)()
        tail = (ctypes.c_size_t(n),) if self.major == 3 else ()
        self._continuous()  # states may be set in continuous-time mode only
        x0 = np.zeros(self.nx)  # the FMU's own states (before the first step: its initial)
        if self.nx:
            self._get_x(self.c, x0.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        dx = np.zeros(self.nx)
        if self.nx and self._get_dx(self.c, dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                                    self.nx) > 1:  # fmt: skip
            raise SimulationError(f"{self.label}: derivatives failed at t = {self.t:.9g} s")
        dt = 1e-7 * max(1.0, abs(self.t))
        y = []
        for sign in (1.0, -1.0):
            x = np.ascontiguousarray(x0 + sign * dt * dx)
            self._set_time(self.c, self.t + sign * dt)
            if self.nx:
                self._set_x(self.c, x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
            if self._get_real(self.c, vr, ctypes.c_size_t(n), out, *tail) > 1:
                raise SimulationError(f"{self.label}: get outputs failed at t = {self.t:.9g} s")
            y.append(np.ctypeslib.as_array(out).copy())
        self._set_time(self.c, self.t)
        if self.nx:  # back exactly: CVODE goes on
            self._set_x(self.c, x0.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        if self.major > 1:
            self.fmu.enterEventMode()  # rest in event mode again: any input may be set
            self.in_event_mode = True
        return (y[0] - y[1]) / (2.0 * dt)

    def _failed(self, why: str) -> int:
        self.error = why
        self.said.append(why)
        return _ERROR

    def report(self) -> dict[str, Any]:
        """For run.json: the solver, its tolerance, states, event indicators and counts
        (CVODE's internal steps, our calls of it, right-hand sides, events)."""
        return {"solver": "CVODE (BDF)", "rtol": self.rtol, "states": self.nx,
                "event_indicators": self.nz, "steps": self.steps_before + self._steps(),
                **self.counts}  # fmt: skip

    def _steps(self) -> int:
        """CVODE's internal steps since its last restart."""
        steps = ctypes.c_long()
        if getattr(self, "mem", None) is not None:
            self.sd.CVodeGetNumSteps(self.mem, ctypes.byref(steps))
        return steps.value

    def free(self) -> None:
        """Free CVODE's memory (the FMU is the caller's)."""
        if getattr(self, "mem", None) is None:
            return
        sd = self.sd
        sd.CVodeFree(ctypes.byref(ctypes.c_void_p(self.mem)))
        sd.SUNLinSolFree_Dense(self.LS)
        sd.SUNMatDestroy_Dense(self.A)
        sd.N_VDestroy_Serial(self.y)
        sd.N_VDestroy_Serial(self.abstol)
        sd.SUNContext_Free(ctypes.byref(self.ctx))
        self.mem = None
