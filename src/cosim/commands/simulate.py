"""``cosim simulate``: any system file (TOML or SSP) run as its tables say, with its
progress, and the status as the exit code."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from cosim.commands.output import discard_unused, out_folder, print_findings, progress_bar
from cosim.errors import CosimError
from cosim.status import BAD_INPUT_EXIT, exit_code


def cmd_simulate(args: argparse.Namespace) -> int:
    from cosim.check import check_system_run
    from cosim.run_system import run_file

    check_system_run(args.system, args.stop, args.step)  # before the run folder is made
    out = out_folder(args.out, args.overwrite)
    name = Path(args.system).stem
    with progress_bar(args.quiet, total=args.stop or 1.0, unit="s", desc=name) as bar:
        wall0 = time.perf_counter()

        def progress(t: float, stop: float) -> None:
            bar.total = stop
            bar.update(t - bar.n)
            wall = time.perf_counter() - wall0
            bar.set_postfix_str(f"{t / wall if wall > 0 else 0:.1f}x real time", refresh=False)

        try:
            res = run_file(args.system, out_dir=out, stop=args.stop, step=args.step,
                           on_unstable=args.on_unstable, raise_on_failure=False,
                           progress=progress, error_bar=args.error_bar,
                           notify=lambda m: bar.write(f"cosim: {m}", file=sys.stderr))
        except CosimError:  # bad input found as the system was set up: no empty folder left
            discard_unused(out)
            raise
    print_findings([], res.warnings)
    if res.failure:
        print(f"cosim: {res.status}: {res.failure}", file=sys.stderr)
        if not res.stats.steps and res.status == "failed":
            return BAD_INPUT_EXIT  # nothing ran: a component refused its inputs
    print(f"{res.status}: results written to {res.folder} ({res.stats.steps} macro steps, "
          f"t = {res.stats.t_end:g} s)")
    return exit_code(res.status)
