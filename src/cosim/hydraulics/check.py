"""Is a cylinder FMU, through its port map, consistent with our convention? A short standard
test (``cosim fmus check FILE.fmu --map MAP.toml``): ``F`` (N) positive pushes (extends),
``s`` (m) grows and ``s_dot`` (m/s) is positive as the rod extends, ``u`` (1) positive
extends, ``k_h`` (N/m) >= 0.

1. valve step, blocked piston: ``u = +1`` at mid-stroke, ``s_dot = 0`` for 0.3 s. The force
   must grow (pressure into chamber A) and end positive;
2. free stroke both ways with the valve closed: ``s_dot = +-v`` (and ``s`` following it)
   for 5 ms: extending must lower the force (A expands, B is compressed), retracting raise it;
3. ``k_h``, where the FMU has it, positive and within a factor of 3 of the force change in 2.

Each failed check names the port and the fix (usually ``scale = -1`` in its port map entry).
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
    comp.setup(0.0)
    try:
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


def check_cylinder(path: str | Path, port_map: dict[str, Any] | None = None,
                   units: dict[str, str] | None = None,
                   parameters: dict[str, Any] | None = None,
                   stroke: float | None = None) -> list[Finding]:
    """Run the standard test of the module docstring on the FMU at ``path`` through
    ``port_map``/``units``; ``stroke`` (m) the test's range (default: the FMU's ``stroke``
    parameter, else 0.5 m)."""
    from cosim.fmi.fmu import FMUComponent

    def make() -> FMUComponent:
        return FMUComponent("cylinder", path, parameters, port_map=port_map, units=units)

    comp = make()
    need = [n for n in ("u", "s", "s_dot") if all(p.name != n for p in comp.inputs)]
    if need or all(p.name != "F" for p in comp.outputs):
        missing = need + ([] if any(p.name == "F" for p in comp.outputs) else ["F (output)"])
        raise ModelError(f"FMU {comp.path.name}: no {', '.join(missing)} through the port map; "
                         "map them: port_map = { u = \"...\", s = \"...\", s_dot = \"...\", "
                         "F = \"...\" }")  # fmt: skip
    L = float(stroke or comp.parameters.get("stroke", 0.5))
    iF = comp.output_index("F")
    found = []
    y = _run(make(), 1.0, 0.5 * L, 0.0, 0.3)
    dF = y[1, iF] - y[0, iF]
    found.append(Finding(
        "valve step (u = +1, piston blocked)", dF > 0 and y[1, iF] > 0,
        f"F from {y[0, iF]:.4g} N to {y[1, iF]:.4g} N" + ("" if dF > 0 and y[1, iF] > 0 else
        "; an extend command must push: the FMU's force is positive pulling (F: scale = -1) "
        "or its valve command is reversed (u: scale = -1)")))  # fmt: skip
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
        + ("" if ok_fs else f"; extending must lower the force: {fix}")))
    if any(p.name == "k_h" for p in comp.outputs):
        k = float(ext[0, comp.output_index("k_h")])
        k_fd = -d_ext / (v * T)
        ok_k = k > 0 and (k_fd <= 0 or 1 / 3 < k / k_fd < 3)
        found.append(Finding("stiffness k_h", ok_k, f"k_h {k:.4g} N/m, from the free stroke "
                             f"{k_fd:.4g} N/m" + ("" if ok_k else
                             "; check the unit of k_h (units = { k_h = \"N/mm\" }?) and its sign")))
    return found
