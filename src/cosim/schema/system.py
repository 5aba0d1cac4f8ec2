"""The system file (``models/lift_boom.toml``, ``models/oscillator.toml``): components,
connections, power bonds, the master's options, the recorder and the watchdog."""

from __future__ import annotations

import math
from typing import Any

from cosim.schema.core import Kind, Schema, Where, boolean, number, string, suggest, table, vector
from cosim.schema.hydraulics import MODELS, fmu_parameters
from cosim.schema.run import WATCHDOG

_SUBSTEP = number("s", "longest internal (RK4 / solver) step", gt=0.0, le=1.0)
_PC = "cosim.master.python_components:"
_SCHEDULE = {"times": vector(None, "s", "switch times, increasing", min_items=1),
             "values": vector(None, "(port unit)", "value from each time on", min_items=1),
             "port": string("output port name", default="u"),
             "unit": string("output unit", default="1")}
#: parameters of our Python component types (a type not listed takes any)
COMPONENT_PARAMETERS: dict[str, dict[str, Schema]] = {
    _PC + "OscillatorMass1": {
        "m1": number("kg", "mass 1", gt=0.0, le=1e9, default=1.0),
        "k1": number("N/m", "wall spring", ge=0.0, le=1e12, default=10.0),
        "d1": number("N s/m", "wall damper", ge=0.0, le=1e12, default=0.0),
        "x1_0": number("m", "initial position", default=1.0),
        "v1_0": number("m/s", "initial velocity", default=0.0),
        "max_substep": _SUBSTEP},
    _PC + "OscillatorMass2": {
        "m2": number("kg", "mass 2", gt=0.0, le=1e9, default=1.0),
        "k2": number("N/m", "wall spring", ge=0.0, le=1e12, default=10.0),
        "kc": number("N/m", "coupling spring", ge=0.0, le=1e12, default=100.0),
        "dc": number("N s/m", "coupling damper", ge=0.0, le=1e12, default=0.0),
        "x2_0": number("m", "initial position", default=0.0),
        "v2_0": number("m/s", "initial velocity", default=0.0),
        "max_substep": _SUBSTEP},
    _PC + "PiecewiseConstant": _SCHEDULE,
    _PC + "PiecewiseLinear": _SCHEDULE,
    "cosim.mechanics.lift_boom:ExudynLiftBoom": {
        "mass": number("kg", "boom with load", gt=0.0, le=1e6, default=2000.0),
        "length": number("m", "boom length", gt=0.0, le=100.0, default=3.0),
        "com": number("m", "centre of mass from the pivot (<= length)", gt=0.0, le=100.0,
                      default=1.5),
        "inertia": number("kg m^2", "about the centre of mass", gt=0.0, le=1e9,
                          default=1500.0),
        "base_x": number("m", "cylinder base x", default=0.6),
        "base_y": number("m", "cylinder base y", default=-0.8),
        "b_mount": number("m", "rod eye along the boom from the pivot", gt=0.0, le=100.0,
                          default=1.0),
        "offset": number("m", "cylinder length at s = 0", gt=0.0, le=100.0, default=0.8),
        "theta0": number("rad", "initial boom angle", ge=-math.pi, le=math.pi),
        "gravity": number("m/s^2", "gravity", ge=0.0, le=100.0, default=9.81),
        "max_substep": _SUBSTEP},
}

COMPONENT = {
    **table({
        "type": string("a Python component class, \"package.module:Class\""),
        "fmu": string("an FMU: our model name (HydraulicCylinder ...) or a .fmu path"),
        "rate": number("1", "steps every rate base macro steps", ge=1, integer=True,
                       default=1),
        "parameters": table({}, "parameter values (SI)", values={}),
        "port_map": table({}, "our port -> the FMU's name", values={}),
        "units": table({}, "the FMU's unit per port", values={"type": "string"}),
        "start": table({}, "start values of inputs", values={"type": "number"}),
        "slope": table({"output": string("the added output"), "of": string("the output "
                        "differentiated"), "by": string("the input it is differentiated by")},
                       "an output made by a rolled-back finite difference"),
        "isolate": boolean("run the FMU in a worker process"),
        "timeout": number("s", "longest wait for one FMU call", gt=0.0),
        "interface": string("the FMU's FMI interface where it has both (default: "
                            "co-simulation)", enum=("co-simulation", "model-exchange")),
    }, "a component: type or fmu"),
    "oneOf": [{"required": ["type"]}, {"required": ["fmu"]}],
    "allOf": [{"if": {"properties": {"type": {"const": t}}, "required": ["type"]},
               "then": {"properties": {"parameters": table(p, f"parameters of {t}")}}}
              for t, p in COMPONENT_PARAMETERS.items()]
    + [{"if": {"properties": {"fmu": {"const": m}}, "required": ["fmu"]},
        "then": {"properties": {"parameters": table(fmu_parameters(), f"parameters of {m}")}}}
       for m in MODELS],
}

