"""Convergence of the whole mission in the macro step: every run against a small-step run.

For each macro step (and coupling scheme) the full-fidelity mission is run and compared on
the recorder's 20 ms grid with the reference run (default 1 ms with 0.5 ms solver steps,
consistent coupling; our own code at a finer step, not an independent reference):
head position (max |dx|, m), joint angles (max, rad / m), cap and rod pressures of every
cylinder (max error relative to that cylinder's peak reference pressure), net cylinder work
per bond (relative to the reference's), event times (max shift, s), the run's status and
its real-time factor, and the spread (standard deviation after 1.5 s) of each cylinder's
rate on the recorder's rows against the reference's: the 20 ms rows sample the extension's
28 Hz stick-slip at phases spread over its period, so the spread measures its amplitude at
any macro step. The watchdog warns instead of stopping a run, so its status shows.
Runs go in parallel processes.

    python benchmarks/bench_mission_convergence.py                      # 1 ms vs 2, 5, 10 ms
    python benchmarks/bench_mission_convergence.py --steps 0.002 0.005 --ref 0.0005
    python benchmarks/bench_mission_convergence.py --coupling predicted --stop 40
    python benchmarks/bench_mission_convergence.py --steps 0.005 0.01 --force-laws on off
"""

from __future__ import annotations

import argparse
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ACTUATORS = ("pitch", "slew", "main", "jib", "ext")


def run(step: float, coupling: str, stop: float, folder: str, force_laws: bool = True,
        solver_step: float | None = None) -> dict[str, Any]:
    """One mission; what the comparison needs (picklable)."""
    from cosim.mission import run_mission

    out = Path(folder) / f"{coupling}_{force_laws}_{step:g}_{solver_step}"
    label = coupling if force_laws else f"{coupling}, no force laws"
    overrides = {"simulation.stop_time": stop, "simulation.coupling": coupling,
                 "simulation.force_laws": force_laws}
    if solver_step is not None:
        label += f", solver step {solver_step * 1e3:g} ms"
        overrides["simulation.solver_step"] = solver_step
    try:
        mission = run_mission(out_dir=out, macro_step=step, plots=False, on_unstable="warn",
                              refine=False, overrides=overrides)
        result, failure = mission.result, None
        events = [(e.t, e.message.split(":")[0]) for e in mission.supervisor.events]
    except Exception as exc:  # noqa: BLE001 - a failed case is a row of the table
        return {"step": step, "coupling": label, "failure": str(exc)}
    rec = result.recorder
    names = ["boom.head_x", "boom.head_y", "boom.head_z"] + [f"boom.q{i}" for i in range(1, 6)]
    names += [f"cyl_{a}.{p}" for a in ACTUATORS for p in ("p_A", "p_B")]
    names += [f"boom.s_dot_{a}" for a in ACTUATORS]
    return {
        "step": step, "coupling": label, "failure": failure or result.failure,
        "status": result.info.get("status"), "time": rec.time,
        "signals": {n: rec[n] for n in names}, "events": events,
        "work": {e["bond"]: e["hydraulics_work_J"] for e in result.energy},
        "residual_abs": {e["bond"]: e["residual_abs_J"] for e in result.energy},
        "rtf": result.stats.as_dict(0.0)["real_time_factor"],
    }


