"""The hydraulics file (``models/hydraulics.toml``): ``[common]`` values, the ``[supply]``
and one ``[actuator.<name>]`` table per boom actuator. Their parameters are those of our
FMUs (HydraulicCylinder, HydraulicSlew), with the units and ranges of the FMUs' variable
tables (``fmus/*/model.toml``, ``fmus/common/variables.toml``), so a name the FMUs do not
know is refused and a value outside the range the FMU checks at its start is found before
the run."""

from __future__ import annotations

from collections.abc import Collection
from functools import cache
from pathlib import Path
from typing import Any

from cosim.schema.core import Kind, Schema, Where, boolean, number, string, suggest, table

ACTUATORS = ("pitch", "slew", "main", "jib", "ext")
#: FMU models whose parameters an actuator table may set
MODELS = ("HydraulicCylinder", "HydraulicSlew")
#: computed from the machine file for every actuator (a value here is replaced)
DERIVED = ("stroke", "theta_range", "p_A0", "p_B0")


@cache
def fmu_parameters() -> dict[str, Schema]:
    """Our FMUs' parameters as numbers with their unit and range (units joined where the
    cylinder and the slew differ: N / N.m)."""
    from cosim.hydraulics.tables import parameters

    out: dict[str, Schema] = {}
    for model in MODELS:
        for name, v in parameters(model).items():
            unit = v.unit or "1"
            if name in out:
                if unit not in out[name]["unit"].split(" / "):
                    out[name]["unit"] += f" / {unit}"
                continue
            out[name] = number(unit, v.description + (" (computed from the machine file)"
                                                      if name in DERIVED else ""),
                               ge=v.min, le=v.max, default=v.start)
    return out


@cache
def our_names() -> tuple[str, ...]:
    """Our FMUs' ports (inputs and outputs) and parameters by their name within an actuator:
    what a vendor FMU's ``port_map`` and ``units`` may name."""
    from cosim.hydraulics.tables import load_model

    ports = {v.base or v.name for m in MODELS for v in load_model(m).variables
             if v.kind in ("input", "output")}
    return tuple(sorted(ports | set(fmu_parameters())))


def port_map_keys() -> dict[str, Schema]:
    """A vendor FMU's ``port_map`` and ``units``, keyed by our ports and parameters
    (:func:`our_names`): in an actuator table and in the port map file of ``cosim fmus
    check`` (:mod:`cosim.schema.portmap`)."""
    return {
        "port_map": table({}, "our port or parameter -> the vendor FMU's name, or { name, "
                          "unit, scale, offset }", values={}, names=our_names()),
        "units": table({}, "the vendor FMU's unit per port, e.g. { p_A = \"bar\" }",
                       values={"type": "string"}, names=our_names()),
    }


def _actuator_keys() -> dict[str, Schema]:
    """Keys of ``[common]`` and ``[actuator.<name>]``: FMU parameters and adapter options."""
    return {
        "fmu": string("our model name (HydraulicCylinder, HydraulicSlew) or a vendor .fmu "
                      "path", default="HydraulicCylinder"),
        **port_map_keys(),
        "fmu_parameters": table({}, "the vendor FMU's own parameters (its names and units, "
                                "or \"210 bar\")", values={}),
        "isolate": boolean("run the FMU in a worker process (default: a vendor file yes, "
                           "ours no)"),
        "timeout": number("s", "longest wait for one FMU call (worker process)", gt=0.0),
        "tolerance": number("1", "relative tolerance asked of the FMU's integrator", gt=0.0,
                            lt=1.0),
        "interface": string("the FMU's FMI interface where it has both (default: "
                            "co-simulation)", enum=("co-simulation", "model-exchange")),
        "stiffness": string("interface stiffness for an FMU without k_h",
                            enum=("finite-difference", "none"), default="finite-difference"),
        "p_low": number("Pa", "initial pressure of the low-pressure side", ge=0.0, le=1e8,
                        default=2.0e6),
        **fmu_parameters(),
    }


SUPPLY = table({
    "kind": string("constant: ideal source at p_S per valve; ls_pump: one load-sensing pump",
                   enum=("constant", "ls_pump"), default="constant"),
    "displacement": number("m^3/rev", "pump displacement", gt=0.0, le=1e-2),
    "speed": number("rev/s", "pump shaft speed", gt=0.0, le=500.0),
    "dp_margin": number("Pa", "load-sensing margin", gt=0.0, le=1e7),
    "p_cutoff": number("Pa", "pressure cut-off", gt=0.0, le=1e8),
    "V_pump": number("m^3", "pump line volume", gt=0.0, le=1.0),
    "beta_pump": number("Pa", "bulk modulus of the pump line", gt=0.0, le=1e11),
    "dp_reg": number("Pa", "proportional band of the flow regulator", gt=0.0, le=1e7),
    "compensator": string("post: flow-sharing sections (LUDV); pre: each inlet edge held at "
                          "dp_comp; none: uncompensated", enum=("post", "pre", "none"),
                          default="post"),
    "dp_comp": number("Pa", "inlet-edge drop the compensators hold (compensator = \"pre\")",
                      gt=0.0, le=1e7),
    "p_LS_relief": number("Pa", "LS relief: the highest load signal", gt=0.0, le=1e8),
    "tau_pump": number("s", "time constant of the pump's displacement", gt=0.0, le=10.0),
    "tau_LS": number("s", "LS line bleed time constant", gt=0.0, le=100.0),
    "p_relief_P": number("Pa", "pump line relief valve (over the cut-off)", gt=0.0, le=1e8),
    "eta_hm": number("1", "pump hydro-mechanical efficiency (shaft power p_P Q_P / eta_hm)",
                     gt=0.0, le=1.0),
    "eta_vol": number("1", "pump volumetric efficiency at full flow and the cut-off (its "
                      "internal leakage)", gt=0.0, le=1.0),
}, "the hydraulic supply (cosim.hydraulics.supply)")


