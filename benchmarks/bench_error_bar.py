"""The error bar (``cosim run --error-bar``: Richardson at order 1 from a run at the next
finer step) against the true error, on the one-cylinder lift boom without and with losses.

The true error is against the independent monolithic reference of the same equations (the
boom and the FMU's equations as one stiff ODE, Radau at rtol 1e-10: tests/
lift_boom_reference.py), not against a smaller step of the co-simulation. Per model and
macro step H: max |s - s_ref| (mm) and max |p_A - p_A,ref| (MPa), the estimate from the run
at the companion step, their ratio (the estimate is to lie in [1, 3] x the truth), and the
wall time of both runs. The companion steps are the mission's ladder (2 -> 1, 5 -> 2 and
5 -> 2.5, 10 -> 5, 20 -> 10 ms).

    python benchmarks/bench_error_bar.py [--models lift_boom.toml,lift_boom_losses.toml]
                                         [--coupling predicted] [--force-laws off]
                                         [--stepped-valve] [--max-substep 1e-4]

``--max-substep`` sets the boom's Exudyn sub-step (s; the files' 0.5 ms): the error bar
halves the macro step only, so the boom's own integration error at its sub-step is a floor
it does not see (the 2 ms row's true error is mostly that floor at 0.5 ms).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import lift_boom_reference as lbr  # noqa: E402

from cosim.master import MasterOptions, simulate  # noqa: E402
from cosim.master.refinement import richardson  # noqa: E402
from cosim.system import load_system  # noqa: E402

PAIRS_MS = ((2.0, 1.0), (5.0, 2.0), (5.0, 2.5), (10.0, 5.0), (20.0, 10.0))
GRID, T_END = 1e-4, 10.0


def _run(model: str, h: float, coupling: str, force_laws: bool,
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    wall = time.perf_counter()
    options = MasterOptions(step=h, coupling=coupling, force_laws=force_laws)  # type: ignore[arg-type]
    res = simulate(load_system(model)[0], options, T_END, raise_on_failure=False,
                   watchdog=False)
    rec = res.recorder
    return rec.time, rec["boom.s_lift"], rec["cyl.p_A"], time.perf_counter() - wall


def _stepped(model: str, folder: Path) -> str:
    """A copy of ``model`` (in ``folder``) whose ramped valve command (PiecewiseLinear)
    steps at the start of each ramp to the ramp's end value (PiecewiseConstant)."""
    from cosim.paths import model_file

    text = model_file(model).read_text()
    data = lbr.model_data(model)["components"]["valve"]["parameters"]
    times, values = data["times"], data["values"]
    keep = [0] + [i for i in range(1, len(times)) if values[i] != values[i - 1]]
    t_new, v_new = [times[0]], [values[0]]
    for i in keep[1:]:  # a ramp that starts at the first time steps there
        if times[i - 1] == t_new[-1]:
            v_new[-1] = values[i]
        else:
            t_new.append(times[i - 1])
            v_new.append(values[i])
    line = next(x for x in text.splitlines() if x.startswith("parameters = { times"))
    text = text.replace("PiecewiseLinear", "PiecewiseConstant").replace(
        line, f"parameters = {{ times = {t_new}, values = {v_new} }}")
    return _write(folder, f"stepped_{Path(model).name}", text)


def _substep(model: str, folder: Path, max_substep: float) -> str:
    """A copy of ``model`` (in ``folder``) whose boom takes Exudyn steps of at most
    ``max_substep`` (s)."""
    from cosim.paths import model_file

    text = re.sub(r"max_substep = [0-9.eE+-]+", f"max_substep = {max_substep!r}",
                  model_file(model).read_text())
    return _write(folder, f"substep_{Path(model).name}", text)


def _write(folder: Path, name: str, text: str) -> str:
    path = folder / name
    path.write_text(text)
    return str(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default="lift_boom.toml,lift_boom_losses.toml")
    ap.add_argument("--coupling", default="consistent", choices=("consistent", "predicted"))
    ap.add_argument("--force-laws", default="on", choices=("on", "off"))
    ap.add_argument("--stepped-valve", action="store_true",
                    help="the models' ramped valve commands as steps at the ramps' starts")
    ap.add_argument("--max-substep", type=float, default=None,
                    help="the boom's Exudyn sub-step (s), e.g. 1e-4")
    args = ap.parse_args()
    laws = args.force_laws == "on"
    models = args.models.split(",")
    with tempfile.TemporaryDirectory() as tmp:  # the edited models' copies
        if args.stepped_valve:
            models = [_stepped(m, Path(tmp)) for m in models]
        if args.max_substep is not None:
            models = [_substep(m, Path(tmp), args.max_substep) for m in models]
        _table(models, args.coupling, laws)


def _table(models: list[str], coupling: str, laws: bool) -> None:
    """The calibration table of ``models``: each pair's true errors against the monolithic
    reference, the error bar's estimates and their ratio."""
    print("| model | H / companion (ms) | true s (mm) | estimate (mm) | ratio | true p_A (MPa) "
          "| estimate (MPa) | ratio | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for model in models:
        ref = lbr.solve(model, T_END, rtol=1e-10, grid=GRID)
        runs: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
        for coarse, fine in PAIRS_MS:
            for ms in (coarse, fine):
                if ms not in runs:
                    runs[ms] = _run(model, ms * 1e-3, coupling, laws)
            (t, s, p, w1), (_, sf, pf, w2) = runs[coarse], runs[fine]
            i = np.rint(t / GRID).astype(int)
            j = np.rint(t / (fine * 1e-3)).astype(int)
            both = np.abs(j * fine * 1e-3 - t) < 1e-9  # the coarse rows the fine run has
            r = coarse / fine
            row = [Path(model).name, f"{coarse:g} / {fine:g}"]
            for x, xf, xr, unit in ((s, sf, ref["s"], 1e3), (p, pf, ref["p_A"], 1e-6)):
                true = float(np.max(np.abs(x - xr[i])))
                est = richardson(float(np.max(np.abs(x[both] - xf[j[both]]))), r)
                row += [f"{true * unit:.4f}", f"{est * unit:.4f}", f"{est / true:.2f}"]
            print("| " + " | ".join([*row, f"{w1 + w2:.2f}"]) + " |", flush=True)


if __name__ == "__main__":
    main()
