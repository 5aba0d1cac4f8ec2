"""Missions: the paper's capture / fell / drag / process / move sequence as a scripted run."""

from cosim.mission.run import MissionRun, build_mission_system, run_mission
from cosim.mission.scenario import Scenario, load_scenario

__all__ = ["MissionRun", "Scenario", "build_mission_system", "load_scenario", "run_mission"]
