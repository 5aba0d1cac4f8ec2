"""Master overhead per macro step: the master stepping N HydraulicCylinder FMUs chained by
N - 1 connections (x_v of one drives the valve u of the next), against the same FMUs called
directly with fmpy's ctypes functions in a bare loop doing the same exchange.

    python benchmarks/bench_master.py [N_FMUS] [STEPS]

Prints the time per macro step of both, the ratio (target < 1.5; the fast path: fixed
step, zero-order hold) and the master's overhead per step, per component and per
connection; the general path (input extrapolation) for comparison. The FMUs sit idle, the
cheapest doStep, so the ratio is the worst case. Times are the process's CPU time (the
other load of a shared machine does not count).

A last case mirrors the product run (``cosim run``): the N FMUs bonded Gauss-Seidel with
interface stiffness (k_h) to one mechanics component (N dampers), their valves driven by a
controller at rate 5; against a bare loop doing the same exchange, including the force rate
k s_dot of the interface stiffness and the held controller outputs.
"""

from __future__ import annotations

import ctypes
import sys
import time
from pathlib import Path

import numpy as np

from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import Component, Master, MasterOptions, Port
from cosim.system import System

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import Runs, header, interleaved  # noqa: E402

H = 1e-3  # s
REPEAT = 5  # interleaved runs per figure (the machine may be busy): their median, min-max
WARMUP = 1
PARAMS = {"p_A0": 5e6, "p_B0": 3e6}
RATE = 5  # of the controller in the product-like case
S0 = 0.45  # m, the cylinders' start position


class Dampers(Component):
    """Mechanics of the product-like case: actuator i is a viscous damper c s_dot_i =
    F_i - k_i h s_dot_i (implicit in the interface stiffness); inputs F_i, k_i, outputs s_i,
    s_dot_i."""

    C = 1e6  # N s/m

    def __init__(self, n: int) -> None:
        super().__init__("mech")
        self.n = n
        self.inputs = ([Port(f"F_a{i}", "input", "N") for i in range(n)]
                       + [Port(f"k_a{i}", "input", "N/m") for i in range(n)])  # fmt: skip
        self.outputs = ([Port(f"s_a{i}", "output", "m", start=S0, depends_on=()) for i in range(n)]
                        + [Port(f"s_dot_a{i}", "output", "m/s", depends_on=())
                           for i in range(n)])  # fmt: skip
        self._in = np.zeros(2 * n)
        self._y = np.concatenate([np.full(n, S0), np.zeros(n)])

    def set_inputs(self, values: np.ndarray) -> None:
        self._in[:] = values

    def do_step(self, t: float, h: float) -> bool:
        n = self.n
        v = self._in[:n] / (self.C + self._in[n:] * h)
        self._y[:n] += v * h
        self._y[n:] = v
        return True

    def get_outputs(self) -> np.ndarray:
        return self._y.copy()


class Valves(Component):
    """Controller of the product-like case: u_i = clip(50 (s_ref(t) - s_i)) per cylinder."""

    def __init__(self, n: int) -> None:
        super().__init__("ctrl")
        self.inputs = [Port(f"s{i}", "input", "m", start=S0) for i in range(n)]
        self.outputs = [Port(f"u{i}", "output", "1", depends_on=()) for i in range(n)]
        self._s = np.full(n, S0)
        self._u = np.zeros(n)

    def set_inputs(self, values: np.ndarray) -> None:
        self._s[:] = values

    def do_step(self, t: float, h: float) -> bool:
        ref = S0 + 0.05 * np.sin(2.0 * np.pi * (t + h))
        self._u = np.clip(50.0 * (ref - self._s), -1.0, 1.0)
        return True

    def get_outputs(self) -> np.ndarray:
        return self._u.copy()


def make_system(n: int, algorithm: str) -> System:
    s = System("bench")
    for i in range(n):
        s.add(FMUComponent(f"c{i}", fmu_path("HydraulicCylinder"), parameters=PARAMS))
    for i in range(1, n):
        s.connect(f"c{i - 1}.x_v -> c{i}.u")
    return s


def product_system(n: int) -> System:
    s = System("bench-product")
    s.add(Valves(n), rate=RATE)
    s.add(Dampers(n))
    for i in range(n):
        s.add(FMUComponent(f"c{i}", fmu_path("HydraulicCylinder"), parameters=PARAMS))
        s.bond("mech", f"a{i}", f"c{i}", mode="output")
        s.connect(f"ctrl.u{i} -> c{i}.u")
        s.connect(f"mech.s_a{i} -> ctrl.s{i}")
    return s


def _raw_fmus(n: int) -> tuple:
    """n set-up cylinder FMUs with their fmi2 functions, handles, value references and
    preallocated ctypes/numpy input and output buffers, for the hand-written loops."""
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
    return (comps, n_in, n_out, set_real, do_step, get_real, handles, vr_in, vr_out,
            bufs_in, bufs_out, np_in, np_out)


