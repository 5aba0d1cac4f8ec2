"""Build the project's hydraulic FMUs (FMI 2.0 and 3.0 co-simulation) from the C sources.

Sources live in the checkout's ``fmus/`` folder (shipped inside the package as
``cosim/hydraulics/fmu_sources`` for installed copies): ``fmus/common/`` holds the actuator
physics, the integrator and the FMI 2 / FMI 3 wrappers, and ``fmus/<Model>/`` the model's
geometry (C) and variables (``model.toml``). The variable tables are the single source of
the value references, start values and ranges: this module writes both ``modelDescription.xml``
files and the C header ``model_vars.h`` from them, then compiles with the system C compiler.

Outputs: ``fmus/<Model>.fmu`` (FMI 2.0) and ``fmus/<Model>_fmi3.fmu`` (FMI 3.0), or, when the
checkout's ``fmus/`` is absent or read-only, the same names in the user cache
(``$XDG_CACHE_HOME/cosim/fmus``, override with ``COSIM_FMU_DIR``). An FMU is rebuilt when the
hash of its inputs (stored as the zip comment) changes.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import tomllib
import uuid
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.errors import CosimError, ModelError
from cosim.paths import cache_dir, repo_root

FMI_VERSIONS = ("2.0", "3.0")
MODEL_EXCHANGE = "2.0-me"  # FMI 2.0 Model Exchange: built on request, not by build_all
MODEL_EXCHANGE_3 = "3.0-me"  # FMI 3.0 Model Exchange, likewise
_SUFFIX = {"2.0": "", "3.0": "_fmi3", MODEL_EXCHANGE: "_me", MODEL_EXCHANGE_3: "_fmi3_me"}
_PKG_SOURCES = Path(__file__).resolve().parent / "fmu_sources"
_COMMON = ("hydcore.h", "hydcore.c", "rosenbrock.h", "rosenbrock.c", "engine.h", "engine.c")
_WRAPPER = {"2.0": ("fmi2_cs.c",), "3.0": ("fmi3_cs.c",),
            MODEL_EXCHANGE: ("fmi2_cs.c", "fmi2_me.c"),
            MODEL_EXCHANGE_3: ("fmi3_cs.c", "fmi3_me.c")}  # fmt: skip
_STATES = ("p_A", "p_B", "x_spool", "v_spool")  # per actuator (engine.h), then the pump's p_P

# SI base-unit exponents of every unit the variable tables may use.
_UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m3": {"m": 3},
    "m3/s": {"m": 3, "s": -1},
    "m3/(s.Pa)": {"kg": -1, "m": 4, "s": 1},
    "W": {"kg": 1, "m": 2, "s": -3},
}
_KINDS = ("independent", "parameter", "input", "output")


@dataclass(frozen=True)
class Variable:
    """One model variable; its value reference is its position in the table."""

    name: str
    kind: str
    description: str
    unit: str | None = None
    start: float | None = None
    min: float | None = None
    max: float | None = None
    depends: tuple[str, ...] | None = None
    base: str | None = None  # name within its actuator (None: a system variable)
    actuator: int = -1  # index of its actuator


@dataclass(frozen=True)
class Actuator:
    """One valve-controlled actuator of a model: its name prefix and kind (a model folder)."""

    name: str
    kind: str
    geometry: str  # C function computing the geometry from the parameters


@dataclass(frozen=True)
class Model:
    """A model's metadata, variables, actuators and input files."""

    name: str
    description: str
    variables: tuple[Variable, ...]
    actuators: tuple[Actuator, ...]
    pump: bool
    sources: tuple[Path, ...]
    tables: tuple[Path, ...]


def source_dir() -> Path:
    """The folder holding ``common/`` and one folder per model (checkout or package data)."""
    root = repo_root()
    if root and (root / "fmus" / "common").is_dir():
        return root / "fmus"
    if (_PKG_SOURCES / "common").is_dir():
        return _PKG_SOURCES
    raise CosimError(f"FMU C sources not found (looked in the checkout's fmus/ and {_PKG_SOURCES})")


