"""The cosim command line: co-simulate the harvester boom, any system file, or a sweep.

Every user-facing failure (a bad option, file, parameter or FMU) is printed as one line on
stderr naming the input and the fix, with exit code 2, never as a traceback; options are
checked before any simulation starts. A run's exit code is its status's
(:mod:`cosim.status`): 0 completed, 1 completed-with-violations, 3 unstable, 4 failed,
5 incomplete; a sweep's is that of its worst case.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from cosim import __version__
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


def _positive_float(text: str) -> float:
    """An option value that must be a finite number > 0 (s)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; give seconds, e.g. "
                                         "0.01") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a number of seconds > 0, e.g. 0.01")
    return v


def _positive_int(text: str) -> int:
    """An option value that must be a whole number >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number; e.g. 2") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text} must be at least 1, e.g. 2")
    return v


def _parse_value(text: str) -> object:
    """A ``--set`` value: a number or TOML-like literal where possible, else the string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _overrides(items: list[str]) -> dict[str, object]:
    """``--set key=value`` items as scenario overrides (values checked by the scenario)."""
    overrides = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise CosimError(f"--set {item!r} must be written key=value, e.g. "
                             "--set control.vel=0.8")
        overrides[key.strip()] = _parse_value(value.strip())
    return overrides


def out_folder(arg: str, overwrite: bool) -> Path:
    """The run folder for ``--out arg``: ``arg`` itself if new, empty, or ``overwrite``;
    else (it holds an earlier run, or one going on) the first free ``arg-2``, ``arg-3``
    ...; created, checked to be writable and locked (:mod:`cosim.folder_lock`) before
    anything runs. With ``overwrite``, a folder another run is writing into is refused."""
    from cosim.folder_lock import FolderBusy, hold
    from cosim.mission.run import prepare_out

    out = Path(arg)
    if out.exists() and not out.is_dir():
        raise CosimError(f"--out {arg}: is a file, not a folder; name a new folder, e.g. "
                         f"--out {arg}-run")
    k, folder = 1, out
    while True:
        if overwrite or not (_holds_run(folder) or folder.is_file()):
            try:
                prepare_out(folder)
            except CosimError as exc:
                raise CosimError(f"--out {arg}: {exc}".replace(" (--out)", "")) from None
            try:
                hold(folder)
                break
            except FolderBusy:
                if overwrite:
                    raise
        k += 1
        folder = out.with_name(f"{out.name}-{k}")
    if k > 1:
        print(f"cosim: {arg} holds an earlier run or one going on; writing to {folder} "
              f"(--overwrite to reuse {arg})", file=sys.stderr)
    return folder


def _holds_run(p: Path) -> bool:
    return p.is_dir() and any((p / n).exists() for n in ("run.json", "results.csv",
                                                         "signals.csv"))


def _cmd_run(args: argparse.Namespace) -> int:
    from cosim.check import scenario_errors
    from cosim.mission import load_scenario, run_mission

    overrides = _overrides(args.set)
    sc = load_scenario(args.scenario)  # bad keys and values end here, before any run
    sc = sc.with_overrides(overrides) if overrides else sc
    if args.step is not None:  # checked here too: a bad --step ends before any run
        sc = sc.with_overrides({"simulation.step": args.step})
    for error in scenario_errors(sc)[:1]:  # its machine, stand and hydraulics files
        raise CosimError(error)
    default = "runs/mission-kinematic" if args.fidelity == "kinematic" else "runs/mission"
    out = out_folder(args.out or default, args.overwrite)
    stop = float(sc["simulation"].get("stop_time", 60.0))
    with _progress(args.quiet, total=stop, unit="s", desc="mission") as bar:
        wall0 = time.perf_counter()

        def progress(t: float, phase: str) -> None:
            bar.update(t - bar.n)
            wall = time.perf_counter() - wall0
            bar.set_postfix_str(f"phase {phase}, {t / wall if wall > 0 else 0:.1f}x real time",
                                refresh=False)

        live = _live_view(args, sc, out) if args.realtime else None
        ended = ("failed", "interrupted")
        try:
            run = run_mission(scenario=sc.path, out_dir=out, macro_step=args.step,
                              fidelity=args.fidelity, overrides=overrides,
                              on_unstable=args.on_unstable, progress=progress,
                              observe=live.observe if live else None,
                              plots=not args.no_plots, refine=not args.realtime,
                              error_bar=True if args.error_bar else None,
                              notify=lambda m: bar.write(f"cosim: {m}", file=sys.stderr))
            ended = (run.result.status, run.result.failure)
        except RunError as exc:
            ended = (exc.status, str(exc))
            raise
        finally:
            if live is not None:
                print(f"cosim: {live.finish(*ended)}", file=sys.stderr)
        bar.update(run.result.stats.t_end - bar.n)
    st = run.result.stats
    _print_findings(run.result.info.get("violations", []), run.result.warnings)
    ref = run.result.info.get("refinement", {})
    at = f" (refined to {ref['step_s'] * 1e3:g} ms steps)" if ref.get("refined") else ""
    print(f"mission {run.result.status}{at}: {len(run.supervisor.events)} events, "
          f"{st.steps} macro steps in {st.wall_time:.1f} s wall; results, report.md"
          f"{'' if args.no_plots else ' and plots'} in {run.folder}")
    return exit_code(run.result.status)


