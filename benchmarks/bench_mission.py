"""Mission throughput: the real-time factor of the paper's mission at full fidelity for macro
steps of 2 ms and at the default 10 ms (5 ms solver steps; and the kinematic-fidelity plant at
2 ms), and where the time of a macro
step goes (boom solve, read-out, actuator writes, glue; controller
supervisor, kinematics, PID; FMUs; laser ray casting and trunk extraction; master).

    python benchmarks/bench_mission.py [--stop 8] [--repeats 3] [--parts-only] [--step 0.01]
    python benchmarks/bench_mission.py --parts-only --fidelity reduced   # the reduced boom
    python benchmarks/bench_mission.py --whole [--repeats 3] [--fidelity reduced]

CPU time (``time.process_time``), because the machine may be shared: a busy neighbour
slows the wall clock of a run, much less its CPU time. The real-time factor comes from
uninstrumented runs, simulated time over the CPU time of the master's loop (set-up and the
results written afterwards excluded; the whole run's CPU time is the next column): one
warm-up of each configuration, then ``--repeats`` rounds of all configurations in turn,
median with min-max, a row's figures from its median run. The split comes from further
runs (interleaved the same way) with the functions of each part wrapped in an exclusive
CPU timer (a part's time excludes the other parts it calls; the wrappers cost about 1 us a
call, which the master's share absorbs), in us per macro step. The capture error is the
head's distance from the true trunk axis at the capture (run.json's ``mission.captures``).

``--whole``: the whole 60 s mission as a user runs it (``cosim run``, a new process, plots
included), its wall time against the wall time of the master's loop in it (run.json's
``step_stats.wall_time_s``): the start-up and tail outside the loop.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.mission import run_mission

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header, interleaved  # noqa: E402

WARMUP = 1
CONFIGS = (("kinematic", 0.002), ("cosim", 0.002), ("cosim", 0.010))

#: the components' set-up and termination inside Master.run: not in the loop's time
SETUP = "set-up and terminate (not in the loop)"
#: part -> (module, class or None, function names); a name missing in the code is skipped
PARTS: dict[str, tuple[str, str | None, tuple[str, ...]]] = {
    "boom: Exudyn solve": ("cosim.mechanics.model", "BoomModel", ("step",)),
    "boom: readout": ("cosim.mechanics.readout", "Readout", ("readout", "actuators",
                                                          "_law_inputs")),
    "boom: set_actuators, force laws": ("cosim.mechanics.model", "BoomModel",
                                        ("set_actuators", "_set_forces", "_pre_step")),
    "boom: other glue": ("cosim.mechanics.component", "BoomMechanics",
                         ("do_step", "set_inputs", "get_outputs", "set_input_derivatives")),
    "controller: supervisor": ("cosim.control.supervisor", "MissionSupervisor", ("update",)),
    "controller: kinematics": ("cosim.kinematics.boom", "BoomKinematics",
                               ("to_cylinders", "cylinder_jacobian", "cylinder_rates", "frames",
                                "forward", "jacobian", "rates", "limit_rates",
                                "check_cylinders", "cylinder_state", "min_cylinder_rates")),
    "controller: PID": ("cosim.control.pid", "DiscretePID", ("step",)),
    "controller: glue": ("cosim.control.controller", "BoomController",
                         ("do_step", "set_inputs", "get_outputs")),
    "FMUs: doStep (C)": ("cosim.fmi.fmu", "FMUComponent", ("_do_step",)),
    "FMUs: wrapper and ctypes": ("cosim.fmi.fmu", "FMUComponent",
                                 ("set_inputs", "set_input_derivatives", "output_rates",
                                  "evaluate_outputs", "do_step", "get_outputs")),
    "laser: ray casting": ("cosim.sensing.laser", "LaserScanner", ("scan",)),
    "laser: trunk extraction": ("cosim.sensing.component", None, ("extract_trunks",)),
    "laser: glue": ("cosim.sensing.component", "LaserComponent", ("do_step", "set_inputs")),
    SETUP: ("cosim.master.algorithm", "Master", ("initialize", "terminate")),
}
#: the reduced boom's own methods of the same parts (its class overrides BoomModel's)
REDUCED_PARTS: dict[str, tuple[str, str | None, tuple[str, ...]]] = {
    "boom: Exudyn solve": ("cosim.mechanics.reduced", "ReducedBoomModel", ("step",)),
    "boom: readout": ("cosim.mechanics.reduced", "ReducedBoomModel",
                      ("readout", "actuators", "_law_inputs")),
    "boom: set_actuators, force laws": ("cosim.mechanics.reduced", "ReducedBoomModel",
                                        ("set_actuators", "_set_forces", "_update_macro")),
}
LOOP = ("cosim.master.algorithm", "Master", "run")
#: the parts that are compiled code: Exudyn's solver steps and the FMUs' own integration
FLOOR = ("boom: Exudyn solve", "FMUs: doStep (C)")


class PartTimer:
    """Exclusive CPU time per part: each wrapped call adds its time less that of the
    wrapped calls inside it."""

    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.calls = 0  # wrapped calls (each costs the caller about overhead() s)
        self._stack: list[float] = []
        self._undo: list[tuple[Any, str, Any]] = []

    def wrap(self, owner: Any, name: str, part: str) -> None:
        fn = owner.__dict__.get(name) if isinstance(owner, type) else getattr(owner, name, None)
        if fn is None:
            return
        clock, stack, total = time.process_time, self._stack, self.total

        def timed(*args: Any, **kwargs: Any) -> Any:
            self.calls += 1
            t0 = clock()
            stack.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                spent = clock() - t0
                total[part] += spent - stack.pop()
                if stack:
                    stack[-1] += spent

        self._undo.append((owner, name, fn))
        setattr(owner, name, timed)

    def install(self) -> None:
        import importlib

        for part, (module, cls, names) in [*PARTS.items(), *REDUCED_PARTS.items()]:
            mod = importlib.import_module(module)
            owner = getattr(mod, cls) if cls else mod
            for n in names:
                self.wrap(owner, n, part)
        module, cls, name = LOOP
        self.wrap(getattr(importlib.import_module(module), cls), name, "master bookkeeping")

    def remove(self) -> None:
        for owner, name, fn in reversed(self._undo):
            setattr(owner, name, fn)
        self._undo.clear()

    @staticmethod
    def overhead(n: int = 100_000) -> float:
        """CPU time (s) a wrapped call costs beyond the call itself (median of 5)."""

        class Probe:
            def f(self) -> None:
                pass

        probe, timer = Probe(), PartTimer()

        def median_time() -> float:
            runs = []
            for _ in range(5):
                t0 = time.process_time()
                for _ in range(n):
                    probe.f()
                runs.append(time.process_time() - t0)
            return sorted(runs)[2]

        bare = median_time()
        timer.wrap(Probe, "f", "probe")
        wrapped = median_time()
        timer.remove()
        return max(0.0, (wrapped - bare) / n)


def _loop_clock() -> tuple[dict[str, float], Callable[[], None]]:
    """CPU time of the master's loop: Master.run less Master.initialize (the components'
    set-up: FMU unzip, library loading, the boom's statics) and less terminate (one wrapper
    around each: no per-step cost)."""
    import cosim.master.algorithm as alg

    spent = {"loop": 0.0, "setup": 0.0}
    saved = {name: getattr(alg.Master, name) for name in ("run", "initialize", "terminate")}

    def clocked(name: str, sign: float) -> Callable[..., Any]:
        fn = saved[name]

        def timed(self: Any, *args: Any, **kwargs: Any) -> Any:
            t0 = time.process_time()
            try:
                return fn(self, *args, **kwargs)
            finally:
                dt = time.process_time() - t0
                spent["loop"] += sign * dt
                if sign < 0:
                    spent["setup"] += dt
        return timed

    alg.Master.run = clocked("run", 1.0)  # type: ignore[method-assign]
    alg.Master.initialize = clocked("initialize", -1.0)  # type: ignore[method-assign]
    alg.Master.terminate = clocked("terminate", -1.0)  # type: ignore[method-assign]

    def undo() -> None:
        for name, fn in saved.items():
            setattr(alg.Master, name, fn)

    return spent, undo


def run_once(fidelity: str, step: float, stop: float,
             timer: PartTimer | None = None) -> dict[str, Any]:
    """One mission run: real-time factor (loop CPU time), CPU time of the whole run, steps,
    the run and (with ``timer``) its parts."""
    spent, undo = _loop_clock()
    if timer is not None:
        timer.total.clear()
        timer.calls = 0
        timer.install()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.process_time()
            run = run_mission(out_dir=tmp, fidelity=fidelity, plots=False, refine=False,
                              overrides={"simulation.stop_time": stop, "simulation.step": step})
            whole = time.process_time() - t0
    finally:
        if timer is not None:
            timer.remove()
        undo()
    parts = dict(timer.total) if timer is not None else {}
    return {"rtf": stop / spent["loop"], "cpu": whole, "loop": spent["loop"],
            "steps": run.result.stats.steps, "run": run, "parts": parts,
            "calls": timer.calls if timer is not None else 0}


def whole_run(out: str, fidelity: str = "cosim") -> tuple[float, float, float, float]:
    """Wall time (s) of ``cosim run`` (the 60 s mission with plots, a new process), the
    wall time of the master's loop inside it, the process's CPU time (s; its drawing
    processes' included) and the simulated time (s)."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim", "run", "--out", out, "--overwrite",
                    "--quiet", "--fidelity", fidelity], check=True)
    whole = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    run = json.loads((Path(out) / "run.json").read_text())
    return whole, run["step_stats"]["wall_time_s"], cpu, run["t_end_s"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=8.0, help="simulated time (s), default 8")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--parts-only", action="store_true", help="only the split (cosim runs)")
    ap.add_argument("--fidelity", choices=("cosim", "reduced", "kinematic"), default="cosim",
                    help="the boom of the split, of --step's runs and of --whole's (default: "
                    "cosim; kinematic: --whole only)")
    ap.add_argument("--step", type=float, action="append",
                    help="only the full-fidelity runs at this macro step (s); repeatable")
    ap.add_argument("--whole", action="store_true",
                    help="only the whole 60 s mission as `cosim run`: wall time outside the loop")
    args = ap.parse_args()
    if args.whole:
        with tempfile.TemporaryDirectory() as tmp:
            runs = [whole_run(tmp, args.fidelity) for _ in range(args.repeats)]
        for whole, loop, cpu, t_end in runs:
            print(f"cosim run --fidelity {args.fidelity} ({t_end:.2f} s simulated, plots): "
                  f"{whole:.2f} s wall, the loop {loop:.2f} s: {whole - loop:.2f} s outside the "
                  f"loop; {cpu:.2f} s CPU: real-time factor {t_end / cpu:.1f} (CPU), "
                  f"{t_end / whole:.1f} (wall)")
        print(f"median outside the loop: {sorted(w - lo for w, lo, *_ in runs)[len(runs) // 2]:.2f}"
              f" s; median whole-run real-time factor (CPU): "
              f"{sorted(t / c for *_, c, t in runs)[len(runs) // 2]:.1f}")
        return
    stop = args.stop
    configs = (CONFIGS if not args.step and args.fidelity == "cosim"
               else tuple((args.fidelity, h) for h in args.step or (0.002, 0.010)))
    print(f"first {stop:g} s of the mission; CPU time; " + header(args.repeats, WARMUP))
    if not args.parts_only:
        runs = interleaved({c: (lambda c=c: run_once(*c, stop)) for c in configs},
                           args.repeats, WARMUP, key=lambda r: r["rtf"])
        for c in configs:
            r = runs[c]
            m = r.median_run
            caps = m["run"].result.info.get("mission", {}).get("captures", [])
            axis = ", ".join(f"{k['tree']} {k['axis_error_m']:.3f} m" for k in caps) or "none"
            print(f"{c[0]:9s} H = {c[1] * 1e3:.0f} ms: real-time factor {r.fmt(digits=2)} "
                  f"(loop {m['loop']:.2f} s CPU, whole run {m['cpu']:.2f} s CPU, set-up and "
                  f"results {m['cpu'] - m['loop']:.2f} s); capture error to the trunk axis: "
                  f"{axis}")
        if configs is CONFIGS:
            base = runs[CONFIGS[1]].median
            print(f"speed-up of 10 ms over 2 ms macro steps: {runs[CONFIGS[2]].median / base:.2f}"
                  f"x; kinematic over full fidelity: {runs[CONFIGS[0]].median / base:.1f}x "
                  "(medians)")
    timer = PartTimer()
    cosim = [c for c in configs if c[0] != "kinematic"]
    split = interleaved({c: (lambda c=c: run_once(*c, stop, timer)) for c in cosim},
                        args.repeats, 0, key=lambda r: r["loop"])
    print("\nus per macro step by part (exclusive CPU time, timed runs; median run of "
          f"{args.repeats}):")
    print(f"{'part':32s}" + "".join(f"{f'H = {c[1] * 1e3:.0f} ms':>12s}" for c in cosim))
    rows = {c: split[c].median_run for c in cosim}
    for part in [*PARTS, "master bookkeeping"]:
        if part == SETUP:
            continue
        us = [rows[c]["parts"].get(part, 0.0) / rows[c]["steps"] * 1e6 for c in cosim]
        print(f"{part:32s}" + "".join(f"{x:12.1f}" for x in us))
    cost = PartTimer.overhead()
    us = [rows[c]["calls"] * cost / rows[c]["steps"] * 1e6 for c in cosim]
    print(f"{'timers themselves (estimate)':32s}" + "".join(f"{x:12.1f}" for x in us))
    us = [rows[c]["loop"] / rows[c]["steps"] * 1e6 for c in cosim]
    print(f"{'total (timed)':32s}" + "".join(f"{x:12.1f}" for x in us))
    floor = [sum(rows[c]["parts"].get(p, 0.0) for p in FLOOR) / rows[c]["steps"] * 1e6
             for c in cosim]  # fmt: skip
    print(f"{'compiled floor (' + ' + '.join(p.split(': ')[1] for p in FLOOR) + ')':32s}"
          + "".join(f"{x:12.1f}" for x in floor))
    print("real-time factor with no Python at all (the floor alone): "
          + ", ".join(f"{c[1] / (x * 1e-6):.1f} at {c[1] * 1e3:.0f} ms"
                      for c, x in zip(cosim, floor, strict=True)))
    print(f"each timed call costs about {cost * 1e6:.2f} us, inside the parts above (mostly in "
          "the caller's, often the master's); the components' set-up and terminate inside "
          "Master.run, "
          + ", ".join(f"{rows[c]['parts'].get(SETUP, 0.0):.2f} s" for c in cosim)
          + ", are not in the loop's time")


if __name__ == "__main__":
    main()