def output_dir() -> Path:
    """Where built FMUs go: ``COSIM_FMU_DIR``, the checkout's ``fmus/`` or the user cache."""
    env = os.environ.get("COSIM_FMU_DIR")
    if env:
        return Path(env)
    root = repo_root()
    if root and (root / "fmus").is_dir() and os.access(root / "fmus", os.W_OK):
        return root / "fmus"
    return cache_dir() / "fmus"


def models() -> list[str]:
    """Names of the models with sources (folders holding a ``model.toml``)."""
    return sorted(p.parent.name for p in source_dir().glob("*/model.toml"))


def _variable(name: str, attrs: dict, units: dict[str, str], start: object, **kw) -> Variable:
    if attrs["kind"] not in _KINDS[1:]:
        raise ModelError(f"variable {name}: kind must be one of {_KINDS[1:]}")
    unit = attrs.get("unit")
    if unit and unit.startswith("{"):
        unit = units[unit.strip("{}")]
    if unit and unit not in _UNITS:
        raise ModelError(f"variable {name}: unit {unit!r} is not in build._UNITS")
    return Variable(name=name, kind=attrs["kind"], description=attrs["description"], unit=unit,
                    start=start if start is not None else attrs.get("start"),
                    min=attrs.get("min"), max=attrs.get("max"), **kw)


def _check_names(where: str, given: dict, known: dict) -> None:
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ModelError(f"{where}: unknown variables {', '.join(unknown)}")


_MODELS: dict[tuple[str, str, tuple[int, ...]], Model] = {}


def _load_model(name: str) -> Model:
    """A model's table (:func:`_read_model`), read again only when one of its source
    folder's tables changed (a mission asks for it once per FMU)."""
    src = source_dir()
    stamps = tuple(p.stat().st_mtime_ns for p in sorted(src.glob("*/*.toml")))
    key = (str(src), name, stamps)
    if key not in _MODELS:
        _MODELS[key] = _read_model(name)
    return _MODELS[key]


def _read_model(name: str) -> Model:
    """Read a model's table: system (and pump) variables, then each actuator's variables."""
    src = source_dir()
    if name not in models():
        raise ModelError(f"unknown FMU model {name!r}; valid models: {', '.join(models())}")
    common = tomllib.loads((src / "common" / "variables.toml").read_text())
    spec = tomllib.loads((src / name / "model.toml").read_text())
    meta = spec["model"]
    pump = meta.get("supply", "constant") == "ls_pump"
    starts = spec.get("start", {})
    system = {**common["system"], **(common["pump"] if pump else {})}
    _check_names(f"{name}/model.toml [start]", starts, system)
    variables = [Variable("time", "independent", "simulation time", unit="s")]
    variables += [_variable(n, a, {}, starts.get(n)) for n, a in system.items()]
    actuators: list[Actuator] = []
    sources = [src / "common" / f for f in _COMMON]
    tables = [src / "common" / "variables.toml", src / name / "model.toml"]
    for k, entry in enumerate(meta["actuators"]):
        kind_file = src / entry["kind"] / "model.toml"
        kind = tomllib.loads(kind_file.read_text()).get("actuator") if kind_file.is_file() else None
        if kind is None:
            raise ModelError(f"{name}/model.toml: actuator kind {entry['kind']!r} must be a model "
                             "folder with an [actuator] table (HydraulicCylinder, HydraulicSlew)")
        actuators.append(Actuator(entry["name"], entry["kind"], kind["geometry"]))
        prefix = f"{entry['name']}." if entry["name"] else ""
        kind_starts = {**kind.get("start", {}), **entry.get("start", {})}
        table = {**common["actuator"], **kind["variables"]}
        _check_names(f"{name}/model.toml, actuator {entry['name'] or entry['kind']!r}: start",
                     kind_starts, table)
        for base, attrs in table.items():
            deps = attrs.get("depends")
            variables.append(_variable(
                prefix + base, attrs, kind["units"], kind_starts.get(base), base=base,
                actuator=k, depends=None if deps is None else tuple(prefix + d for d in deps)))
        for f in [src / entry["kind"] / f for f in kind["sources"]] + [kind_file]:
            if f not in sources + tables:
                (sources if f.suffix == ".c" else tables).append(f)
    return Model(meta["name"], meta["description"], tuple(variables), tuple(actuators), pump,
                 tuple(sources), tuple(tables))