SIMULATION = table({
    "start_time": number("s", "start of the run", ge=0.0, default=0.0),
    "stop_time": number("s", "end of the run", gt=0.0, le=1e9),
    "step": number("s", "macro step", gt=0.0, le=1e3, default=1e-3),
    "algorithm": string("macro-step scheme", enum=("gauss-seidel", "jacobi"),
                        default="gauss-seidel"),
    "extrapolation": {"type": "integer", "enum": [0, 1, 2], "default": 0,
                      "description": "order of the input extrapolation (0 hold, 1 linear, 2 "
                      "quadratic)"},
    "adaptive": boolean("vary the macro step by the estimated coupling error", False),
    "rtol": number("1", "relative tolerance of the adaptive step", gt=0.0, le=1.0,
                   default=1e-3),
    "atol": number("(signal unit)", "absolute tolerance", gt=0.0, default=1e-9),
    "atol_units": table({}, "absolute tolerance per unit, e.g. { N = 1.0, J = 10.0 }",
                        values={"type": "number", "exclusiveMinimum": 0.0}),
    "step_min": number("s", "smallest adaptive step", gt=0.0, default=1e-7),
    "step_max": number("s", "largest adaptive step", gt=0.0),
    "loop_tol": number("1", "fixed-point tolerance of algebraic loops", gt=0.0,
                       default=1e-10),
    "loop_max_iter": number("1", "fixed-point iterations at most", ge=1, integer=True,
                            default=50),
    "fd_velocity": number("m/s", "perturbation of a finite-difference stiffness", gt=0.0,
                          default=1e-3),
    "coupling": string("interface model of the power bonds", enum=("consistent",
                       "predicted"), default="consistent"),
    "force_laws": boolean("re-evaluate the bond forces at the mechanics' solver steps",
                          True),
}, "the master's options (cosim.master.MasterOptions) and the times")

BOND = table({
    "mechanics": string("the mechanics component"),
    "actuator": string("its actuator name (ports F_<a>, s_<a>, s_dot_<a>)"),
    "hydraulics": string("the hydraulic component"),
    "force": string("its force output", default="F"),
    "position": string("its position input", default="s"),
    "velocity": string("its velocity input", default="s_dot"),
    "stiffness": string("its stiffness output", default="k_h"),
    "mode": string("interface stiffness", enum=("auto", "output", "finite-difference",
                                                "none"), default="auto"),
    "position_offset": number("m", "added to s_<a> on its way to the hydraulics",
                              default=0.0),
    "damping": string("its damping output", default="d_h"),
}, "a cylinder power bond", required=["mechanics", "actuator", "hydraulics"])

SCHEMA = table({
    "system": table({"name": string("the system's name", default="system")}, "its name"),
    "simulation": SIMULATION,
    "components": table({}, "the components by name", values=COMPONENT),
    "bonds": {"type": "array", "items": BOND, "description": "power bonds"},
    "connections": {"type": "array", "items": {"type": "string", "pattern": r"^.+->.+$"},
                    "description": "\"src.port -> dst.port\""},
    "recorder": table({"signals": {"type": "array", "items": {"type": "string"},
                                   "description": "\"comp.port\" signals to record"},
                       "interval": number("s", "recording interval", gt=0.0)},
                      "what signals.csv holds"),
    "watchdog": WATCHDOG,
}, "a system file", required=["components"])


def _names(data: dict[str, Any], where: Where) -> list[str]:
    """Connections, bonds and recorded signals name existing components."""
    comps = set(data["components"])
    out = []
    refs = [(f"connection {c!r}", part.strip().partition(".")[0])
            for c in data.get("connections", []) for part in c.split("->")]
    refs += [(f"bond {b['mechanics']}.{b['actuator']}", b[k]) for b in data.get("bonds", [])
             for k in ("mechanics", "hydraulics")]
    refs += [(f"recorder signal {s!r}", s.partition(".")[0])
             for s in data.get("recorder", {}).get("signals", [])]
    for what, name in refs:
        if name not in comps:
            out.append(f"{where('')}: {what} names no component {name!r}"
                       f"{suggest(name, comps)}")
    return out


def _times(data: dict[str, Any], where: Where) -> list[str]:
    """At least one macro step between start and stop; a com on its boom."""
    sim = data.get("simulation", {})
    out = []
    if "stop_time" in sim:
        span = sim["stop_time"] - sim.get("start_time", 0.0)
        step = sim.get("step", 1e-3)
        if span < step:
            out.append(f"{where('simulation.stop_time')} s leaves less than one macro step "
                       f"({step:g} s) after the start; make the stop time longer or the step "
                       "shorter")
    for name, comp in data["components"].items():
        par = comp.get("parameters", {})
        if comp.get("type", "").endswith(":ExudynLiftBoom") and \
                par.get("com", 1.5) > par.get("length", 3.0):
            out.append(f"{where('components.' + name + '.parameters.com')} m lies beyond the "
                       f"boom's length {par.get('length', 3.0):g} m; use com <= length")
    return out


def _schedules(data: dict[str, Any], where: Where) -> list[str]:
    """A schedule's times increase strictly and match its values."""
    out = []
    for name, comp in data["components"].items():
        par = comp.get("parameters", {})
        if comp.get("type", "").split(":")[-1] in ("PiecewiseConstant", "PiecewiseLinear"):
            t, v = par.get("times", []), par.get("values", [])
            if len(t) != len(v) or any(b <= a for a, b in zip(t, t[1:], strict=False)):
                out.append(f"{where('')}: component {name!r}: times must increase strictly "
                           "and match values one to one")
    return out


KIND = Kind("system", "system file", SCHEMA, (_names, _times, _schedules),
            example="models/lift_boom.toml, models/oscillator.toml")
