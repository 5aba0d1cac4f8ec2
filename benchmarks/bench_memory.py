"""Peak memory (RSS) of a run against its length: the two-mass oscillator of
models/oscillator.toml (RK4 substeps of one macro step, 20 ms; every signal recorded every
step), 600 s and 6000 s simulated through ``cosim simulate`` (rows streamed to the run
folder), and the same runs with the rows kept in memory (``run_file`` without a folder) for
contrast. Each run is a process of its own; its peak RSS is the kernel's (``wait4``).

    python benchmarks/bench_memory.py            # 600 s and 6000 s
    python benchmarks/bench_memory.py 60 600     # other lengths (s)
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.paths import load_toml

STEP = 0.02  # s: macro step and RK4 substep
LIMIT = 0.10  # the streamed runs' peaks may differ by this share at most

SYSTEM = """\
connections = ["m2.F -> m1.F", "m1.x1 -> m2.x1", "m1.v1 -> m2.v1"]
[system]
name = "oscillator-long"
[simulation]
step = {step}
algorithm = "gauss-seidel"
extrapolation = 1
[components.m1]
type = "cosim.master.python_components:OscillatorMass1"
parameters = {{ {m1}, max_substep = {step} }}
[components.m2]
type = "cosim.master.python_components:OscillatorMass2"
parameters = {{ {m2}, max_substep = {step} }}
"""


def _system_file(folder: Path) -> Path:
    """The oscillator's masses and springs (from models/oscillator.toml), all signals."""
    data = load_toml("oscillator.toml")[0]["components"]

    def table(name: str) -> str:
        return ", ".join(f"{k} = {v!r}" for k, v in data[name]["parameters"].items())

    path = folder / "oscillator_long.toml"
    path.write_text(SYSTEM.format(step=STEP, m1=table("m1"), m2=table("m2")))
    return path


def _peak(cmd: list[str]) -> tuple[float, float]:
    """Peak RSS (MB) and wall time (s) of the process ``cmd``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{cmd} ended with {proc.returncode}")
    return usage.ru_maxrss / 1024.0, time.perf_counter() - t0


def main(lengths: list[float]) -> None:
    with tempfile.TemporaryDirectory(prefix="bench_memory_") as tmp:
        system = _system_file(Path(tmp))
        streamed, memory = {}, {}
        for stop in lengths:
            out = Path(tmp) / f"run{stop:g}"
            streamed[stop] = _peak([sys.executable, "-m", "cosim", "simulate", str(system),
                                    "--stop", str(stop), "--out", str(out), "-q"])
            rows = sum(1 for _ in (out / "signals.csv").open()) - 1
            print(f"streamed  {stop:7g} s: peak RSS {streamed[stop][0]:6.1f} MB "
                  f"({rows} rows, signals.csv {(out / 'signals.csv').stat().st_size / 1e6:.1f} "
                  f"MB, signals.parquet {(out / 'signals.parquet').stat().st_size / 1e6:.1f} "
                  f"MB, {streamed[stop][1]:.0f} s wall)", flush=True)
            memory[stop] = _peak([sys.executable, "-c", "import sys; from cosim.master.recorder "
                                  "import run_file; run_file(sys.argv[1], stop=float(sys.argv[2]))",
                                  str(system), str(stop)])
            print(f"in memory {stop:7g} s: peak RSS {memory[stop][0]:6.1f} MB "
                  f"({memory[stop][1]:.0f} s wall)", flush=True)
    lo, hi = streamed[min(lengths)][0], streamed[max(lengths)][0]
    print(f"streamed: {max(lengths):g} s / {min(lengths):g} s peak RSS = {hi / lo:.3f} "
          f"(limit {1 + LIMIT:.2f}); in memory: "
          f"{memory[max(lengths)][0] / memory[min(lengths)][0]:.3f}")
    if hi > (1 + LIMIT) * lo:
        raise SystemExit("the streamed run's memory grows with its length")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [600.0, 6000.0])