def parameters(name: str) -> dict[str, Variable]:
    """The parameters of model ``name`` (e.g. "HydraulicCylinder") by their name within an
    actuator (system parameters by their own), from its variable tables."""
    return {v.base or v.name: v for v in _load_model(name).variables if v.kind == "parameter"}


def _inputs_hash(model: Model, fmi_version: str) -> str:
    """Hash of everything an FMU is made from: sources, tables, this generator, FMI version."""
    h = hashlib.sha256(fmi_version.encode())
    files = [*model.sources, *model.tables,
             *(source_dir() / "common" / w for w in _WRAPPER[fmi_version]), Path(__file__)]
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _token(model: Model) -> str:
    """Instantiation token / GUID: derived from the variable table, the same for FMI 2 and 3."""
    digest = hashlib.sha256(repr(model.variables).encode() + model.name.encode()).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16])) + "}"


def _num(x: float) -> str:
    return repr(float(x))


# ---- generated C tables -------------------------------------------------------------------


_GENERATED = "/* Generated by cosim.hydraulics.build from the TOML tables. Do not edit. */"


def _c_tables(model: Model) -> tuple[str, str]:
    """``model_vars.h`` and ``model_vars.c``: value references, start values, ranges, kinds,
    and per actuator the value reference of each of its variables (-1: not in this kind)."""
    vs = model.variables
    n_act = len(model.actuators)
    system = [(i, v) for i, v in enumerate(vs) if v.base is None]
    bases = list(dict.fromkeys(v.base for v in vs if v.base is not None))
    act_vr = [[-1] * len(bases) for _ in range(n_act)]
    for i, v in enumerate(vs):
        if v.base is not None:
            act_vr[v.actuator][bases.index(v.base)] = i
    geometries = list(dict.fromkeys(a.geometry for a in model.actuators))

    def lines(items: list[str], sep: str = ",\n    ") -> str:
        return sep.join(items)

    header = f"""{_GENERATED}
#ifndef MODEL_VARS_H
#define MODEL_VARS_H

#include <stddef.h>

#include "hydcore.h"

#define MODEL_IDENTIFIER "{model.name}"
#define MODEL_TOKEN "{_token(model)}"
#define N_ACT {n_act}
#define HAS_PUMP {int(model.pump)}

enum {{ KIND_INDEPENDENT, KIND_PARAMETER, KIND_INPUT, KIND_OUTPUT }};
/* value references of the system variables */
enum {{
    {lines([f"VR_{v.name} = {i}" for i, v in system])},
    N_VARS = {len(vs)}
}};
/* variables of an actuator: ACT_VR[actuator][A_name] is the value reference */
enum {{
    {lines([f"A_{b}" for b in bases])},
    N_AVARS
}};

typedef int (*GeometryFn)(const double *v, const int *vr, HydParams *p, char *msg, size_t nmsg);
{lines([f"int {g}(const double *v, const int *vr, HydParams *p, char *msg, size_t nmsg);"
        for g in geometries], chr(10))}

extern const double VAR_START[N_VARS], VAR_MIN[N_VARS], VAR_MAX[N_VARS];
extern const int VAR_KIND[N_VARS];
extern const char *const VAR_NAME[N_VARS];
extern const char *const VAR_UNIT[N_VARS];
extern const int ACT_VR[N_ACT][N_AVARS];
extern const GeometryFn ACT_GEOMETRY[N_ACT];

#endif
"""

    def row(values: list[str]) -> str:
        return "{\n    " + lines(values) + "\n}"

    body = f"""{_GENERATED}
#include "model_vars.h"

const double VAR_START[N_VARS] = {row([_num(v.start or 0.0) for v in vs])};
const double VAR_MIN[N_VARS] = {row([_num(-1e300 if v.min is None else v.min) for v in vs])};
const double VAR_MAX[N_VARS] = {row([_num(1e300 if v.max is None else v.max) for v in vs])};
const int VAR_KIND[N_VARS] = {row(["KIND_" + v.kind.upper() for v in vs])};
const char *const VAR_NAME[N_VARS] = {row([f'"{v.name}"' for v in vs])};
const char *const VAR_UNIT[N_VARS] = {row([f'"{v.unit or "1"}"' for v in vs])};
const int ACT_VR[N_ACT][N_AVARS] = {row([row([str(x) for x in r]) for r in act_vr])};
const GeometryFn ACT_GEOMETRY[N_ACT] = {row([a.geometry for a in model.actuators])};
"""
    return header, body


