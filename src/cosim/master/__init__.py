"""cosim.master: component protocol, master algorithms, recorder and run folder."""

from cosim.master.algorithm import Master, MasterOptions, RunStats
from cosim.master.component import Component, Port
from cosim.master.recorder import Recorder, RunResult, simulate

__all__ = ["Component", "Master", "MasterOptions", "Port", "Recorder", "RunResult", "RunStats",
           "simulate"]
