"""``cosim run``: the paper's mission (or a scenario) with its progress, the optional live
view, and the status as the exit code."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from cosim.commands.output import discard_unused, out_folder, print_findings, progress_bar
from cosim.commands.values import set_overrides
from cosim.errors import CosimError, RunError
from cosim.status import exit_code


def cmd_run(args: argparse.Namespace) -> int:
    from cosim.check import scenario_errors
    from cosim.mission import hydraulics_set, load_scenario, run_mission
    from cosim.schema.hydraulics import missing_fmus

    overrides = set_overrides(args.set)
    scenario_keys, hyd = hydraulics_set.split(overrides)
    sc = load_scenario(args.scenario)  # bad keys and values end here, before any run
    sc = sc.with_overrides(scenario_keys) if scenario_keys else sc
    if hyd:  # hydraulics.<table>.<key>: a key of the hydraulics file
        path = sc.model_path("hydraulics")
        for error in missing_fmus(hydraulics_set.applied(path, hyd), path, hyd)[:1]:
            raise CosimError(error)  # an FMU --set names that is not there
    if args.step is not None:  # checked here too: a bad --step ends before any run
        sc = sc.with_overrides({"simulation.step": args.step}, "--step")
    for error in scenario_errors(sc)[:1]:  # its machine, stand and hydraulics files
        raise CosimError(error)
    if args.operator and args.operator_script:
        raise CosimError("--operator and --operator-script: give one (the page drives the "
                         "run, or the script does)")
    script = None
    if args.operator_script:  # a bad script ends here, before the run folder is made
        from cosim.control.operator import InputScript

        script = InputScript.load(args.operator_script)
    default = ("runs/mission" if args.fidelity in (None, "cosim")
               else f"runs/mission-{args.fidelity}")
    out = out_folder(args.out or default, args.overwrite)
    stop = float(sc["simulation"].get("stop_time", 60.0))
    with progress_bar(args.quiet, total=stop, unit="s", desc="mission") as bar:
        wall0 = time.perf_counter()

        def progress(t: float, phase: str) -> None:
            bar.update(t - bar.n)
            wall = time.perf_counter() - wall0
            bar.set_postfix_str(f"phase {phase}, {t / wall if wall > 0 else 0:.1f}x real time",
                                refresh=False)

        live, operator = _live_view(args, sc, out) if args.realtime or args.operator else \
            (None, None)
        if script is not None:  # the inputs replayed (also with the live view)
            operator = script
        ended = ("failed", "interrupted")
        try:
            run = run_mission(scenario=sc.path, out_dir=out, macro_step=args.step,
                              fidelity=args.fidelity, overrides=overrides,
                              on_unstable=args.on_unstable, progress=progress,
                              observe=live.observe if live else None,
                              plots=not args.no_plots, refine=not args.realtime,
                              operator=operator,
                              error_bar=True if args.error_bar else None,
                              notify=lambda m: bar.write(f"cosim: {m}", file=sys.stderr))
            ended = (run.result.status, run.result.failure)
        except RunError as exc:
            ended = (exc.status, str(exc))
            discard_unused(out)
            raise
        except CosimError:  # bad input found as the run was set up: no empty folder left
            discard_unused(out)
            raise
        except KeyboardInterrupt:
            ended = ("interrupted", "interrupted (Ctrl-C); report.md of the run so far written")
            raise
        finally:
            if live is not None:
                print(f"cosim: {live.finish(*ended)}", file=sys.stderr)
        bar.update(run.result.stats.t_end - bar.n)
    st = run.result.stats
    print_findings(run.result.info.get("violations", []), run.result.warnings)
    ref = run.result.info.get("refinement", {})
    at = f" (refined to {ref['step_s'] * 1e3:g} ms steps)" if ref.get("refined") else ""
    print(f"mission {run.result.status}{at}: {len(run.supervisor.events)} events, "
          f"{st.steps} macro steps in {st.wall_time:.1f} s wall; results, report.md"
          f"{'' if args.no_plots else ' and plots'} in {run.folder}")
    return exit_code(run.result.status)


def _live_view(args: argparse.Namespace, sc: Any, out: Path) -> tuple[Any, Any]:
    """``--realtime``: the live view's server, its address printed (and opened); with
    ``--operator`` also the input its page drives (else None)."""
    from cosim.viewer.live import live_run
    from cosim.viewer.page import open_in_browser

    source = None
    if args.operator:
        from cosim.viewer.operator import operator_live_run

        live, source = operator_live_run(sc, out, args.fidelity, port=args.port)
    else:
        live = live_run(sc, out, args.fidelity, port=args.port)
    what = "drive the machine" if args.operator else "pause and resume the run"
    print(f"cosim: live view at {live.url} ({what} there)", file=sys.stderr, flush=True)
    if not args.no_open:
        open_in_browser(live.url)
    return live, source