@cache
def schema() -> Schema:
    """The hydraulics file's schema (built from the FMUs' variable tables)."""
    keys = _actuator_keys()
    return table({
        "common": table(keys, "values for every actuator (an actuator's table overrides "
                        "them)"),
        "supply": SUPPLY,
        "actuator": table({}, "one table per boom actuator (pitch, slew, main, jib, ext)",
                          names=ACTUATORS, values=table(keys, "an actuator's FMU and sizes"),
                          required=ACTUATORS),
    }, "a hydraulics file", required=["actuator"])


def _merged(data: dict[str, Any], name: str) -> dict[str, Any]:
    return {**data.get("common", {}), **data["actuator"][name]}


def _sizes(data: dict[str, Any], where: Where) -> list[str]:
    """Each actuator sized: bore, rod (thinner than the bore), pinion, valve and supply
    given; the tank pressure below the supply."""
    out = []
    for a in ACTUATORS:
        spec = _merged(data, a)
        need = ["D_piston", "Q_nom", "dp_nom", "p_S"] + (["r_pinion"] if a == "slew" else
                                                         ["D_rod"])
        missing = [k for k in need if k not in spec]
        if missing:
            units = ", ".join(f"{k} ({fmu_parameters()[k]['unit']})" for k in missing)
            out.append(f"{where('')}: [actuator.{a}] lacks {units}; add it there or in "
                       "[common]")
            continue
        if a != "slew" and not spec["D_rod"] < spec["D_piston"]:
            out.append(f"{where('actuator.' + a + '.D_rod')} m is not smaller than the bore "
                       f"D_piston = {spec['D_piston']:g} m; make the rod thinner or the bore "
                       "larger")
        if "p_T" in spec and not spec["p_T"] < spec["p_S"]:
            out.append(f"{where('')}: [actuator.{a}] tank pressure p_T = {spec['p_T']:g} Pa is "
                       f"not below the supply p_S = {spec['p_S']:g} Pa; lower p_T or raise p_S")
    return out


def _pump(data: dict[str, Any], where: Where) -> list[str]:
    """A load-sensing pump has its displacement, speed, margin and cut-off."""
    sup = data.get("supply", {})
    if sup.get("kind") != "ls_pump":
        return []
    missing = [k for k in ("displacement", "speed", "dp_margin", "p_cutoff") if k not in sup]
    return [f"{where('')}: [supply] kind = \"ls_pump\" lacks {', '.join(missing)}; add them"
            ] if missing else []


def fmu_problem(fmu: str, base: Path) -> str | None:
    """What is wrong with an FMU a file in the folder ``base`` names (None: it is there):
    a ``.fmu`` file (or any name with a folder) is looked for in ``base``, then in the
    working folder; any other name must be one of our models."""
    from cosim.hydraulics.tables import models

    f = Path(fmu)
    if f.suffix.lower() == ".fmu" or len(f.parts) > 1:
        here = f if f.is_absolute() else base / f
        if here.is_file() or f.is_file():
            return None
        return (f"no such file ({here.resolve()}); a relative path is read from the folder "
                "of the file naming it, fix the path")
    ours = models()
    return None if fmu in ours else (f"no such model of ours{suggest(fmu, ours)} (a vendor "
                                     "FMU is named by its .fmu file)")


def missing_fmus(data: dict[str, Any], path: Path, given: Collection[str] = (),
                 option: str = "--set") -> list[str]:
    """The FMUs a hydraulics file ``path`` (its tables ``data``) names that are not there
    (:func:`fmu_problem`), one line each. A key of ``given`` (e.g. "actuator.main.fmu", set
    by ``option``) is named as ``option hydraulics.<key>=...`` instead of by the file."""
    out = []
    tables = {"common": data.get("common", {}),
              **{f"actuator.{k}": v for k, v in data["actuator"].items()}}
    for name, spec in tables.items():
        fmu = spec.get("fmu")
        why = None if fmu is None else fmu_problem(fmu, path.parent)
        if why:
            where = (f"{option} hydraulics.{name}.fmu={fmu}" if f"{name}.fmu" in given else
                     f"{path}: [{name}] fmu = {fmu!r}")
            out.append(f"{where}: {why}")
    return out


KIND = Kind("hydraulics", "hydraulics file", schema(), (_sizes, _pump),
            example="models/hydraulics.toml")
