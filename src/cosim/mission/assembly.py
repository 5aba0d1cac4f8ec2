"""The mission's system: its components and connections for a fidelity.

"cosim" couples the Exudyn boom to the hydraulic FMUs (the product's full co-simulation);
"reduced" is the same with the boom in minimal coordinates (:mod:`cosim.mechanics.reduced`);
"kinematic" swaps in :class:`~cosim.mission.plant.KinematicBoom` (ideal actuators). All use
the same controller, laser and supervisor; :mod:`cosim.mission.run` steps and records them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.control.controller import ACTUATORS, ActuatorModel, BoomController
from cosim.control.crane_load import CraneLoad
from cosim.control.flow import FlowBudget
from cosim.control.harvest import HarvestSupervisor
from cosim.control.supervisor import MissionSupervisor
from cosim.errors import ModelError
from cosim.hydraulics.actuators import add_actuators, no_load_speed
from cosim.hydraulics.supply import inlet_areas, inlet_view, pump_parameters, supply_kind
from cosim.kinematics import BoomKinematics
from cosim.mechanics.data import MechanicsData
from cosim.mission import hydraulics_set
from cosim.mission.operated import OperatorLevers, operator_supervisor
from cosim.mission.plant import KinematicBoom
from cosim.mission.scenario import Scenario
from cosim.mission.world import make_supervisor, mission_stand, on_chassis
from cosim.paths import load_toml
from cosim.sensing.component import N_TRUNKS, SLOT, LaserComponent
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Tree
from cosim.system import System

FIDELITIES = ("kinematic", "cosim", "reduced")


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
        out[a] = ActuatorModel(K_v, float(spec["omega_h"]), float(spec.get("zeta_h", 0.2)),
                               bool(spec.get("force_feedback", True)))
    return out


def build_mission_system(scenario: Scenario, fidelity: str = "cosim", operator: Any = None,
                         ) -> tuple[System, MissionSupervisor, BoomKinematics]:
    """The mission's components and connections for ``fidelity``; with an ``operator``
    input source (:mod:`cosim.control.operator`) the operator drives, not the phases."""
    if fidelity not in FIDELITIES:
        raise ModelError(f"fidelity {fidelity!r} unknown (one of {FIDELITIES})")
    machine, ctrl_cfg, sim = scenario["machine"], scenario["control"], scenario["simulation"]
    machine = {**machine, **{k: str(scenario.model_path(k)) for k in ("kinematics", "stand",
                                                                      "hydraulics")}}
    kin = BoomKinematics.from_toml(machine["kinematics"])
    stand = mission_stand(scenario, machine["stand"])
    q0 = kin.check_joints(np.asarray(scenario["initial"]["q"], float))
    held = tuple(machine.get("held_joints", [0]))
    sup = (make_supervisor(scenario, kin, stand, held) if operator is None else
           operator_supervisor(scenario, kin, stand, held, operator))
    step = float(sim["step"])
    dt = sup.dt
    ctrl_rate = round(dt / step)
    if ctrl_rate < 1 or abs(ctrl_rate * step - dt) > 1e-9:
        raise ModelError(f"control period {dt} s must be a whole multiple of the macro step "
                         f"{step} s")
    hyd = hydraulics_set.resolve_fmus(*load_toml(machine["hydraulics"], "hydraulics file"))
    actuators = _actuator_models(scenario, inlet_view(hyd))
    harvest = isinstance(sup, HarvestSupervisor) and sup.head is not None
    if supply_kind(hyd) == "ls_pump" or harvest:  # plan within the pump's flow
        sup.limit_flow(FlowBudget(*inlet_areas(hyd, ACTUATORS), pump_parameters(hyd)["Q_pump"],
                                  float(ctrl_cfg.get("flow_share", 0.9))))
    if harvest:  # a stem slows the crane
        sup.limit_load(CraneLoad.from_files(kin, MechanicsData.from_toml(machine["kinematics"]),
                                            hyd, ACTUATORS))
    system = System(name=f"mission-{fidelity}")
    ctrl = BoomController("ctrl", sup, actuators, q0, force_feedback=fidelity != "kinematic",
                          tau_hp=float(ctrl_cfg.get("tau_hp", 0.5)))
    system.add(ctrl, rate=ctrl_rate)
    if operator is not None:  # the operator's inputs recorded as signals
        system.add(OperatorLevers("operator", operator), rate=ctrl_rate)
    sens = scenario.get("sensing", {})
    laser = LaserComponent("laser", LaserScanner.from_table(sens), stand,
                           mount_offset=float(sens.get("mount_offset", 0.4)))
    laser.felled = sup.felled  # the world: felled trees no longer stand
    sup.servo.mount = laser.mount_offset  # the servo's beams start at the scanner
    laser_rate = max(1, round(1.0 / (float(sens.get("rate", 10.0)) * step)))
    system.add(laser, rate=laser_rate)
    if fidelity == "kinematic":
        sup.shaper = None  # its head hangs plumb: no swing to shape
        sup.servo.trim_rate = 0.0  # its ideal actuators have no give to trim
        boom = KinematicBoom("boom", kin, q0, np.array([actuators[a].K_v for a in ACTUATORS]),
                             hang_length=float(ctrl_cfg.get("hang_length", 1.25)))
        system.add(on_chassis(boom, sup))
        for a in ACTUATORS:
            system.connect(f"ctrl.u_{a} -> boom.u_{a}")
    else:
        _add_hydraulic_boom(system, machine, hyd, kin, q0, sup,
                            scenario["simulation"].get("solver_step"), fidelity == "reduced")
    for i in range(1, 6):
        system.connect(f"boom.q{i} -> ctrl.q{i}")
    # the head's rotator keeps the scanner facing along the boom's slew plane
    ports = (("head_x", "x"), ("head_y", "y"), ("head_z", "z"), ("q2", "yaw"))
    if isinstance(sup, HarvestSupervisor):  # the laser scans the world
        ports = (("head_wx", "x"), ("head_wy", "y"), ("head_wz", "z"), ("scan_yaw", "yaw"))
    for src, dst in ports:
        system.connect(f"boom.{src} -> laser.{dst}")
    for k in range(N_TRUNKS):
        for c in SLOT:
            system.connect(f"laser.trunk{k}_{c} -> ctrl.trunk{k}_{c}")
    return system, sup, kin


def _add_hydraulic_boom(system: System, machine: dict[str, Any], hyd: dict[str, Any],
                        kin: BoomKinematics, q0: np.ndarray, sup: MissionSupervisor,
                        solver_step: float | None, reduced: bool = False) -> None:
    """The Exudyn boom (its solver steps at most ``solver_step``, s; None: the boom's
    default; ``reduced``: in minimal coordinates) and one hydraulic FMU per actuator (or,
    with ``[supply] kind = "ls_pump"``, the crane FMU of all five on one pump:
    :mod:`cosim.hydraulics.supply`), bonded Gauss-Seidel with the FMUs' interface stiffness;
    chamber pressures start at the holding forces of ``q0``."""
    from cosim.hydraulics.supply import COMPONENT, add_crane_hydraulics
    from cosim.mechanics.component import BoomMechanics
    from cosim.mechanics.model import SolverOptions

    mech = BoomMechanics("boom", machine.get("kinematics", "harvester.toml"), q0,
                         max_step=SolverOptions.max_step if solver_step is None
                         else float(solver_step), boom="reduced" if reduced else "redundant")
    sup.servo.arms = mech.mechanics.swing_arms  # where the swing sensor puts the head
    boom = on_chassis(mech, sup)
    system.add(boom)
    if supply_kind(hyd) == "ls_pump":
        add_crane_hydraulics(system, boom, hyd, kin.cylinder_limits, ACTUATORS)
        ports = {a: (COMPONENT, f"{a}.") for a in ACTUATORS}
    else:
        ports = {a: (f"cyl_{a}", "") for a in add_actuators(system, boom, hyd,
                                                              kin.cylinder_limits, ACTUATORS)}
    for a, (comp, pre) in ports.items():
        system.connect(f"ctrl.u_{a} -> {comp}.{pre}u")
        system.connect(f"{comp}.{pre}F -> ctrl.F_{a}")
        if any(p.name == f"{pre}k_h" for p in system.component(comp).outputs):
            system.connect(f"{comp}.{pre}k_h -> ctrl.k_{a}")  # else: no force feedback

    def on_load(mass: float, tree: Tree | None) -> None:
        if tree is None:
            boom.detach_trunk()
            return
        # the stem lies across the head: a rod of the stem's length about its middle
        L = tree.height
        inertia = np.diag([mass * tree.radius**2 / 2, mass * L * L / 12, mass * L * L / 12])
        boom.attach_trunk(mass, np.zeros(3), inertia)

    sup.on_load = on_load
    for c in ("pin", "side"):  # the head's swing sensor
        system.connect(f"boom.swing_{c} -> ctrl.swing_{c}")
