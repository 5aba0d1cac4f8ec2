"""Study throughput: cases per minute on 1 and 2 local worker processes, on a local Dask
cluster of 2 workers, and the cost of resuming a finished study.

Cases are kinematic missions of ``--stop`` seconds (default 10), so the figure is the
study machinery's plus the mission's set-up, not the full-fidelity hydraulics (those
take 15-25 s a case alone). Wall time on a shared machine: read the ratios.

    python benchmarks/bench_studies.py [--cases 8] [--stop 10] [--repeats 2]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from _timing import header, interleaved

from cosim.studies.mission import mission_case, mission_fingerprint
from cosim.studies.plans import Sweep
from cosim.studies.sweep import run_sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    sweep = Sweep({"control.vel": {"min": 0.4, "max": 0.9}}, mode="lhs", samples=args.cases,
                  seed=1, fixed={"fidelity": "kinematic", "simulation.stop_time": args.stop})
    root = Path(tempfile.mkdtemp(prefix="bench_studies_"))

    def study(executor: str, workers: int, keep: str | None = None) -> float:
        out = root / (keep or f"{executor}{workers}")
        if keep is None:
            shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        res = run_sweep(mission_case, sweep, out, workers=workers, executor=executor,
                        fingerprint=mission_fingerprint)
        wall = time.perf_counter() - t0
        assert len(res.rows) == args.cases and not res.failed, res.failed
        return wall

    variants = {"process x1": lambda: study("process", 1),
                "process x2": lambda: study("process", 2)}
    try:
        import dask.distributed  # noqa: F401

        variants["dask x2 (local cluster)"] = lambda: study("dask", 2)
    except ImportError:
        pass
    runs = interleaved(variants, args.repeats, warmup=0)
    print(f"{args.cases} kinematic missions of {args.stop:g} s; {header(args.repeats, 0)}")
    base = runs["process x1"].median
    for name, r in runs.items():
        print(f"  {name:24s} {r.fmt(' s')} wall, {60 * args.cases / r.median:.1f} cases/min, "
              f"{base / r.median:.2f}x of 1 worker")
    study("process", 2, keep="resume")
    t = study("process", 2, keep="resume")
    print(f"  resume of the finished study: {t:.2f} s ({args.cases} cases skipped by key)")
    shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
