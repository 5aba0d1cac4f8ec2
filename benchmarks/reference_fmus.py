"""The Modelica Reference FMUs (FMI 1.0 co-simulation and Model Exchange, FMI 2.0 and 3.0
both interfaces) through cosim's FMU adapter and master: every numeric output column of each
FMU's reference CSV recorded and compared, one row of a table per FMU and interface.

Their code is not ours to commit and CI cannot download them: build them yourself
(github.com/modelica/Reference-FMUs; FMI 1.0 up to v0.0.39: ``cmake -DFMI_VERSION=1
-DFMI_TYPE=ME|CS``, ``-DFMI_VERSION=2|3``) and give the folders::

    python benchmarks/reference_fmus.py BUILD1/fmus BUILD2/fmus ... [--refs SRC] [--isolate]

``--refs`` (a checkout of the repository) supplies the reference CSVs
(``<Model>/<Model>_out.csv``) where an FMU does not carry them; they are runs at the start
values (no input signals).
The reference CSVs were computed by the FMUs' co-simulation interface (a fixed-step Euler
inside doStep); a Model Exchange run is integrated by CVODE instead, so its difference from
the CSV is that Euler's error: for Dahlquist it is also compared with the exact solution
x = exp(-k t).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError
from cosim.fmi import make_fmu
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import simulate
from cosim.system import System


def _csv(text: str) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def _num(x: str) -> float:
    return {"true": 1.0, "false": 0.0}.get(x, None) if x in ("true", "false") else float(x)


def _reference(fmu: Path, model: str, refs: Path | None, kind: str) -> str | None:
    """The text of ``<model>_<kind>.csv``: in the FMU, else in ``refs/<model>/``."""
    with zipfile.ZipFile(fmu) as zf:
        name = next((n for n in zf.namelist() if n.endswith(f"{model}_{kind}.csv")), None)
        if name is not None:
            return zf.read(name).decode()
    f = refs / model / f"{model}_{kind}.csv" if refs else None
    return f.read_text() if f is not None and f.is_file() else None


def _bouncing_ball(t: np.ndarray) -> dict[str, np.ndarray]:
    """BouncingBall's exact h, v (m, m/s): from 1 m at rest, g = 9.81 m/s^2, restitution
    0.7, at rest on the ground once it leaves it slower than 0.1 m/s."""
    g, e, v_min = 9.81, 0.7, 0.1
    h, v = np.zeros_like(t), np.zeros_like(t)
    t_hit = np.sqrt(2.0 / g)
    fall = t < t_hit
    h[fall], v[fall] = 1.0 - 0.5 * g * t[fall] ** 2, -g * t[fall]
    v_up = e * g * t_hit
    while v_up >= v_min:
        t_next = t_hit + 2.0 * v_up / g
        fly = (t >= t_hit) & (t < t_next)
        tau = t[fly] - t_hit
        h[fly], v[fly] = v_up * tau - 0.5 * g * tau**2, v_up - g * tau
        t_hit, v_up = t_next, e * v_up
    return {"h": h, "v": v}


def _van_der_pol(t: np.ndarray) -> dict[str, np.ndarray]:
    """VanDerPol (mu = 1, x0 = 2, x1 = 0) by scipy's DOP853 at rtol = atol = 1e-12."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda _t, x: [x[1], (1.0 - x[0] ** 2) * x[1] - x[0]], (t[0], t[-1]),
                    [2.0, 0.0], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-12)
    return {"x0": sol.y[0], "x1": sol.y[1]}


#: independent solutions of Reference FMUs at their default parameters (exact, or scipy's
#: DOP853 at 1e-12), by model: t (s) -> {output: values}
EXACT = {"Dahlquist": lambda t: {"x": np.exp(-t)}, "BouncingBall": _bouncing_ball,
         "VanDerPol": _van_der_pol}  # fmt: skip


