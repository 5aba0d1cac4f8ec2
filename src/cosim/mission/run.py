"""Run the paper's mission: build the system, step it with the master, write results.

Fidelity "cosim" couples the Exudyn boom to the hydraulic FMUs (the product's full
co-simulation); "kinematic" swaps in :class:`~cosim.mission.plant.KinematicBoom` (ideal
actuators) for fast planner checks. Both use the same controller, laser and supervisor.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.control.controller import ACTUATORS, ActuatorModel, BoomController
from cosim.control.supervisor import MissionSupervisor
from cosim.errors import ModelError
from cosim.hydraulics.actuators import add_actuators, no_load_speed
from cosim.kinematics import BoomKinematics
from cosim.kinematics.names import JOINT_NAMES
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import RunResult, run_error, simulate, watchdog_options, write_run_json
from cosim.master.watchdog import WatchdogOptions
from cosim.mission.plant import KinematicBoom
from cosim.mission.scenario import Scenario, load_scenario
from cosim.paths import load_toml
from cosim.sensing.component import LaserComponent
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Tree, load_stand
from cosim.status import COMPLETED, INCOMPLETE, VIOLATIONS
from cosim.system import System

FIDELITIES = ("kinematic", "cosim")


@dataclass
class MissionRun:
    """What a mission produced: the master's result, the supervisor and the run folder."""

    result: RunResult
    supervisor: MissionSupervisor
    folder: Path
    kin: BoomKinematics


def _actuator_models(scenario: Scenario, hyd: dict[str, Any]) -> dict[str, ActuatorModel]:
    """What the inner loop knows of each actuator: the no-load speed at full command from
    the valve and piston sizes of the hydraulics file (half the supply across the inlet
    edge), and omega_h, zeta_h from the scenario's ``[control.actuators.*]``."""
    table = scenario["control"].get("actuators", {})
    out = {}
    for a in ACTUATORS:
        spec = table.get(a)
        if spec is None or "omega_h" not in spec:
            raise ModelError(f"scenario {scenario.path.name}: [control.actuators.{a}] needs "
                             "omega_h (rad/s) and zeta_h")
        K_v = float(spec.get("K_v", no_load_speed(hyd, a)))
        out[a] = ActuatorModel(K_v, float(spec["omega_h"]), float(spec.get("zeta_h", 0.2)))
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
    hyd = load_toml(machine.get("hydraulics", "hydraulics.toml"), "hydraulics file")[0]
    actuators = _actuator_models(scenario, hyd)
    system = System(name=f"mission-{fidelity}")
    ctrl = BoomController("ctrl", sup, actuators, q0, force_feedback=fidelity == "cosim",
                          tau_hp=float(ctrl_cfg.get("tau_hp", 0.5)))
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
        _add_hydraulic_boom(system, machine, hyd, kin, q0, sup)
    for i in range(1, 6):
        system.connect(f"boom.q{i} -> ctrl.q{i}")
    # the head's rotator keeps the scanner facing along the boom's slew plane
    for src, dst in (("head_x", "x"), ("head_y", "y"), ("head_z", "z"), ("q2", "yaw")):
        system.connect(f"boom.{src} -> laser.{dst}")
    for k in range(3):
        for c in "xyzr":
            system.connect(f"laser.trunk{k}_{c} -> ctrl.trunk{k}_{c}")
    return system, sup, kin


def _add_hydraulic_boom(system: System, machine: dict[str, Any], hyd: dict[str, Any],
                        kin: BoomKinematics, q0: np.ndarray, sup: MissionSupervisor) -> None:
    """The Exudyn boom and one hydraulic FMU per actuator, bonded Gauss-Seidel with the
    FMUs' interface stiffness; chamber pressures start at the holding forces of ``q0``."""
    from cosim.mechanics.component import BoomMechanics

    boom = BoomMechanics("boom", machine.get("kinematics", "harvester.toml"), q0)
    system.add(boom)
    for a in add_actuators(system, boom, hyd, kin.cylinder_limits, ACTUATORS):
        system.connect(f"ctrl.u_{a} -> cyl_{a}.u")
        system.connect(f"cyl_{a}.F -> ctrl.F_{a}")
        if any(p.name == "k_h" for p in system.component(f"cyl_{a}").outputs):
            system.connect(f"cyl_{a}.k_h -> ctrl.k_{a}")  # else: no force feedback

    def on_load(mass: float, tree: Tree | None) -> None:
        if tree is None:
            boom.detach_trunk()
            return
        # the stem lies across the head: a rod of the stem's length about its middle
        L = tree.height
        inertia = np.diag([mass * tree.radius**2 / 2, mass * L * L / 12, mass * L * L / 12])
        boom.attach_trunk(mass, np.zeros(3), inertia)

    sup.on_load = on_load


