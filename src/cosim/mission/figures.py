"""The mission's figures: the paper's Figures 8-14, the head's swing, and for a moving
harvester the stand map and the time shares, as PNGs in the run folder.

:class:`MissionFigures` is what the figures read of a run: arrays and plain values, no
live objects, so it pickles and a drawer forked before the run
(:class:`cosim.mission.drawing.Drawer`) can take it. :func:`figure_tasks` turns it into the
figure tasks (each draws and saves its PNGs).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.control.harvest import ELEMENT_ORDER
from cosim.kinematics.names import JOINT_NAMES
from cosim.mission.productivity import fmt_or_na

if TYPE_CHECKING:
    from cosim.mission.result import MissionRun
    from cosim.sensing.stand import Stand

_COLOURS = {"capture": "#cfe8ff", "fell": "#ffe0c2", "drag": "#d8f5d0", "process": "#eee",
            "move": "#f3d9f7", "drive": "#fff3b0"}


#: the recorder's columns the figures read, where the run has them
SERIES = ("cyl_main.p_A", "cyl_main.p_B", "cyl_jib.p_A", "cyl_jib.p_B", "boom.swing_pin",
          "boom.swing_side", "boom.chassis_x", "boom.chassis_y", "boom.head_wx", "boom.head_wy")


@dataclass(frozen=True)
class MissionFigures:
    """A run as its figures see it (SI units; rows at the recorder's times ``t``, s).

    ``q``, ``q_des``, ``qdot``: joints (rad, m), their set points and rates (rad/s, m/s),
    (n, 5); ``c``: cylinder lengths (m), (n, 5); ``tip``: hanging point in {0} (m), (n, 3);
    ``spans``: (phase kind, start s, end s); ``series``/``envelopes``: the recorded
    :data:`SERIES` columns and their min/max over the macro steps of each row;
    ``productivity``: run.json's productivity table for a moving harvester, else None.
    """

    folder: Path
    t: np.ndarray
    q: np.ndarray
    q_des: np.ndarray
    qdot: np.ndarray
    c: np.ndarray
    tip: np.ndarray
    spans: list[tuple[str, float, float]]
    cylinder_limits: np.ndarray
    joint_rate_limits: np.ndarray
    series: dict[str, np.ndarray]
    envelopes: dict[str, tuple[np.ndarray, np.ndarray]]
    stand: Stand
    felled: frozenset[str]
    relocates: bool
    productivity: dict[str, Any] | None

    @classmethod
    def of(cls, run: MissionRun, q: np.ndarray, q_des: np.ndarray, qdot: np.ndarray,
           c: np.ndarray, tip: np.ndarray, spans: list[tuple[str, float, float]],
           ) -> MissionFigures:
        """The snapshot of ``run`` with the arrays report.md was written from."""
        rec, sup = run.result.recorder, run.supervisor
        relocates = bool(getattr(sup, "relocates", False))
        return cls(folder=run.folder, t=rec.time, q=q, q_des=q_des, qdot=qdot, c=c, tip=tip,
                   spans=spans, cylinder_limits=run.kin.cylinder_limits,
                   joint_rate_limits=run.kin.joint_rate_limits,
                   series={n: rec[n] for n in SERIES if n in rec.names},
                   envelopes={n: rec.envelope(n) for n in SERIES if n in rec.envelope_names},
                   stand=sup.stand, felled=frozenset(getattr(sup, "felled", ())),
                   relocates=relocates,
                   productivity=run.result.info.get("productivity") if relocates else None)


def _shade(ax, spans: list[tuple[str, float, float]]) -> None:
    for kind, t0, t1 in spans:
        ax.axvspan(t0, t1, color=_COLOURS.get(kind, "#fff"), lw=0, zorder=0)


def _layout(fig, legend_row: bool = True, top: float = 0.55) -> None:
    """Fixed margins (in) instead of tight_layout (55 ms a figure, a quarter of its cost):
    ``top`` above the axes for the titles, ``legend_row``: room below for the phase legend."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.85 / w, right=1.0 - 0.15 / w, top=1.0 - top / h,
                        bottom=(1.0 if legend_row else 0.6) / h, hspace=0.12, wspace=0.22)


