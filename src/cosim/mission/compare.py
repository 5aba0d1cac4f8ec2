"""Two mission runs side by side (``cosim compare RUN_A RUN_B``): e.g. an operator's run of a
stand beside the autonomous run of the same scenario.

Each run is read from its folder alone (``run.json`` and ``events.json``, as ``cosim run``
or a sweep case wrote them): who drove it, its fidelity and status; the mission time (to
the end of the mission, s; the stop time if it did not complete); the trees felled and the
time per felled tree (mission time / trees, s); each capture's time from its start (the
"capture <tree>" event: the planner's, or the operator's assist) to "captured" (s) and its
accuracy against the true trunk (the plant's head to the stand's trunk axis at capture and
at worst through the hold, m: run.json's ``mission.captures``); the stem volume felled
(m^3); the energy drawn (the crane's hydraulic energy from the supply, and the head's saw
and feed rollers and the chassis' drives, J: run.json's ``productivity``; "n/a" where the
fidelity has no hydraulics); and the violations. :func:`compare_markdown` is the table.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ModelError
from cosim.mission.result import folder_problem


@dataclass(frozen=True)
class RunSummary:
    """One run's figures for the comparison (module docstring); times in s, distances in
    m, volume in m^3, energies in J (None: not available)."""

    name: str
    driver: str
    fidelity: str
    status: str
    mission_time_s: float
    felled: list[str]
    captures: list[dict[str, Any]]  # tree, start_s, t_s, duration_s, axis_m, hold_m
    volume_m3: float | None
    crane_energy_J: float | None
    other_energy_J: float | None
    violations: list[str]

    @property
    def time_per_tree_s(self) -> float | None:
        """Mission time per felled tree (s)."""
        return self.mission_time_s / len(self.felled) if self.felled else None

    def capture_stat(self, key: str, how: str) -> float | None:
        """``how`` (mean or max) of the captures' ``key``."""
        vals = [c[key] for c in self.captures if c[key] is not None]
        return None if not vals else float(np.mean(vals) if how == "mean" else np.max(vals))


def _read_json(path: Path, what: str, kind: type) -> Any:
    """The JSON file ``path`` (``what`` it should be: an object or a list of objects, by
    ``kind``); :class:`ModelError` naming it if it is missing or not that."""
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ModelError(f"{path.parent} is not a run folder (no {path.name}); give a folder "
                         "that `cosim run` or a sweep case wrote") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: not readable as {what} ({exc}); run the mission again "
                         "into that folder") from None
    if not isinstance(data, kind) or (kind is list
                                      and not all(isinstance(e, dict) for e in data)):
        raise ModelError(f"{path}: not {what} (it holds a {type(data).__name__}); run the "
                         "mission again into that folder")
    return data


def summarize(folder: str | Path) -> RunSummary:
    """The figures of the run in ``folder`` (module docstring)."""
    folder = Path(folder)
    problem = folder_problem(folder)
    if problem is not None:
        raise ModelError(f"{folder}: {problem}")
    info = _read_json(folder / "run.json", "a run's run.json", dict)
    events = _read_json(folder / "events.json", "a run's events.json", list)
    mission = info.get("mission") or {}
    if not mission:
        raise ModelError(f"{folder}/run.json has no mission results (a `cosim simulate` run?); "
                         "give a mission's run folder (`cosim run`)")
    complete = bool(mission.get("complete"))
    t_end = float(mission["t_complete_s"] if complete else info.get("t_end_s", 0.0))
    felled = [e["message"].split()[1].rstrip(":") for e in events
              if e["kind"] == "fell" and e["message"].startswith("felled ")]
    truth = {(c["tree"], round(c["t_s"], 2)): c for c in mission.get("captures", [])}
    captures, started = [], {}
    for e in events:
        words = e["message"].split()
        if e["kind"] != "capture" or len(words) < 2:
            continue
        tree = words[1].rstrip(":")
        if words[0] == "capture":
            started[tree] = float(e["t"])
        elif words[0] == "captured" and tree in started:
            c = truth.get((tree, round(float(e["t"]), 2)), {})
            captures.append({"tree": tree, "start_s": started.pop(tree), "t_s": float(e["t"]),
                             "axis_m": c.get("axis_error_m"),
                             "hold_m": c.get("axis_error_hold_max_m")})
            captures[-1]["duration_s"] = captures[-1]["t_s"] - captures[-1]["start_s"]
    prod = info.get("productivity") or {}
    parts = {k: v for k, v in (prod.get("energy_J") or {}).items() if k != "crane"}
    op = info.get("operator")
    return RunSummary(
        name=folder.name,
        driver="autonomous" if op is None else f"operator ({op.get('inputs', 0)} inputs)",
        fidelity=str((info.get("config") or {}).get("fidelity", "?")),
        status=str(info.get("status", "unknown")), mission_time_s=t_end,
        felled=felled, captures=captures, volume_m3=prod.get("volume_m3"),
        crane_energy_J=prod.get("hydraulic_energy_J"),
        other_energy_J=None if None in parts.values() or not parts else sum(parts.values()),
        violations=list(info.get("violations", [])))


