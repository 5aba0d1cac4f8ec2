"""Run the paper's mission: build the system, step it with the master, write results.

Fidelity "cosim" couples the Exudyn boom to the hydraulic FMUs (the product's full
co-simulation); "reduced" is the same with the boom in minimal coordinates
(:mod:`cosim.mechanics.reduced`); "kinematic" swaps in
:class:`~cosim.mission.plant.KinematicBoom` (ideal actuators) for fast planner checks. All
use the same controller, laser and supervisor.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path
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
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import run_error, simulate, watchdog_options, write_run_json
from cosim.master.refinement import DEFAULT_LADDER, Rung, companion, ladder, needs_finer, summary
from cosim.master.watchdog import Observers, WatchdogOptions
from cosim.mechanics.data import MechanicsData
from cosim.mission import hydraulics_set
from cosim.mission.checks import ground_truth, mission_checks, truth_at
from cosim.mission.drawing import Drawer
from cosim.mission.error_bar import (
    SUSPECT_TOLERANCE,
    estimate_errors,
    missed_tolerances,
    tolerances,
)
from cosim.mission.operated import (
    OperatorLevers,
    operator_record,
    operator_steps,
    operator_supervisor,
)
from cosim.mission.plant import KinematicBoom
from cosim.mission.productivity import productivity
from cosim.mission.result import MissionRun
from cosim.mission.scenario import Scenario, load_scenario
from cosim.mission.world import make_supervisor, mission_stand, on_chassis
from cosim.paths import file_digest, load_toml
from cosim.sensing.component import N_TRUNKS, SLOT, LaserComponent
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Tree, save_stand_csv
from cosim.status import COMPLETED, FAILED, UNSTABLE, VIOLATIONS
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


def fmu_files(hyd_path: Path) -> dict[str, dict[str, str]]:
    """The FMU files a hydraulics file names by path (resolved next to it), with SHA-256."""
    hyd = hydraulics_set.resolve_fmus(*load_toml(hyd_path, "hydraulics file"))
    out = {}
    for a, table in hyd.get("actuator", {}).items():
        fmu = table.get("fmu", hyd.get("common", {}).get("fmu"))
        if isinstance(fmu, str) and Path(fmu).is_file():
            out[f"fmu.{a}"] = {"path": str(Path(fmu).resolve()), "sha256": file_digest(fmu)}
    return out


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


def _supply_pressure(model_files: dict[str, dict[str, str]]) -> float | None:
    """The hydraulics file's supply pressure ``[common] p_S`` (Pa), if it gives one."""
    p_S = load_toml(model_files["hydraulics"]["path"], "hydraulics file")[0].get(
        "common", {}).get("p_S")
    return float(p_S) if isinstance(p_S, int | float) else None


def prepare_out(out_dir: str | Path, what: str = "run folder") -> Path:
    """Create the run folder ``out_dir`` and check it takes files before anything runs;
    :class:`ModelError` naming it and the fix if it is a file or not writable."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ModelError(f"{what} {out} is a file, not a folder; name a new folder (--out)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".cosim-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ModelError(f"{what} {out} cannot be written ({exc.strerror or exc}); choose a "
                         "writable folder (--out)") from None
    return out


def write_events(out: Path, sup: MissionSupervisor) -> None:
    """The supervisor's events into ``out/events.json`` (time s, phase counted from 1)."""
    events = [e.as_dict() for e in sup.events]
    (out / "events.json").write_text(json.dumps(events, indent=1, default=float) + "\n")


