"""Mission throughput: simulated seconds per wall second (real-time factor) of the paper's
first capture (8 s) at full fidelity for macro steps of 2 ms and 5 ms, against the
kinematic-fidelity plant, plus the time spent inside each component's do_step.

    python benchmarks/bench_mission.py
"""

from __future__ import annotations

import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from cosim.master.component import Component
from cosim.mission import run_mission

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


def main() -> None:
    totals: dict[str, float] = defaultdict(float)
    _timed(totals)
    rows = []
    for fidelity, step in (("kinematic", 0.002), ("cosim", 0.002), ("cosim", 0.005)):
        totals.clear()
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run = run_mission(out_dir=tmp, fidelity=fidelity, plots=False,
                              overrides={"simulation.stop_time": STOP,
                                         "simulation.step": step})
            wall = time.perf_counter() - t0
        master = run.result.stats.wall_time - sum(totals.values())
        rows.append((fidelity, step, wall, STOP / run.result.stats.wall_time, dict(totals),
                     master, run.supervisor.capture_errors))
    for fidelity, step, wall, rtf, per, master, err in rows:
        print(f"{fidelity:9s} H = {step * 1e3:.0f} ms: run {wall:6.2f} s wall (with set-up), "
              f"real-time factor {rtf:5.2f}, capture error {err[0] if err else float('nan'):.3f} m")
        share = ", ".join(f"{k} {v:.2f} s" for k, v in sorted(per.items(), key=lambda x: -x[1]))
        print(f"          in do_step: {share}; outside do_step (master, input/output "
              f"exchange, recorder) {master:.2f} s")
    base = rows[1][3]
    print(f"speed-up of 5 ms over 2 ms macro steps: {rows[2][3] / base:.2f}x; "
          f"kinematic over full fidelity: {rows[0][3] / base:.1f}x")


if __name__ == "__main__":
    main()
