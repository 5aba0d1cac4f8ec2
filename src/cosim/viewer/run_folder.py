"""A run folder as the viewer reads it: ``run.json``, ``signals.csv`` and ``events.json``
(whatever a mission run, a sweep case or a run that failed part-way wrote), and the
machine and stand files the run used."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.mission.result import folder_problem
from cosim.paths import file_digest, model_file

#: the signals without which there is no boom to show
REQUIRED = tuple(f"boom.q{i}" for i in range(1, 6))


class NotARunError(ModelError):
    """The folder given to the viewer holds no run it can show."""


@dataclass
class RunFolder:
    """What a run wrote: ``info`` (run.json), ``signals`` (name -> values over ``time``, s;
    units in ``units``), ``events`` (events.json, phases counted from 1), the paths of its
    machine, stand and hydraulics files (``None`` if not found), and ``warnings`` (a model
    file changed since the run)."""

    path: Path
    info: dict[str, Any]
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[dict[str, Any]]
    machine: Path
    stand: Path
    hydraulics: Path | None
    warnings: list[str] = field(default_factory=list)

    @property
    def status(self) -> str:
        """The run's status (:mod:`cosim.status`), "unknown" if run.json has none."""
        return str(self.info.get("status", "unknown"))


def _not_a_run(path: Path, why: str) -> NotARunError:
    return NotARunError(f"{path} is not a run folder ({why}); give a folder that `cosim run` "
                        "or a sweep case wrote (it holds run.json and signals.csv)")


def read_signals(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str]]:
    """``signals.csv``: time (s), each column by name (``comp.port``, envelopes
    ``comp.port:min``) and the units of the header."""
    with path.open() as f:
        header = f.readline().strip().split(",")
    names, units = [], {}
    for col in header:
        name, _, unit = col.partition(" [")
        names.append(name)
        units[name] = unit.rstrip("]")
    if names[:1] != ["time"]:
        raise _not_a_run(path.parent, f"{path.name} does not start with a time column")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        reason = str(exc).split("\n")[0].split(" ... ")[0]
        raise NotARunError(f"{path} is corrupt ({reason.rstrip('.')}); run it again or "
                           "restore the file") from None
    if data.shape[0] == 0:
        raise _not_a_run(path.parent, f"{path.name} holds no row: the run failed before "
                                      "its first step")
    return data[:, 0], {n: data[:, j] for j, n in enumerate(names) if j}, units


def _model_path(info: dict[str, Any], key: str, default: str, warnings: list[str]) -> Path:
    """The machine or stand file of the run: the path run.json recorded (``model_files``),
    else the name its configuration gave, looked up as the run would."""
    rec = info.get("model_files", {}).get(key, {})
    p = Path(rec.get("path", ""))
    if rec.get("path") and p.is_file():
        if rec.get("sha256") and file_digest(p) != rec["sha256"]:
            warnings.append(f"{key} file {p} changed since the run (SHA-256 differs): the "
                            "scene shows its present geometry")
        return p
    name = info.get("config", {}).get("machine", {}).get(key, default)
    try:
        return model_file(name)
    except ModelError:
        raise ModelError(f"the run's {key} file {rec.get('path') or name} is not found; "
                         "restore it or run again") from None


def load_run(folder: str | Path) -> RunFolder:
    """Read a run folder; :class:`NotARunError` naming it and what is missing if it is none
    (a sweep's folder names its cases)."""
    path = Path(folder)
    problem = folder_problem(path)
    if problem is not None:
        raise NotARunError(f"{path}: {problem}")
    missing = [n for n in ("run.json", "signals.csv") if not (path / n).is_file()]
    if missing:
        raise _not_a_run(path, f"no {' or '.join(missing)}")
    try:
        info = json.loads((path / "run.json").read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise _not_a_run(path, f"run.json is not valid JSON: {exc}") from None
    if not isinstance(info, dict):
        raise _not_a_run(path, f"run.json holds a {type(info).__name__}, not a run's record")
    time, signals, units = read_signals(path / "signals.csv")
    absent = [n for n in REQUIRED if n not in signals]
    if absent:
        raise _not_a_run(path, f"its signals have no boom joints {', '.join(absent)}: it is "
                               "no boom run")
    events: list[dict[str, Any]] = []
    if (path / "events.json").is_file():
        try:
            events = json.loads((path / "events.json").read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise _not_a_run(path, f"events.json is not valid JSON: {exc}") from None
        if not isinstance(events, list) or not all(isinstance(e, dict) for e in events):
            raise _not_a_run(path, "events.json is not a list of events")
    warnings: list[str] = []
    machine = _model_path(info, "kinematics", "harvester.toml", warnings)
    # a generated stand is written beside the results
    stand = path / "stand.csv" if (path / "stand.csv").is_file() else \
        _model_path(info, "stand", "stand.toml", warnings)
    try:  # only the cylinders' sizes and the pressure scale come from it
        hydraulics: Path | None = _model_path(info, "hydraulics", "hydraulics.toml", warnings)
    except ModelError:
        hydraulics = None
    return RunFolder(path, info, time, signals, units, events, machine, stand, hydraulics,
                     warnings)