def _save_time_figure(fig, bottom_row, title: str, spans: list[tuple[str, float, float]],
                      path) -> None:
    """A figure of signals over time: ``t (s)`` under ``bottom_row``'s axes, ``title``, the
    phase legend below; saved to ``path`` (PNG) and closed."""
    import matplotlib.pyplot as plt

    for ax in bottom_row:
        ax.set_xlabel("t (s)")
    fig.suptitle(title)
    _layout(fig)
    _phase_legend(fig, spans)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _phase_legend(fig, spans: list[tuple[str, float, float]]) -> None:
    """A figure legend of the phase colours (the kinds that occur, in mission order)."""
    from matplotlib.patches import Patch

    kinds = list(dict.fromkeys(k for k, _, _ in spans))
    if kinds:
        fig.legend([Patch(color=_COLOURS.get(k, "#fff")) for k in kinds],
                   [f"{k} phase" for k in kinds], loc="lower center", ncol=len(kinds),
                   frameon=False)


def _path_marks(ax, x: np.ndarray, y: np.ndarray, legend: bool = True) -> None:
    """Start (green circle), end (red square) and arrows along a path, every 1/8 of it."""
    ax.plot(x[0], y[0], "o", color="green", ms=8, label="start" if legend else None, zorder=5)
    ax.plot(x[-1], y[-1], "s", color="red", ms=8, label="end" if legend else None, zorder=5)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    if s[-1] <= 0:
        return
    for f in np.arange(1, 8) / 8:
        k = min(int(np.searchsorted(s, f * s[-1])), len(x) - 2)
        ax.annotate("", xy=(x[k + 1], y[k + 1]), xytext=(x[k], y[k]),
                    arrowprops=dict(arrowstyle="-|>", color="k", lw=1.0, mutation_scale=14))


