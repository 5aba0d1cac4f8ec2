"""The boom's hydraulic actuators from a hydraulics file (``models/hydraulics.toml``).

Each ``[actuator.<name>]`` table (over ``[common]``) names its FMU (ours, or any vendor
FMU: ``fmu`` a path, ``port_map = {ours = "theirs"}`` and ``units`` as for
:class:`~cosim.fmi.fmu.FMUComponent`) and sizes the actuator: ``D_piston``,
``D_rod`` (m; ``r_pinion`` m for the rack-and-pinion slew), ``Q_nom`` (m^3/s) at ``dp_nom``
(Pa), ``p_S`` (Pa)... Derived here: the stroke from the cylinder range, the piston position
offset (the FMU's ``s`` is the pin-to-pin length minus the retracted length) and initial
chamber pressures that balance the holding force, so a run starts without a jerk.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.errors import ModelError

ADAPTER_KEYS = ("port_map", "units")


@dataclass
class ActuatorSpec:
    """One actuator's FMU, its parameters, the position offset (m) of its bond and its
    no-load speed at full valve command ``K_v`` (m/s; rad/s for the slew)."""

    name: str
    fmu: str
    parameters: dict[str, float]
    position_offset: float
    K_v: float
    adapter: dict[str, dict[str, str]] = field(default_factory=dict)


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
    adapter = {k: dict(spec.pop(k)) for k in ADAPTER_KEYS if k in spec}
    p_low = float(spec.pop("p_low", 2.0e6))
    try:
        params = {k: float(v) for k, v in spec.items()}
    except (TypeError, ValueError) as exc:
        raise ModelError(f"hydraulics file: [actuator.{actuator}] values must be numbers "
                         f"({exc})") from None
    A_A = _piston_area(params, actuator)
    if actuator == "slew":  # rack and pinion: torque = (p_A - p_B) A r
        A_B, offset = A_A, 0.0
        params["theta_range"] = float(limits[1] - limits[0])
    else:
        A_B = A_A - np.pi / 4 * params["D_rod"] ** 2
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
    return ActuatorSpec(actuator, fmu, params, offset, no_load_speed(hyd, actuator), adapter)


def add_actuators(system: Any, boom: Any, hyd: dict[str, Any], limits: np.ndarray,
                  actuators: tuple[str, ...]) -> dict[str, ActuatorSpec]:
    """Add one FMU ``cyl_<a>`` per actuator to ``system`` and bond it to the mechanics
    component ``boom`` (Gauss-Seidel, the FMU's interface stiffness); pressures start at
    the boom's holding forces."""
    from cosim.fmi.fmu import FMUComponent

    hold = boom.holding_forces()
    specs = {}
    for i, a in enumerate(actuators):
        spec = actuator_spec(hyd, a, limits[i], hold[i])
        system.add(FMUComponent(f"cyl_{a}", spec.fmu, spec.parameters, **spec.adapter))
        system.bond(boom.name, a, f"cyl_{a}", position_offset=spec.position_offset)
        specs[a] = spec
    return specs
