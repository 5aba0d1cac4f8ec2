"""The boom's hydraulic actuators from a hydraulics file (``models/hydraulics.toml``).

Each ``[actuator.<name>]`` table (over ``[common]``) names its FMU (ours, or any vendor
FMU: ``fmu`` a path, ``port_map`` and ``units`` as for :class:`~cosim.fmi.fmu.FMUComponent`)
and sizes the actuator: ``D_piston``, ``D_rod`` (m; ``r_pinion`` m for the rack-and-pinion
slew), ``Q_nom`` (m^3/s) at ``dp_nom`` (Pa), ``p_S`` (Pa)... Derived here: the stroke from
the cylinder range, the piston position offset (the FMU's ``s`` is the pin-to-pin length
minus the retracted length) and initial chamber pressures that balance the holding force,
so a run starts without a jerk.

A vendor FMU: ``port_map`` entries may take their ``offset`` from one of these parameters
by name (``s = {name = "rodPosition", unit = "mm", scale = -1, offset = "stroke"}``);
``fmu_parameters = {theirName = value}`` sets the FMU's own parameters (its units, or
``"210 bar"``). Only the parameters the FMU has (under our names or mapped) are sent; what
it lacks is reported once at the start and kept in run.json (``source`` of the component):
no ``k_h`` output (then ``stiffness = "finite-difference"``, the default where the FMU can
save its state: the adapter adds ``k_h`` from a rolled-back step, which keeps the
interface stiffness and the controller's force feedback; ``"none"``: neither), no initial
pressures (then a hold phase of 1 s before the start drives its force to the holding force
through its valve: no jerk at the start), no relief setting. An FMU given as a file runs in
a worker process (:mod:`cosim.fmi.worker`; ``isolate = false`` to keep it in this one,
``timeout`` in s): a crash or a hang fails the run with a message. Ours (by model name) run
in this process unless ``isolate = true`` or ``COSIM_ISOLATE_FMUS`` says otherwise.
``tolerance`` (e.g. in ``[common]``) is the relative tolerance asked of the FMU's own
integrator (FMI's experiment tolerance; left out: the FMU's default), or of CVODE for a
Model Exchange FMU; ``interface = "model-exchange"`` picks that interface of an FMU that has
both.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.errors import ModelError

ADAPTER_KEYS = ("port_map", "units", "fmu_parameters")
WORKER_KEYS = ("isolate", "timeout")
FMU_KEYS = ("tolerance", "interface")  # its integration's tolerance; which FMI interface
STIFFNESS = ("finite-difference", "none")


@dataclass
class ActuatorSpec:
    """One actuator's FMU, its parameters, the position offset (m) of its bond and its
    no-load speed at full valve command ``K_v`` (m/s; rad/s for the slew)."""

    name: str
    fmu: str
    parameters: dict[str, float]
    position_offset: float
    K_v: float
    adapter: dict[str, dict[str, Any]] = field(default_factory=dict)
    stiffness: str = "finite-difference"
    F_hold: float = 0.0
    F_max: float = 1.0


def _table(hyd: dict[str, Any], actuator: str) -> dict[str, Any]:
    table = hyd.get("actuator", {}).get(actuator)
    if table is None:
        raise ModelError(f"hydraulics file: [actuator.{actuator}] missing (one table per "
                         "actuator: pitch, slew, main, jib, ext)")
    return {**hyd.get("common", {}), **table}


def _piston_area(spec: dict[str, Any], actuator: str) -> float:
    """Effective area of chamber A: m^2, or m^3/rad for the slew (area times pinion radius)."""
    try:
        A_A = np.pi / 4 * float(spec["D_piston"]) ** 2
        return A_A * float(spec["r_pinion"]) if actuator == "slew" else A_A
    except KeyError as exc:
        raise ModelError(f"hydraulics file: [actuator.{actuator}] needs {exc.args[0]}") from None


def chamber_areas(hyd: dict[str, Any], actuator: str) -> tuple[float, float]:
    """Areas of chamber A (piston) and B (annulus) of ``actuator``: m^2, or m^3/rad for the
    slew (its two rack cylinders are alike)."""
    spec = _table(hyd, actuator)
    A_A = _piston_area(spec, actuator)
    if actuator == "slew":
        return A_A, A_A
    return A_A, A_A - np.pi / 4 * float(spec["D_rod"]) ** 2


def no_load_speed(hyd: dict[str, Any], actuator: str) -> float:
    """Speed at full valve command (m/s; rad/s) with half the supply across the inlet edge."""
    spec = _table(hyd, actuator)
    K = float(spec["Q_nom"]) / np.sqrt(float(spec["dp_nom"]))
    return K * np.sqrt(0.5 * float(spec["p_S"])) / _piston_area(spec, actuator)


def actuator_spec(hyd: dict[str, Any], actuator: str, limits: np.ndarray,
                  F_hold: float) -> ActuatorSpec:
    """The actuator ``actuator`` with cylinder range ``limits`` (m; rad) holding ``F_hold``
    (N; N m) at the start."""
    spec = _table(hyd, actuator)
    fmu = str(spec.pop("fmu", "HydraulicCylinder"))
    adapter: dict[str, Any] = {k: dict(spec.pop(k)) for k in ADAPTER_KEYS if k in spec}
    adapter.update({k: spec.pop(k) for k in WORKER_KEYS + FMU_KEYS if k in spec})
    if "tolerance" in adapter:
        from cosim.fmi import relative_tolerance

        adapter["tolerance"] = relative_tolerance(f"hydraulics file: [actuator.{actuator}]",
                                                  adapter["tolerance"])
    stiffness = str(spec.pop("stiffness", "finite-difference"))
    if stiffness not in STIFFNESS:
        raise ModelError(f"hydraulics file: [actuator.{actuator}] stiffness = {stiffness!r}; "
                         f"use one of {', '.join(STIFFNESS)} (for an FMU without k_h)")
    p_low = float(spec.pop("p_low", 2.0e6))
    try:
        params = {k: float(v) for k, v in spec.items()}
    except (TypeError, ValueError) as exc:
        raise ModelError(f"hydraulics file: [actuator.{actuator}] values must be numbers "
                         f"({exc})") from None
    A_A, A_B = chamber_areas({"actuator": {actuator: params}}, actuator)
    if actuator == "slew":  # rack and pinion: torque = (p_A - p_B) A r
        offset = 0.0
        params["theta_range"] = float(limits[1] - limits[0])
    else:
        offset = -float(limits[0])
        params["stroke"] = float(limits[1] - limits[0])
    if F_hold >= 0:
        params["p_B0"], params["p_A0"] = p_low, (F_hold + p_low * A_B) / A_A
    else:
        params["p_A0"], params["p_B0"] = p_low, (p_low * A_A - F_hold) / A_B
    if max(params["p_A0"], params["p_B0"]) > params.get("p_S", np.inf):
        raise ModelError(f"actuator {actuator}: holding force {F_hold:.0f} needs "
                         f"{max(params['p_A0'], params['p_B0']) / 1e6:.1f} MPa, more than the "
                         "supply; enlarge D_piston in the hydraulics file")
    if "port_map" in adapter:
        adapter["port_map"] = _resolve_offsets(adapter["port_map"], params, actuator)
    return ActuatorSpec(actuator, fmu, params, offset, no_load_speed(hyd, actuator), adapter,
                        stiffness, float(F_hold), float(params.get("p_S", 2e7)) * A_A)


def _resolve_offsets(port_map: dict[str, Any], params: dict[str, float],
                     actuator: str) -> dict[str, Any]:
    """``port_map`` with each ``offset`` that names one of our parameters (e.g. "stroke")
    replaced by its value (SI)."""
    out = {}
    for ours, entry in port_map.items():
        if isinstance(entry, dict) and isinstance(entry.get("offset"), str):
            key = entry["offset"]
            if key not in params:
                raise ModelError(f"hydraulics file: [actuator.{actuator}] port_map entry "
                                 f"{ours!r}: offset {key!r} is neither a number nor one of "
                                 f"the actuator's parameters ({', '.join(sorted(params))})")
            entry = {**entry, "offset": params[key]}
        out[ours] = entry
    return out


def _ours(fmu: str) -> bool:
    """True for one of our FMUs named by model (e.g. "HydraulicCylinder"), not a file."""
    from cosim.hydraulics.build import models

    return fmu in models()


LOSSES = {  # what an actuator loses when its FMU lacks one of our variables
    "p_relief": "no relief setting (the FMU keeps its own)",
}
SETTLE_TIME = 1.0  # s, hold phase before the start of an FMU without initial pressures


def build_actuator(spec: ActuatorSpec, name: str) -> tuple[Any, dict[str, Any]]:
    """The FMU component ``name`` of ``spec`` with the parameters it has, and what it
    lacked: ``{"fmu", "dropped_parameters", "lost"}`` (also printed once to stderr)."""
    from cosim.fmi import ISOLATE_ENV, make_fmu
    from cosim.fmi.fmu import FMUComponent

    adapter = dict(spec.adapter)
    fmu_params = adapter.pop("fmu_parameters", {})
    isolate, timeout = adapter.pop("isolate", None), adapter.pop("timeout", None)
    if isolate is None and os.environ.get(ISOLATE_ENV) is None:
        isolate = not _ours(spec.fmu)  # a vendor's FMU (a file): in a worker by default
    probe = FMUComponent(name, spec.fmu, **adapter)
    has_k = any(p.name == "k_h" for p in probe.outputs)
    slope = None
    lost = []
    if not has_k:
        if spec.stiffness == "finite-difference" and probe.can_get_set_state:
            slope = {"output": "k_h", "of": "F", "by": "s_dot"}
            lost.append("no k_h output: k_h by the adapter's rolled-back finite difference "
                        "(an extra FMU step per macro step); force feedback on it")
        else:
            lost.append("no k_h output and no finite difference (stiffness = 'none' or no "
                        "state saving): no interface stiffness, controller force feedback off")
    if not any(p.name == "d_h" for p in probe.outputs):
        lost.append("no d_h output: no interface damping")
    sent = {k: v for k, v in spec.parameters.items() if k in probe.parameters}
    dropped = sorted(set(spec.parameters) - set(sent))
    lost += [why for k, why in LOSSES.items() if k in dropped]
    settle = None
    if "p_A0" in dropped:
        if {"u", "s", "s_dot"} <= {p.name for p in probe.inputs}:
            settle = {"input": "u", "output": "F", "target": spec.F_hold,
                      "scale": spec.F_max, "time": SETTLE_TIME}  # fmt: skip
            lost.append(f"no initial chamber pressures: a {SETTLE_TIME:g} s hold phase before "
                        f"the start brings F to the holding force {spec.F_hold:.6g}")
        else:
            lost.append("no initial chamber pressures (the FMU starts from its own; expect a "
                        "jerk at the start)")
    comp = make_fmu(name, spec.fmu, fmu_params, slope=slope, settle=settle, isolate=isolate,
                    timeout=timeout, **adapter)
    comp.parameters.update(sent)  # ours: SI, whatever unit the FMU declares
    info = {"fmu": spec.fmu, "dropped_parameters": dropped, "lost": lost}
    if dropped or lost:
        print(f"note: {name} ({probe.path.name}): " + "; ".join(
            lost + ([f"parameters it does not have: {', '.join(dropped)}"] if dropped else [])),
            file=sys.stderr)  # fmt: skip
    return comp, info



def add_actuators(system: Any, boom: Any, hyd: dict[str, Any], limits: np.ndarray,
                  actuators: tuple[str, ...]) -> dict[str, ActuatorSpec]:
    """Add one FMU ``cyl_<a>`` per actuator to ``system`` and bond it to the mechanics
    component ``boom`` (Gauss-Seidel, the FMU's interface stiffness); pressures start at
    the boom's holding forces."""
    hold = boom.holding_forces()
    specs = {}
    for i, a in enumerate(actuators):
        spec = actuator_spec(hyd, a, limits[i], hold[i])
        comp, info = build_actuator(spec, f"cyl_{a}")
        system.add(comp)
        system.sources[comp.name] = info
        system.bond(boom.name, a, f"cyl_{a}", position_offset=spec.position_offset)
        specs[a] = spec
    return specs
