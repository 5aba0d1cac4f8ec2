"""The ``cosim`` command line: ``cosim run``, ``cosim fmus build``, ``cosim sweep`` ...

Every user-facing failure (a :class:`cosim.errors.CosimError` or ``ValueError``) is printed
as one line on stderr with exit code 2, never as a traceback. A run's exit code is its
status's (:mod:`cosim.status`): 0 completed, 1 completed-with-violations, 3 unstable,
4 failed, 5 incomplete; a sweep's is that of its worst case.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from cosim.errors import CosimError, RunError
from cosim.status import BAD_INPUT_EXIT, exit_code


def _cmd_run(args: argparse.Namespace) -> int:
    from cosim.mission import run_mission

    overrides = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise CosimError(f"--set {item!r} must be written key=value, e.g. control.vel=0.8")
        overrides[key.strip()] = _parse_value(value.strip())
    run = run_mission(scenario=args.scenario, out_dir=args.out, macro_step=args.step,
                      fidelity=args.fidelity, overrides=overrides, on_unstable=args.on_unstable)
    st = run.result.stats
    _print_findings(run.result.info.get("violations", []), run.result.warnings)
    print(f"mission {run.result.status}: {len(run.supervisor.events)} events, "
          f"{st.steps} macro steps in {st.wall_time:.1f} s wall; results, report.md and plots "
          f"in {run.folder}")
    return exit_code(run.result.status)


def _print_findings(violations: list[str], warnings: list[str]) -> None:
    for v in violations:
        print(f"cosim: violation: {v}", file=sys.stderr)
    for w in warnings:
        print(f"cosim: warning: {w}", file=sys.stderr)


def _parse_value(text: str) -> object:
    """A ``--set`` value: a number or TOML-like literal where possible, else the string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _cmd_sweep(args: argparse.Namespace) -> int:
    from cosim.studies.mission import mission_case
    from cosim.studies.sweep import Sweep, run_sweep

    sweep = Sweep.from_toml(args.sweep)
    res = run_sweep(mission_case, sweep, args.out, workers=args.workers,
                    executor="dask" if args.dask is not None else args.executor,
                    dask_address=args.dask or None)
    counts = ", ".join(f"{n} {s}" for s, n in res.counts().items())
    print(f"{len(res.rows)} cases ({counts}); table in {res.path}")
    return exit_code(res.status)


def _cmd_fmus_build(args: argparse.Namespace) -> int:
    from cosim.hydraulics.build import build_all

    for path in build_all(force=args.force):
        print(f"built {path}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from cosim.master.recorder import run_file

    res = run_file(args.system, out_dir=args.out, stop=args.stop, step=args.step,
                   on_unstable=args.on_unstable, raise_on_failure=False)
    _print_findings([], res.warnings)
    if res.failure:
        print(f"cosim: {res.status}: {res.failure}", file=sys.stderr)
        if not res.stats.steps and res.status == "failed":
            return BAD_INPUT_EXIT  # nothing ran: a component refused its inputs
    print(f"{res.status}: results written to {res.folder} ({res.stats.steps} macro steps, "
          f"t = {res.stats.t_end:g} s)")
    return exit_code(res.status)


_ON_UNSTABLE_HELP = ("when a watchdog check trips: stop the run (default) or warn and go on; "
                     "the status is 'unstable' (exit 3) either way")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cosim`` command."""
    p = argparse.ArgumentParser(prog="cosim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the paper's mission (capture/fell/drag/process/move)")
    run.add_argument("--scenario", default="mission.toml", help="scenario TOML (models/ name)")
    run.add_argument("--out", default="runs/mission", help="run folder for results and plots")
    run.add_argument("--step", type=float, default=None, help="macro step in s (override)")
    run.add_argument("--fidelity", choices=("cosim", "kinematic"), default=None,
                     help="cosim: Exudyn boom + hydraulic FMUs; kinematic: ideal actuators")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario value, e.g. --set control.vel=0.8 (repeatable)")
    run.add_argument("--on-unstable", choices=("stop", "warn"), default=None,
                     help=_ON_UNSTABLE_HELP)
    run.set_defaults(func=_cmd_run)

    simu = sub.add_parser("simulate", help="run a system TOML file through the master")
    simu.add_argument("system", help="system TOML file (path or models/ name)")
    simu.add_argument("--out", default="runs/simulate", help="run folder (signals.csv, run.json)")
    simu.add_argument("--stop", type=float, default=None, help="stop time in s (override)")
    simu.add_argument("--step", type=float, default=None, help="macro step in s (override)")
    simu.add_argument("--on-unstable", choices=("stop", "warn"), default=None,
                      help=_ON_UNSTABLE_HELP)
    simu.set_defaults(func=_cmd_simulate)

    sw = sub.add_parser("sweep", help="run a design study: a mission per parameter case")
    sw.add_argument("sweep", help="sweep TOML ([parameters] name = [values], [fixed])")
    sw.add_argument("--out", default="runs/sweep", help="folder for results.csv and cases")
    sw.add_argument("--workers", type=int, default=None, help="parallel workers")
    sw.add_argument("--executor", choices=("process", "thread", "serial"), default="process")
    sw.add_argument("--dask", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run on Dask: a scheduler address, or none for a local cluster")
    sw.set_defaults(func=_cmd_sweep)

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
    except RunError as exc:  # the run started: its results are written
        print(f"cosim: {exc.status}: {exc}", file=sys.stderr)
        return exit_code(exc.status) if exc.started else BAD_INPUT_EXIT
    except (CosimError, ValueError, FileNotFoundError) as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
