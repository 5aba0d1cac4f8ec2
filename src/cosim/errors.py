"""Error types shared by all cosim packages."""


class CosimError(Exception):
    """A user-facing error: bad input file, parameter, FMU or target.

    The message names the offending input and how to fix it; the CLI prints it on one
    line and exits with code 2.
    """


class ModelError(CosimError, ValueError):
    """Inconsistent or missing machine / model data (a TOML file, a parameter)."""


class SimulationError(CosimError):
    """A run failed (an FMU error, a NaN output, a diverging solver).

    ``status`` is the run status it stands for (see :mod:`cosim.status`): "failed" here,
    "unstable" for :class:`UnstableRun`; the CLI exits with that status's code.
    """

    status = "failed"


class TerminationRequested(SimulationError):
    """A component (an FMU: FMI 2 Discard + fmi2Terminated, FMI 3 ``terminateSimulation``)
    asked to end the simulation at time ``t`` (s): the end of the run, not a failure."""

    def __init__(self, message: str, t: float) -> None:
        super().__init__(message)
        self.t = t

    def __reduce__(self) -> tuple[type, tuple[str, float]]:  # across a worker's pipe
        return type(self), (str(self), self.t)


class RunError(SimulationError):
    """A run that started ended early with ``status`` "failed" or "unstable"; what it
    computed is written (run.json, signals.csv). The CLI exits with the status's code
    (:mod:`cosim.status`); other :class:`SimulationError` before a run are bad input, and
    so is a failure before the first macro step (``started`` False: a component that does
    not initialise with its parameters)."""

    def __init__(self, message: str, status: str = "failed", started: bool = True) -> None:
        super().__init__(message)
        self.status = status
        self.started = started


class UnstableRun(RunError):
    """The run diverged or a watchdog check tripped (coupling energy, pressure bounds,
    oscillation at the macro-step frequency, non-finite values, Newton failure).

    ``trip`` (if any) is the watchdog's record of it: check, bond or signal, time (s),
    measured value and limit.
    """

    def __init__(self, message: str, trip: dict | None = None) -> None:
        super().__init__(message, "unstable")
        self.trip = trip
