"""Missions: the paper's capture / fell / drag / process / move sequence as a scripted run
(:mod:`cosim.mission.run`), and :mod:`cosim.mission.crane_demo`, the whole boom on its five
hydraulic FMUs following joint set-points with the controller's PIDs."""

from cosim.mission.assembly import build_mission_system
from cosim.mission.run import MissionRun, run_mission
from cosim.mission.scenario import Scenario, load_scenario

__all__ = ["MissionRun", "Scenario", "build_mission_system", "load_scenario", "run_mission"]
