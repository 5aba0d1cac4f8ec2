"""cosim: co-simulation of hydraulically actuated machines (a logging harvester boom)."""

from cosim.errors import CosimError

__version__ = "0.1.0"

__all__ = ["CosimError", "__version__"]
