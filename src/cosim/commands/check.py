"""``cosim check``: a model or scenario file checked without running it."""

from __future__ import annotations

import argparse


def cmd_check(args: argparse.Namespace) -> int:
    from cosim.check import report

    return report(args.file, args.kind)
