"""The variable tables of the project's hydraulic FMUs: ``fmus/common/variables.toml`` and
each model's ``fmus/<Model>/model.toml`` read into :class:`Model` (its variables, in value
reference order, its actuators and its input files), the single source that
:mod:`cosim.hydraulics.build` writes the model descriptions and C headers from and the
hydraulics file's schema documents. Units SI."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import CosimError, ModelError
from cosim.paths import repo_root

# the shared C sources of every model (fmus/common/)
_COMMON = ("hydcore.h", "hydcore.c", "rosenbrock.h", "rosenbrock.c", "engine.h", "engine.c")
_PKG_SOURCES = Path(__file__).resolve().parent / "fmu_sources"
# SI base-unit exponents of every unit the variable tables may use.
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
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


def models() -> list[str]:
    """Names of the models with sources (folders holding a ``model.toml``)."""
    return sorted(p.parent.name for p in source_dir().glob("*/model.toml"))


def _variable(name: str, attrs: dict, units: dict[str, str], start: object, **kw) -> Variable:
    if attrs["kind"] not in _KINDS[1:]:
        raise ModelError(f"variable {name}: kind must be one of {_KINDS[1:]}")
    unit = attrs.get("unit")
    if unit and unit.startswith("{"):
        unit = units[unit.strip("{}")]
    if unit and unit not in UNIT_EXPONENTS:
        raise ModelError(f"variable {name}: unit {unit!r} is not in "
                         "cosim.hydraulics.tables.UNIT_EXPONENTS")
    return Variable(name=name, kind=attrs["kind"], description=attrs["description"], unit=unit,
                    start=start if start is not None else attrs.get("start"),
                    min=attrs.get("min"), max=attrs.get("max"), **kw)


def _check_names(where: str, given: dict, known: dict) -> None:
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ModelError(f"{where}: unknown variables {', '.join(unknown)}")


_MODELS: dict[tuple[str, str, tuple[int, ...]], Model] = {}


def load_model(name: str) -> Model:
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
    return {v.base or v.name: v for v in load_model(name).variables if v.kind == "parameter"}
