"""What an FMU offers (``cosim fmus info FILE.fmu``): FMI version, capabilities, ports with
causality, type, unit and start, parameters, and the variables that are no port."""

from __future__ import annotations

from pathlib import Path

from cosim.fmi.files import binary_platforms, missing_binary
from cosim.fmi.fmu import FMUComponent
from cosim.fmi.instances import interface_of


def describe(path: str | Path) -> str:
    """A text table of the FMU at ``path`` as the adapter sees it (units: the FMU's own)."""
    c = FMUComponent("fmu", path, binary=False)  # one without a binary for here described
    md = c.md
    lib = missing_binary(c.path, c.major, interface_of(md, c.interface).modelIdentifier)
    here = f" (no {lib}: it cannot run on this platform)" if lib else ""
    caps = {
        "canGetAndSetFMUstate": c.can_get_set_state,
        "canInterpolateInputs": c.can_interpolate_inputs,
        "maxOutputDerivativeOrder": int(getattr(interface_of(md, c.interface),
                                                "maxOutputDerivativeOrder", 0) or 0),
        "canHandleVariableCommunicationStepSize": c.can_vary_step,
    }
    both = md.coSimulation is not None and md.modelExchange is not None
    also = ' (also model-exchange: interface = "model-exchange")' if both else ""
    lines = [f"{c.path.name}: {md.modelName}, FMI {md.fmiVersion} {c.interface}{also} "
             f"({md.generationTool or 'unknown tool'})",
             "capabilities: " + ", ".join(f"{k} {v}" for k, v in caps.items()),
             "platforms: " + (", ".join(binary_platforms(c.path)) or "none") + here]
    for title, ports in (("inputs", c.inputs), ("outputs", c.outputs)):
        lines.append(f"{title}:")
        for p in ports:
            v = c._vars[p.name]
            raw = (p.start - c._offset[p.name]) / c._factor[p.name]
            start = f", start {raw:g}" if p.causality == "input" else ""
            lines.append(f"  {p.name:28s} {v.type:11s} [{c._unit[p.name]}]{start}"
                         f"{'  ' + v.description if v.description else ''}")  # fmt: skip
    lines.append("parameters:")
    for k, x in c.parameters.items():
        v = c._vars[k]
        raw = (x - c._offset[k]) / c._factor[k]
        lines.append(f"  {k:28s} {v.type:11s} [{c._unit[k]}] = {raw:g}")
    for k, text in c.text_parameters.items():
        lines.append(f"  {k:28s} {c._vars[k].type:11s} = {text!r}")
    if c.skipped:
        lines.append("not ports: " + "; ".join(f"{k} ({why})" for k, why in c.skipped.items()))
    return "\n".join(lines)