def run_mission(scenario: str | Path = "mission.toml", out_dir: str | Path = "runs/mission",
                macro_step: float | None = None, fidelity: str | None = None,
                overrides: dict[str, Any] | None = None, plots: bool = True,
                watchdog: WatchdogOptions | dict[str, Any] | bool | None = None,
                on_unstable: str | None = None,
                progress: Callable[[float, str], None] | None = None,
                observer: Any = None,
                observe: Callable[[System, MissionSupervisor], Any] | None = None,
                refine: bool | None = None, notify: Callable[[str], None] | None = None,
                error_bar: bool | None = None, operator: Any = None) -> MissionRun:
    """Run a mission scenario and write ``signals.csv``, ``run.json``, ``events.json``,
    ``report.md`` and the plots into ``out_dir``. A failure keeps what was computed.

    ``progress(t, phase)`` (if given) is called about every 0.25 s of simulated time;
    ``observer`` (if given) sees every macro step (:func:`~cosim.master.recorder.simulate`);
    ``observe(system, supervisor)`` (if given) returns one more observer, made for the built
    system (e.g. the live view's wall-clock pacing).
    ``watchdog``: options of the run-time checks (default: the scenario's ``[watchdog]``
    table, if any, over the defaults); ``on_unstable`` ("stop", "warn") overrides theirs.
    The status (``run.result.status``, in run.json and report.md) is ``completed``,
    ``completed-with-violations``, ``incomplete`` (returned), ``unstable`` or ``failed``
    (raised as :class:`~cosim.errors.UnstableRun` / :class:`SimulationError` after the
    results are written).

    A run that ends ``unstable`` is run again on the scenario's step ladder
    (``simulation.refine``, :mod:`cosim.master.refinement`) unless ``refine`` is False;
    each abandoned rung's results stay in ``out_dir/rungs/``, ``notify(message)`` (if
    given) hears of each new rung and the preflight's warnings, and run.json's
    ``refinement`` lists them all.
    ``error_bar`` (default: the scenario's ``simulation.error_bar``): run the mission once
    more at the next finer rung (in ``out_dir/error_bar/``) and write the run's estimated
    errors into run.json's ``error_estimate`` (:mod:`cosim.mission.error_bar`); not for a
    run that ended unstable or failed. A suspect run, one that climbed the ladder or (full
    fidelity) ended with violations, gets its error bar whatever ``error_bar`` says
    (unless ``refine`` is False), held to the scenario's tolerance or, if it sets none, to
    :data:`~cosim.mission.error_bar.SUSPECT_TOLERANCE`: a violation that a finer step does
    not repeat is the step's, and the run climbs on.
    ``overrides`` may hold keys of the hydraulics file (``hydraulics.supply.dp_margin``,
    :mod:`cosim.mission.hydraulics_set`): the run reads its changed copy in ``out_dir``.
    ``operator``: an input source (:mod:`cosim.control.operator`) driving the run in place
    of the phases (:mod:`cosim.mission.operated`), its inputs going to ``operator.json``; a
    replayable one (a script) is refined and error-barred as the mission is, a live one
    neither."""
    overrides, hyd = hydraulics_set.split(overrides or {})
    sc = load_scenario(scenario)
    if overrides:
        sc = sc.with_overrides(overrides)
    hyd_data = hydraulics_set.applied(sc.model_path("hydraulics"), hyd) if hyd else None
    if macro_step is not None:
        sc = sc.with_overrides({"simulation.step": macro_step})
    if watchdog is None or watchdog is True:
        watchdog = dict(sc.get("watchdog", {}))
    dog = watchdog_options(watchdog)
    if on_unstable is not None:
        dog = dataclasses.replace(dog, on_unstable=on_unstable)
        dog.check()
    fid = fidelity or sc["simulation"].get("fidelity", "cosim")
    live = operator is not None and not getattr(operator, "replayable", False)
    if operator is not None:
        sc = sc.with_overrides(operator_steps(sc, fid, operator, live), "operator steps")
    steps = _rungs(sc)
    if live:
        refine, error_bar = False, False  # a live session cannot be run again
    rungs = steps if refine is not False else steps[:1]
    tolerance = tolerances(sc["simulation"].get("tolerance", {}),
                           f"{sc.path.name}: simulation.tolerance")
    if error_bar is None:
        flag = sc["simulation"].get("error_bar", False)
        if not isinstance(flag, bool):
            raise ModelError(f"{sc.path.name}: simulation.error_bar = {flag!r}: needs true or "
                             "false, e.g. --set simulation.error_bar=true")
        error_bar = flag or bool(tolerance)
    out = prepare_out(out_dir)
    if hyd_data is not None:
        sc = sc.with_overrides(
            {"machine.hydraulics": str(hydraulics_set.write(hyd_data, hyd, out))})
    model_files = sc.model_files()
    model_files.update(fmu_files(Path(model_files["hydraulics"]["path"])))
    # forked first (one process, matplotlib imported on another core while the run goes on)
    with Drawer(enabled=plots) as drawer:
        tried: list[tuple[Rung, dict[str, Any]]] = []
        # the error bar's companion run of a rung that missed its tolerance is the next
        # rung's run (the same steps, the same deterministic mission): taken, not run again
        # (not with a live page, an observer or an operator, which the companion lacks)
        reusable = observer is None and observe is None and operator is None
        fine: MissionRun | None = None
        for n, rung in enumerate(rungs):
            try:
                run = (_adopt(fine, out, rungs[n - 1]) if fine is not None else
                       _run_rung(sc.with_overrides(_rung_keys(sc, rung)), fid, out, dog,
                                 progress, observer, observe, model_files, notify, operator))
            except KeyboardInterrupt as exc:  # Ctrl-C: the report of the run so far
                _interrupted_report(exc, plots, drawer)
                raise
            result = run.result
            tried.append((rung, {"status": result.status, "t_end_s": result.stats.t_end,
                                 "failure": result.failure,
                                 "wall_time_s": result.stats.wall_time,
                                 **({"error_bar_of": rungs[n - 1].label()} if fine else {})}))
            fine = None
            missed: list[str] = []
            # a suspect result is checked too: it climbed (its first step was not enough for
            # it), or it says the machine missed (violations) where the numerics may have
            suspect = refine is not False and (n > 0 or (result.status == VIOLATIONS
                                                         and fid != "kinematic"))
            if (error_bar or suspect) and result.status not in (UNSTABLE, FAILED):
                est, companion_run, fine_rung = _error_bar(sc, fid, out, dog, model_files,
                                                           run, steps, rung, operator)
                result.info["error_estimate"] = est
                limit = tolerance or (SUSPECT_TOLERANCE if suspect else {})
                missed = est["missed"] = missed_tolerances(est, limit)
                tried[-1][1]["tolerance_missed"] = missed
            last = n == len(rungs) - 1
            if last or not (needs_finer(result.status) or missed):
                if missed:  # on the finest rung: the run's accuracy is a violated limit
                    result.info["violations"] += [f"{m} at {rung.label()}" for m in missed]
                    if result.status == COMPLETED:
                        result.status = result.info["status"] = VIOLATIONS
                break
            why = result.status if not missed else "tolerance missed"
            if missed and reusable and fine_rung == rungs[n + 1]:
                fine = companion_run
            _set_aside(out, rung)
            if notify is not None:
                again = "taking its error-bar run" if fine is not None else "running again"
                notify(f"{why} at {rung.label()} ({result.failure or '; '.join(missed) or why}); "
                       f"{again} at {rungs[n + 1].label()}")
        result.info["refinement"] = summary(tried)
        write_run_json(out, result.info)
        from cosim.mission.report import write_report

        write_report(run, plots=plots, drawer=drawer)
        if result.failure:
            trip = next((t for t in result.watchdog.get("trips", []) if t["action"] == "stop"),
                        None)  # fmt: skip
            at = f" at {rung.label()}, the finest step tried" if len(tried) > 1 else ""
            replay = (f"; --operator-script {out / 'operator.json'} replays the session's "
                      "inputs and runs them again at finer steps"
                      if live and result.status == UNSTABLE else "")  # fmt: skip
            raise run_error(f"mission {result.status}{at}: {result.failure} (partial results "
                            f"in {out}{replay})", result.status, result.stats.steps > 0, trip)
        return run


