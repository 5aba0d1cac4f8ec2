"""Harvester productivity, the figures forest engineers judge a harvester by.

- trees and m^3 (stem volume over bark, :mod:`cosim.sensing.volume`) per productive machine
  hour (PMH: the time of the work elements, i.e. the mission's time without delays);
- time shares of the work elements: boom-out (capture), felling, processing (drag and
  process), boom-in (move, stowing the boom before a drive), driving (between work points,
  with the rescan after it) (:mod:`cosim.control.harvest`);
- energy per m^3: the hydraulic energy drawn from the supply, ``p_S`` times the flow the
  valves take from the pressure line (:func:`cosim.hydraulics.energy.supply_flow`) summed
  over the actuators, at the recorder's rows (full fidelity; None at kinematic fidelity,
  which has no hydraulics); the chassis' drive energy is not modelled.

:func:`productivity` computes them from a run, :func:`productivity_metrics` from a run's
``run.json`` (for sweeps), :func:`productivity_lines` is report.md's table and
:func:`productivity_plots` draws the stand map and the time shares.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.control.harvest import ELEMENT_ORDER, ELEMENTS
from cosim.hydraulics.energy import supply_flow

if TYPE_CHECKING:
    from cosim.mission.run import MissionRun


def element_times(run: MissionRun) -> dict[str, float]:
    """Seconds per work element: the supervisor's own tally where it keeps one (a moving
    harvester), else from the phases' spans."""
    tally = getattr(run.supervisor, "element_time", None)
    if tally is not None:
        return {k: float(tally.get(k, 0.0)) for k in ELEMENT_ORDER}
    from cosim.mission.report import phase_spans

    out = dict.fromkeys(ELEMENT_ORDER, 0.0)
    rec = run.result.recorder
    end = float(rec.time[-1]) if len(rec.time) else 0.0
    for kind, t0, t1 in phase_spans(run, end):
        out[ELEMENTS[kind]] += t1 - t0
    return out


def supply_energy(rec: Any, p_supply: float) -> float | None:
    """Energy (J) drawn from the pressure line at ``p_supply`` (Pa) by every actuator whose
    ``<cyl>.Q_A``, ``<cyl>.Q_B`` (m^3/s) and spool ``<cyl>.x_v`` were recorded
    (:func:`cosim.hydraulics.energy.supply_flow`); None if none was."""
    names = [n[:-4] for n in rec.names if n.endswith(".Q_A")
             and f"{n[:-4]}.Q_B" in rec.names and f"{n[:-4]}.x_v" in rec.names]
    if not names or len(rec.time) < 2:
        return None
    t = rec.time
    flow = sum(supply_flow(rec[f"{n}.Q_A"], rec[f"{n}.Q_B"], rec[f"{n}.x_v"]) for n in names)
    return float(p_supply * np.sum(0.5 * (flow[1:] + flow[:-1]) * np.diff(t)))


def productivity(run: MissionRun, p_supply: float | None) -> dict[str, Any]:
    """The run's productivity (module docstring); keys with their units."""
    sup = run.supervisor
    felled = [sup.stand.by_name(n) for n in sorted(sup.felled)]
    volume = float(sum(t.volume() for t in felled))
    times = element_times(run)
    pmh = sum(times.values()) / 3600.0
    energy = None if p_supply is None else supply_energy(run.result.recorder, p_supply)
    chassis = getattr(sup, "chassis", None)
    visited = getattr(sup, "visited", [])
    return {
        "trees": len(felled), "volume_m3": volume,
        "mean_stem_m3": volume / len(felled) if felled else None,
        "productive_time_s": pmh * 3600.0,
        "trees_per_pmh": len(felled) / pmh if pmh > 0 else None,
        "m3_per_pmh": volume / pmh if pmh > 0 else None,
        "element_time_s": times,
        "time_share": {k: (v / (pmh * 3600.0) if pmh > 0 else None) for k, v in times.items()},
        "hydraulic_energy_J": energy,
        "energy_per_m3_J": energy / volume if energy is not None and volume > 0 else None,
        "work_points": [{"t_s": t, "x_m": p.x, "y_m": p.y, "heading_rad": p.heading}
                        for t, p in visited],
        "distance_driven_m": chassis.distance() if chassis is not None else 0.0,
        "felled": [{"tree": t.name, "dbh_m": t.dbh, "height_m": t.height,
                    "volume_m3": t.volume()} for t in felled],
        "marked": len(sup.stand.marked()),
    }


def productivity_metrics(info: dict[str, Any]) -> dict[str, float]:
    """Flat productivity metrics of a run's ``run.json`` contents ``info``, for sweep
    tables (NaN where not available): trees, volume_m3, trees_per_pmh, m3_per_pmh,
    energy_per_m3_J, distance_driven_m and share_<element> (boom_out, felling, ...)."""
    p = info.get("productivity") or {}
    keys = ["trees", "volume_m3", "trees_per_pmh", "m3_per_pmh", "energy_per_m3_J",
            "distance_driven_m"]
    out = {k: p.get(k) for k in keys}
    shares = p.get("time_share") or {}
    out.update({f"share_{k.replace('-', '_')}": shares.get(k) for k in ELEMENT_ORDER})
    return {k: math.nan if v is None else float(v) for k, v in out.items()}