# ---- modelDescription.xml -------------------------------------------------------------------

def _attrs(v: Variable) -> tuple[dict[str, str], dict[str, str]]:
    """Causality/variability/initial attributes and value attributes (start, unit, min, max),
    the same for FMI 2 and FMI 3."""
    a = {"causality": v.kind, "variability": "fixed" if v.kind == "parameter" else "continuous"}
    if v.kind in ("parameter", "output"):
        a["initial"] = "exact" if v.kind == "parameter" else "calculated"
    values: dict[str, str] = {}
    if v.kind in ("parameter", "input"):
        values["start"] = _num(v.start or 0.0)
    if v.unit:
        values["unit"] = v.unit
    if v.min is not None:
        values["min"] = _num(v.min)
    if v.max is not None:
        values["max"] = _num(v.max)
    return a, values


def _unit_definitions(root: ET.Element, model: Model) -> None:
    used = sorted({v.unit for v in model.variables if v.unit})
    defs = ET.SubElement(root, "UnitDefinitions")
    for u in used:
        ET.SubElement(ET.SubElement(defs, "Unit", name=u), "BaseUnit",
                      {k: str(e) for k, e in _UNITS[u].items()})


def _log_categories(root: ET.Element) -> None:
    cats = ET.SubElement(root, "LogCategories")
    for c in ("logStatusWarning", "logStatusDiscard", "logStatusError"):
        ET.SubElement(cats, "Category", name=c, description=f"messages of status {c[9:]}")


def _states(model: Model) -> list[str]:
    """Names of the continuous states of a Model Exchange FMU, in the engine's order."""
    names = [f"{a.name + '.' if a.name else ''}state.{x}" for a in model.actuators
             for x in _STATES]  # fmt: skip
    return names + (["state.p_P"] if model.pump else [])


