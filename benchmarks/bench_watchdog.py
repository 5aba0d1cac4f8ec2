"""Cost of the run-time checks and the recorder in the master's loop, on the mission at
full fidelity (first capture, 8 s at 2 ms and 5 ms macro steps): microseconds per macro step
spent in ``Watchdog.record`` (including its checks every window) and in
``Recorder.record`` (rows every 20 ms with the min/max envelopes of the bonded hydraulic
signals), each measured around the call, less the cost of the timing itself; and the
wall time per macro step of the whole run with and without the watchdog.

    python benchmarks/bench_watchdog.py
"""

from __future__ import annotations

import time

from cosim.master.algorithm import Master, MasterOptions
from cosim.master.recorder import Recorder
from cosim.master.watchdog import Observers, Watchdog
from cosim.mission.assembly import build_mission_system
from cosim.mission.scenario import load_scenario

STOP = 8.0


class Timed:
    """Observer wrapper adding the wall time of ``inner.record`` to ``total``."""

    def __init__(self, inner: object) -> None:
        self.inner, self.total, self.calls = inner, 0.0, 0

    def record(self, t: float, y) -> None:
        t0 = time.perf_counter()
        self.inner.record(t, y)
        self.total += time.perf_counter() - t0
        self.calls += 1


class Nothing:
    def record(self, t: float, y) -> None:
        pass


def run(watchdog: bool, step: float) -> dict[str, float]:
    sc = load_scenario("mission.toml").with_overrides({"simulation.step": step})
    system, _, _ = build_mission_system(sc, "cosim")
    master = Master(system, MasterOptions(step=step, algorithm="gauss-seidel",
                                          coupling=sc["simulation"].get("coupling",
                                                                        "consistent")))
    rec = Timed(Recorder(master, None, 0.02))
    empty = Timed(Nothing())
    observers = [rec, empty]
    dog = None
    if watchdog:
        dog = Timed(Watchdog(master))
        observers.append(dog)
    t0 = time.perf_counter()
    stats = master.run(0.0, STOP, Observers(*observers))
    wall = time.perf_counter() - t0
    if dog is not None:
        dog.inner.finish()
    n = stats.steps
    timing = empty.total / empty.calls
    out = {"wall_us_per_step": wall / n * 1e6,
           "recorder_us_per_step": (rec.total / rec.calls - timing) * 1e6}
    if dog is not None:
        out["watchdog_us_per_step"] = (dog.total / dog.calls - timing) * 1e6
    return out


def main() -> None:
    for step in (0.002, 0.005):
        for watchdog in (False, True, False, True):
            res = run(watchdog, step)
            print(f"{step * 1e3:g} ms, watchdog {'on ' if watchdog else 'off'}: "
                  + ", ".join(f"{k} {v:.2f}" for k, v in res.items()))


if __name__ == "__main__":
    main()
