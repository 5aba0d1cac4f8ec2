"""``cosim sweep``: a design study's cases run (resumed where a folder holds some), with
a line per case or a progress bar, and its study.md."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from cosim.commands.output import discard_unused, out_folder, progress_bar
from cosim.errors import CosimError
from cosim.status import exit_code

if TYPE_CHECKING:
    from cosim.studies.plans import Sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    from cosim.check import load_study
    from cosim.studies.sweep import check_dask, run_sweep

    executor = "dask" if args.dask is not None else args.executor
    if executor == "dask" and args.dask:
        check_dask(args.dask)  # first: no scheduler, no wait for the mission's imports
    from cosim.mission.run import prepare_out
    from cosim.studies.mission import mission_case, mission_fingerprint
    from cosim.studies.report import write_study

    sweep, cases = load_study(args.sweep)  # every case checked: bad input before any runs
    study = Path(args.out)
    resume = not args.overwrite and (study / "results.csv").is_file()
    if resume:
        from cosim.folder_lock import hold

        out = prepare_out(study, "--out")
        hold(out)
    else:
        out = out_folder(args.out, args.overwrite)
    if sweep.options.get("stop_check", True):  # with --out checked: the corner runs
        try:
            _check_stop_time(sweep, args, out)
        except CosimError:
            discard_unused(out)  # no study folder left holding only its lock
            raise
    counts: dict[str, int] = {}
    finished: list[dict] = []
    t0 = time.perf_counter()
    with progress_bar(args.quiet, "{n}/{total}", total=len(cases), unit="cases",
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
            held = "results.csv and study.md hold them; " if finished else ""
            print(f"cosim: sweep stopped after {len(finished)} of {len(cases)} cases; "
                  f"{held}run it again to finish", file=sys.stderr)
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


def _check_stop_time(sweep: Sweep, args: argparse.Namespace, out: Path) -> None:
    """:mod:`cosim.studies.stop_check` before a full-fidelity study: bad input (its
    message) if the stop time does not cover the slowest corner; a check passed is
    recorded in the study's folder ``out`` (a resume does not run it again)."""
    from cosim.studies.stop_check import (
        check_stop_time,
        corner_plan,
        passed_before,
        plan_key,
        record_pass,
    )

    checked = corner_plan(sweep)
    if checked is None:
        return
    plan, stop = checked
    key = plan_key(plan)
    before = passed_before(out, key)
    if before:
        if not args.quiet:
            print(f"cosim: {before} (checked before)", file=sys.stderr)
        return
    if not args.quiet:
        print(f"cosim: checking the stop time: {len(plan.cases())} kinematic runs at the "
              "corners of the study", file=sys.stderr, flush=True)
    problem, note = check_stop_time(plan, stop, args.workers, sweep.where)
    if problem:
        raise CosimError(problem)
    record_pass(out, key, note)
    if not args.quiet:
        print(f"cosim: {note}", file=sys.stderr)
