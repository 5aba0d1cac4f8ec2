"""Master overhead per macro step: the master stepping N HydraulicCylinder FMUs chained by
N - 1 connections (x_v of one drives the valve u of the next), against the same FMUs called
directly with fmpy's ctypes functions in a bare loop doing the same exchange.

    python benchmarks/bench_master.py [N_FMUS] [STEPS]

Prints the time per macro step of both, the ratio (target < 1.5; the fast path: fixed
step, zero-order hold) and the master's overhead per step, per component and per
connection; the general path (input extrapolation) for comparison. The FMUs sit idle, the
cheapest doStep, so the ratio is the worst case.
"""

from __future__ import annotations

import ctypes
import sys
import time

import numpy as np

from cosim.hydraulics.build import fmu_path
from cosim.hydraulics.fmu import FMUComponent
from cosim.master import Master, MasterOptions
from cosim.system import System

H = 1e-3  # s
REPEAT = 5  # best of: the machine may be busy
PARAMS = {"p_A0": 5e6, "p_B0": 3e6}


def make_system(n: int, algorithm: str) -> System:
    s = System("bench")
    for i in range(n):
        s.add(FMUComponent(f"c{i}", fmu_path("HydraulicCylinder"), parameters=PARAMS))
    for i in range(1, n):
        s.connect(f"c{i - 1}.x_v -> c{i}.u")
    return s


def bare_loop(n: int, steps: int) -> float:
    """Seconds per macro step: fmi2SetReal / fmi2DoStep / fmi2GetReal on preallocated arrays,
    the chain exchange done with numpy, the same FMU instances the adapter makes."""
    comps = [FMUComponent(f"c{i}", fmu_path("HydraulicCylinder"), parameters=PARAMS)
             for i in range(n)]  # fmt: skip
    for c in comps:
        c.setup(0.0)
    n_in, n_out = len(comps[0].inputs), len(comps[0].outputs)
    f = comps[0].fmu._functions
    set_real, do_step, get_real = f["fmi2SetReal"], f["fmi2DoStep"], f["fmi2GetReal"]
    handles = [c.fmu.component for c in comps]
    vr_in = [c._vr_in for c in comps]
    vr_out = [c._vr_out for c in comps]
    bufs_in = [(ctypes.c_double * n_in)() for _ in comps]
    bufs_out = [(ctypes.c_double * n_out)() for _ in comps]
    np_in = [np.ctypeslib.as_array(b) for b in bufs_in]
    np_out = [np.ctypeslib.as_array(b) for b in bufs_out]
    iu, ix = comps[0].input_index("u"), comps[0].output_index("x_v")
    for k in range(n):
        np_in[k][:] = [p.start for p in comps[k].inputs]
    y = np.zeros((n, n_out))
    t0 = time.perf_counter()
    for step in range(steps):
        t = step * H
        for k in range(1, n):
            np_in[k][iu] = y[k - 1, ix]
        for k in range(n):
            set_real(handles[k], vr_in[k], n_in, bufs_in[k])
            do_step(handles[k], t, H, 1)
            get_real(handles[k], vr_out[k], n_out, bufs_out[k])
            y[k] = np_out[k]
    wall = time.perf_counter() - t0
    for c in comps:
        c.terminate()
    return wall / steps


def master_loop(n: int, steps: int, algorithm: str, extrapolation: int = 0) -> float:
    """Seconds per macro step of Master.run on the same chain (initialisation excluded)."""
    opts = MasterOptions(step=H, algorithm=algorithm, extrapolation=extrapolation)
    master = Master(make_system(n, algorithm), opts)
    t_init = time.perf_counter()
    master.run(0.0, 1e-9 + 1e-6 * H)  # initialisation only: one tiny step
    init = time.perf_counter() - t_init
    master = Master(make_system(n, algorithm), opts)
    t0 = time.perf_counter()
    master.run(0.0, steps * H)
    return (time.perf_counter() - t0 - init) / steps


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    bare = min(bare_loop(n, steps) for _ in range(REPEAT))
    print(f"{n} FMUs, {n - 1} connections, {steps} macro steps of {H * 1e3:g} ms")
    print(f"bare fmpy loop{'':16s}: {bare * 1e6:8.1f} us/step")
    for alg, order in (("jacobi", 0), ("gauss-seidel", 0), ("gauss-seidel", 1)):
        m = min(master_loop(n, steps, alg, order) for _ in range(REPEAT))
        over = m - bare
        label = f"{alg}, extrap. {order}"
        print(f"master {label:22s}: {m * 1e6:8.1f} us/step  ratio {m / bare:5.2f}  overhead "
              f"{over * 1e6:6.1f} us/step = {over / n * 1e6:5.1f} us/component, "
              f"{over / max(n - 1, 1) * 1e6:5.1f} us/connection")


if __name__ == "__main__":
    main()
