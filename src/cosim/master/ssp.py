"""SSP 1.0: import a system of FMUs from an ``.ssp`` archive or an ``.ssd`` file, and export
the FMU part of a :class:`cosim.system.System` to an ``.ssp`` archive.

Supported (what OMSimulator, libcosim and FMI tools write): components of type
``application/x-fmu-sharedlibrary``, their Real connectors, parameter bindings inline or in
``.ssv`` files, parameter mappings (inline or ``.ssm``: renames with a linear
transformation), connections with an optional linear transformation (composed along a path),
nested systems (flattened: component ``sub_comp`` for ``comp`` in system ``sub``, their
connections through the systems' connectors resolved to the components), and the default
experiment with a step from its tool annotations (libcosim's ``baseStepSize``, any
``stepSize`` or ``fixedStepSize``). A connector's ``unit`` that differs from its FMU's
variable is an error naming both. Signal dictionaries and connectors of the top system that
nothing drives are reported as unsupported.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.master.system import System

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
}
FMU_TYPE = "application/x-fmu-sharedlibrary"


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"SSP file {path}: cannot read XML ({exc})") from None


def _values(pset: ET.Element) -> dict[str, float]:
    out = {}
    for par in pset.iterfind("ssv:Parameters/ssv:Parameter", NS):
        for kind in ("Real", "Integer", "Boolean"):
            v = par.find(f"ssv:{kind}", NS)
            if v is not None:
                raw = v.get("value", "0")
                out[par.get("name", "")] = float(raw == "true") if kind == "Boolean" else float(
                    raw)  # fmt: skip
    return out


def _parameters(comp: ET.Element, base: Path) -> dict[str, float]:
    params: dict[str, float] = {}
    for binding in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = binding.get("prefix", "")
        src = binding.get("source")
        if src:
            psets = [_parse(base / src)]
        else:
            psets = list(binding.iterfind("ssd:ParameterValues/ssv:ParameterSet", NS))
        values: dict[str, float] = {}
        for pset in psets:
            values.update(_values(pset))
        for name, value in _mapped(binding, base, values).items():
            params[name.removeprefix(prefix)] = value
    return params


def _mapped(binding: ET.Element, base: Path, values: dict[str, float]) -> dict[str, float]:
    """``values`` through the binding's parameter mapping (inline or an ``.ssm`` file): each
    entry renames ``source`` to ``target``, with its linear transformation if any."""
    pm = binding.find("ssd:ParameterMapping", NS)
    if pm is None:
        return values
    src = pm.get("source")
    mapping = _parse(base / src) if src else pm.find("ssm:ParameterMapping", NS)
    out = dict(values)
    for entry in [] if mapping is None else mapping.iterfind("ssm:MappingEntry", NS):
        source, target = entry.get("source", ""), entry.get("target", "")
        if source in values:
            lin = entry.find("ssc:LinearTransformation", NS)
            f, o = (1.0, 0.0) if lin is None else (float(lin.get("factor", "1")),
                                                   float(lin.get("offset", "0")))
            out.pop(source, None)
            out[target] = f * values[source] + o
    return out


def _extract_ssp(path: Path) -> tuple[Path, Path]:
    from cosim.fmi.files import check_fmu_zip, safe_extract

    check_fmu_zip(path)
    # cosim_<pid>_*: a killed process's folder is removed by the next run (fmi.files)
    folder = Path(tempfile.mkdtemp(prefix=f"cosim_{os.getpid()}_ssp_"))
    atexit.register(shutil.rmtree, folder, True)
    safe_extract(path, folder)
    ssd = folder / "SystemStructure.ssd"
    if not ssd.is_file():
        shutil.rmtree(folder, ignore_errors=True)
        raise ModelError(f"SSP {path} has no SystemStructure.ssd at its root")
    return ssd, folder


Node = tuple[str, str, str]  # ("comp" | "system", flat name or system path, connector)


def _collect(sys_el: ET.Element, prefix: str, p: Path, comps: dict[str, ET.Element],
             edges: list[tuple[Node, Node, float, float]]) -> None:
    """The FMU components of ``sys_el`` and its nested systems (flat names ``prefix`` +
    name) and every connection as (start, end, factor, offset)."""
    subs = set()
    for el in sys_el.iterfind("ssd:Elements/*", NS):
        name, tag = el.get("name", ""), el.tag.split("}")[-1]
        if tag == "System":
            subs.add(name)
            _collect(el, f"{prefix}{name}_", p, comps, edges)
        elif tag == "Component" and el.get("type", FMU_TYPE) == FMU_TYPE:
            if prefix + name in comps:
                raise ModelError(f"SSP {p}: two components flatten to {prefix + name!r}; "
                                 "rename one")
            comps[prefix + name] = el
        else:
            raise ModelError(f"SSP {p}: element {name!r} ({tag}, {el.get('type')}) is not "
                             "supported; only FMU components and systems of them")  # fmt: skip

    def node(element: str | None, connector: str) -> Node:
        if not element:
            return ("system", prefix, connector)
        if element in subs:
            return ("system", f"{prefix}{element}_", connector)
        return ("comp", prefix + element, connector)

    for conn in sys_el.iterfind("ssd:Connections/ssd:Connection", NS):
        lin = conn.find("ssc:LinearTransformation", NS)
        factor, offset = (1.0, 0.0) if lin is None else (float(lin.get("factor", "1")),
                                                         float(lin.get("offset", "0")))
        edges.append((node(conn.get("startElement"), conn.get("startConnector", "")),
                      node(conn.get("endElement"), conn.get("endConnector", "")),
                      factor, offset))  # fmt: skip


def _resolve(edges: list[tuple[Node, Node, float, float]],
             p: Path) -> list[tuple[Node, Node, float, float]]:
    """Component-to-component connections: each path through systems' connectors walked
    back to the component output that drives it, the transformations composed."""
    incoming: dict[Node, tuple[Node, float, float]] = {}
    for start, end, f, o in edges:
        if end in incoming:
            raise ModelError(f"SSP {p}: connector {end[2]!r} of {end[1] or 'the system'} is "
                             "driven twice")  # fmt: skip
        incoming[end] = (start, f, o)
    out = []
    for end, (start, f, o) in incoming.items():
        if end[0] != "comp":
            continue
        seen = set()
        while start[0] == "system":
            if start not in incoming or start in seen:
                raise ModelError(f"SSP {p}: connector {start[2]!r} of system "
                                 f"{start[1].rstrip('_') or 'top'} feeds {end[1]}.{end[2]} "
                                 "but nothing drives it; connect it inside the SSP")
            seen.add(start)
            start, f2, o2 = incoming[start]
            f, o = f * f2, f * o2 + o
        out.append((start, end, f, o))
    return out


def _step(exp: ET.Element) -> float | None:
    """A fixed step (s) from the default experiment's tool annotations, if one is given."""
    for el in exp.iter():
        for attr in ("baseStepSize", "stepSize", "fixedStepSize"):
            if el.get(attr) is not None:
                return float(el.get(attr, "0"))
    return None


