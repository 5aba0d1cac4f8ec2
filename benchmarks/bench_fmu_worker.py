"""Per-step cost of an FMU: a bare fmpy loop, the in-process adapter (cosim.fmi.fmu) and an
out-of-process worker (cosim.fmi.worker), on our HydraulicCylinder FMU at 5 ms steps.

    python benchmarks/bench_fmu_worker.py [--steps 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.fmi.fmu import FMUComponent
from cosim.fmi.worker import IsolatedFMU
from cosim.hydraulics.build import fmu_path


def bare(path: str, n: int, h: float) -> float:
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(path)
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    vin = [vr["u"], vr["s"], vr["s_dot"]]
    vout = [vr[v.variable.name] for v in md.outputs]
    t0 = time.perf_counter()
    for k in range(n):
        f.setReal(vin, [0.1, 0.45, 0.0])
        f.doStep(k * h, h)
        f.getReal(vout)
    dt = (time.perf_counter() - t0) / n
    f.terminate()
    f.freeInstance()
    return dt


def component(c: FMUComponent, n: int, h: float) -> float:
    c.setup(0.0)
    u = np.array([p.start for p in c.inputs])
    u[c.input_index("u")] = 0.1
    t0 = time.perf_counter()
    for k in range(n):
        c.set_inputs(u)
        c.do_step(k * h, h)
        c.get_outputs()
    dt = (time.perf_counter() - t0) / n
    c.terminate()
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    path, h, n = str(fmu_path("HydraulicCylinder")), 0.005, args.steps
    t_bare = bare(path, n, h)
    t_in = component(FMUComponent("cyl", path), n, h)
    t_out = component(IsolatedFMU("cyl", path), n, h)
    print(f"per step ({n} steps of {h * 1e3:g} ms): bare fmpy {t_bare * 1e6:.1f} us, "
          f"in-process adapter {t_in * 1e6:.1f} us (+{(t_in - t_bare) * 1e6:.1f}), "
          f"worker process {t_out * 1e6:.1f} us (+{(t_out - t_bare) * 1e6:.1f})")


if __name__ == "__main__":
    main()
