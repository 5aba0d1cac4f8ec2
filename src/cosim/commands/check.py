"""``cosim check``: model or scenario files checked without running them."""

from __future__ import annotations

import argparse
import sys

from cosim.commands.output import one_line
from cosim.errors import CosimError


def cmd_check(args: argparse.Namespace) -> int:
    """Each file's ``OK`` or its errors (one line each); exit 2 if any file is bad."""
    from cosim.check import report
    from cosim.status import BAD_INPUT_EXIT

    worst = 0
    for name in args.file:
        try:
            worst = max(worst, report(name, args.kind))
        except CosimError as exc:  # one that cannot be read: the others are still checked
            print(f"cosim: error: {one_line(exc)}", file=sys.stderr)
            worst = BAD_INPUT_EXIT
    return worst
