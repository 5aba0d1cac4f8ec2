"""Coupling error against macro step for each coupling scheme of a power bond, on the
one-cylinder lift boom without losses (models/lift_boom.toml) and with them
(models/lift_boom_losses.toml: friction, leakage, spool dynamics, lift - hold - lower - hold).

The reference of each model is the same equations as one stiff ODE (the boom's angle and
rate with the FMU's equations, tests/lift_boom_reference.py and tests/hydref.py), Radau at
rtol 1e-10 on a 0.1 ms grid. Each co-simulation records every macro step; the errors are the
maximum over the run of |s - s_ref| (piston, mm) and |p_A - p_A,ref| over the peak reference
p_A (%). Schemes:

- ``jacobi``: plain Jacobi, zero-order hold both ways, no interface stiffness (bond mode none)
- ``gs``: Gauss-Seidel, mechanics first, no interface stiffness (bond mode none)
- ``gs-k_h``: Gauss-Seidel with the FMU's k_h as on the landed main
  (``MasterOptions.coupling = "predicted"`` where that option exists)
- ``consistent``: the new default (``coupling = "consistent"``), where it exists; the
  mechanics follows the FMU's force law (friction, end stops) at each of its steps
- ``consistent-linear``: the same with ``force_laws = False`` (friction frozen over the
  macro step but for the implicit d_h)

Per run: the errors, the bond's coupling energy (``RunResult.energy[0]``: signed residual
created by the coupling, its sum of magnitudes per step, the hydraulic work), the run's
status (completed, unstable, failed; ``@t`` where it stopped early: then the errors and
energies are those up to there), the wall time of the run, and the observed order of the
position error between a step and the one before. ``--no-watchdog`` runs every case to the
end (where the watchdog exists).

    python benchmarks/bench_coupling.py [--steps 1,2,5,10,20] [--models lift_boom.toml,...]
                                        [--schemes consistent,...] [--no-watchdog]
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import lift_boom_reference as lbr  # noqa: E402

from cosim.master import MasterOptions, simulate  # noqa: E402
from cosim.paths import model_file  # noqa: E402
from cosim.system import load_system, system_from_dict  # noqa: E402

MODELS = ("lift_boom.toml", "lift_boom_losses.toml")
STEPS_MS = (1.0, 2.0, 5.0, 10.0, 20.0)
GRID = 1e-4  # s, reference grid
HAS_COUPLING = "coupling" in {f.name for f in dataclasses.fields(MasterOptions)}
HAS_WATCHDOG = "watchdog" in inspect.signature(simulate).parameters

# name: (algorithm, bond mode, MasterOptions.coupling or None for the options' default,
# MasterOptions.force_laws or None for the default)
SCHEMES = {
    "jacobi": ("jacobi", "none", None, None),
    "gs": ("gauss-seidel", "none", None, None),
    "gs-k_h": ("gauss-seidel", "auto", "predicted" if HAS_COUPLING else None, None),
    "consistent": ("gauss-seidel", "auto", "consistent", None),
    "consistent-linear": ("gauss-seidel", "auto", "consistent", False),
}


def options(h: float, algorithm: str, coupling: str | None,
            force_laws: bool | None) -> MasterOptions | None:  # fmt: skip
    """The run's options; None if the scheme needs an option this master lacks."""
    if coupling is None:
        return MasterOptions(step=h, algorithm=algorithm)
    if not HAS_COUPLING:
        return None
    extra = {} if force_laws is None else {"force_laws": force_laws}
    try:
        return MasterOptions(step=h, algorithm=algorithm, coupling=coupling,  # type: ignore
                             **extra)
    except TypeError:
        return None


