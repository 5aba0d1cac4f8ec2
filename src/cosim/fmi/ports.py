"""An FMU's variables as a component's ports: our names through its port map, SI units
through its declared or given units, start values, the inputs' start values given by the
user, the parameters, and the variables that are no port (and why). Read once, when the
adapter (:class:`cosim.fmi.fmu.FMUComponent`) is made."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.fmi.portmap import PortMap, known_unit, parse_port_map
from cosim.fmi.variables import array_size, kind_of, start_values
from cosim.master.component import Port
from cosim.master.units import UNITS, si_factor


def si_unit(unit: str) -> str:
    """The SI unit a value in ``unit`` is exposed in (``unit`` itself if it is not known)."""
    return UNITS[unit][0] if unit in UNITS else unit


@dataclass
class PortTable:
    """The ports of an FMU and how each maps to its variable: ``vars`` (our name -> the
    FMU's variable), ``unit`` (its unit), ``factor`` and ``offset`` (ours = factor * theirs +
    offset, SI), the numeric ``parameters`` (SI), the ``text_parameters`` (String, Binary),
    the ``inputs`` and ``outputs``, and the ``skipped`` variables with the reason."""

    maps: dict[str, PortMap]
    ours: dict[str, str]  # the FMU's name -> ours
    vars: dict[str, Any] = field(default_factory=dict)
    unit: dict[str, str] = field(default_factory=dict)
    factor: dict[str, float] = field(default_factory=dict)
    offset: dict[str, float] = field(default_factory=dict)
    parameters: dict[str, float] = field(default_factory=dict)
    text_parameters: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    inputs: list[Port] = field(default_factory=list)
    outputs: list[Port] = field(default_factory=list)


def port_table(name: str, path: Path, md: Any, port_map: dict[str, Any] | None,
               units: dict[str, str] | None, start: dict[str, float] | None) -> PortTable:
    """The :class:`PortTable` of component ``name``, the FMU at ``path`` with model
    description ``md``; :class:`ModelError` naming the entry for a port map, unit or start
    value that does not fit the FMU."""
    theirs = {v.name: v for v in md.modelVariables}
    maps = parse_port_map(name, dict(port_map or {}))
    for ours, m in maps.items():
        if m.name not in theirs:
            raise ModelError(f"{name}: port_map maps {ours!r} to {m.name!r}, which FMU "
                             f"{path.name} does not have (its variables: "
                             f"{', '.join(theirs)})")  # fmt: skip
    ours_of = {m.name: ours for ours, m in maps.items()}
    units = dict(units or {})
    for ours, unit in units.items():
        known_unit(unit, f"{name}: units entry {ours!r}")
    t = PortTable(maps, ours_of)
    sizes = {v.name: array_size(v, theirs) for v in md.modelVariables}
    ins: list[Port] = []
    outs: list[tuple[Any, str, str]] = []
    typed_ins: list[Port] = []
    for v in md.modelVariables:
        ours = ours_of.get(v.name, v.name)
        m = maps.get(ours, PortMap(v.name))
        unit = (m.unit or units.get(ours) or v.unit
                or (v.declaredType.unit if v.declaredType else None))  # fmt: skip
        unit = unit or "1"
        kind = kind_of(v.type)
        n = sizes[v.name]
        names = [ours] if n is None else [f"{ours}[{i + 1}]" for i in range(n)]
        for el in names:
            t.unit[el] = unit
            t.factor[el] = si_factor(unit) * m.scale if kind != "bool" else 1.0
            t.offset[el] = m.offset if kind != "bool" else 0.0
            t.vars[el] = v
        if v.causality == "structuralParameter":
            t.skipped[v.name] = "structural parameter: read only (array sizes)"
            continue
        if v.causality not in ("input", "output", "parameter"):
            continue
        if v.causality == "parameter" and v.variability == "constant":
            continue
        if kind == "text":
            if v.causality == "parameter":
                t.text_parameters[ours] = v.start or ""
            else:
                t.skipped[v.name] = f"{v.type} {v.causality}: no numeric signal"
            continue
        if kind is None or n == 0:
            t.skipped[v.name] = f"{v.type} {v.causality}: not supported"
            continue
        x0s = start_values(v, len(names))
        for el, x0 in zip(names, x0s, strict=True):
            value = x0 * t.factor[el] + t.offset[el]
            if v.causality == "input":
                port = Port(el, "input", si_unit(unit) if kind != "bool" else "1",
                            v.description or "", value)  # fmt: skip
                (ins if kind == "real" else typed_ins).append(port)
            elif v.causality == "output":
                outs.append((v, el, unit))
            else:
                t.parameters[el] = value
    ins += typed_ins  # Float64 first: one ctypes array for them in the step loop
    input_names = {p.name for p in ins}
    deps = {u.variable.name: u.dependencies for u in md.outputs}
    real_outs = [o for o in outs if kind_of(o[0].type) == "real"]
    for v, ours, unit in real_outs + [o for o in outs if kind_of(o[0].type) != "real"]:
        d = deps.get(v.name)
        dep = None if d is None else tuple(
            ours_of.get(x.name, x.name) for x in d
            if ours_of.get(x.name, x.name) in input_names)  # fmt: skip
        nominal = getattr(v, "nominal", None)  # FMI's scaling magnitude, in SI
        t.outputs.append(Port(ours, "output", si_unit(unit) if kind_of(v.type) != "bool"
                              else "1", v.description or "", 0.0, dep,
                              None if nominal is None or kind_of(v.type) != "real"
                              else abs(float(nominal) * t.factor[ours])))
    for key, value in (start or {}).items():  # start values of inputs (SI)
        i = next((j for j, p in enumerate(ins) if p.name == key), None)
        if i is None:
            raise ModelError(f"{name}: start value for {key!r}, which is not an input of "
                             f"FMU {path.name} (inputs: "
                             f"{', '.join(p.name for p in ins) or 'none'})")  # fmt: skip
        ins[i] = dataclasses.replace(ins[i], start=float(value))
    t.inputs = ins
    return t
