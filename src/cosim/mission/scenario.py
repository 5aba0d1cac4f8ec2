"""Mission scenario files (``models/mission.toml``): machine, stand, control, phases."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.paths import file_digest, load_toml, resolve_included

REQUIRED_TABLES = ("machine", "initial", "control", "simulation", "phase")

#: the machine files a scenario includes: key in [machine], default name, what it is
INCLUDED = (("kinematics", "harvester.toml", "machine file"),
            ("stand", "stand.toml", "stand file"),
            ("hydraulics", "hydraulics.toml", "hydraulics file"))

#: valid ranges of scenario values: (low, high, unit), low exclusive, high inclusive
RANGES: dict[str, tuple[float, float, str]] = {
    "control.dt": (0.0, 1.0, "s"),
    "control.vel": (0.0, 2.0, "m/s"),
    "control.acc": (0.0, 5.0, "m/s^2"),
    "control.tol": (0.0, 0.5, "m"),
    "control.settle_tol": (0.0, 1.0, "m"),
    "control.settle_speed": (0.0, 2.0, "m/s"),
    "control.settle_timeout": (0.0, 600.0, "s"),
    "control.grip_tol": (0.0, 1.0, "m"),
    "control.tau_hp": (0.0, 100.0, "s"),
    "control.grip_height": (0.0, 10.0, "m"),
    "control.hang_length": (0.0, 10.0, "m"),
    "control.trunk_density": (0.0, 2000.0, "kg/m^3"),
    "control.laser_match": (0.0, 10.0, "m"),
    "control.laser_radius_tol": (0.0, 10.0, "1"),
    "control.flow_share": (0.0, 10.0, "1"),
    "sensing.rate": (0.0, 1000.0, "Hz"),
    "sensing.fov": (0.0, 6.2832, "rad"),
    "sensing.resolution": (0.0, 1.0, "rad"),
    "sensing.max_range": (0.0, 200.0, "m"),
    "sensing.sigma": (-1e-300, 1.0, "m"),
    "chassis.speed": (0.0, 5.0, "m/s"),
    "chassis.acc": (0.0, 5.0, "m/s^2"),
    "chassis.margin": (-1e-300, 2.0, "m"),
    "chassis.rescan": (-1e-300, 60.0, "s"),
    "simulation.step": (0.0, 1.0, "s"),
    "simulation.solver_step": (0.0, 1.0, "s"),
    "simulation.stop_time": (0.0, 1.0e6, "s"),
    "simulation.output_interval": (0.0, 100.0, "s"),
}


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def check_values(data: dict[str, Any], where: str, overridden: set[str] = frozenset(),
                 ) -> None:
    """:class:`ModelError` naming the first value of :data:`RANGES` that is no number or
    out of its range (``--set key=value`` for the keys in ``overridden``), and a macro step
    that does not divide the control period."""
    for key, (lo, hi, unit) in RANGES.items():
        table, _, name = key.partition(".")
        if name not in data.get(table, {}):
            continue
        v = data[table][name]
        src = (("--step" if key == "simulation.step" else f"--set {key}=") + f"{v}"
               if key in overridden else f"{where}: {key} = {v!r}")
        src = src.replace("--step", "--step ", 1) if src.startswith("--step") else src
        low = "0 <=" if lo < 0 else f"{lo:g} <"
        if not _is_number(v):
            raise ModelError(f"{src}: {key} needs a number in {unit} (valid: {low} {key} "
                             f"<= {hi:g}), e.g. --set {key}={_example(lo, hi)}")
        if not (lo < v <= hi) or v != v:
            raise ModelError(f"{src}: {key} = {v:g} {unit} is out of range; valid: {low} "
                             f"{key} <= {hi:g} {unit}")
    dt = float(data.get("control", {}).get("dt", 0.01))
    step = data.get("simulation", {}).get("step")
    if _is_number(step):
        n = round(dt / step)
        if n < 1 or abs(n * step - dt) > 1e-9 * max(dt, 1.0):
            src = "--step / simulation.step" if "simulation.step" in overridden else \
                f"{where}: simulation.step"
            ok = [f"{dt / k:g}" for k in (1, 2, 5, 10) if dt / k >= 1e-4]
            raise ModelError(f"{src} = {step:g} s must divide the control period control.dt = "
                             f"{dt:g} s into whole steps; use e.g. {', '.join(ok)} s")


def _example(lo: float, hi: float) -> str:
    return f"{min(hi, max(lo, 0.0) + (hi - max(lo, 0.0)) / 4):.2g}"


@dataclass
class Scenario:
    """A parsed scenario: the raw tables plus the file they came from."""

    data: dict[str, Any]
    path: Path
    overridden: frozenset[str] = frozenset()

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
            if name not in node and key not in RANGES:
                raise ModelError(f"--set {key}: {self.path.name} has no key {name!r} in "
                                 f"[{table or 'top level'}] (keys: {', '.join(sorted(node))})")
            old = node.get(name)
            if _is_number(old) and not _is_number(value):
                raise ModelError(f"--set {key}={value}: {key} needs a number like its value "
                                 f"{old!r} in {self.path.name}, e.g. --set {key}={old!r}")
            if isinstance(old, list) and not isinstance(value, list):
                raise ModelError(f"--set {key}={value}: {key} needs a list like {old!r}")
            node[name] = value
        keys = self.overridden | frozenset(overrides)
        check_values(data, self.path.name, keys)
        return Scenario(data, self.path, keys)

    def model_path(self, key: str) -> Path:
        """The resolved path of the file that ``[machine] key`` names ("kinematics",
        "stand", "hydraulics"): next to the scenario first (in the working folder for a
        ``--set machine.<key>=...``), then the package's models."""
        default, what = next((d, w) for k, d, w in INCLUDED if k == key)
        name = self.data["machine"].get(key, default)
        if f"machine.{key}" in self.overridden:
            return resolve_included(name, Path.cwd(), f"--set machine.{key}: {what}")
        return resolve_included(name, self.path.parent, f"{what} {key} =")

    def model_files(self) -> dict[str, dict[str, str]]:
        """Each model file of the run (the scenario and what it includes): its resolved
        path and SHA-256, for run.json."""
        files = {"scenario": self.path.resolve()}
        files.update({k: self.model_path(k) for k, _, _ in INCLUDED
                      if not (k == "stand" and "stand" in self.data)})  # [stand]: generated
        return {k: {"path": str(p), "sha256": file_digest(p)} for k, p in files.items()}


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
    check_values(data, str(p))
    return Scenario(data, p.resolve())