def run(model: str, ref: dict[str, np.ndarray], h: float, scheme: str,
        watchdog: bool = True) -> dict | None:  # fmt: skip
    algorithm, mode, coupling, force_laws = SCHEMES[scheme]
    opts = options(h, algorithm, coupling, force_laws)
    if opts is None:
        return None
    _, data = load_system(model)
    data["bonds"][0]["mode"] = mode
    system = system_from_dict(data, model_file(model).parent)
    stop = float(data["simulation"]["stop_time"])
    kw = {} if not HAS_WATCHDOG else {"watchdog": watchdog}
    t0 = time.perf_counter()
    res = simulate(system, opts, stop, raise_on_failure=False, **kw)
    wall = time.perf_counter() - t0
    rec = res.recorder
    t = rec.time
    i = np.rint(t / GRID).astype(int)
    with np.errstate(invalid="ignore", over="ignore"):
        s_err = np.nanmax(np.abs(rec["boom.s_lift"] - ref["s"][i])) if t.size else np.nan
        p_err = (np.nanmax(np.abs(rec["cyl.p_A"] - ref["p_A"][i])) / np.max(ref["p_A"])
                 if t.size else np.nan)  # fmt: skip
    t_last = float(t[-1]) if t.size else 0.0
    status = getattr(res, "status", "failed" if res.failure else "completed")
    if t_last < stop - 1e-9:
        status += f"@{t_last:.3g}"
    return {"s_mm": s_err * 1e3, "p_pct": p_err * 100, "energy": res.energy[0], "wall": wall,
            "status": status, "ok": res.failure is None and status == "completed"}


def fmt(x: float, width: int, prec: int) -> str:
    if not np.isfinite(x):
        return f"{'nan':>{width}}"
    if abs(x) >= 10 ** (width - prec - 2):
        return f"{x:>{width}.3g}"
    return f"{x:>{width}.{prec}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", default=",".join(f"{s:g}" for s in STEPS_MS),
                    help="macro steps in ms, comma-separated")  # fmt: skip
    ap.add_argument("--models", default=",".join(MODELS), help="system files, comma-separated")
    ap.add_argument("--schemes", default=",".join(SCHEMES), help="schemes, comma-separated")
    ap.add_argument("--no-watchdog", action="store_true",
                    help="run every case to the end (errors over the whole run)")  # fmt: skip
    args = ap.parse_args()
    steps = [float(s) * 1e-3 for s in args.steps.split(",")]
    models = args.models.split(",")
    print(f"MasterOptions.coupling: {'present' if HAS_COUPLING else 'absent (landed main)'}; "
          f"default {getattr(MasterOptions(), 'coupling', 'n/a')!r}; watchdog "
          f"{'off' if args.no_watchdog or not HAS_WATCHDOG else 'on'} (a run it stops: "
          "errors up to the stop)")
    for model in models:
        t0 = time.perf_counter()
        ref = lbr.solve(model, rtol=1e-10, grid=GRID)
        print(f"\n{model}: reference Radau rtol 1e-10 in {time.perf_counter() - t0:.1f} s; "
              f"peak p_A {np.max(ref['p_A']) / 1e6:.2f} MPa, s {ref['s'].min():.3f}.."
              f"{ref['s'].max():.3f} m")
        head = (f"{'scheme':<18}{'H ms':>6}{'s mm':>10}{'p_A %':>9}{'resid J':>11}"
                f"{'|resid| J':>11}{'W_hyd J':>11}  {'status':<17}{'wall s':>7}{'order s':>9}")
        print(head)
        print("-" * len(head))
        for scheme in args.schemes.split(","):
            prev: tuple[float, float] | None = None
            for h in steps:
                r = run(model, ref, h, scheme, watchdog=not args.no_watchdog)
                if r is None:
                    print(f"{scheme:<18}{h * 1e3:>6g}  n/a: MasterOptions has no coupling field")
                    continue
                en = r["energy"]
                order = ""  # between this step and the previous, both runs complete
                if prev is not None and r["ok"] and r["s_mm"] > 0:
                    order = f"{np.log(r['s_mm'] / prev[1]) / np.log(h / prev[0]):>9.2f}"
                prev = (h, r["s_mm"]) if r["ok"] else None
                print(f"{scheme:<18}{h * 1e3:>6g}{fmt(r['s_mm'], 10, 3)}{fmt(r['p_pct'], 9, 2)}"
                      f"{fmt(en['residual_J'], 11, 2)}{fmt(en['residual_abs_J'], 11, 2)}"
                      f"{fmt(en['hydraulics_work_J'], 11, 1)}  {r['status']:<17}"
                      f"{r['wall']:>7.2f}{order}")  # fmt: skip
            print()


if __name__ == "__main__":
    main()