def _check_units(comp: Any, el: ET.Element, p: Path) -> None:
    """A connector's declared unit must be its FMU variable's."""
    for c in el.iterfind("ssd:Connectors/ssd:Connector", NS):
        real = c.find("ssc:Real", NS)
        unit = None if real is None else real.get("unit")
        port = comp._ours.get(c.get("name", ""), c.get("name", ""))
        if unit is not None and port in comp._unit and unit != comp._unit[port]:
            raise ModelError(f"SSP {p}: connector {el.get('name')}.{c.get('name')} has unit "
                             f"{unit!r}, its FMU variable {comp._unit[port]!r}; fix the SSP "
                             "(or give the FMU's unit)")  # fmt: skip


def import_ssp(path: str | Path) -> tuple[System, dict[str, Any]]:
    """Build a System of FMU components from an ``.ssp`` or ``.ssd``; returns it and the
    run settings found (``{"simulation": {"start_time", "stop_time", "step"}}``)."""
    from cosim.fmi.fmu import FMUComponent

    p = Path(path)
    if not p.is_file():
        raise ModelError(f"SSP file {p} not found")
    ssd = _extract_ssp(p)[0] if p.suffix.lower() == ".ssp" else p
    root = _parse(ssd)
    base = ssd.parent
    sys_el = root.find("ssd:System", NS)
    if sys_el is None:
        raise ModelError(f"SSP file {p}: no <ssd:System> element")
    system = System(sys_el.get("name") or root.get("name") or p.stem)
    comps: dict[str, ET.Element] = {}
    edges: list[tuple[Node, Node, float, float]] = []
    _collect(sys_el, "", p, comps, edges)
    fmus: dict[str, FMUComponent] = {}
    for name, comp in comps.items():
        source = comp.get("source", "")
        fmus[name] = FMUComponent(name, base / source, parameters=_parameters(comp, base))
        _check_units(fmus[name], comp, p)
        system.add(fmus[name])
        system.sources[name] = {"fmu": source}
    for (_, a, a_port), (_, b, b_port), factor, offset in _resolve(edges, p):
        c = system.connect(f"{a}.{fmus[a]._ours.get(a_port, a_port)} -> "
                           f"{b}.{fmus[b]._ours.get(b_port, b_port)}")
        if factor != 1.0 or offset != 0.0:  # on the FMUs' own units: raw_dst = f raw_src + o
            f_src, f_dst = fmus[a].si_scale(c.src_port), fmus[b].si_scale(c.dst_port)
            system.connections[-1] = type(c)(c.src, c.src_port, c.dst, c.dst_port,
                                             factor * f_dst / f_src, offset * f_dst)
    sim: dict[str, float] = {}
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        for key, attr in (("start_time", "startTime"), ("stop_time", "stopTime")):
            if exp.get(attr) is not None:
                sim[key] = float(exp.get(attr, "0"))
        step = _step(exp)
        if step is not None:
            sim["step"] = step
    return system, {"simulation": sim}


