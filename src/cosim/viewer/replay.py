"""The replay scene of a run folder: the static geometry, the run's frames decimated to a
frame rate, the laser's scans at a slower rate, the events, the felled trees and the run's
status, ready for :func:`cosim.viewer.page.write_page`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from cosim.viewer.run_folder import RunFolder, load_run
from cosim.viewer.scene import BoomScene

#: default frame rate (Hz) of the replay; the page interpolates between frames
FRAME_RATE = 10.0
#: default interval (s) between the laser scans kept
SCAN_INTERVAL = 0.5


def pick_rows(time: np.ndarray, interval: float) -> np.ndarray:
    """Indices of the rows nearest to every multiple of ``interval`` (s) over ``time`` (s),
    and the last row (where a run ended or failed)."""
    if len(time) == 0:
        return np.zeros(0, dtype=int)
    grid = np.arange(time[0], time[-1], interval)
    idx = np.clip(np.searchsorted(time, grid), 0, len(time) - 1)
    return np.unique(np.append(idx, len(time) - 1))


def run_meta(run: RunFolder) -> dict[str, Any]:
    """What the page's panel says of the run: folder, status, fidelity, failure, times,
    whether an operator drove it."""
    info = run.info
    return {"folder": run.path.name, "path": str(run.path.resolve()), "status": run.status,
            "fidelity": info.get("config", {}).get("fidelity"),
            "failure": info.get("failure"), "violations": info.get("violations", []),
            "t_end": float(run.time[-1]), "stop": info.get("stop_s"),
            "case": _case(run.path), "operator": "operator" in info}


def _case(path: Path) -> dict[str, Any] | None:
    """A sweep case's number and scenario overrides (the dotted keys of its case.json), if
    the folder is one."""
    import json

    f = path / "case.json"
    try:
        row = json.loads(f.read_text()) if f.is_file() else None
    except json.JSONDecodeError:
        return None
    if not isinstance(row, dict):
        return None
    overrides = {k: v for k, v in row.items() if "." in k
                 and not (isinstance(v, float) and not math.isfinite(v))}
    return {"case": row.get("case"), "overrides": overrides}


def replay_scene(folder: str | Path | RunFolder, rate: float = FRAME_RATE,
                 scan_interval: float = SCAN_INTERVAL) -> dict[str, Any]:
    """The page data of a run folder: ``meta``, ``machine`` (static geometry), ``frames`` at
    ``rate`` (Hz), ``scans`` every ``scan_interval`` (s), ``events``, ``fellings``."""
    run = folder if isinstance(folder, RunFolder) else load_run(folder)
    config = run.info.get("config", {})
    scene = BoomScene.from_files(run.machine, run.stand, config, run.hydraulics)
    rows = pick_rows(run.time, 1.0 / rate)
    sig = {n: v[rows] for n, v in run.signals.items()}
    frames = scene.frames(run.time[rows], sig)
    head = np.asarray(frames["head"]).reshape(-1, 3)
    fellings = scene.fellings(run.events, run.time[rows], head[:, 2])
    scans: dict[str, list[Any]] = {"t": [], "pts": []}
    yaw = np.asarray(frames["yaw"], float)
    for k in pick_rows(run.time[rows], scan_interval):
        t = float(run.time[rows][k])
        felled = {n for n, f in fellings.items() if f.t <= t}
        scans["t"].append(round(t, 4))
        scans["pts"].append(scene.scan(head[k], float(yaw[k]), felled))
    return {"meta": run_meta(run), "machine": scene.static(), "frames": frames,
            "scans": scans, "events": run.events,
            "fellings": {n: f.as_dict() for n, f in fellings.items()},
            "warnings": run.warnings}