def compare(case: dict[str, Any], ref: dict[str, Any]) -> dict[str, Any]:
    """Errors of ``case`` against ``ref`` on the common recorder grid."""
    n = min(case["time"].size, ref["time"].size)
    s, r = case["signals"], ref["signals"]
    head = np.sqrt(sum((s[f"boom.head_{c}"][:n] - r[f"boom.head_{c}"][:n]) ** 2 for c in "xyz"))
    q = max(np.max(np.abs(s[f"boom.q{i}"][:n] - r[f"boom.q{i}"][:n])) for i in range(1, 6))
    p = {a: max(np.max(np.abs(s[f"cyl_{a}.{x}"][:n] - r[f"cyl_{a}.{x}"][:n]))
                / np.max(np.abs(r[f"cyl_{a}.{x}"])) for x in ("p_A", "p_B"))
         for a in ACTUATORS}  # fmt: skip
    work = {b: (w - ref["work"][b]) / max(abs(ref["work"][b]), 1.0)
            for b, w in case["work"].items()}  # fmt: skip
    same = [e[1] for e in case["events"]] == [e[1] for e in ref["events"]]
    shift = (max(abs(a[0] - b[0]) for a, b in zip(case["events"], ref["events"], strict=True))
             if same else float("inf"))  # fmt: skip
    t = case["time"][:n]
    spread = {a: float(np.std(s[f"boom.s_dot_{a}"][:n][t > 1.5])
                       / np.std(r[f"boom.s_dot_{a}"][:n][t > 1.5])) for a in ACTUATORS}
    return {"head_mm": 1e3 * float(np.max(head)), "q": float(q), "p": p, "work": work,
            "event_shift_s": shift, "spread": spread}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=float, nargs="+", default=[0.002, 0.005, 0.01])
    ap.add_argument("--ref", type=float, default=0.001, help="reference macro step (s)")
    ap.add_argument("--ref-solver-step", type=float, default=0.0005,
                    help="the reference's solver step at most (s; default 0.5 ms, the step "
                    "ladder's finest rung: solver steps at half the macro step)")
    ap.add_argument("--coupling", nargs="+", default=["consistent"])
    ap.add_argument("--force-laws", nargs="+", choices=["on", "off"], default=["on"],
                    help="the mechanics follows friction and end stops at its solver steps")
    ap.add_argument("--solver-step", type=float, default=None,
                    help="the boom's solver step at most (s) of the compared runs")
    ap.add_argument("--stop", type=float, default=60.0, help="stop time (s)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(args.workers) as pool:
        jobs = [(args.ref, "consistent", True)] + [
            (h, c, f == "on") for c in args.coupling for f in args.force_laws for h in args.steps]
        futures = [pool.submit(run, h, c, args.stop, tmp, f,
                               args.ref_solver_step if k == 0 else args.solver_step)
                   for k, (h, c, f) in enumerate(jobs)]
        results = [f.result() for f in futures]
    ref, cases = results[0], results[1:]
    if ref.get("failure"):
        raise SystemExit(f"reference run failed: {ref['failure']}")
    print(f"reference: {args.ref * 1e3:g} / {args.ref_solver_step * 1e3:g} ms, consistent, "
          f"{args.stop:g} s, status "
          f"{ref['status']}, real-time factor {ref['rtf']:.2f}; net cylinder work (kJ): "
          + ", ".join(f"{b.split('.')[1]} {w / 1e3:.2f}" for b, w in ref["work"].items()))
    print("| step (ms) | coupling | status | RTF | head (mm) | joints (rad/m) | events (s) | "
          "worst pressure (% of peak) | worst net work (%) | sum |residual| (kJ) | "
          "rate spread / ref. (ext, pitch, main) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for case in cases:
        if case.get("failure") and "time" not in case:
            print(f"| {case['step'] * 1e3:g} | {case['coupling']} | failed: "
                  f"{case['failure'][:60]} | | | | | | | | |")
            continue
        e = compare(case, ref)
        pa, pw = max(e["p"], key=e["p"].get), max(e["work"], key=lambda b: abs(e["work"][b]))
        print(f"| {case['step'] * 1e3:g} | {case['coupling']} | {case['status']} | "
              f"{case['rtf']:.2f} | {e['head_mm']:.2f} | {e['q']:.2e} | "
              f"{e['event_shift_s']:.3f} | {100 * e['p'][pa]:.2f} ({pa}) | "
              f"{100 * e['work'][pw]:+.2f} ({pw.split('.')[1]}) | "
              f"{sum(case['residual_abs'].values()) / 1e3:.3f} | "
              + ", ".join(f"{e['spread'][a]:.2f}" for a in ("ext", "pitch", "main")) + " |")


if __name__ == "__main__":
    main()
