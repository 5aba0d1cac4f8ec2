"""cosim.mechanics: the Exudyn multibody model of the boom and its co-simulation component.

- :class:`MechanicsData` reads the ``[mechanics.*]`` mass tables of a machine file;
- :class:`BoomModel` builds the Exudyn system (bodies, pins, the jib four-bar closed by a
  constraint, cylinder force elements, hanging head) and steps it;
- :class:`BoomMechanics` is the component the co-simulation master drives;
- the whole boom on its five hydraulic FMUs is :mod:`cosim.mission.crane_demo` (a layer
  up: it uses the controller's PID).
"""

from cosim.mechanics.component import BoomMechanics
from cosim.mechanics.data import BodyData, MechanicsData
from cosim.mechanics.model import ACTUATORS, BoomModel, SolverOptions

__all__ = ["ACTUATORS", "BodyData", "BoomMechanics", "BoomModel", "MechanicsData",
           "SolverOptions"]
