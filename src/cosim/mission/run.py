"""Run the paper's mission: build its system (:mod:`cosim.mission.assembly`, at fidelity
"cosim", "reduced" or "kinematic"), step it with the master on the scenario's step ladder,
write the results, the error bar, the report and the plots.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.control.supervisor import MissionSupervisor
from cosim.errors import ModelError
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import run_error, simulate, watchdog_options, write_run_json
from cosim.master.refinement import DEFAULT_LADDER, Rung, companion, ladder, needs_finer, summary
from cosim.master.watchdog import Observers, WatchdogOptions
from cosim.mission import hydraulics_set
from cosim.mission.assembly import build_mission_system
from cosim.mission.checks import ground_truth, mission_checks, truth_at
from cosim.mission.drawing import Drawer
from cosim.mission.error_bar import (
    SUSPECT_TOLERANCE,
    estimate_errors,
    missed_tolerances,
    tolerances,
)
from cosim.mission.operated import (
    operator_record,
    operator_steps,
)
from cosim.mission.productivity import productivity
from cosim.mission.result import MissionRun
from cosim.mission.scenario import Scenario, load_scenario
from cosim.paths import file_digest, load_toml
from cosim.sensing.stand import save_stand_csv
from cosim.status import COMPLETED, FAILED, UNSTABLE, VIOLATIONS
from cosim.system import System


def fmu_files(hyd_path: Path) -> dict[str, dict[str, str]]:
    """The FMU files a hydraulics file names by path (resolved next to it), with SHA-256."""
    hyd = hydraulics_set.resolve_fmus(*load_toml(hyd_path, "hydraulics file"))
    out = {}
    for a, table in hyd.get("actuator", {}).items():
        fmu = table.get("fmu", hyd.get("common", {}).get("fmu"))
        if isinstance(fmu, str) and Path(fmu).is_file():
            out[f"fmu.{a}"] = {"path": str(Path(fmu).resolve()), "sha256": file_digest(fmu)}
    return out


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
        sc = sc.with_overrides({"simulation.step": macro_step}, "--step")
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