def _interrupted_report(exc: KeyboardInterrupt, plots: bool, drawer: Drawer) -> None:
    """report.md and the plots of an interrupted run (``exc.run``, if it got that far)."""
    run = getattr(exc, "run", None)
    if run is None:
        return
    from cosim.mission.report import write_report

    write_report(run, plots=plots, drawer=drawer)


def _error_bar(sc: Scenario, fid: str, out: Path, dog: WatchdogOptions,
               model_files: dict[str, Any], run: MissionRun, rungs: list[Rung],
               final: Rung, operator: Any = None) -> tuple[dict[str, Any], MissionRun, Rung]:
    """The final run's error estimate from a companion run at the next finer rung (driven
    by the same replayable ``operator``, if any), the companion run and its rung."""
    fine_rung = companion(rungs, final)
    folder = prepare_out(out / "error_bar", "error-bar run folder")
    fine = _run_rung(sc.with_overrides(_rung_keys(sc, fine_rung)), fid, folder, dog, None,
                     None, None, model_files, None, operator)
    return estimate_errors(run, fine, final, fine_rung), fine, fine_rung


def _adopt(fine: MissionRun, out: Path, coarse: Rung) -> MissionRun:
    """The error-bar run of rung ``coarse`` (set aside in ``out/rungs/``) as the run in
    ``out``: its files copied there, its folder ``out``."""
    kept = _rung_folder(out, coarse) / "error_bar"
    for name in (*RUN_FILES, "stand.csv"):
        if (kept / name).is_file():
            shutil.copyfile(kept / name, out / name)
    fine.result.folder = out
    return dataclasses.replace(fine, folder=out)


