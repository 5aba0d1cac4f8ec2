"""``cosim fmus``: build our hydraulic FMUs from their C sources, describe an FMU, and run
the standard cylinder test on a vendor's FMU."""

from __future__ import annotations

import argparse
from pathlib import Path


def cmd_fmus_build(args: argparse.Namespace) -> int:
    from cosim.hydraulics.build import build_all, fmu_file, models

    def stamp(p: Path) -> float | None:
        return p.stat().st_mtime_ns if p.is_file() else None

    try:
        before = {str(fmu_file(m, v)): stamp(fmu_file(m, v)) for m in models()
                  for v in ("2.0", "3.0")}
    except Exception:  # noqa: BLE001 - only for the message; build_all reports real errors
        before = {}
    for path in build_all(force=args.force):
        state = "built" if stamp(path) != before.get(str(path), -1) else "up to date"
        print(f"{state}: {path}")
    return 0


def cmd_fmus_info(args: argparse.Namespace) -> int:
    from cosim.fmi.info import describe

    print(describe(args.fmu))
    return 0


def cmd_fmus_check(args: argparse.Namespace) -> int:
    from cosim.hydraulics.check import check_cylinder
    from cosim.paths import load_toml

    spec = load_toml(args.map, "port map file")[0] if args.map else {}
    findings = check_cylinder(args.fmu, spec.get("port_map"), spec.get("units"),
                              spec.get("parameters"), spec.get("stroke"))  # fmt: skip
    for f in findings:
        print(f)
    return 0 if all(f.ok for f in findings) else 1
