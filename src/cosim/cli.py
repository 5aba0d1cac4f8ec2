"""The cosim command line: co-simulate the harvester boom, any system file, or a sweep.

Every user-facing failure (a bad option, file, parameter or FMU) is printed as one line on
stderr naming the input and the fix, with exit code 2, never as a traceback; options are
checked before any simulation starts. A run's exit code is its status's
(:mod:`cosim.status`): 0 completed, 1 completed-with-violations, 3 unstable, 4 failed,
5 incomplete; a sweep's is that of its worst case.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from cosim import __version__
from cosim.commands.check import cmd_check
from cosim.commands.compare import cmd_compare
from cosim.commands.fmus import cmd_fmus_build, cmd_fmus_check, cmd_fmus_info
from cosim.commands.output import (
    BAD_PATH,
    PIPE_CLOSED_EXIT,
    bad_path,
    one_line,
    stdout_closed,
)
from cosim.commands.run import cmd_run
from cosim.commands.simulate import cmd_simulate
from cosim.commands.sweep import cmd_sweep
from cosim.commands.values import (
    frame_size,
    port_number,
    positive_float,
    positive_int,
    positive_number,
)
from cosim.commands.view import cmd_view
from cosim.errors import CosimError, RunError
from cosim.status import BAD_INPUT_EXIT, FAILED, exit_code

_EPILOG_STATUS = ("exit codes: 0 completed, 1 completed-with-violations, 2 bad input, "
                  "3 unstable, 4 failed (also a full disk), 5 incomplete, 130 / 143 / 129 "
                  "interrupted by Ctrl-C / SIGTERM / SIGHUP (the results so far are written)")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line naming the option, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(BAD_INPUT_EXIT, f"cosim: error: {message} (see '{self.prog} --help')\n")


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Help with each option's default (where the help does not tell it) and the
    descriptions' line breaks (examples) kept."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if "default" in text or d in (None, False, [], argparse.SUPPRESS) or not \
                action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


_ON_UNSTABLE_HELP = ("when a watchdog check trips: stop the run or warn and go on; the "
                     "status is 'unstable' (exit 3) either way (default: the file's "
                     "[watchdog] on_unstable, else stop)")
_QUIET_HELP = ("no progress bar (it shows only on a terminal: simulated time, real-time "
               "factor and phase; a sweep's finished cases by status and the time left)")
_OVERWRITE_HELP = "write into --out even if it holds an earlier run (else: a new -2, -3 folder)"

_RUN_DESCRIPTION = """\
Co-simulate the paper's mission (capture, fell, drag, process, move, capture, fell): the
Exudyn boom, five hydraulic FMUs, the controller and the laser. Writes signals.csv,
run.json, events.json, report.md and the plots to the run folder; the status is the exit
code. Files the scenario names (machine, stand, hydraulics, FMUs) are looked up next to it
first, then in the package's models.

examples:
  cosim run
  cosim run --fidelity kinematic
  cosim run --step 0.002 --set control.vel=0.8 --out runs/fast
  cosim run --scenario my/mission.toml --set simulation.stop_time=20
  cosim run --error-bar                         # each quantity's estimated error (run.json)
  cosim run --set 'simulation.tolerance={head_m=0.005}'   # finer steps until it holds
  cosim run --fidelity kinematic --realtime     # live 3D view at http://127.0.0.1:8765/
