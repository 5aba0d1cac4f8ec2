"""``cosim compare``: two mission runs side by side as a markdown table."""

from __future__ import annotations

import argparse
from pathlib import Path


def cmd_compare(args: argparse.Namespace) -> int:
    from cosim.mission.compare import compare_markdown, summarize

    text = compare_markdown(summarize(args.run_a), summarize(args.run_b))
    if args.out:
        Path(args.out).write_text(text)
        print(f"compare: {args.out}")
    else:
        print(text, end="")
    return 0
