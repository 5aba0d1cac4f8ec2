"""A co-simulation system from a TOML system file (see ``models/lift_boom.toml``) with
:func:`load_system` (the system itself, built from Python, is :mod:`cosim.master.system`)::

    bonds = [{ mechanics = "boom", actuator = "lift", hydraulics = "cyl" }]   # PowerBond keys
    connections = ["valve.u -> cyl.u"]            # top-level keys come before any table
    [system]      name = "lift_boom"
    [simulation]  stop_time, step, algorithm, extrapolation, adaptive, rtol, ... (MasterOptions)
    [components.<name>]  type = "package.module:Class"  or  fmu = "file.fmu" / "ModelName"
                         rate = 1, parameters = {...}, port_map = {ours = "theirs"},
                         units = {port = "bar"}, start = {input = 0.3},
                         isolate = true, timeout = 60.0 (s),
                         slope = {output = "k_h", of = "F", by = "s_dot"}  (FMUs; cosim.fmi)
    [recorder]    signals = ["comp.port", ...], interval = 0.01

The connections are checked as :meth:`cosim.master.system.System.connect` makes them.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.master.component import Component
from cosim.master.system import Connection, PowerBond, StiffnessMode, System

__all__ = ["Connection", "PowerBond", "StiffnessMode", "System", "load_system",
           "system_from_dict"]


def _import_class(spec: str, where: str) -> type[Component]:
    mod_name, sep, cls_name = spec.partition(":")
    if not sep:
        raise ModelError(f"{where}: type {spec!r} must be 'package.module:Class'")
    try:
        cls = getattr(importlib.import_module(mod_name), cls_name)
    except (ImportError, AttributeError) as exc:
        raise ModelError(f"{where}: cannot import component type {spec!r} ({exc})") from None
    if not (isinstance(cls, type) and issubclass(cls, Component)):
        raise ModelError(f"{where}: {spec!r} is not a cosim Component class")
    return cls


def _build_component(name: str, spec: dict[str, Any], base: Path) -> Component:
    where = f"component {name!r}"
    params = dict(spec.get("parameters", {}))
    if "fmu" in spec:
        from cosim.fmi import make_fmu
        from cosim.fmi.files import resolve_fmu

        return make_fmu(
            name,
            resolve_fmu(spec["fmu"], base),
            parameters=params,
            port_map=spec.get("port_map", {}),
            units=spec.get("units", {}),
            start=spec.get("start", {}),
            slope=spec.get("slope"),
            isolate=spec.get("isolate"),
            timeout=spec.get("timeout"),
            interface=spec.get("interface"),
        )
    if "type" not in spec:
        raise ModelError(f"{where}: give either 'type = \"module:Class\"' or 'fmu = \"...\"'")
    cls = _import_class(spec["type"], where)
    try:
        return cls(name, **params)
    except TypeError as exc:
        raise ModelError(f"{where}: bad parameters for {spec['type']}: {exc}") from None


def system_from_dict(data: dict[str, Any], base: Path | None = None) -> System:
    """Build a :class:`System` from the parsed TOML structure (see :func:`load_system`)."""
    base = base or Path.cwd()
    comps = data.get("components")
    if not isinstance(comps, dict) or not comps:
        raise ModelError("system file has no [components.<name>] tables; add at least one")
    system = System(str(data.get("system", {}).get("name", "system")))
    for name, spec in comps.items():
        comp = _build_component(name, spec, base)
        system.add(comp, rate=spec.get("rate", 1))
        system.sources[name] = {k: v for k, v in spec.items() if k in ("type", "fmu")}
    for b in data.get("bonds", []):
        try:
            system.bond(**b)
        except TypeError as exc:
            raise ModelError(f"bond {b}: {exc}") from None
    for spec in data.get("connections", []):
        system.connect(spec)
    return system


def load_system(path: str | Path) -> tuple[System, dict[str, Any]]:
    """Read a system TOML file; returns the system and the whole parsed file
    (its ``[simulation]`` and ``[recorder]`` tables configure the run)."""
    from cosim.paths import load_toml

    data, p = load_toml(path, "system file")
    return system_from_dict(data, p.parent), data