def metrics_from_folder(folder: str | Path) -> dict[str, float]:
    """:func:`productivity_metrics` of the run folder ``folder`` (its ``run.json``)."""
    return productivity_metrics(json.loads((Path(folder) / "run.json").read_text()))


def _fmt(v: float | None, spec: str, unit: str = "") -> str:
    return "n/a" if v is None else format(v, spec) + unit


def productivity_lines(p: dict[str, Any]) -> list[str]:
    """report.md's productivity section."""
    energy = p.get("hydraulic_energy_J")
    per_m3 = p.get("energy_per_m3_J")
    lines = ["", "## Productivity", "",
             "| figure | value |", "|---|---|",
             f"| trees felled (of marked) | {p['trees']} ({p['marked']}) |",
             f"| stem volume over bark | {p['volume_m3']:.2f} m^3 (mean stem "
             f"{_fmt(p['mean_stem_m3'], '.3f')} m^3) |",
             f"| productive time | {p['productive_time_s']:.1f} s |",
             f"| trees per PMH | {_fmt(p['trees_per_pmh'], '.1f')} |",
             f"| m^3 per PMH | {_fmt(p['m3_per_pmh'], '.2f')} |",
             f"| hydraulic energy from the supply | "
             f"{_fmt(None if energy is None else energy / 1e6, '.3f', ' MJ')} |",
             f"| energy per m^3 | "
             f"{_fmt(None if per_m3 is None else per_m3 / 1e3, '.1f', ' kJ/m^3')} |",
             f"| work points / distance driven | {len(p['work_points'])} / "
             f"{p['distance_driven_m']:.1f} m |",
             "", "| work element | time (s) | share |", "|---|---|---|"]
    for k in ELEMENT_ORDER:
        lines.append(f"| {k} | {p['element_time_s'][k]:.1f} | "
                     f"{_fmt(p['time_share'][k], '.1%')} |")
    return lines


def productivity_plots(run: MissionRun, p: dict[str, Any]) -> None:
    """``stand_map.png`` (trees felled / left, the strip road, work points, the chassis'
    path) and ``time_shares.png`` into the run folder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out, stand, rec = run.folder, run.supervisor.stand, run.result.recorder
    fig, ax = plt.subplots(figsize=(12, 5.5))
    road = stand.road
    if road is not None:
        a, b = np.array(road.start), np.array(road.end)
        n = np.array([-np.sin(road.heading), np.cos(road.heading)]) * road.width / 2
        ax.fill(*np.array([a + n, b + n, b - n, a - n]).T, color="#e8dcc0", label="strip road")
    felled = run.supervisor.felled
    groups = (("felled", lambda t: t.name in felled, "tab:green"),
              ("marked, standing", lambda t: t.marked and t.name not in felled, "tab:red"),
              ("not marked", lambda t: not t.marked, "grey"))
    for label, pick, colour in groups:
        trees = [t for t in stand.trees if pick(t)]
        if trees:
            ax.scatter([t.x for t in trees], [t.y for t in trees],
                       s=[(60 * t.dbh) ** 2 for t in trees], color=colour, alpha=0.8,
                       label=f"{label} ({len(trees)})", edgecolors="k", linewidths=0.3)
    if "boom.chassis_x" in rec.names:
        ax.plot(rec["boom.chassis_x"], rec["boom.chassis_y"], "b-", lw=1, label="chassis path")
        ax.plot(rec["boom.head_wx"], rec["boom.head_wy"], "k-", lw=0.4, alpha=0.5,
                label="head path")
    wp = p["work_points"]
    if wp:
        ax.plot([w["x_m"] for w in wp], [w["y_m"] for w in wp], "b^", ms=9,
                label=f"work points ({len(wp)})")
        labels: dict[tuple[float, float], list[str]] = {}  # visits of the same point
        for k, w in enumerate(wp):
            labels.setdefault((round(w["x_m"], 1), round(w["y_m"], 1)), []).append(str(k + 1))
        for (x, y), names in labels.items():
            ax.annotate(",".join(names), (x, y), textcoords="offset points", xytext=(0, -14),
                        ha="center", color="b", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, world)")
    ax.set_ylabel("y (m, world)")
    ax.set_title(f"Stand map: {p['trees']} trees, {p['volume_m3']:.1f} m^3 felled "
                 f"(marker area ~ dbh^2)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, markerscale=0.7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "stand_map.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    times = p["element_time_s"]
    total = sum(times.values()) or 1.0
    left = 0.0
    colours = ("#cfe8ff", "#ffe0c2", "#d8f5d0", "#f3d9f7", "#fff3b0")
    for k, c in zip(ELEMENT_ORDER, colours, strict=True):
        ax.barh([0], [times[k]], left=left, color=c, edgecolor="k", label=k)
        if times[k] / total > 0.04:
            ax.text(left + times[k] / 2, 0, f"{k}\n{times[k] / total:.0%}", ha="center",
                    va="center", fontsize=8)
        left += times[k]
    ax.set_yticks([])
    ax.set_xlabel("productive time (s)")
    ax.set_title(f"Time shares per work element: {_fmt(p['trees_per_pmh'], '.0f')} trees/PMH,"
                 f" {_fmt(p['m3_per_pmh'], '.1f')} m^3/PMH")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=5, fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "time_shares.png", dpi=110)
    plt.close(fig)