def _num(v: float | None, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def _diff(a: float | None, b: float | None, spec: str) -> str:
    return "" if a is None or b is None else format(b - a, "+" + spec)


def compare_markdown(a: RunSummary, b: RunSummary) -> str:
    """The two runs side by side as markdown: the figures with B - A where both are
    numbers, then each capture of either run."""
    na, nb = (a.name, b.name) if a.name != b.name else ("A", "B")
    mj = [None if x is None else x / 1e6 for x in (a.crane_energy_J, b.crane_energy_J)]
    kj = [None if x is None else x / 1e3 for x in (a.other_energy_J, b.other_energy_J)]
    numeric = [
        ("mission time (s; the stop time if not complete)", a.mission_time_s,
         b.mission_time_s, ".2f"),
        ("trees felled", len(a.felled), len(b.felled), "d"),
        ("time per felled tree (s)", a.time_per_tree_s, b.time_per_tree_s, ".2f"),
        ("captures", len(a.captures), len(b.captures), "d"),
        ("time per capture, mean (s)", a.capture_stat("duration_s", "mean"),
         b.capture_stat("duration_s", "mean"), ".2f"),
        ("head to trunk axis at capture, mean (m)", a.capture_stat("axis_m", "mean"),
         b.capture_stat("axis_m", "mean"), ".3f"),
        ("head to trunk axis at capture, worst (m)", a.capture_stat("axis_m", "max"),
         b.capture_stat("axis_m", "max"), ".3f"),
        ("head to trunk axis through the hold, worst (m)", a.capture_stat("hold_m", "max"),
         b.capture_stat("hold_m", "max"), ".3f"),
        ("stem volume felled (m^3)", a.volume_m3, b.volume_m3, ".3f"),
        ("crane energy from the supply (MJ)", mj[0], mj[1], ".3f"),
        ("saw, feed and drive energy (kJ)", kj[0], kj[1], ".1f"),
        ("violations", len(a.violations), len(b.violations), "d"),
    ]
    lines = [f"# {na} against {nb}", "", f"| quantity | {na} | {nb} | {nb} - {na} |",
             "|---|---|---|---|",
             f"| driven by | {a.driver} | {b.driver} | |",
             f"| fidelity | {a.fidelity} | {b.fidelity} | |",
             f"| status | {a.status} | {b.status} | |"]
    lines += [f"| {label} | {_num(x, spec)} | {_num(y, spec)} | {_diff(x, y, spec)} |"
              for label, x, y, spec in numeric]
    lines += [f"| trees | {', '.join(a.felled) or '-'} | {', '.join(b.felled) or '-'} | |",
              "", "| run | tree | capture start (s) | captured (s) | duration (s) | "
              "head to axis (m) | worst through the hold (m) |", "|---|---|---|---|---|---|---|"]
    for name, s in ((na, a), (nb, b)):
        lines += [f"| {name} | {c['tree']} | {c['start_s']:.2f} | {c['t_s']:.2f} | "
                  f"{c['duration_s']:.2f} | {_num(c['axis_m'], '.3f')} | "
                  f"{_num(c['hold_m'], '.3f')} |" for c in s.captures]
    for name, s in ((na, a), (nb, b)):
        lines += [f"- violation in {name}: {v}" for v in s.violations]
    return "\n".join(lines) + "\n"
