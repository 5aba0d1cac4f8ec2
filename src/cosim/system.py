"""A co-simulation system: components, parameters, connections and power bonds.

Built from Python::

    sys = System("lift")
    sys.add(LiftBoom("boom"))
    sys.add(FMUComponent("cyl", fmu_path("HydraulicCylinder")))
    sys.bond("boom", "lift", "cyl")           # F -> F_lift, s_lift -> s, s_dot_lift -> s_dot
    sys.connect("valve.u -> cyl.u")

or from a TOML system file (see ``models/lift_boom.toml``) with :func:`load_system`::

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

Every connection is checked when it is made: unknown component or port, wrong causality,
a unit mismatch (scaled where both units are known), an input connected twice.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cosim.errors import ModelError
from cosim.master.component import Component, Port
from cosim.master.units import conversion_factor

StiffnessMode = Literal["auto", "output", "finite-difference", "none"]


@dataclass(frozen=True)
class Connection:
    """``src.src_port -> dst.dst_port``; the destination gets ``scale * source + offset``
    (``offset`` in the destination's unit, e.g. a pin-to-pin length to a piston position)."""

    src: str
    src_port: str
    dst: str
    dst_port: str
    scale: float = 1.0
    offset: float = 0.0

    def __str__(self) -> str:
        return f"{self.src}.{self.src_port} -> {self.dst}.{self.dst_port}"


@dataclass(frozen=True)
class PowerBond:
    """A cylinder power bond between a mechanics component and a hydraulic component.

    The hydraulics' ``force`` output (N) drives the mechanics' ``F_<actuator>`` input; the
    mechanics' ``s_<actuator>`` (m) and ``s_dot_<actuator>`` (m/s) drive the hydraulics'
    ``position`` and ``velocity`` inputs. The interface stiffness for the mechanics'
    ``k_<actuator>`` input (N/m) comes from the hydraulics' ``stiffness`` output
    (``mode`` "output"), from a finite difference the master makes with rollback
    ("finite-difference"), or is not used ("none"); "auto" picks the first possible.
    With an interface stiffness, the hydraulics' ``damping`` output (N s/m, -dF/ds_dot),
    where it has one, drives the mechanics' ``d_<actuator>`` input (where it has one), so
    velocity-dependent forces (friction slope, cushions) are implicit in the mechanics too;
    ``damped`` says whether that connection was made.
    """

    mechanics: str
    actuator: str
    hydraulics: str
    force: str = "F"
    position: str = "s"
    velocity: str = "s_dot"
    stiffness: str = "k_h"
    mode: StiffnessMode = "auto"
    damping: str = "d_h"
    damped: bool = False

    @property
    def name(self) -> str:
        """``mechanics.actuator``, the bond's name in diagnostics."""
        return f"{self.mechanics}.{self.actuator}"


@dataclass
class System:
    """Components (by name), connections, power bonds, per-component step rates and where
    each component came from (``sources``: its ``type``/``fmu`` entry, for run.json)."""

    name: str = "system"
    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    bonds: list[PowerBond] = field(default_factory=list)
    rates: dict[str, int] = field(default_factory=dict)
    sources: dict[str, dict[str, Any]] = field(default_factory=dict)

    # building ---------------------------------------------------------------
    def add(self, comp: Component, rate: int = 1) -> Component:
        """Add a component; it steps every ``rate`` base macro steps (multi-rate)."""
        if not comp.name or "." in comp.name:
            raise ModelError(f"component name {comp.name!r} must be non-empty without '.'")
        if comp.name in self.components:
            raise ModelError(f"component {comp.name!r} is defined twice; use unique names")
        if int(rate) != rate or rate < 1:
            raise ModelError(f"component {comp.name!r}: rate must be an integer >= 1, got {rate}")
        self.components[comp.name] = comp
        self.rates[comp.name] = int(rate)
        return comp

    def component(self, name: str) -> Component:
        """The component called ``name``."""
        try:
            return self.components[name]
        except KeyError:
            known = ", ".join(self.components) or "none"
            raise ModelError(f"unknown component {name!r} (components: {known})") from None

    def port(self, ref: str, causality: str) -> tuple[Component, Port]:
        """Resolve ``"comp.port"`` to a component and its port of the given causality."""
        ref = ref.strip()
        comp_name, sep, port_name = ref.partition(".")
        if not sep or not port_name:
            raise ModelError(f"signal {ref!r} must be written 'component.port'")
        comp = self.component(comp_name)
        ports = comp.inputs if causality == "input" else comp.outputs
        for p in ports:
            if p.name == port_name:
                return comp, p
        other = comp.outputs if causality == "input" else comp.inputs
        if any(p.name == port_name for p in other):
            wrong = "an output" if causality == "input" else "an input"
            raise ModelError(
                f"{ref} is {wrong} but is used as {causality}; connections run "
                "'output -> input'"
            )
        known = ", ".join(p.name for p in ports) or "none"
        raise ModelError(f"component {comp_name!r} has no {causality} {port_name!r} "
                         f"(its {causality}s: {known})")  # fmt: skip

    def connect(self, spec: str, offset: float = 0.0) -> Connection:
        """Add a connection written ``"src.port -> dst.port"``; checked at once. The input
        receives the (unit-converted) output plus ``offset`` (destination unit)."""
        src_ref, arrow, dst_ref = spec.partition("->")
        if not arrow:
            raise ModelError(f"connection {spec!r} must be written 'src.port -> dst.port'")
        src, sp = self.port(src_ref, "output")
        dst, dp = self.port(dst_ref, "input")
        conn = Connection(src.name, sp.name, dst.name, dp.name, 1.0)
        scale = conversion_factor(sp.unit, dp.unit, f"connection {conn}")
        for c in self.connections:
            if c.dst == dst.name and c.dst_port == dp.name:
                raise ModelError(f"input {dst.name}.{dp.name} is connected twice ({c} and "
                                 f"{conn}); an input takes one source")  # fmt: skip
        conn = Connection(src.name, sp.name, dst.name, dp.name, scale, float(offset))
        self.connections.append(conn)
        return conn

    def bond(
        self,
        mechanics: str,
        actuator: str,
        hydraulics: str,
        *,
        force: str = "F",
        position: str = "s",
        velocity: str = "s_dot",
        stiffness: str = "k_h",
        mode: StiffnessMode = "auto",
        position_offset: float = 0.0,
        damping: str = "d_h",
    ) -> PowerBond:
        """Connect a cylinder power bond (see :class:`PowerBond`) and record it.
        ``position_offset`` (m) is added to the mechanics' ``s_<actuator>`` on its way to
        the hydraulics (pin-to-pin length -> piston position: minus the retracted length)."""
        b = PowerBond(mechanics, actuator, hydraulics, force, position, velocity, stiffness, mode)
        mech, hyd = self.component(mechanics), self.component(hydraulics)
        self.connect(f"{hydraulics}.{force} -> {mechanics}.F_{actuator}")
        self.connect(f"{mechanics}.s_{actuator} -> {hydraulics}.{position}", position_offset)
        self.connect(f"{mechanics}.s_dot_{actuator} -> {hydraulics}.{velocity}")
        has_k_in = any(p.name == f"k_{actuator}" for p in mech.inputs)
        has_k_out = any(p.name == stiffness for p in hyd.outputs)
        if mode == "auto":
            mode = "none" if not has_k_in else "output" if has_k_out else (
                "finite-difference" if hyd.can_get_set_state else "none")  # fmt: skip
        if mode != "none" and not has_k_in:
            raise ModelError(f"bond {b.name}: {mechanics} has no input k_{actuator} for the "
                             "interface stiffness; use mode 'none'")  # fmt: skip
        if mode == "output":
            self.connect(f"{hydraulics}.{stiffness} -> {mechanics}.k_{actuator}")
        elif mode == "finite-difference" and not hyd.can_get_set_state:
            raise ModelError(f"bond {b.name}: finite-difference stiffness needs rollback but "
                             f"{hydraulics} cannot save its state; use mode 'none'")  # fmt: skip
        elif mode not in ("finite-difference", "none"):
            raise ModelError(f"bond {b.name}: unknown stiffness mode {mode!r} "
                             "(auto, output, finite-difference, none)")  # fmt: skip
        damped = (mode != "none" and any(p.name == f"d_{actuator}" for p in mech.inputs)
                  and any(p.name == damping for p in hyd.outputs))  # fmt: skip
        if damped:
            self.connect(f"{hydraulics}.{damping} -> {mechanics}.d_{actuator}")
        b = PowerBond(mechanics, actuator, hydraulics, force, position, velocity, stiffness, mode,
                      damping, damped)  # fmt: skip
        self.bonds.append(b)
        return b

    def set_parameter(self, ref: str, value: float) -> None:
        """Set parameter ``"comp.name"`` before the run."""
        comp_name, _, par = ref.partition(".")
        comp = self.component(comp_name)
        if par not in comp.parameters:
            known = ", ".join(comp.parameters) or "none"
            raise ModelError(f"component {comp_name!r} has no parameter {par!r} "
                             f"(its parameters: {known})")  # fmt: skip
        comp.parameters[par] = float(value)

    # checks -----------------------------------------------------------------
    def unconnected_inputs(self) -> list[str]:
        """Inputs no connection drives (they keep their start value), as ``comp.port``."""
        driven = {(c.dst, c.dst_port) for c in self.connections}
        fd = {(b.mechanics, f"k_{b.actuator}") for b in self.bonds if b.mode == "finite-difference"}
        return [f"{n}.{p.name}" for n, comp in self.components.items() for p in comp.inputs
                if (n, p.name) not in driven | fd]  # fmt: skip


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