def _model_description(model: Model, fmi_version: str, sources: list[str]) -> bytes:
    fmi3, me = fmi_version.startswith("3"), fmi_version.endswith("-me")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": fmi_version[:3], "modelName": model.name,
        "description": model.description,
        ("instantiationToken" if fmi3 else "guid"): _token(model),
        "generationTool": "cosim.hydraulics.build", "variableNamingConvention": "flat",
        **({} if fmi3 else {"numberOfEventIndicators": "0"}),
    })
    cs_only = {} if me else {"canHandleVariableCommunicationStepSize": "true"}
    cs = ET.SubElement(root, "ModelExchange" if me else "CoSimulation", {
        "modelIdentifier": model.name, **cs_only,
        ("canGetAndSetFMUState" if fmi3 else "canGetAndSetFMUstate"): "true",
        ("canSerializeFMUState" if fmi3 else "canSerializeFMUstate"): "true",
        ("providesDirectionalDerivatives" if fmi3 else "providesDirectionalDerivative"): "true",
        **(({"needsCompletedIntegratorStep": "false"} if fmi3 else
            {"completedIntegratorStepNotNeeded": "true"}) if me else
           {"maxOutputDerivativeOrder": "1"}),
        **({} if fmi3 else {"canNotUseMemoryManagementFunctions": "true"}),
        **({} if fmi3 or me else {"canInterpolateInputs": "true"}),
    })
    if not fmi3:
        files = ET.SubElement(cs, "SourceFiles")
        for s in sources:
            if s.endswith(".c"):
                ET.SubElement(files, "File", name=s)
    _unit_definitions(root, model)
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="2.0", tolerance="1e-06",
                  stepSize="0.001")
    mv = ET.SubElement(root, "ModelVariables")
    vr = {v.name: i for i, v in enumerate(model.variables)}
    for i, v in enumerate(model.variables):
        a, values = _attrs(v)
        if fmi3:
            ET.SubElement(mv, "Float64", {"name": v.name, "valueReference": str(i),
                                          "description": v.description, **a, **values})
        else:
            sv = ET.SubElement(mv, "ScalarVariable", {"name": v.name, "valueReference": str(i),
                                                      "description": v.description, **a})
            ET.SubElement(sv, "Real", values)
    states = _states(model) if me else []
    n = len(model.variables)
    for i, x in enumerate(states + [f"der({x})" for x in states]):  # states, derivatives
        vr[x] = n + i
        a = {"name": x, "valueReference": str(n + i), "causality": "local",
             "variability": "continuous"}  # fmt: skip
        # the derivative names its state: FMI 3 by value reference, FMI 2 by 1-based index
        der = {"derivative": str(n + i - len(states) + (0 if fmi3 else 1))} if (
            i >= len(states)) else {}  # fmt: skip
        if fmi3:
            ET.SubElement(mv, "Float64", {**a, **der})
        else:
            ET.SubElement(ET.SubElement(mv, "ScalarVariable", a), "Real", der)
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in model.variables if v.kind == "output"]
    # FMI 2 refers to variables by their 1-based index, FMI 3 by value reference.
    ref = (lambda name: str(vr[name])) if fmi3 else (lambda name: str(vr[name] + 1))
    key = "valueReference" if fmi3 else "index"
    parents = (ms, ms) if fmi3 else (ET.SubElement(ms, "Outputs"), None)
    for v in outputs:
        attrs = {key: ref(v.name)}
        if v.depends is not None:
            attrs["dependencies"] = " ".join(ref(d) for d in (*v.depends, *states))
        ET.SubElement(parents[0], "Output" if fmi3 else "Unknown", attrs)
    if me:
        ders = ms if fmi3 else ET.SubElement(ms, "Derivatives")
        for x in states:
            ET.SubElement(ders, "ContinuousStateDerivative" if fmi3 else "Unknown",
                          {key: ref(f"der({x})")})  # fmt: skip
    init_parent = ms if fmi3 else ET.SubElement(ms, "InitialUnknowns")
    for name in [v.name for v in outputs] + states + [f"der({x})" for x in states]:
        ET.SubElement(init_parent, "InitialUnknown" if fmi3 else "Unknown", {key: ref(name)})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _build_description(model: Model, sources: list[str]) -> bytes:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    cfg = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.name)
    fs = ET.SubElement(cfg, "SourceFileSet", language="C99")
    for s in sources:
        if s.endswith(".c"):
            ET.SubElement(fs, "SourceFile", name=s)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


# ---- compile and package -----------------------------------------------------------------


def c_compiler() -> list[str]:
    """The C compiler command: ``$CC``, else cc, gcc or clang on the PATH."""
    cc = os.environ.get("CC")
    if cc:
        return shlex.split(cc)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    raise CosimError("no C compiler found to build the hydraulic FMUs: install gcc or clang, "
                     "or set the CC environment variable")


def _fmi_headers() -> Path:
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise CosimError(f"FMI headers not found in {d} (reinstall fmpy)")
    return d