def bare_loop(n: int, steps: int) -> float:
    """Seconds per macro step: fmi2SetReal / fmi2DoStep / fmi2GetReal on preallocated arrays,
    the chain exchange done with numpy, the same FMU instances the adapter makes."""
    (comps, n_in, n_out, set_real, do_step, get_real, handles, vr_in, vr_out, bufs_in,
     bufs_out, np_in, np_out) = _raw_fmus(n)
    iu, ix = comps[0].input_index("u"), comps[0].output_index("x_v")
    for k in range(n):
        np_in[k][:] = [p.start for p in comps[k].inputs]
    y = np.zeros((n, n_out))
    t0 = time.process_time()
    for step in range(steps):
        t = step * H
        for k in range(1, n):
            np_in[k][iu] = y[k - 1, ix]
        for k in range(n):
            set_real(handles[k], vr_in[k], n_in, bufs_in[k])
            do_step(handles[k], t, H, 1)
            get_real(handles[k], vr_out[k], n_out, bufs_out[k])
            y[k] = np_out[k]
    cpu = time.process_time() - t0
    for c in comps:
        c.terminate()
    return cpu / steps


def bare_product_loop(n: int, steps: int) -> float:
    """Seconds per macro step of the product-like case done by hand: controller every RATE
    steps, then the dampers with the cylinders' F + k s_dot h / 2 (the mean force of the
    interface stiffness) and k, then each FMU with its valve command, s and s_dot."""
    ctrl, mech = Valves(n), Dampers(n)
    (comps, n_in, n_out, set_real, do_step, get_real, handles, vr_in, vr_out, bufs_in,
     bufs_out, np_in, np_out) = _raw_fmus(n)
    i_f, i_k = comps[0].output_index("F"), comps[0].output_index("k_h")
    y_cyl = np.zeros((n, n_out))
    for k in range(n):
        get_real(handles[k], vr_out[k], n_out, bufs_out[k])
        y_cyl[k] = np_out[k]
    y_mech = np.concatenate([np.full(n, S0), np.zeros(n)])
    u = np.zeros(n)
    mech_in = np.zeros(2 * n)
    t0 = time.process_time()
    for step in range(steps):
        t = step * H
        if step % RATE == 0:
            ctrl.set_inputs(y_mech[:n])
            ctrl.do_step(t, RATE * H)
            u = ctrl.get_outputs()
        f_h, k_h = y_cyl[:, i_f], y_cyl[:, i_k]
        mech_in[:n] = f_h + k_h * y_mech[n:] * H / 2
        mech_in[n:] = k_h
        mech.set_inputs(mech_in)
        mech.do_step(t, H)
        y_mech = mech.get_outputs()
        for k in range(n):
            np_in[k][:] = (u[k], y_mech[k], y_mech[n + k])
            set_real(handles[k], vr_in[k], n_in, bufs_in[k])
            do_step(handles[k], t, H, 1)
            get_real(handles[k], vr_out[k], n_out, bufs_out[k])
            y_cyl[k] = np_out[k]
    cpu = time.process_time() - t0
    for c in comps:
        c.terminate()
    return cpu / steps


class _Clock:
    """Observer noting the CPU time of the initial state and of the last step."""

    def __init__(self) -> None:
        self.first: float | None = None
        self.last = 0.0

    def record(self, t: float, y: np.ndarray) -> None:
        self.last = time.process_time()
        if self.first is None:
            self.first = self.last


def master_loop(n: int, steps: int, algorithm: str, extrapolation: int = 0,
                product: bool = False) -> float:  # fmt: skip
    """Seconds per macro step of Master.run on the same system (from the initial state to
    the last step: initialisation and termination excluded)."""
    opts = MasterOptions(step=H, algorithm=algorithm, extrapolation=extrapolation)
    system = product_system(n) if product else make_system(n, algorithm)
    clock = _Clock()
    Master(system, opts).run(0.0, steps * H, clock)
    assert clock.first is not None
    return (clock.last - clock.first) / steps


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    cases = (("jacobi", 0), ("gauss-seidel", 0), ("gauss-seidel", 1))
    variants = {"bare": lambda: bare_loop(n, steps)}
    variants.update({c: (lambda c=c: master_loop(n, steps, *c)) for c in cases})
    runs = interleaved(variants, REPEAT, WARMUP)
    bare = runs["bare"].median
    print(f"{n} FMUs, {n - 1} connections, {steps} macro steps of {H * 1e3:g} ms; "
          + header(REPEAT, WARMUP) + " (us/step)")
    us = {k: Runs([v * 1e6 for v in r.values], r.details) for k, r in runs.items()}
    print(f"bare fmpy loop{'':16s}: {us['bare'].fmt()}")
    for alg, order in cases:
        m = runs[(alg, order)].median
        over = m - bare
        label = f"{alg}, extrap. {order}"
        print(f"master {label:22s}: {us[(alg, order)].fmt()}  ratio {m / bare:5.2f}  overhead "
              f"{over * 1e6:6.1f} us/step = {over / n * 1e6:5.1f} us/component, "
              f"{over / max(n - 1, 1) * 1e6:5.1f} us/connection")
    prod = interleaved({"bare": lambda: bare_product_loop(n, steps),
                        "master": lambda: master_loop(n, steps, "gauss-seidel", product=True)},
                       REPEAT, WARMUP)  # fmt: skip
    bare, m = prod["bare"].median, prod["master"].median
    over = m - bare
    fmt = {k: Runs([v * 1e6 for v in r.values], r.details).fmt() for k, r in prod.items()}
    print(f"product-like: {n} FMUs bonded with k_h to one mechanics, controller at rate {RATE}")
    print(f"bare loop{'':21s}: {fmt['bare']}")
    print(f"master {'gauss-seidel, bonds k_h':22s}: {fmt['master']}  ratio {m / bare:5.2f}"
          f"  overhead {over * 1e6:6.1f} us/step = {over / (n + 2) * 1e6:5.1f} us/component")


if __name__ == "__main__":
    main()
