"""The Modelica Reference FMUs (FMI 2 and 3) through cosim's FMU adapter and master: every
output column of each FMU's reference CSV recorded and compared.

Their code is not ours to commit and CI cannot download them: build them yourself
(github.com/modelica/Reference-FMUs, ``cmake -DFMI_VERSION=2|3``) and give the folder::

    python benchmarks/reference_fmus.py BUILD/fmus [--sources SRC] [--isolate]

``--sources`` (the repository) supplies the input CSVs (``<Model>/<Model>_in.csv``).
Per FMU: status, outputs matched / compared, the worst error, variables not mapped.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import zipfile
from pathlib import Path

import numpy as np

from cosim.errors import CosimError
from cosim.fmi import make_fmu
from cosim.fmi.fmu import TerminationRequested
from cosim.master.algorithm import MasterOptions
from cosim.master.python_components import PiecewiseConstant
from cosim.master.recorder import simulate
from cosim.system import System


def _csv(text: str) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def _num(x: str) -> float:
    return {"true": 1.0, "false": 0.0}.get(x, None) if x in ("true", "false") else float(x)


def run_one(fmu: Path, sources: Path | None, isolate: bool) -> str:
    model = fmu.stem
    with zipfile.ZipFile(fmu) as zf:
        ref = next((n for n in zf.namelist() if n.endswith(f"{model}_out.csv")), None)
        if ref is None:
            return f"{fmu.name}: no reference CSV in the FMU"
        head, rows = _csv(zf.read(ref).decode())
    t_ref = np.array([float(r[0]) for r in rows])
    comp = make_fmu("fmu", fmu, isolate=isolate)
    system = System(model)
    system.add(comp)
    inp = sources / model / f"{model}_in.csv" if sources else None
    if inp is not None and inp.is_file():
        ih, irows = _csv(inp.read_text())
        for j, name in enumerate(ih[1:], start=1):
            if any(p.name == name for p in comp.inputs):
                src = PiecewiseConstant(f"in{j}", [float(r[0]) for r in irows],
                                        [_num(r[j]) for r in irows], port="y")
                system.add(src)
                system.connect(f"in{j}.y -> fmu.{name}")
    outs = {p.name for p in comp.outputs}
    arrays = {c: sorted((p.name for p in comp.outputs if p.name.startswith(f"{c}[")),
                        key=lambda n: int(n[len(c) + 1:-1])) for c in head[1:]}  # fmt: skip
    cols = [c for c in head[1:] if c in outs or arrays[c]]
    missing = [c for c in head[1:] if c not in cols]
    step = float(np.min(np.diff(t_ref))) if len(t_ref) > 1 else 0.1
    try:
        res = simulate(system, MasterOptions(step=step), stop=float(t_ref[-1]),
                       signals=[f"fmu.{e}" for c in cols for e in (arrays[c] or [c])],
                       interval=step,
                       raise_on_failure=False, watchdog=False)
        status, why = res.status, res.info.get("failure") or ""
    except TerminationRequested as exc:
        return f"{fmu.name}: terminated at {exc.t}"
    except CosimError as exc:
        return f"{fmu.name}: {exc}"
    worst, matched = 0.0, 0
    t_rec = res.recorder.time
    bad = []
    for c in cols:
        j = head.index(c)
        n = min(len(t_rec), len(t_ref))
        err = 0.0
        for k, e in enumerate(arrays[c] or [c]):
            ref_v = np.array([_num(r[j].split()[k]) for r in rows])
            got = np.interp(t_ref[:n], t_rec, res.recorder[f"fmu.{e}"])
            err = max(err, float(np.max(np.abs(got - ref_v[:n])
                                        / np.maximum(1.0, np.abs(ref_v[:n])))))  # fmt: skip
        worst = max(worst, err)
        matched += err < 1e-6
        if err >= 1e-6:
            bad.append(f"{c} ({err:.3g})")
    return (f"{fmu.name} (FMI {comp.md.fmiVersion}): {status}{' (' + why + ')' if why else ''}; "
            f"{matched}/{len(cols)} outputs match, worst rel. error {worst:.3g}"
            f"{' in ' + ', '.join(bad) if bad else ''}; "
            f"not recorded: {', '.join(missing) or 'none'}; skipped: {comp.skipped or 'none'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--sources", type=Path)
    ap.add_argument("--isolate", action="store_true")
    args = ap.parse_args()
    for fmu in sorted(args.folder.glob("*.fmu")):
        try:
            print(run_one(fmu, args.sources, args.isolate))
        except CosimError as exc:
            print(f"{fmu.name}: {exc}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
