"""A mission run driven by an operator (:mod:`cosim.control.operator`): its supervisor in
place of the scenario's phases, the operator's inputs as recorded signals, and what the run
folder keeps of them (``operator.json``, replayable, and run.json's ``operator``), and the
steps an operator's run is run at (:func:`operator_steps`).

The chassis starts at ``[chassis] start`` (default the strip road's start, else the origin)
and drives along its heading at up to ``[chassis] speed`` (m/s, default 1), ``acc`` (m/s^2,
default 0.5); a scenario without a ``[chassis]`` table gets these defaults. With a strip road
or ``[chassis] work_points`` the operator's work-point button drives to the work point the
autonomous harvest would choose for the next marked tree out of reach (``margin``,
``spacing``; the boom first to ``q_transport``, default the initial joints).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cosim.control.driven_chassis import DrivenChassis
from cosim.control.operator import INPUTS, OperatorSupervisor, write_script
from cosim.kinematics import BoomKinematics
from cosim.master.component import Component, Port
from cosim.mission.scenario import Scenario
from cosim.mission.world import chassis_start, work_point_planner
from cosim.sensing.stand import Stand

#: s, the boom's solver step at most in a live session at full or reduced fidelity: levers
#: reversed blindly at full speed (the extension leaving its end stop under load) stop a run
#: unstable at the scenario's 5 ms, which a script's run climbs away from and a session
#: cannot, and hold at 2.5 ms, at about 1.6x the CPU (docs/viewer.md)
LIVE_SOLVER_STEP = 0.0025


def operator_steps(scenario: Scenario, fidelity: str, source: Any,
                   live: bool) -> dict[str, float]:
    """The step overrides of an operator's run of ``scenario`` with input ``source``: a
    ``live`` session at full or reduced fidelity runs its boom's solver at
    :data:`LIVE_SOLVER_STEP` at most; a script recorded by a run (its ``steps``) starts at
    that run's macro and solver step. A step that the user set (``--set``, ``--step``:
    ``scenario.overridden``) is kept."""
    if live:
        solver = scenario["simulation"].get("solver_step")
        if fidelity == "kinematic" or solver is None or "simulation.solver_step" in \
                scenario.overridden:  # None: the boom's default, LIVE_SOLVER_STEP
            return {}
        return {"simulation.solver_step": min(float(solver), LIVE_SOLVER_STEP)}
    steps = getattr(source, "steps", None) or {}
    keys = {"simulation.step": steps.get("step_s"),
            "simulation.solver_step": steps.get("solver_step_s")}
    return {k: float(v) for k, v in keys.items() if v is not None
            and k not in scenario.overridden}


def operator_supervisor(scenario: Any, kin: BoomKinematics, stand: Stand,
                        held: tuple[int, ...], source: Any) -> OperatorSupervisor:
    """The supervisor of an operator's run of ``scenario`` with input ``source``."""
    table = scenario.get("chassis") or {}
    pose = chassis_start(scenario, stand)
    chassis = DrivenChassis(pose, float(table.get("speed", 1.0)), float(table.get("acc", 0.5)))
    q0 = np.asarray(scenario["initial"]["q"], float)
    q_transport = kin.check_joints(np.asarray(table.get("q_transport", q0), float))
    return OperatorSupervisor(kin, stand, [], scenario["control"], held=held, chassis=chassis,
                              q_transport=q_transport, source=source,
                              work_points=work_point_planner(scenario, kin, stand, held, pose))


class OperatorLevers(Component):
    """The operator's inputs as signals ``op_<input>`` (1): the input of the control
    period that ends at each output time."""

    def __init__(self, name: str, source: Any) -> None:
        super().__init__(name)
        self.source = source
        self.outputs = [Port(f"op_{n}", "output", "1", f"operator input {n}", depends_on=())
                        for n in INPUTS]
        self._y = np.zeros(len(INPUTS))

    def set_inputs(self, values: np.ndarray) -> None:  # none: the operator is the source
        pass

    def do_step(self, t: float, h: float) -> bool:
        self._y = np.asarray(self.source.at(t), float)
        return True

    def get_outputs(self) -> np.ndarray:
        return self._y.copy()


def operator_record(out: Path, sup: OperatorSupervisor, scenario: Scenario) -> dict[str, Any]:
    """Write the inputs into ``out/operator.json`` with the steps of ``scenario`` they ran
    at (its replay starts there); the summary for run.json: the number of input changes,
    the trees felled and the logs cut (a live run's key-to-valve latency is run.json's
    ``latency``: :mod:`cosim.viewer.operator`)."""
    sim = scenario["simulation"]
    solver = sim.get("solver_step")
    write_script(out / "operator.json", sup.source.log, {
        "step_s": float(sim["step"]), "solver_step_s": None if solver is None else float(solver)})
    return {"inputs": len(sup.source.log), "script": "operator.json",
            "felled": sorted(sup.felled), "logs": sup.logs}


def operator_lines(op: dict[str, Any], t_end: float) -> list[str]:
    """report.md's section on an operator's run (run.json's ``operator``; ``t_end``: the
    run's end, s)."""
    felled, logs = op.get("felled", []), op.get("logs", [])
    volume = sum(g["volume_m3"] for g in logs)
    lines = ["", "## Operator", "", "| quantity | value |", "|---|---|",
             f"| input changes (operator.json) | {op.get('inputs', 0)} |",
             f"| trees felled | {len(felled)} ({', '.join(felled) or 'none'}) |",
             f"| logs cut | {len(logs)}, {volume:.3f} m^3 |"]
    if felled:
        lines.append(f"| time per felled tree | {t_end / len(felled):.1f} s |")
    return lines