def mission_checks(run: MissionRun) -> tuple[str, list[str]]:
    """The mission's status (:mod:`cosim.status`) and its named violations.

    The run's own status (``unstable``, ``failed``) comes first; then ``incomplete`` if the
    stop time came before the last phase ended; then ``completed-with-violations`` if a
    joint's largest rate (from the recorded joints) exceeded its limit or a capture ended
    (by ``settle_timeout``) with the tip farther than ``settle_tol`` from its target."""
    result, sup, kin = run.result, run.supervisor, run.kin
    violations = []
    rec = result.recorder
    if len(rec.time) > 2:
        q = np.column_stack([rec[f"boom.q{i}"] for i in range(1, 6)])
        rates = np.abs(np.gradient(q, rec.time, axis=0)).max(axis=0)
        for i in np.flatnonzero(rates > kin.joint_rate_limits):
            unit = "m/s" if i == 4 else "rad/s"
            violations.append(f"joint {i + 1} ({JOINT_NAMES[i]}) rate {rates[i]:.3f} {unit} "
                              f"above its limit {kin.joint_rate_limits[i]:.3f} {unit}")
    tol = float(sup.control.get("settle_tol", 0.05))
    captures = [e for e in sup.events if e.message.startswith("captured")]
    for e, err in zip(captures, sup.capture_errors, strict=False):
        if err > tol:
            violations.append(f"capture at {e.t:.2f} s ended {err:.3f} m from its target "
                              f"(settle_tol {tol:.3f} m)")
    if result.status != COMPLETED:
        return result.status, violations
    if sup.t_complete is None:
        return INCOMPLETE, violations
    return (VIOLATIONS if violations else COMPLETED), violations


def run_mission(scenario: str | Path = "mission.toml", out_dir: str | Path = "runs/mission",
                macro_step: float | None = None, fidelity: str | None = None,
                overrides: dict[str, Any] | None = None, plots: bool = True,
                watchdog: WatchdogOptions | dict[str, Any] | bool | None = None,
                on_unstable: str | None = None) -> MissionRun:
    """Run a mission scenario and write ``signals.csv``, ``run.json``, ``events.json``,
    ``report.md`` and the plots into ``out_dir``. A failure keeps what was computed.

    ``watchdog``: options of the run-time checks (default: the scenario's ``[watchdog]``
    table, if any, over the defaults); ``on_unstable`` ("stop", "warn") overrides theirs.
    The status (``run.result.status``, in run.json and report.md) is ``completed``,
    ``completed-with-violations``, ``incomplete`` (returned), ``unstable`` or ``failed``
    (raised as :class:`~cosim.errors.UnstableRun` / :class:`SimulationError` after the
    results are written)."""
    sc = load_scenario(scenario)
    if overrides:
        sc = sc.with_overrides(overrides)
    if macro_step is not None:
        sc = sc.with_overrides({"simulation.step": macro_step})
    if watchdog is None or watchdog is True:
        watchdog = dict(sc.get("watchdog", {}))
    dog = watchdog_options(watchdog)
    if on_unstable is not None:
        dog = dataclasses.replace(dog, on_unstable=on_unstable)
        dog.check()
    fid = fidelity or sc["simulation"].get("fidelity", "cosim")
    system, sup, kin = build_mission_system(sc, fid)
    sim = sc["simulation"]
    options = MasterOptions(step=float(sim["step"]),
                            algorithm=sim.get("algorithm", "gauss-seidel"),
                            coupling=sim.get("coupling", "consistent"))
    out = Path(out_dir)
    result = simulate(system, options, float(sim.get("stop_time", 60.0)), out_dir=out,
                      interval=float(sim.get("output_interval", 0.02)),
                      config={"scenario": str(sc.path), "fidelity": fid, **sc.data},
                      raise_on_failure=False, watchdog=dog)
    run = MissionRun(result, sup, out, kin)
    status, violations = mission_checks(run)
    result.status = status
    result.info.update(status=status, violations=violations, mission={
        "complete": sup.t_complete is not None, "t_complete_s": sup.t_complete,
        "capture_errors_m": list(sup.capture_errors)})
    write_run_json(out, result.info)
    events = [e.__dict__ for e in sup.events]
    (out / "events.json").write_text(json.dumps(events, indent=1, default=float) + "\n")
    from cosim.mission.report import write_report

    write_report(run, plots=plots)
    if result.failure:
        trip = next((t for t in result.watchdog.get("trips", []) if t["action"] == "stop"),
                    None)  # fmt: skip
        raise run_error(f"mission {status}: {result.failure} (partial results in {out})",
                        status, result.stats.steps > 0, trip)
    return run