def figure_tasks(f: MissionFigures) -> list[Callable[[], None]]:
    """The figure tasks of the run (each draws and saves its PNGs into the run folder), in
    the order :func:`cosim.mission.drawing.draw` deals them out to its processes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out, t, q, q_des, qdot, c, tip = f.folder, f.t, f.q, f.q_des, f.qdot, f.c, f.tip
    spans = f.spans

    def joints() -> None:
        fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
        labels = ["theta2 slew (rad)", "theta3 main (rad)", "theta4 jib (rad)",
                  "d5 extension (m)"]
        for ax, i, lab in zip(axes.flat, range(1, 5), labels, strict=True):
            _shade(ax, spans)
            ax.plot(t, q[:, i], label="measured")
            ax.plot(t, q_des[:, i], "--", label="desired")
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
        axes[0, 0].legend()
        _save_time_figure(fig, axes[1], "Joint displacements (paper Figs. 9-12)", spans,
                          out / "joints.png")

    def cylinders() -> None:
        pressures = all(f"cyl_{a}.p_A" in f.series for a in ("main", "jib"))
        fig, axes = plt.subplots(2 if pressures else 1, 2,
                                 figsize=(11, 7 if pressures else 3.8), sharex=True,
                                 squeeze=False)  # fmt: skip
        for ax, i, lab in zip(axes[0], (2, 3),
                              ("L_CM main cylinder (m)", "L_DE jib cylinder (m)"), strict=True):
            _shade(ax, spans)
            ax.plot(t, c[:, i])
            ax.axhline(f.cylinder_limits[i, 0], color="k", lw=0.6, ls=":")
            ax.axhline(f.cylinder_limits[i, 1], color="k", lw=0.6, ls=":")
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
        if pressures:  # chamber pressures, shaded: min .. max over the macro steps of each row
            for ax, a in zip(axes[1], ("main", "jib"), strict=True):
                _shade(ax, spans)
                for port, colour in (("p_A", "C0"), ("p_B", "C3")):
                    name = f"cyl_{a}.{port}"
                    if name in f.envelopes:
                        lo, hi = f.envelopes[name]
                        ax.fill_between(t, lo / 1e6, hi / 1e6, color=colour, alpha=0.3, lw=0)
                    ax.plot(t, f.series[name] / 1e6, color=colour, lw=0.8, label=port)
                ax.set_ylabel(f"{a} cylinder pressure (MPa)")
                ax.legend(loc="upper right")
                ax.grid(alpha=0.3)
        _save_time_figure(fig, axes[-1], "Cylinder displacements (paper Figs. 13-14), dotted: "
                          "stroke ends" + ("; chamber pressures, shaded: min-max over the "
                                           "macro steps" if pressures else ""),
                          spans, out / "cylinders.png")  # fmt: skip

    def path() -> None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 5))
        ax = axes[0]
        ax.plot(tip[:, 0], tip[:, 1], "k-", lw=1.2, label="tip path")
        _path_marks(ax, tip[:, 0], tip[:, 1])
        for tree in [] if f.relocates else f.stand.trees:  # a moving harvester: stand_map
            ax.add_patch(plt.Circle((tree.x, tree.y), max(tree.radius, 0.12), color="sienna"))
            ax.annotate(tree.name, (tree.x, tree.y), textcoords="offset points", xytext=(5, 5))
        ax.plot(0, 0, "bs", label="slew axis")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title("Top view (paper Fig. 8)")
        ax.legend(loc="lower left")
        ax.grid(alpha=0.3)
        ax = axes[1]
        ax.plot(np.hypot(tip[:, 0], tip[:, 1]), tip[:, 2], "k-")
        _path_marks(ax, np.hypot(tip[:, 0], tip[:, 1]), tip[:, 2], legend=False)
        ax.set_xlabel("radius from slew axis (m)")
        ax.set_ylabel("tip height (m)")
        ax.set_title("Side view")
        ax.grid(alpha=0.3)
        _layout(fig, legend_row=False, top=0.4)
        fig.savefig(out / "path.png", dpi=110)
        plt.close(fig)

    def joint_rates() -> None:
        fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
        for ax, i in zip(axes.flat, range(1, 5), strict=True):
            _shade(ax, spans)
            ax.plot(t, qdot[:, i])
            lim = f.joint_rate_limits[i]
            ax.axhline(lim, color="r", lw=0.7, ls="--")
            ax.axhline(-lim, color="r", lw=0.7, ls="--")
            ax.set_ylabel(f"{JOINT_NAMES[i]} rate ({'m/s' if i == 4 else 'rad/s'})")
            ax.grid(alpha=0.3)
        axes[0, 0].plot([], [], "r--", lw=0.7, label="limit")
        axes[0, 0].legend(loc="upper right")
        _save_time_figure(fig, axes[1], "Joint velocities and their limits (paper Table 4)",
                          spans, out / "joint_rates.png")

    def head_swing() -> None:
        fig, ax = plt.subplots(figsize=(11, 3.5))
        _shade(ax, spans)
        ax.plot(t, np.degrees(f.series["boom.swing_pin"]), label="about the tip pin")
        ax.plot(t, np.degrees(f.series["boom.swing_side"]), label="sideways")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("head swing (deg)")
        ax.set_title("The freely hanging head's swing")
        ax.legend()
        ax.grid(alpha=0.3)
        _layout(fig, legend_row=False, top=0.4)
        fig.savefig(out / "head_swing.png", dpi=110)
        plt.close(fig)

    # dealt out in turn: on two processes cylinders, path, head swing (0.22 + 0.12 + 0.07 s)
    # against joints, joint rates (0.19 + 0.16 s)
    tasks = [cylinders, joints, path, joint_rates]
    if "boom.swing_pin" in f.series:
        tasks.append(head_swing)
    if f.productivity is not None:
        tasks.append(lambda: _productivity_figures(f))
    return tasks


def _productivity_figures(f: MissionFigures) -> None:
    """``stand_map.png`` (trees felled / left, the strip road, work points, the chassis'
    path) and ``time_shares.png`` into the run folder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out, stand, rec, p = f.folder, f.stand, f.series, f.productivity
    fig, ax = plt.subplots(figsize=(12, 5.5))
    road = stand.road
    if road is not None:
        a, b = np.array(road.start), np.array(road.end)
        n = np.array([-np.sin(road.heading), np.cos(road.heading)]) * road.width / 2
        ax.fill(*np.array([a + n, b + n, b - n, a - n]).T, color="#e8dcc0", label="strip road")
    felled = f.felled
    groups = (("felled", lambda t: t.name in felled, "tab:green"),
              ("marked, standing", lambda t: t.marked and t.name not in felled, "tab:red"),
              ("not marked", lambda t: not t.marked, "grey"))
    for label, pick, colour in groups:
        trees = [t for t in stand.trees if pick(t)]
        if trees:
            ax.scatter([t.x for t in trees], [t.y for t in trees],
                       s=[(60 * t.dbh) ** 2 for t in trees], color=colour, alpha=0.8,
                       label=f"{label} ({len(trees)})", edgecolors="k", linewidths=0.3)
    if "boom.chassis_x" in rec:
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
    ax.set_title(f"Time shares per work element: {fmt_or_na(p['trees_per_pmh'], '.0f')} trees/PMH,"
                 f" {fmt_or_na(p['m3_per_pmh'], '.1f')} m^3/PMH")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=5, fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "time_shares.png", dpi=110)
    plt.close(fig)
