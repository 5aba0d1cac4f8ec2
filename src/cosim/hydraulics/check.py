"""Is a cylinder FMU, through its port map, consistent with our convention? A short standard
test (``cosim fmus check FILE.fmu --map MAP.toml``): ``F`` (N) positive pushes (extends),
``s`` (m) grows and ``s_dot`` (m/s) is positive as the rod extends, ``u`` (1) positive
extends, ``k_h`` (N/m) >= 0.

1. valve step, blocked piston: ``u = +1`` at mid-stroke, ``s_dot = 0`` for 0.3 s. The force
   must grow (pressure into chamber A) and end positive;
2. free stroke both ways with the valve closed: ``s_dot = +-v`` (and ``s`` following it)
   for 5 ms: extending must lower the force (A expands, B is compressed), retracting raise it;
3. ``k_h``, where the FMU has it, positive and within a factor of 3 of the force change in 2;
4. position inside the stroke: at rest with the valve closed the force at a quarter and at
   three quarters of the stroke must be the same (no end stop reached): else ``s`` misses the
   FMU's stroke (reversed without its offset, a wrong offset or unit);
5. position direction: 2 % of the stroke beyond each end the end stops must push the rod
   back: F rises beyond ``s = 0`` and falls beyond ``s = stroke``; reversed, ``s`` is mirrored
   (``scale = -1, offset = "stroke"``). An FMU without end stops passes with a note.

Each failed check names the port and the fix (usually ``scale = -1`` in its port map entry);
a map entry's ``offset`` may name the stroke (``offset = "stroke"``) as in a hydraulics file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ModelError


@dataclass
class Finding:
    """One check: its name, whether it passed, what was measured and the fix if not."""

    check: str
    ok: bool
    detail: str

    def __str__(self) -> str:
        return f"{'ok  ' if self.ok else 'FAIL'} {self.check}: {self.detail}"


def _run(comp: Any, u: float, s0: float, v: float, T: float, h: float = 1e-3) -> np.ndarray:
    """Outputs after ``T`` s with valve ``u``, position from ``s0`` at rate ``v``."""
    try:
        comp.setup(0.0)  # in the try: a failed set-up leaves no unpacked folder
        x = np.array([p.start for p in comp.inputs], dtype=float)
        iu, is_, iv = (comp.input_index(n) for n in ("u", "s", "s_dot"))
        y = comp.get_outputs()
        y0 = y.copy()
        for k in range(int(round(T / h))):
            x[iu], x[is_], x[iv] = u, s0 + v * k * h, v
            comp.set_inputs(x)
            comp.do_step(k * h, h)
            y = comp.get_outputs()
        return np.stack([y0, y])
    finally:
        comp.terminate()


def _at_rest(make: Any, s: float) -> float:
    """F (N) after one 1 ms step at rest at position ``s`` (m), the valve closed."""
    comp = make()
    return float(_run(comp, 0.0, s, 0.0, 1e-3)[1, comp.output_index("F")])


def _position_checks(make: Any, L: float) -> list[Finding]:
    """Checks 4 and 5 of the module docstring."""
    F_q1, F_q3 = _at_rest(make, 0.25 * L), _at_rest(make, 0.75 * L)
    inside = abs(F_q1 - F_q3) <= 0.01 * max(abs(F_q1), abs(F_q3)) + 100.0
    found = [Finding(
        "position inside the stroke (at rest, s = 1/4 and 3/4 of the stroke)", inside,
        f"F {F_q1:.4g} N and {F_q3:.4g} N" + ("" if inside else
        "; the force depends on where the rod rests: s is outside the FMU's stroke (reversed "
        'without its offset: s = { scale = -1, offset = "stroke" }; or a wrong offset or '
        "unit of s)"))]  # fmt: skip
    d = 0.02 * L
    dF_0 = _at_rest(make, -d) - _at_rest(make, d)  # beyond s = 0: must push out
    dF_L = _at_rest(make, L + d) - _at_rest(make, L - d)  # beyond the stroke: must pull in
    stops = max(abs(dF_0), abs(dF_L)) > 0.01 * max(abs(F_q1), 1e3)
    ok = not stops or (dF_0 > 0 > dF_L)
    found.append(Finding(
        "position direction (end stops, 2 % beyond each end)", ok,
        (f"F changes by {dF_0:.4g} N beyond s = 0 and {dF_L:.4g} N beyond s = {L:g} m"
         if stops else "no end stop felt: the direction of s is not checked")
        + ("" if ok else "; beyond s = 0 the stop must push out: s runs the other way "
           '(s = { scale = -1, offset = "stroke" })')))  # fmt: skip
    return found


def resolve_offsets(port_map: dict[str, Any], stroke: float) -> dict[str, Any]:
    """``port_map`` with ``offset = "stroke"`` replaced by ``stroke`` (m)."""
    out = {}
    for ours, entry in port_map.items():
        if isinstance(entry, dict) and isinstance(entry.get("offset"), str):
            if entry["offset"] != "stroke":
                raise ModelError(f"port_map entry {ours!r}: offset {entry['offset']!r} must be "
                                 'a number or "stroke"')
            entry = {**entry, "offset": stroke}
        out[ours] = entry
    return out


def check_cylinder(path: str | Path, port_map: dict[str, Any] | None = None,
                   units: dict[str, str] | None = None,
                   parameters: dict[str, Any] | None = None,
                   stroke: float | None = None) -> list[Finding]:
    """Run the standard test of the module docstring on the FMU at ``path`` through
    ``port_map``/``units``; ``stroke`` (m) the test's range (default: the FMU's ``stroke``
    parameter, else 0.5 m)."""
    from cosim.fmi.fmu import FMUComponent

    port_map = dict(port_map or {})
    if stroke is None and any(isinstance(e, dict) and isinstance(e.get("offset"), str)
                              for e in port_map.values()):  # fmt: skip
        probe = FMUComponent("cylinder", path, parameters, units=units,
                             port_map=resolve_offsets(port_map, 0.0))  # fmt: skip
        stroke = probe.parameters.get("stroke")
        if stroke is None:
            raise ModelError(f'FMU {probe.path.name}: offset = "stroke" needs the stroke: give '
                             "stroke = ... (m) in the map file or map the FMU's stroke "
                             'parameter (port_map: stroke = "theirName")')
    L = float(stroke or 0.5)
    port_map = resolve_offsets(port_map, L)

    def make() -> FMUComponent:
        return FMUComponent("cylinder", path, parameters, port_map=port_map, units=units)

    comp = make()
    need = [n for n in ("u", "s", "s_dot") if all(p.name != n for p in comp.inputs)]
    if need or all(p.name != "F" for p in comp.outputs):
        missing = need + ([] if any(p.name == "F" for p in comp.outputs) else ["F (output)"])
        raise ModelError(f"FMU {comp.path.name}: no {', '.join(missing)} through the port map; "
                         "map them: port_map = { u = \"...\", s = \"...\", s_dot = \"...\", "
                         "F = \"...\" }")  # fmt: skip
    rotary = {p.name: p.unit for p in (*comp.inputs, *comp.outputs)
              if p.name in ("s", "s_dot", "F") and ("rad" in p.unit or p.unit == "N.m")}
    if rotary:
        raise ModelError(f"FMU {comp.path.name}: a rotary actuator ("
                         + ", ".join(f"{n} in {u}" for n, u in rotary.items())
                         + "); this test is for linear cylinders (s in m, s_dot in m/s, F in "
                         "N): check a slew drive's signs in a short run instead")
    L = float(stroke or comp.parameters.get("stroke", 0.5))
    iF = comp.output_index("F")
    position = _position_checks(make, L)
    s_out = ("; s is outside the FMU's stroke (see the position check): fix s first, the "
             "force's and the valve's signs cannot be judged until then")  # fmt: skip
    found = []
    y = _run(make(), 1.0, 0.5 * L, 0.0, 0.3)
    dF = y[1, iF] - y[0, iF]
    found.append(Finding(
        "valve step (u = +1, piston blocked)", dF > 0 and y[1, iF] > 0,
        f"F from {y[0, iF]:.4g} N to {y[1, iF]:.4g} N" + ("" if dF > 0 and y[1, iF] > 0 else
        "; an extend command must push: the FMU's force is positive pulling (F: scale = -1) "
        "or its valve command is reversed (u: scale = -1)" if position[0].ok else s_out)))
        # fmt: skip
    v = 0.02
    T = 0.005  # 0.1 mm: short of cavitation in the expanding chamber
    ext = _run(make(), 0.0, 0.5 * L, v, T)
    ret = _run(make(), 0.0, 0.5 * L, -v, T)
    d_ext, d_ret = ext[1, iF] - ext[0, iF], ret[1, iF] - ret[0, iF]
    ok_fs = d_ext < 0 < d_ret
    sign_F = found[0].ok
    fix = ("the FMU's velocity runs the other way (s_dot: scale = -1; and s with it: scale = -1,"
           " offset = stroke)") if sign_F else "see the valve step: F or u is reversed"
    found.append(Finding(
        "free stroke, valve closed (s_dot = +-0.02 m/s)", ok_fs,
        f"F changes by {d_ext:.4g} N extending, {d_ret:.4g} N retracting"
        + ("" if ok_fs else f"; extending must lower the force: {fix}" if position[0].ok
           else s_out)))
    if any(p.name == "k_h" for p in comp.outputs):
        k = float(ext[0, comp.output_index("k_h")])
        k_fd = -d_ext / (v * T)
        ok_k = k > 0 and (k_fd <= 0 or 1 / 3 < k / k_fd < 3)
        found.append(Finding("stiffness k_h", ok_k, f"k_h {k:.4g} N/m, from the free stroke "
                             f"{k_fd:.4g} N/m" + ("" if ok_k else
                             "; check the unit of k_h (units = { k_h = \"N/mm\" }?) and its sign")))
    return found + position
