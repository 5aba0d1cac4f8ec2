"""``cosim view``: a run folder replayed as a 3D page in the browser, or as a video."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.commands.output import progress_bar
from cosim.errors import CosimError


def cmd_view(args: argparse.Namespace) -> int:
    from cosim.viewer.page import open_in_browser, write_page
    from cosim.viewer.replay import replay_scene
    from cosim.viewer.run_folder import load_run

    if args.out and Path(args.out).is_dir():
        raise CosimError(f"--out {args.out} is a folder; name the page file, e.g. --out "
                         f"{Path(args.out) / 'view.html'}")
    if args.pip and not args.video:
        raise CosimError(f"--pip {args.pip} is the video's plot; give --video OUT.mp4 too")
    run = load_run(args.run)
    for w in run.warnings:
        print(f"cosim: warning: {w}", file=sys.stderr)
    data = replay_scene(run, rate=args.rate)
    frames = len(data["frames"]["t"])
    if args.video:
        import tempfile

        from cosim.viewer.video import render_video

        with tempfile.TemporaryDirectory(prefix="cosim_view_") as tmp, \
                progress_bar(args.quiet, "{n}/{total}", total=1, unit="frames",
                          desc="video") as bar:
            page = write_page(data, Path(tmp) / "view.html")

            def progress(k: int, n: int) -> None:
                bar.total = n
                bar.update(k - bar.n)

            v = render_video(page, args.video, run.events, speed=args.speed, fps=args.fps,
                             size=args.size, progress=progress, pip=args.pip)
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
