"""An FMU of any FMI version (1.0, 2.0, 3.0) and interface (co-simulation or Model
Exchange) instantiated and initialised through fmpy, with a logger that keeps its warnings
and errors (printf arguments filled in by fmpy's native logger proxy for FMI 1 and 2)."""

from __future__ import annotations

import collections
from collections.abc import Callable
from ctypes import byref
from pathlib import Path
from typing import Any

from cosim.errors import ModelError

CO_SIMULATION, MODEL_EXCHANGE = "co-simulation", "model-exchange"
INTERFACES = (CO_SIMULATION, MODEL_EXCHANGE)


def fmi_major(md: Any, path: Path) -> int:
    """1, 2 or 3: the FMI version of the model description ``md`` of the FMU at ``path``."""
    major = str(md.fmiVersion).split(".")[0]
    if major not in ("1", "2", "3"):
        raise ModelError(f"FMU {path}: FMI {md.fmiVersion} not supported (1.0, 2.0, 3.0)")
    return int(major)


def fmi1_capabilities(md: Any, path: Path) -> None:
    """FMI 1.0 co-simulation: the capabilities of ``Implementation/*/Capabilities`` (which
    fmpy does not read) set on ``md.coSimulation`` under their FMI 2 names."""
    import zipfile
    from xml.etree import ElementTree as ET

    if md.coSimulation is None:
        return
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    caps = root.find("Implementation/*/Capabilities")
    if caps is None:
        return
    for name in ("canHandleVariableCommunicationStepSize", "canInterpolateInputs"):
        setattr(md.coSimulation, name, caps.get(name, "false") in ("true", "1"))
    md.coSimulation.maxOutputDerivativeOrder = int(caps.get("maxOutputDerivativeOrder", "0"))


def choose_interface(md: Any, path: Path, interface: str | None) -> str:
    """The interface to use: ``interface`` if given (checked), else co-simulation where the
    FMU has it, else Model Exchange."""
    has = {CO_SIMULATION: md.coSimulation is not None,
           MODEL_EXCHANGE: md.modelExchange is not None}  # fmt: skip
    if interface is None:
        if not any(has.values()):
            only = (" (only FMI 3 Scheduled Execution, which cosim does not run)" if
                    getattr(md, "scheduledExecution", None) is not None else "")
            raise ModelError(f"FMU {path} declares neither co-simulation nor Model "
                             f"Exchange{only}; ask for an export with one of them")
        return CO_SIMULATION if has[CO_SIMULATION] else MODEL_EXCHANGE
    if interface not in INTERFACES:
        raise ModelError(f"FMU {path.name}: interface = {interface!r}; use one of "
                         f"{', '.join(INTERFACES)} (or leave it out)")
    if not has[interface]:
        other = next(k for k in INTERFACES if k != interface)
        raise ModelError(f"FMU {path.name} has no {interface} interface; use interface = "
                         f"{other!r} or leave it out")  # fmt: skip
    return interface


def interface_of(md: Any, interface: str) -> Any:
    """fmpy's description of the chosen interface (modelIdentifier, capabilities)."""
    return md.coSimulation if interface == CO_SIMULATION else md.modelExchange


def instantiate(md: Any, major: int, interface: str, common: dict[str, str],
                said: collections.deque[str]) -> Any:
    """The fmpy FMU object, instantiated; its warnings and errors are appended to ``said``."""
    from fmpy import fmi1, fmi2, fmi3

    def keep(status: int, message: bytes | None) -> None:
        if status >= 1 and message:  # warning and worse
            said.append(message.decode("utf-8", "replace").strip())

    me = interface == MODEL_EXCHANGE
    if major == 3:
        fmu = (fmi3.FMU3Model if me else fmi3.FMU3Slave)(guid=md.instantiationToken, **common)
        fmu.instantiate(logMessage=lambda env, status, cat, msg: keep(status, msg))
        return fmu
    from fmpy.logging import addLoggerProxy

    mod = fmi1 if major == 1 else fmi2
    callbacks = mod.fmi1CallbackFunctions() if major == 1 else mod.fmi2CallbackFunctions()
    logger = mod.fmi1CallbackLoggerTYPE if major == 1 else mod.fmi2CallbackLoggerTYPE
    callbacks.logger = logger(lambda c, name, status, cat, msg: keep(status, msg))
    callbacks.allocateMemory = mod.defaultCallbacks.allocateMemory
    callbacks.freeMemory = mod.defaultCallbacks.freeMemory
    addLoggerProxy(byref(callbacks))  # formats the printf message natively
    cls = {(1, False): fmi1.FMU1Slave, (1, True): fmi1.FMU1Model,
           (2, False): fmi2.FMU2Slave, (2, True): fmi2.FMU2Model}[major, me]  # fmt: skip
    fmu = cls(guid=md.guid, **common)
    if major == 1:
        fmu.instantiate(functions=callbacks)
        if not fmu.component:
            raise RuntimeError("failed to instantiate the FMU")
    else:
        fmu.instantiate(callbacks=callbacks)
    fmu.keep_callbacks = callbacks  # referenced by the FMU for its whole life
    return fmu


def initialize(fmu: Any, major: int, interface: str, tolerance: float | None, t0: float,
               write_parameters: Callable[[], None], set_inputs: Callable[[], None]) -> Any:
    """Set-up, parameters, start values of the inputs and initialisation, in each version's
    order. Returns FMI 1 Model Exchange's initial event info (else None); an FMI 2 / 3
    Model Exchange FMU is left in event mode."""
    me = interface == MODEL_EXCHANGE
    if major == 1:
        if me:
            fmu.setTime(t0)
        write_parameters()
        set_inputs()
        if me:
            return fmu.initialize(toleranceControlled=int(tolerance is not None),
                                  relativeTolerance=tolerance or 0.0)
        fmu.initialize(tStart=t0)
        return None
    if major == 2:
        fmu.setupExperiment(tolerance=tolerance, startTime=t0)
    write_parameters()
    if major == 3:
        fmu.enterInitializationMode(tolerance=tolerance, startTime=t0)
    else:
        fmu.enterInitializationMode()
    set_inputs()
    fmu.exitInitializationMode()
    return None


def c_function(fmu: Any, major: int, name: str) -> str:
    """The C name of FMI function ``name`` (FMI 2 spelling without prefix, e.g. "SetReal",
    "DoStep") in this FMU's library."""
    if major == 3:
        return "fmi3" + {"SetReal": "SetFloat64", "GetReal": "GetFloat64",
                         "GetRealOutputDerivatives": "GetOutputDerivatives"}.get(name, name)
    if major == 2:
        return "fmi2" + name
    return f"{fmu.modelIdentifier}_fmi{name}"
