"""Mission scenario files (``models/mission.toml``): machine, stand, control, phases."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.paths import file_digest, load_toml, resolve_included
from cosim.schema.core import suggest
from cosim.schema.scenario import KIND

#: the machine files a scenario includes: key in [machine], default name, what it is
INCLUDED = (("kinematics", "harvester.toml", "machine file"),
            ("stand", "stand.toml", "stand file"),
            ("hydraulics", "hydraulics.toml", "hydraulics file"))


@dataclass
class Scenario:
    """A parsed scenario: the raw tables plus the file they came from; ``overridden``: the
    dotted keys set in place of the file's, each with the option that set it (``--set
    key=``, ``--step``, ``study value key=``), which the errors of its value name."""

    data: dict[str, Any]
    path: Path
    overridden: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def get(self, key: str, default: Any = None) -> Any:
        """Table ``key`` or ``default``."""
        return self.data.get(key, default)

    def with_overrides(self, overrides: dict[str, Any], option: str = "--set") -> Scenario:
        """A copy with dotted keys replaced, e.g. ``{"control.vel": 0.8}``, checked by the
        scenario's schema (:mod:`cosim.schema.scenario`; errors name ``option key=value``,
        or ``--step value`` for ``option="--step"``)."""
        data = copy.deepcopy(self.data)
        for key, value in overrides.items():
            table, _, name = key.rpartition(".")
            node = data
            for part in table.split(".") if table else []:
                if part not in node:  # a table the file lacks changes the mission: not here
                    raise ModelError(f"{option} {key}={value}: {self.path.name} has no table "
                                     f"{part!r}{suggest(part, node)} (add it to the file)")
                if not isinstance(node[part], dict):
                    raise ModelError(f"{option} {key}={value}: {part} is a value in "
                                     f"{self.path.name}, not a table; set {part} itself")
                node = node[part]
            node[name] = value
        keys = {**self.overridden, **{k: "--step" if option == "--step" else f"{option} {k}="
                                      for k in overrides}}
        KIND.validate(data, self.path.name, keys)
        return Scenario(data, self.path, keys)

    def model_path(self, key: str) -> Path:
        """The resolved path of the file that ``[machine] key`` names ("kinematics",
        "stand", "hydraulics"): next to the scenario first (in the working folder for a
        ``--set machine.<key>=...``), then the package's models."""
        default, what = next((d, w) for k, d, w in INCLUDED if k == key)
        name = self.data["machine"].get(key, default)
        option = self.overridden.get(f"machine.{key}")
        if option is not None:
            return resolve_included(name, Path.cwd(), f"{option.rstrip('=')}: {what}")
        return resolve_included(name, self.path.parent, f"{what} {key} =")

    def model_files(self) -> dict[str, dict[str, str]]:
        """Each model file of the run (the scenario and what it includes): its resolved
        path and SHA-256, for run.json."""
        files = {"scenario": self.path.resolve()}
        files.update({k: self.model_path(k) for k, _, _ in INCLUDED
                      if not (k == "stand" and "stand" in self.data)})  # [stand]: generated
        return {k: {"path": str(p), "sha256": file_digest(p)} for k, p in files.items()}


def load_scenario(path: str | Path = "mission.toml") -> Scenario:
    """Read a scenario file and check it against its schema (:mod:`cosim.schema.scenario`)."""
    data, p = load_toml(path, "scenario")  # checked by its schema there
    return Scenario(data, p.resolve())
