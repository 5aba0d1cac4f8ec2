"""SSP 1.0: import a system of FMUs from an ``.ssp`` archive or an ``.ssd`` file, and export
the FMU part of a :class:`cosim.system.System` to an ``.ssp`` archive.

Supported (what OMSimulator and libcosim write for flat systems of FMUs): components of
type ``application/x-fmu-sharedlibrary``, their Real connectors, parameter bindings inline
or in ``.ssv`` files, component-to-component connections with an optional linear
transformation, and the default experiment. Nested systems, signal dictionaries and
connections to system-level connectors are reported as unsupported.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from cosim.errors import ModelError
from cosim.system import System

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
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
        for pset in psets:
            for name, value in _values(pset).items():
                params[name.removeprefix(prefix)] = value
    return params


def _extract_ssp(path: Path) -> tuple[Path, Path]:
    from cosim.fmi.files import check_fmu_zip, safe_extract

    check_fmu_zip(path)
    folder = Path(tempfile.mkdtemp(prefix="cosim_ssp_"))
    atexit.register(shutil.rmtree, folder, True)
    safe_extract(path, folder)
    ssd = folder / "SystemStructure.ssd"
    if not ssd.is_file():
        shutil.rmtree(folder, ignore_errors=True)
        raise ModelError(f"SSP {path} has no SystemStructure.ssd at its root")
    return ssd, folder


def import_ssp(path: str | Path) -> tuple[System, dict[str, Any]]:
    """Build a System of FMU components from an ``.ssp`` or ``.ssd``; returns it and the
    run settings found (``{"simulation": {"start_time", "stop_time"}}``)."""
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
    fmus: dict[str, FMUComponent] = {}
    for comp in sys_el.iterfind("ssd:Elements/*", NS):
        name = comp.get("name", "")
        tag = comp.tag.split("}")[-1]
        ctype = comp.get("type", FMU_TYPE)
        if tag != "Component" or ctype != FMU_TYPE:
            raise ModelError(f"SSP {p}: element {name!r} ({tag}, {ctype}) is not supported; "
                             "only FMU components in one flat system")  # fmt: skip
        source = comp.get("source", "")
        fmus[name] = FMUComponent(name, base / source, parameters=_parameters(comp, base))
        system.add(fmus[name])
        system.sources[name] = {"fmu": source}
    for conn in sys_el.iterfind("ssd:Connections/ssd:Connection", NS):
        a, b = conn.get("startElement"), conn.get("endElement")
        spec = f"{a}.{conn.get('startConnector')} -> {b}.{conn.get('endConnector')}"
        if not a or not b:
            raise ModelError(f"SSP {p}: connection {spec} uses a system connector; "
                             "connect components directly")  # fmt: skip
        c = system.connect(spec)
        lin = conn.find("ssc:LinearTransformation", NS)
        if lin is not None:  # acts on the FMUs' own units: raw_dst = factor raw_src + offset
            src, dst = fmus[c.src], fmus[c.dst]
            f_src, f_dst = src.si_scale(c.src_port), dst.si_scale(c.dst_port)
            system.connections[-1] = type(c)(
                c.src, c.src_port, c.dst, c.dst_port, float(lin.get("factor", "1")) * f_dst / f_src,
                float(lin.get("offset", "0")) * f_dst)  # fmt: skip
    sim: dict[str, float] = {}
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        for key, attr in (("start_time", "startTime"), ("stop_time", "stopTime")):
            if exp.get(attr) is not None:
                sim[key] = float(exp.get(attr, "0"))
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