def _live_view(args: argparse.Namespace, sc: Any, out: Path) -> Any:
    """``--realtime``: the live view's server, its address printed (and opened)."""
    from cosim.viewer.live import live_run
    from cosim.viewer.page import open_in_browser

    live = live_run(sc, out, args.fidelity, port=args.port)
    print(f"cosim: live view at {live.url} (pause and resume the run there)", file=sys.stderr,
          flush=True)
    if not args.no_open:
        open_in_browser(live.url)
    return live


def _cmd_view(args: argparse.Namespace) -> int:
    from cosim.viewer.page import open_in_browser, write_page
    from cosim.viewer.replay import replay_scene
    from cosim.viewer.run_folder import load_run

    if args.out and Path(args.out).is_dir():
        raise CosimError(f"--out {args.out} is a folder; name the page file, e.g. --out "
                         f"{Path(args.out) / 'view.html'}")
    run = load_run(args.run)
    for w in run.warnings:
        print(f"cosim: warning: {w}", file=sys.stderr)
    data = replay_scene(run, rate=args.rate)
    frames = len(data["frames"]["t"])
    if args.video:
        import tempfile

        from cosim.viewer.video import render_video

        with tempfile.TemporaryDirectory(prefix="cosim_view_") as tmp, \
                _progress(args.quiet, "{n}/{total}", total=1, unit="frames",
                          desc="video") as bar:
            page = write_page(data, Path(tmp) / "view.html")

            def progress(k: int, n: int) -> None:
                bar.total = n
                bar.update(k - bar.n)

            v = render_video(page, args.video, run.events, speed=args.speed, fps=args.fps,
                             size=args.size, progress=progress)
        print(f"video: {v.path} ({v.frames} frames at {v.fps:g} fps, {v.speed:g}x real time, "
              f"t = {v.span[0]:g}..{v.span[1]:g} s of {run.status} run {run.path}); stills: "
              f"{', '.join(p.name for p in v.stills)}")
        return 0
    out = Path(args.out) if args.out else run.path / "view.html"
    write_page(data, out)
    print(f"view: {out} ({out.stat().st_size / 1e6:.1f} MB, {frames} frames at "
          f"{args.rate:g} Hz of the {run.status} run, t = 0..{run.time[-1]:g} s)")
    if not args.no_open:
        open_in_browser(out.resolve().as_uri())
    return 0


def _size(text: str) -> tuple[int, int]:
    """A ``--size`` value WIDTHxHEIGHT in pixels."""
    w, x, h = text.lower().partition("x")
    try:
        size = (int(w), int(h))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, e.g. 1280x720") from None
    if not x or min(size) < 64 or max(size) > 7680:
        raise argparse.ArgumentTypeError(f"{text} must be WIDTHxHEIGHT, 64..7680 pixels each")
    return size