def export_ssp(system: System, path: str | Path, stop_time: float | None = None) -> list[str]:
    """Write the FMU components of ``system``, their changed parameters and the connections
    between them to an ``.ssp`` archive (FMUs under ``resources/``, names as in the FMUs).
    Returns what was left out (non-FMU components, connections touching them)."""
    from cosim.fmi.fmu import FMUComponent

    fmus = {n: c for n, c in system.components.items() if isinstance(c, FMUComponent)}
    if not fmus:
        raise ModelError(f"system {system.name!r} has no FMU components to export to SSP")
    left_out = [f"component {n}" for n in system.components if n not in fmus]
    ET.register_namespace("ssd", NS["ssd"])
    ET.register_namespace("ssc", NS["ssc"])
    ET.register_namespace("ssv", NS["ssv"])
    root = ET.Element(f"{{{NS['ssd']}}}SystemStructureDescription",
                      {"version": "1.0", "name": system.name})  # fmt: skip
    sys_el = ET.SubElement(root, f"{{{NS['ssd']}}}System", {"name": system.name})
    elements = ET.SubElement(sys_el, f"{{{NS['ssd']}}}Elements")
    files: dict[str, Path] = {}
    for name, comp in fmus.items():
        res = f"resources/{name}_{comp.path.name}"
        files[res] = comp.path
        el = ET.SubElement(elements, f"{{{NS['ssd']}}}Component",
                           {"name": name, "type": FMU_TYPE, "source": res})  # fmt: skip
        conns = ET.SubElement(el, f"{{{NS['ssd']}}}Connectors")
        for port in comp.inputs + comp.outputs:
            var = comp.fmu_name(port.name)
            c = ET.SubElement(conns, f"{{{NS['ssd']}}}Connector",
                              {"name": var, "kind": port.causality})  # fmt: skip
            ET.SubElement(c, f"{{{NS['ssc']}}}Real")
        changed = comp.changed_parameters()
        if changed:
            pb = ET.SubElement(ET.SubElement(el, f"{{{NS['ssd']}}}ParameterBindings"),
                               f"{{{NS['ssd']}}}ParameterBinding")  # fmt: skip
            pset = ET.SubElement(ET.SubElement(pb, f"{{{NS['ssd']}}}ParameterValues"),
                                 f"{{{NS['ssv']}}}ParameterSet",
                                 {"version": "1.0", "name": f"{name}_parameters"})
            pars = ET.SubElement(pset, f"{{{NS['ssv']}}}Parameters")
            for var, value in changed.items():
                par = ET.SubElement(pars, f"{{{NS['ssv']}}}Parameter", {"name": var})
                ET.SubElement(par, f"{{{NS['ssv']}}}Real", {"value": repr(value)})
    conns_el = ET.SubElement(sys_el, f"{{{NS['ssd']}}}Connections")
    for c in system.connections:
        if c.src not in fmus or c.dst not in fmus:
            left_out.append(f"connection {c}")
            continue
        src, dst = fmus[c.src], fmus[c.dst]
        f_src, f_dst = src.si_scale(c.src_port), dst.si_scale(c.dst_port)
        o_src, o_dst = src.si_offset(c.src_port), dst.si_offset(c.dst_port)
        scale = c.scale * f_src / f_dst
        offset = (c.scale * o_src + c.offset - o_dst) / f_dst
        el = ET.SubElement(conns_el, f"{{{NS['ssd']}}}Connection", {
            "startElement": c.src, "startConnector": src.fmu_name(c.src_port),
            "endElement": c.dst, "endConnector": dst.fmu_name(c.dst_port)})  # fmt: skip
        if scale != 1.0 or offset != 0.0:
            ET.SubElement(el, f"{{{NS['ssc']}}}LinearTransformation",
                          {"factor": repr(scale), "offset": repr(offset)})  # fmt: skip
    if stop_time is not None:
        ET.SubElement(root, f"{{{NS['ssd']}}}DefaultExperiment",
                      {"startTime": "0", "stopTime": repr(float(stop_time))})  # fmt: skip
    ET.indent(root)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ET.tostring(root, xml_declaration=True,
                                                       encoding="UTF-8"))  # fmt: skip
        for res, src_path in files.items():
            zf.write(src_path, res)
    return left_out
