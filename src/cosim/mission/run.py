"""Run the paper's mission: build the system, step it with the master, write results.

Fidelity "cosim" couples the Exudyn boom to the hydraulic FMUs (the product's full
co-simulation); "kinematic" swaps in :class:`~cosim.mission.plant.KinematicBoom` (ideal
actuators) for fast planner checks. Both use the same controller, laser and supervisor.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.control.controller import ACTUATORS, ActuatorModel, BoomController
from cosim.control.supervisor import MissionSupervisor
from cosim.errors import ModelError, SimulationError
from cosim.kinematics import BoomKinematics
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import RunResult, simulate
from cosim.mission.plant import KinematicBoom
from cosim.mission.scenario import Scenario, load_scenario
from cosim.sensing.component import LaserComponent
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import load_stand
from cosim.system import System

FIDELITIES = ("kinematic", "cosim")


@dataclass
class MissionRun:
    """What a mission produced: the master's result, the supervisor and the run folder."""

    result: RunResult
    supervisor: MissionSupervisor
    folder: Path
    kin: BoomKinematics


def _actuator_models(scenario: Scenario) -> dict[str, ActuatorModel]:
    table = scenario["control"].get("actuators", {})
    out = {}
    for a in ACTUATORS:
        spec = table.get(a)
        if spec is None:
            raise ModelError(f"scenario {scenario.path.name}: [control.actuators.{a}] missing "
                             "(K_v m/s or rad/s, omega_h rad/s, zeta_h)")
        out[a] = ActuatorModel(float(spec["K_v"]), float(spec["omega_h"]),
                               float(spec.get("zeta_h", 0.2)))
    return out


def build_mission_system(scenario: Scenario, fidelity: str = "cosim",
                         ) -> tuple[System, MissionSupervisor, BoomKinematics]:
    """The mission's components and connections for ``fidelity``."""
    if fidelity not in FIDELITIES:
        raise ModelError(f"fidelity {fidelity!r} unknown (one of {FIDELITIES})")
    machine, ctrl_cfg, sim = scenario["machine"], scenario["control"], scenario["simulation"]
    kin = BoomKinematics.from_toml(machine.get("kinematics", "harvester.toml"))
    stand = load_stand(machine.get("stand", "stand.toml"))
    q0 = kin.check_joints(np.asarray(scenario["initial"]["q"], float))
    sup = MissionSupervisor(kin, stand, scenario["phase"], ctrl_cfg,
                            held=tuple(machine.get("held_joints", [0])))
    step = float(sim["step"])
    dt = sup.dt
    ctrl_rate = round(dt / step)
    if ctrl_rate < 1 or abs(ctrl_rate * step - dt) > 1e-9:
        raise ModelError(f"control period {dt} s must be a whole multiple of the macro step "
                         f"{step} s")
    actuators = _actuator_models(scenario)
    system = System(name=f"mission-{fidelity}")
    ctrl = BoomController("ctrl", sup, actuators, q0)
    system.add(ctrl, rate=ctrl_rate)
    sens = scenario.get("sensing", {})
    scanner = LaserScanner(fov=float(sens.get("fov", np.pi)),
                           resolution=float(sens.get("resolution", np.deg2rad(0.25))),
                           max_range=float(sens.get("max_range", 15.0)),
                           sigma=float(sens.get("sigma", 0.01)))
    laser = LaserComponent("laser", scanner, stand)
    laser.felled = sup.felled  # the world: felled trees no longer stand
    laser_rate = max(1, round(1.0 / (float(sens.get("rate", 10.0)) * step)))
    system.add(laser, rate=laser_rate)
    if fidelity == "kinematic":
        boom = KinematicBoom("boom", kin, q0, np.array([actuators[a].K_v for a in ACTUATORS]),
                             hang_length=float(ctrl_cfg.get("hang_length", 1.25)))
        system.add(boom)
        for a in ACTUATORS:
            system.connect(f"ctrl.u_{a} -> boom.u_{a}")
    else:
        raise SimulationError("fidelity 'cosim' is not wired yet")
    for i in range(1, 6):
        system.connect(f"boom.q{i} -> ctrl.q{i}")
    for src, dst in (("head_x", "x"), ("head_y", "y"), ("head_z", "z"), ("head_yaw", "yaw")):
        system.connect(f"boom.{src} -> laser.{dst}")
    for k in range(3):
        for c in "xyzr":
            system.connect(f"laser.trunk{k}_{c} -> ctrl.trunk{k}_{c}")
    return system, sup, kin


def run_mission(scenario: str | Path = "mission.toml", out_dir: str | Path = "runs/mission",
                macro_step: float | None = None, fidelity: str | None = None,
                overrides: dict[str, Any] | None = None, plots: bool = True) -> MissionRun:
    """Run a mission scenario and write ``signals.csv``, ``run.json``, ``events.json``,
    ``report.md`` and the plots into ``out_dir``. A failure keeps what was computed."""
    sc = load_scenario(scenario)
    if overrides:
        sc = sc.with_overrides(overrides)
    if macro_step is not None:
        sc = sc.with_overrides({"simulation.step": macro_step})
    fid = fidelity or sc["simulation"].get("fidelity", "cosim")
    system, sup, kin = build_mission_system(sc, fid)
    sim = sc["simulation"]
    options = MasterOptions(step=float(sim["step"]),
                            algorithm=sim.get("algorithm", "gauss-seidel"))
    out = Path(out_dir)
    result = simulate(system, options, float(sim.get("stop_time", 60.0)), out_dir=out,
                      interval=float(sim.get("output_interval", 0.02)),
                      config={"scenario": str(sc.path), "fidelity": fid, **sc.data},
                      raise_on_failure=False)
    run = MissionRun(result, sup, out, kin)
    events = [e.__dict__ for e in sup.events]
    (out / "events.json").write_text(json.dumps(events, indent=1, default=float) + "\n")
    from cosim.mission.report import write_report

    write_report(run, plots=plots)
    if result.failure:
        raise SimulationError(f"mission failed: {result.failure} (partial results in {out})")
    return run
