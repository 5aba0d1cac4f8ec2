"""What a mission run produced, as a plain object: the master's result, the supervisor, the
run folder and the boom's kinematics (:class:`MissionRun`), and the phases the supervisor went
through (:func:`phase_spans`). The checks, the report, its figures and the productivity take
it; :mod:`cosim.mission.run` makes it. :func:`folder_problem` says why a path given as a run
folder is none (for the viewer and the comparison)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cosim.control.supervisor import MissionSupervisor
    from cosim.kinematics import BoomKinematics
    from cosim.master.recorder import RunResult


@dataclass
class MissionRun:
    """What a mission produced: the master's result, the supervisor and the run folder."""

    result: RunResult
    supervisor: MissionSupervisor
    folder: Path
    kin: BoomKinematics


def phase_spans(run: MissionRun, t_end: float) -> list[tuple[str, float, float]]:
    """(kind, start, end) of every phase the supervisor entered."""
    starts: dict[int, tuple[str, float]] = {}
    for e in run.supervisor.events:
        if 0 <= e.phase < len(run.supervisor.phases) and e.phase not in starts:
            starts[e.phase] = (e.kind, e.t)
        elif e.phase >= len(run.supervisor.phases):
            t_end = e.t  # mission complete
    order = sorted(starts)
    spans = []
    for j, i in enumerate(order):
        kind, t0 = starts[i]
        t1 = starts[order[j + 1]][1] if j + 1 < len(order) else t_end
        spans.append((kind, t0, t1))
    return spans


def folder_problem(path: Path) -> str | None:
    """Why ``path``, given as a run folder, is none before its files are read, with the fix:
    it does not exist, it is a file, or it is a sweep's folder (then one of its cases is
    named); None if it is a folder that may hold a run."""
    if not path.is_dir():
        what = "a file, not a folder" if path.exists() else "no such folder"
        return f"{what}; give a run folder that `cosim run` wrote (e.g. runs/mission)"
    if (path / "results.csv").is_file() and not (path / "run.json").is_file():
        cases = sorted(p.name for p in path.iterdir() if (p / "run.json").is_file())
        return "a sweep's folder; give one of its cases" + (
            f", e.g. {path / cases[0]}" if cases else "")
    return None
