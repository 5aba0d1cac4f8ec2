"""Mission throughput: simulated seconds per wall second (real-time factor) of the paper's
first capture (8 s) at full fidelity for macro steps of 2 ms and 5 ms, against the
kinematic-fidelity plant, plus the time spent inside each component's do_step.

    python benchmarks/bench_mission.py [--repeats 3]

The real-time factor comes from uninstrumented runs (the master's own wall clock of the
stepping, set-up excluded): one warm-up of each configuration, then ``--repeats`` rounds of
all configurations in turn, median with min-max. The split by component comes from one
further run with every do_step wrapped in a timer (which costs a few us a call, so it is
kept out of the real-time factor). The capture error is the head's distance from the true
trunk axis at the capture (run.json's ``mission.captures``), not from the laser's target.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.master.component import Component
from cosim.mission import run_mission

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header, interleaved  # noqa: E402

WARMUP = 1

STOP = 8.0


def _timed(totals: dict[str, float]) -> None:
    """Wrap every component class's do_step (and the step of its zero-copy fast path) to
    add its wall time to ``totals``."""

    def timed(name: str, step: Callable[..., bool]) -> Callable[..., bool]:
        def run(*args: float) -> bool:
            t0 = time.perf_counter()
            try:
                return step(*args)
            finally:
                totals[name] += time.perf_counter() - t0

        return run

    def patch(cls: type[Component]) -> None:
        if getattr(cls, "_timed", False):
            return
        cls._timed = True  # type: ignore[attr-defined]
        step = cls.__dict__.get("do_step")
        if step is not None:
            cls.do_step = lambda self, t, h, _s=step: timed(self.name, _s)(self, t, h)
        fast = cls.__dict__.get("fast_step")
        if fast is not None:  # the master's zero-copy path bypasses do_step

            def fast_step(self: Component, y: Any, off: int, _f=fast) -> Any:
                res = _f(self, y, off)
                return None if res is None else (timed(self.name, res[0]), res[1])

            cls.fast_step = fast_step  # type: ignore[method-assign]

    import cosim.control.controller
    import cosim.fmi.fmu
    import cosim.mechanics.component
    import cosim.mission.plant
    import cosim.sensing.component

    for mod in (cosim.control.controller, cosim.fmi.fmu, cosim.mechanics.component,
                cosim.mission.plant, cosim.sensing.component):
        for obj in vars(mod).values():
            if isinstance(obj, type) and issubclass(obj, Component) and obj is not Component:
                patch(obj)


CONFIGS = (("kinematic", 0.002), ("cosim", 0.002), ("cosim", 0.005))


def run_once(fidelity: str, step: float) -> tuple[float, float, Any]:
    """(real-time factor, wall time with set-up (s), the run) of one mission run."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = run_mission(out_dir=tmp, fidelity=fidelity, plots=False,
                          overrides={"simulation.stop_time": STOP, "simulation.step": step})
        wall = time.perf_counter() - t0
    return STOP / run.result.stats.wall_time, wall, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    runs = interleaved({c: (lambda c=c: run_once(*c)) for c in CONFIGS}, args.repeats, WARMUP,
                       key=lambda r: r[0])  # fmt: skip
    totals: dict[str, float] = defaultdict(float)
    _timed(totals)  # from here on every do_step is timed
    split = {}
    for c in CONFIGS:
        totals.clear()
        _, _, run = run_once(*c)
        split[c] = (dict(totals), run.result.stats.wall_time - sum(totals.values()))
    print(f"first {STOP:g} s of the mission; real-time factor: " + header(args.repeats, WARMUP))
    for c in CONFIGS:
        fidelity, step = c
        r = runs[c]
        _, wall, run = r.median_run
        caps = run.result.info.get("mission", {}).get("captures", [])
        axis = ", ".join(f"{k['tree']} {k['axis_error_m']:.3f} m" for k in caps) or "none"
        print(f"{fidelity:9s} H = {step * 1e3:.0f} ms: real-time factor {r.fmt(digits=2)}, "
              f"run {wall:6.2f} s wall (with set-up); capture error to the trunk axis: {axis}")
        per, master = split[c]
        share = ", ".join(f"{k} {v:.2f} s" for k, v in sorted(per.items(), key=lambda x: -x[1]))
        print(f"          in do_step (timed run): {share}; outside do_step (master, "
              f"input/output exchange, recorder) {master:.2f} s")
    base = runs[CONFIGS[1]].median
    print(f"speed-up of 5 ms over 2 ms macro steps: {runs[CONFIGS[2]].median / base:.2f}x; "
          f"kinematic over full fidelity: {runs[CONFIGS[0]].median / base:.1f}x (medians)")


if __name__ == "__main__":
    main()
