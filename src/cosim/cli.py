"""The ``cosim`` command line: ``cosim run``, ``cosim fmus build``, ``cosim sweep`` ...

Every user-facing failure (a :class:`cosim.errors.CosimError` or ``ValueError``) is printed
as one line on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from cosim.errors import CosimError


def _cmd_run(args: argparse.Namespace) -> int:
    from cosim.mission import run_mission

    out = run_mission(scenario=args.scenario, out_dir=args.out, macro_step=args.step)
    print(f"results written to {out}")
    return 0


def _cmd_fmus_build(args: argparse.Namespace) -> int:
    from cosim.hydraulics.build import build_all

    for path in build_all(force=args.force):
        print(f"built {path}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from cosim.master.recorder import run_file

    res = run_file(args.system, out_dir=args.out, stop=args.stop, step=args.step)
    print(f"results written to {res.folder} ({res.stats.steps} macro steps)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cosim`` command."""
    p = argparse.ArgumentParser(prog="cosim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the paper's mission (capture/fell/drag/process/move)")
    run.add_argument("--scenario", default="mission.toml", help="scenario TOML (models/ name)")
    run.add_argument("--out", default="runs/mission", help="run folder for results and plots")
    run.add_argument("--step", type=float, default=None, help="macro step in s (override)")
    run.set_defaults(func=_cmd_run)

    simu = sub.add_parser("simulate", help="run a system TOML file through the master")
    simu.add_argument("system", help="system TOML file (path or models/ name)")
    simu.add_argument("--out", default="runs/simulate", help="run folder (signals.csv, run.json)")
    simu.add_argument("--stop", type=float, default=None, help="stop time in s (override)")
    simu.add_argument("--step", type=float, default=None, help="macro step in s (override)")
    simu.set_defaults(func=_cmd_simulate)

    fmus = sub.add_parser("fmus", help="hydraulic FMUs")
    fsub = fmus.add_subparsers(dest="fmus_command", required=True)
    fb = fsub.add_parser("build", help="compile fmus/<Model>/ C sources into fmus/<Model>.fmu")
    fb.add_argument("--force", action="store_true", help="rebuild even when up to date")
    fb.set_defaults(func=_cmd_fmus_build)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except (CosimError, ValueError, FileNotFoundError) as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
