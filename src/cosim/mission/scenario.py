"""Mission scenario files (``models/mission.toml``): machine, stand, control, phases."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.paths import load_toml

REQUIRED_TABLES = ("machine", "initial", "control", "simulation", "phase")


@dataclass
class Scenario:
    """A parsed scenario: the raw tables plus the file they came from."""

    data: dict[str, Any]
    path: Path

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def get(self, key: str, default: Any = None) -> Any:
        """Table ``key`` or ``default``."""
        return self.data.get(key, default)

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with dotted keys replaced, e.g. ``{"control.vel": 0.8}``."""
        data = copy.deepcopy(self.data)
        for key, value in overrides.items():
            table, _, name = key.rpartition(".")
            node = data
            for part in table.split(".") if table else []:
                if not isinstance(node.get(part), dict):
                    raise ModelError(f"override {key!r}: {self.path.name} has no table {part!r}")
                node = node[part]
            if name not in node:
                raise ModelError(f"override {key!r}: {self.path.name} has no key {name!r} in "
                                 f"[{table or 'top level'}] (keys: {sorted(node)})")
            node[name] = value
        return Scenario(data, self.path)


def load_scenario(path: str | Path = "mission.toml") -> Scenario:
    """Read and check a scenario file."""
    data, p = load_toml(path, "scenario")
    missing = [t for t in REQUIRED_TABLES if t not in data]
    if missing:
        raise ModelError(f"scenario {p} lacks {missing} (see models/mission.toml for the layout)")
    q0 = data["initial"].get("q")
    if not (isinstance(q0, list) and len(q0) == 5):
        raise ModelError(f"scenario {p}: [initial] q must list 5 joint values (rad, rad, rad, "
                         "rad, m)")
    return Scenario(data, p)
