"""The mission with the main cylinder swapped for the third-party test FMU
(tests/data/vendor_cylinder, swapped through hydraulics.toml alone) against our FMU: status,
joint and force differences, run times.

    python benchmarks/bench_vendor_fmu.py [--stop 60] [--isolate]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_vendor_fmu import MAP, _hydraulics  # noqa: E402
from vendor_fmus import build_test_fmu  # noqa: E402

from cosim.mission import run_mission  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0)
    ap.add_argument("--isolate", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        fmu = build_test_fmu("VendorCylinder", tmp, "vendor_cylinder")
        hyd = _hydraulics(tmp, fmu, MAP + ("\nisolate = true" if args.isolate else ""))
        common = {"simulation.stop_time": args.stop}
        t0 = time.perf_counter()
        ours = run_mission(out_dir=tmp / "ours", plots=False, overrides=common)
        t1 = time.perf_counter()
        theirs = run_mission(out_dir=tmp / "theirs", plots=False,
                             overrides={**common, "machine.hydraulics": str(hyd)})
        t2 = time.perf_counter()
    r1, r2 = ours.result.recorder, theirs.result.recorder
    print(f"status: ours {ours.result.info['status']}, vendor {theirs.result.info['status']}; "
          f"run time {t1 - t0:.1f} s / {t2 - t1:.1f} s")
    for sig in ("boom.q1", "boom.q2", "boom.q3", "boom.q4", "boom.q5", "cyl_main.F",
                "cyl_main.p_A", "cyl_main.p_B"):
        a, b = r1[sig], r2[sig]
        n = min(len(a), len(b))
        d = float(np.max(np.abs(a[:n] - b[:n])))
        print(f"{sig:13s} max |diff| {d:.4g} (range {np.ptp(a):.4g}, peak {np.max(np.abs(a)):.4g})")


if __name__ == "__main__":
    main()