def fmu_file(model: str, fmi_version: str = "2.0") -> Path:
    """Path of the built FMU (without building): ``<Model>.fmu``, ``<Model>_fmi3.fmu`` or
    (Model Exchange, ``fmi_version`` "2.0-me" / "3.0-me") ``<Model>_me.fmu`` /
    ``<Model>_fmi3_me.fmu``."""
    if fmi_version not in _SUFFIX:
        raise ModelError(f"fmi_version {fmi_version!r} must be one of {tuple(_SUFFIX)}")
    return output_dir() / f"{model}{_SUFFIX[fmi_version]}.fmu"


def _up_to_date(path: Path, digest: str) -> bool:
    try:
        with zipfile.ZipFile(path) as zf:
            return zf.comment.decode() == digest
    except (OSError, zipfile.BadZipFile):
        return False


@contextlib.contextmanager
def _lock(folder: Path) -> Iterator[None]:
    """Serialise builds of concurrent processes (pytest-xdist, parallel studies)."""
    (folder / "build").mkdir(parents=True, exist_ok=True)
    with open(folder / "build" / ".lock", "w") as fh:
        if sys.platform != "win32":
            import fcntl

            fcntl.flock(fh, fcntl.LOCK_EX)
        yield


def _build(model: Model, fmi_version: str, target: Path, digest: str) -> None:
    import fmpy

    fmi3 = fmi_version.startswith("3")
    with tempfile.TemporaryDirectory(prefix="cosim-fmu-") as tmp:
        sources_dir = Path(tmp) / "sources"
        sources_dir.mkdir()
        for f in [*model.sources, *(source_dir() / "common" / w for w in _WRAPPER[fmi_version])]:
            shutil.copy2(f, sources_dir / f.name)
        header, body = _c_tables(model)
        (sources_dir / "model_vars.h").write_text(header)
        (sources_dir / "model_vars.c").write_text(body)
        names = sorted(p.name for p in sources_dir.iterdir())
        platform = fmpy.platform_tuple if fmi3 else fmpy.platform
        lib = f"binaries/{platform}/{model.name}{fmpy.sharedLibraryExtension}"
        (Path(tmp) / lib).parent.mkdir(parents=True)
        cmd = [*c_compiler(), "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra",
               "-fvisibility=hidden", f"-I{sources_dir}", f"-I{_fmi_headers()}",
               *(["-DCOSIM_MODEL_EXCHANGE"] if fmi_version.endswith("-me") else []),
               *[str(sources_dir / n) for n in names if n.endswith(".c")],
               "-o", str(Path(tmp) / lib), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0 or res.stderr.strip():
            raise CosimError(f"compiling {model.name} (FMI {fmi_version}) failed:\n"
                             f"{' '.join(cmd)}\n{res.stderr}")
        part = target.with_name(f".{os.getpid()}.{target.name}")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", _model_description(model, fmi_version, names))
            zf.write(Path(tmp) / lib, lib)
            for n in names:
                zf.write(sources_dir / n, f"sources/{n}")
            if fmi3:
                zf.writestr("sources/buildDescription.xml", _build_description(model, names))
            zf.comment = digest.encode()
        os.replace(part, target)


def fmu_path(model: str, fmi_version: str = "2.0", force: bool = False) -> Path:
    """The FMU of ``model`` for ``fmi_version`` ("2.0" or "3.0"), built first if missing or
    older than its sources."""
    spec = _load_model(model)
    target = fmu_file(model, fmi_version)
    digest = _inputs_hash(spec, fmi_version)
    if force or not _up_to_date(target, digest):
        with _lock(target.parent):
            if force or not _up_to_date(target, digest):
                _build(spec, fmi_version, target, digest)
    return target


def build_all(force: bool = False) -> list[Path]:
    """Build (or confirm up to date) every model for FMI 2.0 and 3.0; returns the FMU paths."""
    return [fmu_path(m, v, force=force) for m in models() for v in FMI_VERSIONS]
