"""The mission as a study case: scenario and hydraulics overrides in, metrics out.

A case is a dict of dotted names: scenario values (``control.vel``, as ``cosim run
--set``), hydraulics values (``hydraulics.common.p_S``, ``hydraulics.actuator.main.Q_nom``:
a key of that table of the scenario's hydraulics file, or of its ``[common]``), and
``scenario`` / ``fidelity`` choosing the file and the plant. A study that names no fidelity
runs the reduced boom where its scenario would run the redundant one
(:func:`with_study_fidelity`).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.errors import ModelError, RunError
from cosim.mission import hydraulics_set
from cosim.mission.run import fmu_files, run_mission
from cosim.mission.scenario import Scenario, load_scenario
from cosim.schema.hydraulics import missing_fmus
from cosim.studies.metrics import StepLog, mission_metrics

if TYPE_CHECKING:
    from cosim.studies.plans import Sweep

#: the boom of a study that names none, where its scenario runs the redundant boom on a
#: standing machine (the paper's mission: the two agree, docs/fidelity.md)
STUDY_FIDELITY = "reduced"


@lru_cache(maxsize=8)
def _scenario(name: str) -> Scenario:
    return load_scenario(name)


def _choices(case: dict[str, Any]) -> tuple[str, str | None, dict[str, Any]]:
    """scenario name, fidelity and the other values (overrides) of ``case``."""
    rest = dict(case)
    return str(rest.pop("scenario", "mission.toml")), rest.pop("fidelity", None), rest


def _split(case: dict[str, Any]) -> tuple[str, str | None, dict[str, Any], dict[str, Any]]:
    """scenario name, fidelity, scenario overrides, hydraulics overrides of ``case``."""
    scenario, fidelity, rest = _choices(case)
    return scenario, fidelity, *hydraulics_set.split(rest)


def with_study_fidelity(sweep: Sweep) -> Sweep:
    """``sweep`` with ``fidelity = STUDY_FIDELITY`` among its fixed values when no value of
    it names a fidelity (``fidelity``, ``simulation.fidelity``) and its one scenario runs
    the redundant boom (``cosim``) without a ``[chassis]`` or ``[harvest]`` (where the
    reduced boom's agreement is not shown); else ``sweep`` as it is. The cases then carry
    the fidelity: their keys, table rows and rerun commands name it."""
    if {*sweep.fixed, *sweep.parameters} & {"fidelity", "simulation.fidelity"} or \
            "scenario" in sweep.parameters:
        return sweep
    sc = _scenario(str(sweep.fixed.get("scenario", "mission.toml")))
    if (sc.get("simulation", {}).get("fidelity", "cosim") != "cosim" or sc.get("chassis")
            or sc.get("harvest")):
        return sweep
    sweep.fixed = {**sweep.fixed, "fidelity": STUDY_FIDELITY}
    return sweep


def check_case(case: dict[str, Any]) -> None:
    """:class:`ModelError` naming the key if ``case`` does not apply to its scenario or
    hydraulics file (an unknown key, a word for a number, a value out of range), before
    anything runs."""
    scenario, fidelity, overrides, hyd = _split(case)
    sc = _scenario(scenario).with_overrides(overrides, "study value")
    if fidelity not in (None, "cosim", "reduced", "kinematic"):
        raise ModelError(f"study: fidelity = {fidelity!r}; use 'cosim', 'reduced' or "
                         "'kinematic'")
    if hyd:
        path = sc.model_path("hydraulics")
        data = hydraulics_set.applied(path, hyd, "study parameter")
        for error in missing_fmus(data, path, hyd, "study parameter")[:1]:
            raise ModelError(error)


def mission_fingerprint(case: dict[str, Any]) -> dict[str, str]:
    """SHA-256 of each model file the case reads (scenario, machine, stand, hydraulics and
    the FMU files it names by path)."""
    scenario, _, overrides, _ = _split(case)
    sc = _scenario(scenario)
    machine = {k: v for k, v in overrides.items() if k.startswith("machine.")}
    if machine:
        sc = sc.with_overrides(machine)
    files = sc.model_files()
    files.update(fmu_files(Path(files["hydraulics"]["path"])))
    return {k: v["sha256"] for k, v in files.items()}


def rerun_command(case: dict[str, Any], out_dir: Path) -> str:
    """The ``cosim run`` command line that reruns ``case`` by hand into ``out_dir/rerun``:
    every value of the case as a ``--set`` (hydraulics keys too)."""
    import shlex

    scenario, fidelity, rest = _choices(case)
    words = ["cosim", "run"]
    if scenario != "mission.toml":
        words += ["--scenario", scenario]
    if fidelity is not None:
        words += ["--fidelity", str(fidelity)]
    words += [w for k, v in rest.items()
              for w in ("--set", f"{k}={hydraulics_set.toml_value(v)}")]
    return shlex.join([*words, "--out", str(Path(out_dir).resolve() / "rerun")])


def mission_case(case: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Run the mission with ``case`` in ``out_dir`` and return its metrics
    (:func:`~cosim.studies.metrics.mission_metrics`, with ``status`` as in run.json: a run
    that ended unstable or failed part-way is recorded with its status and what it
    computed, and its failure in ``error``; ``rerun``: :func:`rerun_command`)."""
    scenario, fidelity, overrides = _choices(case)
    log = StepLog()
    error = ""
    try:
        run_mission(scenario, out_dir, fidelity=fidelity, overrides=overrides, plots=False,
                    observer=log)
    except RunError as exc:
        if not (Path(out_dir) / "run.json").is_file():
            raise
        error = str(exc)
    metrics = mission_metrics(out_dir, log)
    metrics["error"] = error
    metrics["rerun"] = rerun_command(case, out_dir)
    return metrics


#: simulated time (s) of the warm-up run: a few macro steps, every component stepped
WARM_UP_STOP = 0.1


def warm_mission(case: dict[str, Any]) -> None:
    """Start ``case``'s mission in this process and discard it (its first
    :data:`WARM_UP_STOP` s in a temporary folder): imports, model files, FMU libraries
    and Exudyn are then loaded for the cases forked from here
    (:func:`cosim.studies.worker.warm_up`)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="cosim-warm-") as tmp:
        mission_case({**case, "simulation.stop_time": WARM_UP_STOP,
                      "simulation.error_bar": False}, Path(tmp))


mission_case.warm_up = warm_mission  # type: ignore[attr-defined]