"""

_VIEW_DESCRIPTION = """\
Show a run in 3D: the boom bodies from the forward kinematics of the recorded joints, the
cylinders coloured by cap pressure, the head on its shackle, the trees (felled ones fall
and leave), the laser's last scan, the planned and the actual tip path, with a timeline
(play, pause, scrub) and the phase, time, joints and pressures. Writes one self-contained
HTML page (three.js inlined: it opens offline, no request to any host), or with --video an
MP4 rendered in headless Chromium (the system's; set COSIM_CHROMIUM to choose one).

examples:
  cosim view runs/mission
  cosim view runs/sweep/case0001 --out case1.html
  cosim view runs/mission --video mission.mp4 --speed 4
"""

_SIMULATE_DESCRIPTION = """\
Run any system file (components, connections, bonds) through the master; writes
signals.csv and run.json to the run folder.

example:
  cosim simulate lift_boom.toml --stop 5 --out runs/lift
"""

_SWEEP_DESCRIPTION = """\
Run a design study: one mission per case of a study file ([study] plan = grid, zip, lhs,
sobol, saltelli or morris; [parameters] lists, ranges or distributions; [fixed]); writes
results.csv and results.parquet (one row per case: parameters, metrics, status, folder),
study.md, the plots (scatter, Pareto front, sensitivity) and a folder per case. Rerun with
the same --out to resume: finished cases (same values, same model files) are skipped.
Exit code: the worst case's.

examples:
  cosim sweep sweep_vel.toml --workers 2
  cosim sweep sweep_vel.toml --dask tcp://scheduler:8786
"""

_FMUS_DESCRIPTION = """\
Compile the hydraulic FMUs from their C sources (fmus/<Model>/, FMI 2.0 and 3.0) where they
are missing or older than their sources; says "up to date" otherwise. The FMUs go to fmus/
of a checkout, or to the user cache for an installed package; each path is printed.

example:
  cosim fmus build --force
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cosim`` command."""
    p = _Parser(prog="cosim", description=__doc__.splitlines()[0], epilog=_EPILOG_STATUS,
                formatter_class=_Formatter)
    p.add_argument("--version", action="version", version=f"cosim {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           parser_class=_Parser)

    run = sub.add_parser("run", help="co-simulate the paper's mission", formatter_class=_Formatter,
                         description=_RUN_DESCRIPTION, epilog=_EPILOG_STATUS)
    run.add_argument("--scenario", default="mission.toml",
                     help="scenario TOML: a path, or a name in the package's models")
    run.add_argument("--out", default=None,
                     help="run folder (default runs/mission, runs/mission-kinematic)")
    run.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    run.add_argument("--step", type=positive_float, default=None,
                     help="macro step in s, dividing control.dt (default: the scenario's "
                          "simulation.step, 0.01)")
    run.add_argument("--fidelity", choices=("cosim", "reduced", "kinematic"), default=None,
                     help="cosim: Exudyn boom + hydraulic FMUs; reduced: the same, the boom in "
                          "minimal coordinates; kinematic: ideal actuators (default: the "
                          "scenario's)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario value, e.g. --set control.vel=0.8 (repeatable; "
                          "default: none)")
    run.add_argument("--on-unstable", choices=("stop", "warn"), default=None,
                     help=_ON_UNSTABLE_HELP)
    run.add_argument("--quiet", "-q", action="store_true", help=_QUIET_HELP)
    run.add_argument("--error-bar", action="store_true",
                     help="run the mission once more at the next finer step and write each "
                          "quantity's estimated error into run.json and report.md (about 3x "
                          "the CPU; default: the scenario's simulation.error_bar)")
    run.add_argument("--realtime", action="store_true",
                     help="pace the run to wall-clock time (real-time factor 1; a line when "
                          "it falls behind) and stream it to a live 3D view on 127.0.0.1, "
                          "where the run can be paused and resumed")
    run.add_argument("--operator", action="store_true",
                     help="drive the run yourself from the live page (keyboard or gamepad; "
                          "implies --realtime; docs/viewer.md)")
    run.add_argument("--operator-script", metavar="FILE", default=None,
                     help="replay an operator's inputs (a run's operator.json)")
    run.add_argument("--port", type=port_number, default=8765,
                     help="port of the live view with --realtime (0: a free one)")
    run.add_argument("--no-open", action="store_true",
                     help="do not open the live view in a browser (it opens only where a "
                          "display is)")
    run.add_argument("--no-plots", action="store_true",
                     help="skip the PNG figures (about 1 s); the CSV, JSON and report.md are "
                          "written as always")
    run.set_defaults(func=cmd_run)

    view = sub.add_parser("view", help="3D replay page or video of a run folder",
                          formatter_class=_Formatter, description=_VIEW_DESCRIPTION)
    view.add_argument("run", help="run folder (cosim run's, a sweep case's, a failed run's)")
    view.add_argument("--out", default=None,
                      help="page file (default: view.html in the run folder)")
    view.add_argument("--rate", type=positive_number("Hz", "10"), default=10.0,
                      help="frames per second of simulated time kept in the page (the page "
                           "interpolates between them)")
    view.add_argument("--video", default=None, metavar="OUT.mp4",
                      help="render the run offscreen (headless Chromium) to an MP4 video and "
                           "stills (OUT-phase<n>-<kind>.png) instead of writing the page")
    view.add_argument("--speed", type=positive_number("x real time", "4"), default=4.0,
                      help="video: simulated seconds per second of video")
    view.add_argument("--fps", type=positive_number("frames/s", "25"), default=25.0,
                      help="video: frame rate")
    view.add_argument("--pip", choices=("joints", "pressures"), default=None,
                      help="video: a plot of the joints or the cap pressures in the corner, "
                           "with a cursor at the time shown (default: none)")
    view.add_argument("--size", type=frame_size, default=(1280, 720), metavar="WxH",
                      help="video: frame size in pixels (default: 1280x720)")
    view.add_argument("--no-open", action="store_true",
                      help="do not open the page in a browser (it opens only where a display "
                           "is)")
    view.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    view.set_defaults(func=cmd_view)

    cmp = sub.add_parser("compare", help="two mission runs side by side (markdown)",
                         formatter_class=_Formatter,
                         description="Two mission run folders side by side, e.g. an "
                                     "operator's and the autonomous run of the same scenario: "
                                     "mission time, time per tree and per capture, capture "
                                     "accuracy against the true trunk, energy, violations "
                                     "(docs/viewer.md).")
    cmp.add_argument("run_a", metavar="RUN_A", help="run folder (the first column)")
    cmp.add_argument("run_b", metavar="RUN_B", help="run folder (the second column)")
    cmp.add_argument("--out", default=None, help="markdown file to write (default: print it)")
    cmp.set_defaults(func=cmd_compare)

    simu = sub.add_parser("simulate", help="run a system TOML file through the master",
                          formatter_class=_Formatter, description=_SIMULATE_DESCRIPTION,
                          epilog=_EPILOG_STATUS)
    simu.add_argument("system", help="system TOML file: a path, or a name in the package's "
                                     "models")
    simu.add_argument("--out", default="runs/simulate", help="run folder")
    simu.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    simu.add_argument("--stop", type=positive_float, default=None,
                      help="stop time in s (default: the file's)")
    simu.add_argument("--step", type=positive_float, default=None,
                      help="macro step in s (default: the file's)")
    simu.add_argument("--on-unstable", choices=("stop", "warn"), default=None,
                      help=_ON_UNSTABLE_HELP)
    simu.add_argument("--error-bar", action="store_true",
                      help="run the file again at half the macro step and write each recorded "
                           "signal's estimated error into run.json (error_estimate)")
    simu.add_argument("--quiet", "-q", action="store_true", help=_QUIET_HELP)
    simu.set_defaults(func=cmd_simulate)

    sw = sub.add_parser("sweep", help="run a design study: a mission per parameter case",
                        formatter_class=_Formatter, description=_SWEEP_DESCRIPTION,
                        epilog=_EPILOG_STATUS)
    sw.add_argument("sweep", help="sweep TOML: a path, or a name in the package's models")
    sw.add_argument("--out", default="runs/sweep", help="folder for results.csv and the cases")
    sw.add_argument("--overwrite", action="store_true",
                    help="run every case again into --out (else: a study in --out is "
                         "resumed, its finished cases skipped)")
    sw.add_argument("--workers", type=positive_int, default=None,
                    help="parallel workers (default: one per core)")
    sw.add_argument("--executor", choices=("process", "thread", "serial"), default="process",
                    help="where the cases run: local processes, threads, or one after another")
    sw.add_argument("--dask", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run on Dask: a scheduler address (tcp://host:8786), or none for a "
                         "local cluster")
    sw.add_argument("--quiet", "-q", action="store_true", help=_QUIET_HELP)
    sw.set_defaults(func=cmd_sweep)

    chk = sub.add_parser("check", help="check an input file without running it",
                         formatter_class=_Formatter,
                         description="Check a scenario, machine, stand, hydraulics, system, "
                                     "study or port map file against its schema (docs/schema-*.md) "
                                     "and for physical sense, without running anything: "
                                     "prints OK (exit 0) or each error on a line (exit 2).")
    chk.add_argument("file", help="the TOML (or stand CSV) file: a path, or a name in the "
                                  "package's models")
    chk.add_argument("--kind", choices=("scenario", "machine", "stand", "hydraulics",
                                        "system", "study", "portmap"), default=None,
                     help="the file's kind (default: told from its tables)")
    chk.set_defaults(func=cmd_check)

    fmus = sub.add_parser("fmus", aliases=["fmu"], formatter_class=_Formatter,
                          help="build our FMUs; describe and check any FMU",
                          description="Build the hydraulic FMUs from the C sources in fmus/; "
                                      "describe any FMU file; check a vendor cylinder FMU.")
    fsub = fmus.add_subparsers(dest="fmus_command", required=True, metavar="COMMAND",
                               parser_class=_Parser)
    fb = fsub.add_parser("build", help="build the FMUs that are missing or stale",
                         formatter_class=_Formatter, description=_FMUS_DESCRIPTION)
    fb.add_argument("--force", action="store_true", help="rebuild even when up to date")
    fb.set_defaults(func=cmd_fmus_build)
    fi = fsub.add_parser("info", help="what the adapter sees of any FMU file",
                         formatter_class=_Formatter,
                         description="Interfaces, platforms, capabilities, ports (our names), "
                                     "units and parameters of an FMI 1.0 / 2.0 / 3.0 FMU.")
    fi.add_argument("fmu", help="the .fmu file")
    fi.set_defaults(func=cmd_fmus_info)
    fc = fsub.add_parser("check", help="test a vendor cylinder FMU through a port map",
                         formatter_class=_Formatter,
                         description="Valve step, free stroke both ways and k_h of a cylinder "
                                     "FMU through the port map of MAP (a TOML file with "
                                     "[port_map], [units] and [parameters] tables as in "
                                     "hydraulics.toml, and the stroke in m); exit 1 if a "
                                     "check fails, each naming the port and the fix.")
    fc.add_argument("fmu", help="the .fmu file")
    fc.add_argument("--map", help="TOML file with port_map / units / parameters")
    fc.add_argument("--as", dest="kind", choices=["cylinder"], default="cylinder",
                    help="the standard test to run (a cylinder: valve step, free stroke, k_h)")
    fc.set_defaults(func=cmd_fmus_check)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version, a bad option
        return int(exc.code or 0)
    func: Callable[[argparse.Namespace], int] = args.func
    from cosim import termination
    from cosim.folder_lock import release_all
    from cosim.master.rows import NO_ROOM

    try:
        with termination.handled():
            return func(args)
    except RunError as exc:  # the run started: its results are written
        print(f"cosim: {exc.status}: {one_line(exc)}", file=sys.stderr)
        return exit_code(exc.status) if exc.started else BAD_INPUT_EXIT
    except (CosimError, ValueError, FileNotFoundError, FileExistsError,
            NotADirectoryError, PermissionError) as exc:
        print(f"cosim: error: {one_line(exc)}", file=sys.stderr)
        return BAD_INPUT_EXIT
    except BrokenPipeError:
        if not stdout_closed():
            raise
        return PIPE_CLOSED_EXIT  # its reader is gone (| head): no traceback, nothing to say
    except OSError as exc:
        if exc.errno in BAD_PATH:  # a path given that no file can have (too long, read-only)
            print(f"cosim: error: {bad_path(exc)}", file=sys.stderr)
            return BAD_INPUT_EXIT
        if exc.errno not in NO_ROOM:
            raise
        print(f"cosim: failed: cannot write {exc.filename or 'the results'} ({exc.strerror}); "
              "free some space there or give --out on another disk", file=sys.stderr)
        return exit_code(FAILED)
    except KeyboardInterrupt as exc:
        print(f"cosim: interrupted ({termination.describe(exc)}); the results so far are in "
              "the run folder", file=sys.stderr)
        return termination.exit_code(exc)
    finally:
        release_all()


if __name__ == "__main__":
    raise SystemExit(main())
