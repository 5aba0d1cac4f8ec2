"""Cost of one doStep of the hydraulic FMUs: in C (a driver calling the engine directly) and
through fmpy (FMU2Slave loop with setReal / doStep / getReal per step, as a master does).

    python benchmarks/bench_fmu.py [--model HydraulicCylinder] [--seconds 20]

The driver is compiled (once) from the sources inside the built FMU, so both measure the same
code; C and fmpy runs alternate, after a warm-up, and each figure is a median with min-max
of the process's CPU time (the other load of a shared machine does not count).
Scenario: valve command 0.8 sin(2 pi 0.5 t), piston velocity 0.05 cos(2 pi 0.5 t) m/s.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.hydraulics.build import c_compiler, fmu_path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header, interleaved  # noqa: E402

WARMUP = 1

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "engine.h"

int main(int argc, char **argv) {
    const double h = atof(argv[1]), t_end = atof(argv[2]);
    const int n = (int)(t_end / h + 0.5);
    Engine e;
    engine_init(&e, "bench", NULL, NULL);
    engine_setup(&e, 0, 0.0, 0.0);
    engine_enter_init(&e);
    if (engine_exit_init(&e) != ENG_OK) return 1;
    unsigned int in[3 * N_ACT], out[N_ACT];
    double u[3 * N_ACT], s[N_ACT], F[N_ACT], check = 0.0;
    for (int a = 0; a < N_ACT; a++) {
        in[3 * a] = ACT_VR[a][A_u];
        in[3 * a + 1] = ACT_VR[a][A_s];
        in[3 * a + 2] = ACT_VR[a][A_s_dot];
        out[a] = ACT_VR[a][A_F];
        s[a] = e.st.v[ACT_VR[a][A_s]];
    }
    struct timespec t0, t1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
    for (int k = 0; k < n; k++) {
        const double t = k * h, w = 2.0 * 3.14159265358979 * 0.5;
        for (int a = 0; a < N_ACT; a++) {
            u[3 * a] = 0.8 * sin(w * t);
            u[3 * a + 2] = 0.05 * cos(w * t);
            u[3 * a + 1] = s[a];
            s[a] += h * u[3 * a + 2];
        }
        engine_set(&e, in, 3 * N_ACT, u);
        if (engine_do_step(&e, h) != ENG_OK) return 2;
        engine_get(&e, out, N_ACT, F);
        check += F[0];
    }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
    const double dt = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    printf("%.6f %.17g\n", dt / n * 1e6, check / n);
    return 0;
}
"""


def compile_driver(fmu: Path, folder: Path) -> Path:
    """The C driver built from the sources inside ``fmu``, in ``folder``."""
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder, [n for n in zf.namelist() if n.startswith("sources/")])
    src = folder / "sources"
    (src / "driver.c").write_text(DRIVER)
    exe = folder / "driver"
    c_files = [str(p) for p in src.glob("*.c") if not p.name.startswith("fmi")]
    subprocess.run([*c_compiler(), "-O2", "-std=c99", f"-I{src}", *c_files, "-o", str(exe),
                    "-lm"], check=True)  # fmt: skip
    return exe


def bench_c(exe: Path, h: float, t_end: float) -> tuple[float, float]:
    """Microseconds per step and the mean force, from one run of the compiled C driver."""
    out = subprocess.run([str(exe), repr(h), repr(t_end)], check=True, capture_output=True,
                         text=True).stdout.split()  # fmt: skip
    return float(out[0]), float(out[1])


def bench_fmpy(fmu: Path, h: float, t_end: float) -> tuple[float, float]:
    """Microseconds per step and the mean force, through fmpy's FMU2Slave."""
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    prefixes = [v.name[:-1] for v in md.modelVariables if v.name.endswith("u")
                and v.causality == "input"]  # "" or "<actuator>."
    vin = [vr[p + n] for p in prefixes for n in ("u", "s", "s_dot")]
    vout = [vr[p + "F"] for p in prefixes]
    s = [float(md.modelVariables[vr[p + "s"]].start) for p in prefixes]
    n = round(t_end / h)
    w = 2 * math.pi * 0.5
    check = 0.0
    t0 = time.process_time()
    for k in range(n):
        t = k * h
        u, v = 0.8 * math.sin(w * t), 0.05 * math.cos(w * t)
        slave.setReal(vin, [x for sa in s for x in (u, sa, v)])
        s = [sa + h * v for sa in s]
        slave.doStep(t, h)
        check += slave.getReal(vout)[0]
    dt = time.process_time() - t0
    slave.terminate()
    slave.freeInstance()
    return dt / n * 1e6, check / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="HydraulicCylinder")
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated time per run (s)")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved runs per figure")
    args = ap.parse_args()
    fmu = fmu_path(args.model)
    print(f"{args.model}: {args.seconds:g} s simulated per C run; "
          + header(args.repeats, WARMUP) + " (us/step)")
    print(f"{'step':>8} {'C us/step [min-max]':>22} {'fmpy us/step [min-max]':>24} {'fmpy/C':>7} "
          f"{'rt factor C':>12}")
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_driver(fmu, Path(tmp))
        for h in (1e-4, 1e-3, 5e-3, 1e-2):
            t_py = min(args.seconds, 20000 * h)
            runs = interleaved({"c": lambda h=h: bench_c(exe, h, args.seconds),
                                "py": lambda h=h, t=t_py: bench_fmpy(fmu, h, t)},
                               args.repeats, WARMUP, key=lambda r: r[0])  # fmt: skip
            c, py = runs["c"], runs["py"]
            mark = "  <- 1 ms" if h == 1e-3 else ""
            print(f"{h * 1e3:6.1f}ms {c.fmt(digits=2):>22} {py.fmt(digits=2):>24} "
                  f"{py.median / c.median:7.1f} {h * 1e6 / c.median:12.0f}{mark}")
            c_mean, py_mean = c.details[0][1], py.details[0][1]
            if abs(c_mean - py_mean) > 1e-6 * max(abs(c_mean), 1.0) and t_py == args.seconds:
                print(f"  warning: mean force differs, C {c_mean} vs fmpy {py_mean}")


if __name__ == "__main__":
    main()