def _port(text: str) -> int:
    """A ``--port`` value: 0 (a free port) .. 65535."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number; e.g. 8765") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text} must be 0 (a free port) .. 65535")
    return v


def _progress(quiet: bool, count: str = "{n:.1f}/{total:g}", **kwargs: object) -> Any:
    """A tqdm progress bar on stderr; silent with ``--quiet`` or when stderr is no terminal.

    Without tqdm's monitor thread (it only corrects a bar's refresh rate): a thread in the
    process keeps the figures from being drawn in forked processes (cosim.mission.drawing)."""
    from tqdm import tqdm

    tqdm.monitor_interval = 0
    return tqdm(disable=quiet or not sys.stderr.isatty(), leave=False, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| " + count + " {unit} "
                           "[{elapsed}<{remaining}{postfix}]", **kwargs)


def _print_findings(violations: list[str], warnings: list[str]) -> None:
    for v in violations:
        print(f"cosim: violation: {v}", file=sys.stderr)
    for w in warnings:
        print(f"cosim: warning: {w}", file=sys.stderr)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from cosim.studies.sweep import Sweep, check_dask, run_sweep

    executor = "dask" if args.dask is not None else args.executor
    if executor == "dask" and args.dask:
        check_dask(args.dask)  # first: no scheduler, no wait for the mission's imports
    from cosim.mission.run import prepare_out
    from cosim.studies.mission import check_case, mission_case, mission_fingerprint
    from cosim.studies.report import write_study

    sweep = Sweep.from_toml(args.sweep)
    cases = sweep.cases()
    for i, case in enumerate(cases):
        try:
            check_case(case)
        except CosimError as exc:
            raise CosimError(f"{sweep.where}, case {i}: {_one_line(exc)}") from None
    study = Path(args.out)
    resume = not args.overwrite and (study / "results.csv").is_file()
    if resume:
        from cosim.folder_lock import hold

        out = prepare_out(study, "--out")
        hold(out)
    else:
        out = out_folder(args.out, args.overwrite)
    counts: dict[str, int] = {}
    finished: list[dict] = []
    t0 = time.perf_counter()
    with _progress(args.quiet, "{n}/{total}", total=len(cases), unit="cases",
                   desc="sweep") as bar:

        def on_row(row: dict, n: int) -> None:
            finished.append(row)
            counts[row["status"]] = counts.get(row["status"], 0) + 1
            bar.update(1)
            bar.set_postfix_str(", ".join(f"{k} {v}" for k, v in counts.items()), refresh=False)
            if bar.disable and not args.quiet:  # no terminal: a line per case
                print(f"case {row['case']} {row['status']} ({row.get('wall_s', 0.0):.1f} s); "
                      f"{sum(counts.values())}/{n} done", file=sys.stderr, flush=True)

        try:
            res = run_sweep(mission_case, sweep, out, workers=args.workers, executor=executor,
                            dask_address=args.dask or None, on_row=on_row,
                            fingerprint=mission_fingerprint, resume=not args.overwrite,
                            case_timeout=sweep.options.get("case_timeout"))
        except KeyboardInterrupt:  # the finished cases' summary; the rest runs on a rerun
            if finished:
                write_study(sweep, finished, out, wall_s=time.perf_counter() - t0,
                            plots=False)  # (at once: the plots come with the rerun)
                with (out / "study.md").open("a") as f:
                    f.write(f"\n**Interrupted** after {len(finished)} of {len(cases)} cases: "
                            "run the study again to finish it.\n")
            print(f"cosim: sweep stopped after {len(finished)} of {len(cases)} cases; "
                  f"results.csv and study.md hold them; run it again to finish",
                  file=sys.stderr)
            raise
    wall = time.perf_counter() - t0
    written = write_study(sweep, res.rows, out, wall_s=wall)
    for s in written["skipped"]:
        print(f"cosim: warning: {s}", file=sys.stderr)
    counts_text = ", ".join(f"{n} {s}" for s, n in res.counts().items())
    resumed = f", {res.resumed} finished before" if res.resumed else ""
    print(f"{len(res.rows)} cases ({counts_text}{resumed}) in {wall:.1f} s; table in "
          f"{res.path}, summary in {out / 'study.md'}")
    return exit_code(res.status)


def _cmd_fmus_build(args: argparse.Namespace) -> int:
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


def _cmd_fmus_info(args: argparse.Namespace) -> int:
    from cosim.fmi.info import describe

    print(describe(args.fmu))
    return 0


def _cmd_fmus_check(args: argparse.Namespace) -> int:
    from cosim.hydraulics.check import check_cylinder
    from cosim.paths import load_toml

    spec = load_toml(args.map, "port map file")[0] if args.map else {}
    findings = check_cylinder(args.fmu, spec.get("port_map"), spec.get("units"),
                              spec.get("parameters"), spec.get("stroke"))  # fmt: skip
    for f in findings:
        print(f)
    return 0 if all(f.ok for f in findings) else 1


def _cmd_simulate(args: argparse.Namespace) -> int:
    from cosim.check import check_system_run
    from cosim.master.recorder import run_file

    check_system_run(args.system, args.stop, args.step)  # before the run folder is made
    out = out_folder(args.out, args.overwrite)
    name = Path(args.system).stem
    with _progress(args.quiet, total=args.stop or 1.0, unit="s", desc=name) as bar:
        wall0 = time.perf_counter()

        def progress(t: float, stop: float) -> None:
            bar.total = stop
            bar.update(t - bar.n)
            wall = time.perf_counter() - wall0
            bar.set_postfix_str(f"{t / wall if wall > 0 else 0:.1f}x real time", refresh=False)

        res = run_file(args.system, out_dir=out, stop=args.stop, step=args.step,
                       on_unstable=args.on_unstable, raise_on_failure=False, progress=progress,
                       error_bar=args.error_bar,
                       notify=lambda m: bar.write(f"cosim: {m}", file=sys.stderr))
    _print_findings([], res.warnings)
    if res.failure:
        print(f"cosim: {res.status}: {res.failure}", file=sys.stderr)
        if not res.stats.steps and res.status == "failed":
            return BAD_INPUT_EXIT  # nothing ran: a component refused its inputs
    print(f"{res.status}: results written to {res.folder} ({res.stats.steps} macro steps, "
          f"t = {res.stats.t_end:g} s)")
    return exit_code(res.status)


def _cmd_check(args: argparse.Namespace) -> int:
    from cosim.check import report

    return report(args.file, args.kind)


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
    run.add_argument("--step", type=_positive_float, default=None,
                     help="macro step in s, dividing control.dt (default: the scenario's "
                          "simulation.step, 0.01)")
    run.add_argument("--fidelity", choices=("cosim", "kinematic"), default=None,
                     help="cosim: Exudyn boom + hydraulic FMUs; kinematic: ideal actuators "
                          "(default: the scenario's)")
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
    run.add_argument("--port", type=_port, default=8765,
                     help="port of the live view with --realtime (0: a free one)")
    run.add_argument("--no-open", action="store_true",
                     help="do not open the live view in a browser (it opens only where a "
                          "display is)")
    run.add_argument("--no-plots", action="store_true",
                     help="skip the PNG figures (about 1 s); the CSV, JSON and report.md are "
                          "written as always")
    run.set_defaults(func=_cmd_run)

    view = sub.add_parser("view", help="3D replay page or video of a run folder",
                          formatter_class=_Formatter, description=_VIEW_DESCRIPTION)
    view.add_argument("run", help="run folder (cosim run's, a sweep case's, a failed run's)")
    view.add_argument("--out", default=None,
                      help="page file (default: view.html in the run folder)")
    view.add_argument("--rate", type=_positive_float, default=10.0,
                      help="frames per second of simulated time kept in the page (the page "
                           "interpolates between them)")
    view.add_argument("--video", default=None, metavar="OUT.mp4",
                      help="render the run offscreen (headless Chromium) to an MP4 video and "
                           "stills (OUT-phase<n>-<kind>.png) instead of writing the page")
    view.add_argument("--speed", type=_positive_float, default=4.0,
                      help="video: simulated seconds per second of video")
    view.add_argument("--fps", type=_positive_float, default=25.0, help="video: frame rate")
    view.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH",
                      help="video: frame size in pixels (default: 1280x720)")
    view.add_argument("--no-open", action="store_true",
                      help="do not open the page in a browser (it opens only where a display "
                           "is)")
    view.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    view.set_defaults(func=_cmd_view)

    simu = sub.add_parser("simulate", help="run a system TOML file through the master",
                          formatter_class=_Formatter, description=_SIMULATE_DESCRIPTION,
                          epilog=_EPILOG_STATUS)
    simu.add_argument("system", help="system TOML file: a path, or a name in the package's "
                                     "models")
    simu.add_argument("--out", default="runs/simulate", help="run folder")
    simu.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    simu.add_argument("--stop", type=_positive_float, default=None,
                      help="stop time in s (default: the file's)")
    simu.add_argument("--step", type=_positive_float, default=None,
                      help="macro step in s (default: the file's)")
    simu.add_argument("--on-unstable", choices=("stop", "warn"), default=None,
                      help=_ON_UNSTABLE_HELP)
    simu.add_argument("--error-bar", action="store_true",
                      help="run the file again at half the macro step and write each recorded "
                           "signal's estimated error into run.json (error_estimate)")
    simu.add_argument("--quiet", "-q", action="store_true", help=_QUIET_HELP)
    simu.set_defaults(func=_cmd_simulate)

    sw = sub.add_parser("sweep", help="run a design study: a mission per parameter case",
                        formatter_class=_Formatter, description=_SWEEP_DESCRIPTION,
                        epilog=_EPILOG_STATUS)
    sw.add_argument("sweep", help="sweep TOML: a path, or a name in the package's models")
    sw.add_argument("--out", default="runs/sweep", help="folder for results.csv and the cases")
    sw.add_argument("--overwrite", action="store_true",
                    help="run every case again into --out (else: a study in --out is "
                         "resumed, its finished cases skipped)")
    sw.add_argument("--workers", type=_positive_int, default=None,
                    help="parallel workers (default: one per core)")
    sw.add_argument("--executor", choices=("process", "thread", "serial"), default="process",
                    help="where the cases run: local processes, threads, or one after another")
    sw.add_argument("--dask", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run on Dask: a scheduler address (tcp://host:8786), or none for a "
                         "local cluster")
    sw.add_argument("--quiet", "-q", action="store_true", help=_QUIET_HELP)
    sw.set_defaults(func=_cmd_sweep)

    chk = sub.add_parser("check", help="check an input file without running it",
                         formatter_class=_Formatter,
                         description="Check a scenario, machine, stand, hydraulics, system "
                                     "or study file against its schema (docs/schema-*.md) "
                                     "and for physical sense, without running anything: "
                                     "prints OK (exit 0) or each error on a line (exit 2).")
    chk.add_argument("file", help="the TOML (or stand CSV) file: a path, or a name in the "
                                  "package's models")
    chk.add_argument("--kind", choices=("scenario", "machine", "stand", "hydraulics",
                                        "system", "study"), default=None,
                     help="the file's kind (default: told from its tables)")
    chk.set_defaults(func=_cmd_check)

    fmus = sub.add_parser("fmus", aliases=["fmu"], formatter_class=_Formatter,
                          help="build our FMUs; describe and check any FMU",
                          description="Build the hydraulic FMUs from the C sources in fmus/; "
                                      "describe any FMU file; check a vendor cylinder FMU.")
    fsub = fmus.add_subparsers(dest="fmus_command", required=True, metavar="COMMAND",
                               parser_class=_Parser)
    fb = fsub.add_parser("build", help="build the FMUs that are missing or stale",
                         formatter_class=_Formatter, description=_FMUS_DESCRIPTION)
    fb.add_argument("--force", action="store_true", help="rebuild even when up to date")
    fb.set_defaults(func=_cmd_fmus_build)
    fi = fsub.add_parser("info", help="what the adapter sees of any FMU file",
                         formatter_class=_Formatter,
                         description="Interfaces, platforms, capabilities, ports (our names), "
                                     "units and parameters of an FMI 1.0 / 2.0 / 3.0 FMU.")
    fi.add_argument("fmu", help="the .fmu file")
    fi.set_defaults(func=_cmd_fmus_info)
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
    fc.set_defaults(func=_cmd_fmus_check)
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
        print(f"cosim: {exc.status}: {_one_line(exc)}", file=sys.stderr)
        return exit_code(exc.status) if exc.started else BAD_INPUT_EXIT
    except (CosimError, ValueError, FileNotFoundError, FileExistsError,
            NotADirectoryError, PermissionError) as exc:
        print(f"cosim: error: {_one_line(exc)}", file=sys.stderr)
        return BAD_INPUT_EXIT
    except OSError as exc:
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


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split("\n")[0].split()) if str(exc).strip() else type(exc).__name__


if __name__ == "__main__":
    raise SystemExit(main())
