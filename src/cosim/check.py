"""``cosim check FILE``: an input file checked without running it. Its kind is told from
its content (or ``--kind``), it is checked against the kind's schema and physical sense
(:mod:`cosim.schema`); a study also for its plan and the values of its cases, a hydraulics
file for the FMUs it names, a scenario for the files it names, the trees its phases name,
its step ladder and whether its drag and move targets are within the boom's reach.
``cosim run``, ``cosim simulate`` and ``cosim sweep`` make the same checks before their
run folder is made."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cosim.errors import CosimError, ModelError
from cosim.schema.core import suggest
from cosim.schema.kinds import detect, kind, other_kind


def check_file(path: str | Path, kind_name: str | None = None) -> tuple[str, list[str]]:
    """The kind of the file ``path`` and its errors (one line each; none: valid)."""
    from cosim.paths import load_toml, model_file

    p = model_file(str(path))
    if p.suffix == ".csv":
        return "stand", _csv_stand(p)
    data, p = load_toml(p, "input file", check=False)
    name = kind_name or detect(data, str(p))
    other = other_kind(data, str(p), kind(name))  # a machine file named as the stand ...
    errors = [other] if other else kind(name).errors(data, str(p))
    if name == "hydraulics" and not errors:
        errors = fmu_errors(data, p)
    if name == "study" and not errors:
        try:
            load_study(p)
        except CosimError as exc:
            errors = [str(exc)]
    if name == "scenario" and not errors:
        from cosim.mission.scenario import Scenario

        errors = scenario_errors(Scenario(data, p.resolve()))
    return name, errors


def load_study(path: str | Path) -> tuple[Any, list[dict[str, Any]]]:
    """A study file's :class:`~cosim.studies.plans.Sweep` (its fidelity as a study runs it)
    and its cases, each checked against its scenario and hydraulics file
    (:func:`cosim.studies.mission.check_case`); :class:`CosimError` naming the case and
    the key, before anything runs."""
    from cosim.commands.output import one_line
    from cosim.studies.mission import check_case, with_study_fidelity
    from cosim.studies.plans import Sweep

    sweep = with_study_fidelity(Sweep.from_toml(path))
    cases = sweep.cases()
    for i, case in enumerate(cases):
        try:
            check_case(case)
        except CosimError as exc:
            raise CosimError(f"{sweep.where}, case {i}: {one_line(exc)}") from None
    return sweep, cases


def _csv_stand(p: Path) -> list[str]:
    from cosim.sensing.stand import load_stand

    try:
        load_stand(p)
    except ModelError as exc:
        return [str(exc)]
    return []


def scenario_errors(sc: Any) -> list[str]:
    """Errors of the files a valid :class:`~cosim.mission.scenario.Scenario` names, then
    the trees its phases name that its stand lacks, then its targets out of the boom's
    reach."""
    from cosim.mission.scenario import INCLUDED

    errors: list[str] = []
    for key, _, _ in INCLUDED:
        if key == "stand" and "stand" in sc.data:
            continue
        try:
            errors += check_file(sc.model_path(key), key if key != "kinematics" else
                                 "machine")[1]
        except ModelError as exc:
            errors.append(str(exc))
    return (errors or refine_errors(sc) or tree_errors(sc)
            or reach_errors(sc.data, sc.model_path("kinematics"), sc.path.name))


def refine_errors(sc: Any) -> list[str]:
    """The step ladder's finer macro steps (``simulation.refine``) as the run reads them
    (:func:`cosim.master.refinement.ladder`): positive, decreasing, dividing the control
    period."""
    from cosim.master.refinement import DEFAULT_LADDER, ladder

    sim = sc.data["simulation"]
    where = ("--set simulation.refine" if "simulation.refine" in sc.overridden else
             f"{sc.path.name}: simulation.refine")
    try:
        ladder(float(sim.get("step", 0.01)), None, float(sc.data["control"].get("dt", 0.01)),
               sim.get("refine", DEFAULT_LADDER), where)
    except ModelError as exc:
        return [str(exc)]
    return []


def tree_errors(sc: Any) -> list[str]:
    """The trees a scenario's capture (``tree``) and drive (``for``) phases name that its
    stand file does not hold; none for a generated ``[stand]`` or a harvest cycle (whose
    phases take the stand's marked trees in turn)."""
    from cosim.sensing.stand import load_stand

    if "stand" in sc.data or sc.data.get("harvest", {}).get("cycle", False):
        return []
    path = sc.model_path("stand")
    names = [t.name for t in load_stand(path).trees]
    out = []
    for i, ph in enumerate(sc.data["phase"]):
        key = "tree" if ph["kind"] == "capture" else "for" if ph["kind"] == "drive" else None
        if key in ph and ph[key] not in names:
            out.append(f"{sc.path.name}: phase #{i + 1} ({ph['kind']}) {key} = {ph[key]!r}: "
                       f"no such tree in {path}{suggest(ph[key], names)}")
    return out


def fmu_errors(data: dict[str, Any], path: Path) -> list[str]:
    """The FMUs a hydraulics file ``path`` names that are not there: a ``.fmu`` file (or
    any name with a folder) is looked for next to the file, any other name must be one of
    our models (cosim.hydraulics.build)."""
    from cosim.hydraulics.tables import models

    ours = models()
    out = []
    tables = {"common": data.get("common", {}),
              **{f"actuator.{k}": v for k, v in data["actuator"].items()}}
    for table, spec in tables.items():
        fmu = spec.get("fmu")
        if fmu is None:
            continue
        where = f"{path}: [{table}] fmu = {fmu!r}"
        f = Path(fmu)
        if f.suffix.lower() == ".fmu" or len(f.parts) > 1:
            here = f if f.is_absolute() else path.parent / f
            if not (here.is_file() or f.is_file()):  # next to the file, else the working one
                out.append(f"{where}: no such file ({here.resolve()}); a relative path is "
                           "read from the hydraulics file's folder, fix the path")
        elif fmu not in ours:
            out.append(f"{where}: no such model of ours{suggest(fmu, ours)} (a vendor FMU is "
                       "named by its .fmu file)")
    return out


def reach_errors(data: dict[str, Any], machine: Path, where: str) -> list[str]:
    """Drag and move targets (in the chassis frame {0}, also on a moving harvester) lie
    within the boom's longest reach from the slew axis, the sum of its link lengths and
    the full extension (m); one line per target beyond it."""
    from cosim.paths import load_toml

    kin = load_toml(machine, "machine file")[0]["kinematics"]
    dh, tool = kin["dh"], kin["tool"]
    reach = (sum(abs(r[2]) for r in dh[1:]) + sum(abs(r[1]) for r in dh[3:])
             + kin["joint_limits"][4][1] + math.hypot(tool[0][3], tool[2][3]))
    out = []
    for i, ph in enumerate(data["phase"]):
        target = ph.get("to") if ph["kind"] == "drag" else ph.get("via") \
            if ph["kind"] == "move" else None
        if target is None:
            continue
        r = math.hypot(target[0], target[1])
        if r > reach:
            key = "to" if ph["kind"] == "drag" else "via"
            out.append(f"{where}: phase #{i + 1} ({ph['kind']}) {key} = {list(target)} is "
                       f"{r:.1f} m from the slew axis, beyond the boom's reach of at most "
                       f"{reach:.1f} m ({machine.name}); bring the target closer")
    return out


def check_system_run(path: str | Path, stop: float | None, step: float | None) -> None:
    """:class:`ModelError` if the system file ``path`` (TOML) with ``--stop``/``--step``
    is not valid or leaves no macro step to run, before anything is written."""
    from cosim.paths import load_toml

    if str(path).lower().endswith((".ssp", ".ssd")):
        return
    data, p = load_toml(path, "system file", check=False)
    sim = data.setdefault("simulation", {}) if isinstance(data.get("simulation"), dict) \
        else data.get("simulation", {})
    given = {"simulation.stop_time": ("--stop", stop), "simulation.step": ("--step", step)}
    for key, (_, value) in given.items():
        if value is not None and isinstance(sim, dict):
            sim[key.partition(".")[2]] = value
    other = other_kind(data, str(p), kind("system"))
    if other:
        raise ModelError(other)
    kind("system").validate(data, str(p), {k: o for k, (o, v) in given.items()
                                           if v is not None})


def report(path: str, kind_name: str | None) -> int:
    """``cosim check``: print ``OK`` and the file's kind, or its errors one a line on
    stderr; the exit code (0 valid, 2 not)."""
    import sys

    from cosim.status import BAD_INPUT_EXIT

    name, errors = check_file(path, kind_name)
    for line in errors:
        print(f"cosim: error: {line}", file=sys.stderr)
    if errors:
        return BAD_INPUT_EXIT
    print(f"OK: {path} is a valid {kind(name).what}")
    return 0