def run_one(fmu: Path, refs: Path | None, interface: str, isolate: bool) -> dict[str, Any]:
    """One FMU through one interface: its row of the table."""
    model = fmu.stem
    row: dict[str, Any] = {"model": model, "interface": interface, "status": "", "match": "",
                           "worst": math.nan, "exact": math.nan, "note": ""}
    ref = _reference(fmu, model, refs, "out")
    if ref is None:
        row["status"] = "no reference CSV"
        return row
    head, rows = _csv(ref)
    t_ref = np.array([float(r[0]) for r in rows])
    comp = make_fmu("fmu", fmu, isolate=isolate, interface=interface)
    row["fmi"] = comp.md.fmiVersion
    system = System(model)
    system.add(comp)
    outs = {p.name for p in comp.outputs}
    arrays = {c: sorted((p.name for p in comp.outputs if p.name.startswith(f"{c}[")),
                        key=lambda n: int(n[len(c) + 1:-1])) for c in head[1:]}  # fmt: skip
    cols = [c for c in head[1:] if c in outs or arrays[c]]
    step = float(np.min(np.diff(t_ref))) if len(t_ref) > 1 else 0.1
    try:
        res = simulate(system, MasterOptions(step=step), stop=float(t_ref[-1]),
                       signals=[f"fmu.{e}" for c in cols for e in (arrays[c] or [c])],
                       interval=step, raise_on_failure=False, watchdog=False)
    except CosimError as exc:
        row["status"] = f"error: {exc}"
        return row
    row["status"] = res.status
    t_rec = res.recorder.time
    n = int(np.searchsorted(t_ref, t_rec[-1] + 1e-9))  # rows up to the end of the run
    worst, matched, bad = 0.0, 0, []
    exact = EXACT[model](t_ref[:n]) if model in EXACT else {}
    for c in cols:
        j = head.index(c)
        err = 0.0
        for k, e in enumerate(arrays[c] or [c]):
            ref_v = np.array([_num(r[j].split()[k]) for r in rows])[:n]
            got = np.interp(t_ref[:n], t_rec, res.recorder[f"fmu.{e}"])
            err = max(err, float(np.max(np.abs(got - ref_v) / np.maximum(1.0, np.abs(ref_v)))))
            if c in exact:
                dev = float(np.max(np.abs(got - exact[c]) / np.maximum(1.0, np.abs(exact[c]))))
                row["exact"] = max(dev, 0.0 if math.isnan(row["exact"]) else row["exact"])
        worst = max(worst, err)
        matched += err < 1e-6
        if err >= 1e-6:
            bad.append(f"{c} {err:.2g}")
    row.update(match=f"{matched}/{len(cols)}", worst=worst, rows=f"{n}/{len(t_ref)}")
    missing = [c for c in head[1:] if c not in cols]
    row["note"] = "; ".join(x for x in (", ".join(bad),
                                        "not outputs: " + ", ".join(missing) if missing else "")
                            if x)  # fmt: skip
    return row


def _interfaces(fmu: Path) -> list[str]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    return [name for name, has in (("co-simulation", md.coSimulation),
                                   ("model-exchange", md.modelExchange)) if has]


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a fixed-width text table."""
    head = (f"{'model':13s} {'FMI':4s} {'interface':15s} {'status':10s} {'rows':8s} "
            f"{'match':6s} {'worst rel.':>10s} {'vs indep.':>9s}  note")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['model']:13s} {r.get('fmi', ''):4s} {r['interface']:15s} "
                     f"{r['status'][:60]:10s} {r.get('rows', ''):8s} {r['match']:6s} "
                     f"{r['worst']:10.2g} {r['exact']:9.2g}  {r['note']}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", type=Path, nargs="+")
    ap.add_argument("--refs", type=Path)
    ap.add_argument("--isolate", action="store_true")
    args = ap.parse_args()
    rows = []
    for folder in args.folders:
        for fmu in sorted(folder.glob("*.fmu")):
            for interface in _interfaces(fmu):
                rows.append(run_one(fmu, args.refs, interface, args.isolate))
    print(table(rows))


if __name__ == "__main__":
    main()