def _rungs(sc: Scenario) -> list[Rung]:
    """The step ladder of scenario ``sc``: its macro and solver step, then the finer macro
    steps of ``simulation.refine`` (default :data:`~cosim.master.refinement.DEFAULT_LADDER`)."""
    sim = sc["simulation"]
    solver = sim.get("solver_step")
    return ladder(float(sim["step"]), None if solver is None else float(solver),
                  float(sc["control"].get("dt", 0.01)), sim.get("refine", DEFAULT_LADDER),
                  f"{sc.path.name}: simulation.refine")


def _rung_keys(sc: Scenario, rung: Rung) -> dict[str, Any]:
    """The scenario overrides that run ``rung``."""
    keys: dict[str, Any] = {"simulation.step": rung.step}
    if rung.solver_step is not None:
        keys["simulation.solver_step"] = rung.solver_step
    return keys


#: the files of one run in its folder
RUN_FILES = ("run.json", "signals.csv", "signals.parquet", "events.json")


def _rung_folder(out: Path, rung: Rung) -> Path:
    """Where a rung's results are kept once the next rung runs: ``out/rungs/step-<ms>ms``."""
    return out / "rungs" / f"step-{rung.step * 1e3:g}ms"


def _set_aside(out: Path, rung: Rung) -> None:
    """Move a rung's results (:data:`RUN_FILES` and its error-bar run) into
    :func:`_rung_folder`: kept, and out of the way of the next rung's."""
    keep = _rung_folder(out, rung)
    keep.mkdir(parents=True, exist_ok=True)
    for name in (*RUN_FILES, "error_bar"):
        if (out / name).exists():
            (out / name).replace(keep / name)


def _run_rung(sc: Scenario, fid: str, out: Path, dog: WatchdogOptions,
              progress: Callable[[float, str], None] | None, observer: Any,
              observe: Callable[[System, MissionSupervisor], Any] | None,
              model_files: dict[str, Any],
              notify: Callable[[str], None] | None, operator: Any = None) -> MissionRun:
    """One run of the mission at the steps of ``sc``: simulate, judge, write run.json and
    events.json (the caller writes the report); ``notify`` hears the preflight's warnings."""
    system, sup, kin = build_mission_system(sc, fid, operator)
    sup.on_progress = progress
    sim = sc["simulation"]
    options = MasterOptions(step=float(sim["step"]),
                            algorithm=sim.get("algorithm", "gauss-seidel"),
                            coupling=sim.get("coupling", "consistent"),
                            force_laws=bool(sim.get("force_laws", True)))
    if "stand" in sc.data:  # generated: the trees as a stand file beside the results
        save_stand_csv(sup.stand, out / "stand.csv")
    watcher = observe(system, sup) if observe is not None else None
    if watcher is not None:
        observer = Observers(observer, watcher)
    try:
        result = simulate(system, options, float(sim.get("stop_time", 60.0)),
                          out_dir=out, interval=float(sim.get("output_interval", 0.02)),
                          config={"scenario": str(sc.path), "fidelity": fid, **sc.data},
                          raise_on_failure=False, watchdog=dog, observer=observer,
                          notify=notify)
    except KeyboardInterrupt as exc:  # signals.csv and run.json are written: the events too
        write_events(out, sup)
        if operator is not None:
            operator_record(out, sup, sc)
        if getattr(exc, "result", None) is not None:  # the run so far, for report.md
            exc.run = MissionRun(exc.result, sup, out, kin)
        raise
    run = MissionRun(result, sup, out, kin)
    status, violations = mission_checks(run)
    result.status = status
    captures = ground_truth(run)[0]
    result.info.update(status=status, violations=violations, mission={
        "complete": sup.t_complete is not None,
        "t_complete_s": None if sup.t_complete is None else round(sup.t_complete, 6),
        "stopped": sup.aborted, "capture_errors_m": list(sup.capture_errors),
        "captures": captures,
        "missed": [{"t_s": t, "tree": n, "encoder_error_m": e,
                    "axis_error_m": truth_at(run, n, t)} for t, n, e in sup.missed]},
        model_files=model_files)
    if hasattr(watcher, "ended"):  # the live page hears the status now, before the report
        watcher.ended(status, result.failure)
    result.info["productivity"] = productivity(run, _supply_pressure(model_files)
                                               if fid != "kinematic" else None)
    if operator is not None:
        result.info["operator"] = operator_record(out, sup, sc)
    write_run_json(out, result.info)
    write_events(out, sup)
    return run
