"""Error types shared by all cosim packages."""


class CosimError(Exception):
    """A user-facing error: bad input file, parameter, FMU or target.

    The message names the offending input and how to fix it; the CLI prints it on one
    line and exits with code 2.
    """


class ModelError(CosimError, ValueError):
    """Inconsistent or missing machine / model data (a TOML file, a parameter)."""


class SimulationError(CosimError):
    """A run failed (an FMU error, a NaN output, a diverging solver)."""
