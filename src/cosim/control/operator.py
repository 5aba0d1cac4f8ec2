"""An operator at the controls: lever and button inputs mapped to the boom, the chassis and
the head (the paper's steps 1 and 8 are the operator's; its steps 6-7 the tip control).

The operator's input is a vector of :data:`INPUTS`: levers in -1..1 (``slew``, ``main``,
``jib``, ``ext`` for joint mode, one lever a function as on conventional harvesters;
``vx``, ``vy``, ``vz`` for boom-tip mode, the tip's Cartesian velocity in the chassis frame
{0} at ``control.vel`` m/s for a full lever, at most that for several; ``drive``, the
chassis speed along its heading at ``[chassis] speed`` m/s) and buttons in 0/1
(``tip_mode``, ``grip``, ``fell``, ``feed``, ``assist``, ``end``, ``work_point``).
:class:`OperatorSupervisor` turns it, every control period, into the desired joints and
rates of the controller's inner loop:

- joint mode: each joint's rate is its lever times ``OPERATOR_RATE`` of its rate limit (the
  pitch joint held);
- tip mode: the tip velocity resolved into joint rates through the kinematics' Jacobian
  (:class:`~cosim.control.planner.RateResolver`, with the held joints and rate limits);
- both ramp to a new lever position over ``RAMP_S`` (from rest to full);
- a desired pose past a joint or cylinder limit, or with the claws below ground, is not
  taken: the boom stops there, braked before it as from a released lever (over up to
  ``RAMP_S``, not from full speed within a period);
- ``assist`` (a press): the autonomous capture (:class:`~cosim.control.planner.
  CapturePlanner`, closed on the laser) of the nearest standing tree within reach; any lever
  takes the boom back;
- ``work_point`` (a press): the drive to the next work point (:mod:`cosim.control.work_point`:
  the boom to the transport pose, the chassis along its heading to the planner's work point
  for the next marked tree out of reach); any lever stops it;
- ``grip`` toggles the claws (they close on a standing stem whose axis is within
  ``control.grip_tol`` of the claws' centre), ``fell`` cuts the gripped stem (its mass to
  the head), ``feed`` held feeds the felled stem through the head at :data:`FEED_SPEED`
  cutting a log every ``LOG_LENGTH`` (a log event with length, top diameter and volume),
  the last log ending the stem (``processed``); ``end`` ends the run.

An input source gives the input at a control period's time ``t``: :class:`InputScript` (a
recorded or scripted sequence, piecewise constant) or the live page's latest
(:mod:`cosim.control.live_input`, logged at the period it was taken in, so that its log
replays to the same run).
"""

from __future__ import annotations

import bisect
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.control.harvest import HarvestSupervisor
from cosim.control.planner import LimitError
from cosim.control.supervisor import Event
from cosim.control.work_point import WorkPointGo, next_work_point
from cosim.errors import ModelError, TerminationRequested
from cosim.sensing.stand import Tree

LEVERS = ("slew", "main", "jib", "ext", "vx", "vy", "vz", "drive")
BUTTONS = ("tip_mode", "grip", "fell", "feed", "assist", "end", "work_point")
INPUTS = LEVERS + BUTTONS
#: joint of each joint-mode lever (index into q1..q5)
JOINT_OF = {"slew": 1, "main": 2, "jib": 3, "ext": 4}
#: share of a joint's rate limit at a full lever in joint mode
OPERATOR_RATE = 0.5
#: s from rest to a full lever's rate (and back): the valves' ramps, as on crane levers (a
#: step in the valve command rings the full-fidelity boom's hydraulic modes)
RAMP_S = 0.5
#: the share added to the boom's braking distance before a limit: a cylinder's stroke and
#: the ground curve in joint space, so a straight look-ahead would brake late
BRAKE_MARGIN = 0.2
#: m/s, the feed rollers' speed (harvester heads feed at 3-6 m/s)
FEED_SPEED = 4.0
#: m, the logs' length (a saw log; the bucking of a real head follows price lists)
LOG_LENGTH = 4.0
#: m, the smallest top diameter that makes a log (pulpwood's)
MIN_TOP = 0.07


def input_vector(values: dict[str, Any], where: str = "operator input") -> np.ndarray:
    """The input vector of ``values`` (names of :data:`INPUTS`, missing ones 0); a
    :class:`ModelError` naming a bad name or value and the fix."""
    out = np.zeros(len(INPUTS))
    for name, v in values.items():
        if name not in INPUTS:
            raise ModelError(f"{where}: {name!r} is no operator input (one of "
                             f"{', '.join(INPUTS)})")
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = math.nan
        lo = -1.0 if name in LEVERS else 0.0
        if not lo <= x <= 1.0:
            raise ModelError(f"{where}: {name} = {v!r} must be a number in [{lo:g}, 1]")
        out[INPUTS.index(name)] = x
    return out


def as_dict(u: np.ndarray) -> dict[str, float]:
    """The non-zero inputs of vector ``u`` by name."""
    return {n: float(x) for n, x in zip(INPUTS, u.tolist(), strict=True) if x != 0.0}


class InputScript:
    """A sequence of inputs (times in s, ascending), each held until the next. Replayable:
    the same inputs at the same times however often it is asked, so a run it drives can be
    run again at a finer step (a live page's input cannot)."""

    replayable = True

    def __init__(self, times: list[float], inputs: list[np.ndarray],
                 steps: dict[str, float | None] | None = None) -> None:
        self.times, self.inputs = list(times), [np.asarray(u, float) for u in inputs]
        self.log = list(zip(self.times, self.inputs, strict=True))
        self.steps = steps  # the recorded run's step_s and solver_step_s (s), if known

    @classmethod
    def load(cls, path: str | Path) -> InputScript:
        """An ``operator.json``: a run's, ``{"steps": {"step_s": s, "solver_step_s": s},
        "inputs": [...]}`` (the steps the run ran at), or written by hand, the inputs
        alone: ``[{"t": s, "input": {name: value}}, ...]``; :class:`ModelError` naming the
        file and the fix."""
        p = Path(path)
        try:
            data = json.loads(p.read_text())
        except (OSError, ValueError) as exc:
            raise ModelError(f"operator script {p}: cannot be read ({exc}); give a run's "
                             "operator.json") from None
        rows = data.get("inputs") if isinstance(data, dict) else data
        if not isinstance(rows, list) or not all(isinstance(r, dict) and "t" in r
                                                 for r in rows):
            raise ModelError(f"operator script {p}: needs a list of {{\"t\": s, \"input\": "
                             "{...}} entries")
        times = [float(r["t"]) for r in rows]
        if any(b < a for a, b in zip(times, times[1:], strict=False)):
            raise ModelError(f"operator script {p}: the times must ascend")
        steps = data.get("steps") if isinstance(data, dict) else None
        if steps is not None and not (isinstance(steps, dict) and all(
                v is None or isinstance(v, int | float) and not isinstance(v, bool) and v > 0
                for v in steps.values())):
            raise ModelError(f"operator script {p}: steps = {steps!r} needs step_s and "
                             "solver_step_s in s (a run's operator.json)")
        return cls(times, [input_vector(r.get("input", {}), f"{p} at t = {r['t']}")
                           for r in rows], steps)

    def at(self, t: float) -> np.ndarray:
        """The input held at ``t`` (s): the last entry at or before it (zeros before)."""
        k = bisect.bisect_right(self.times, t + 1e-9)
        return self.inputs[k - 1] if k else np.zeros(len(INPUTS))


def write_script(path: Path, log: list[tuple[float, np.ndarray]],
                 steps: dict[str, float | None] | None = None) -> None:
    """The input log as ``operator.json`` (replayable with :meth:`InputScript.load`), with
    the ``steps`` it ran at (``step_s``, ``solver_step_s``, s) if given."""
    rows = [{"t": round(t, 6), "input": as_dict(u)} for t, u in log]
    data = rows if steps is None else {"steps": steps, "inputs": rows}
    path.write_text(json.dumps(data, indent=1) + "\n")


@dataclass
class OperatorSupervisor(HarvestSupervisor):
    """The supervisor of an operator's run; see the module docstring. ``source``: the
    input source (``at(t)``)."""

    source: Any = None
    gripped: str | None = None  # the stem in the claws (standing or felled)
    fed: float = 0.0  # m of the felled stem fed through the head

    def __post_init__(self) -> None:
        super().__post_init__()
        self.index = 0
        self._q: np.ndarray | None = None
        self._u_prev = np.zeros(len(INPUTS))
        self._assist: str | None = None
        self._go: WorkPointGo | None = None
        self._vel = float(self.control.get("vel", 0.5))
        self._rates = self.kin.joint_rate_limits * OPERATOR_RATE
        self._qdot_cmd = np.zeros(5)  # the joint-mode rates and tip velocity, ramped
        self._v_cmd = np.zeros(3)

    @property
    def finished(self) -> bool:
        """True once the operator has ended the run."""
        return self.t_complete is not None

    def _say(self, t: float, kind: str, message: str,
             data: dict[str, Any] | None = None) -> None:
        self.events.append(Event(t, self.index, kind, message, data))

    def update(self, t: float, q: np.ndarray, trunks: np.ndarray,
               ) -> tuple[np.ndarray, np.ndarray]:
        """Desired joints and rates for the control period at ``t`` (s) from the operator's
        input, measured joints ``q`` and the laser's trunks (rows x, y, z, r; m, world)."""
        if self.t_complete is not None:
            raise TerminationRequested(f"the operator ended the run (t = {self.t_complete:.2f} "
                                       "s)", t)
        if self.on_progress is not None and t >= self._next_progress:
            self._next_progress = t + self.progress_interval
            self.on_progress(t, "operator")
        u = self.source.at(t)
        press = (u > 0.5) & (self._u_prev <= 0.5)
        self._u_prev = u
        b = dict(zip(BUTTONS, press[len(LEVERS):].tolist(), strict=True))
        lever = dict(zip(LEVERS, u[:len(LEVERS)].tolist(), strict=True))
        if self._q is None:
            self._q = np.asarray(q, float).copy()
            self._say(t, "operator", "operator at the controls")
        self._pose = self.chassis.pose(t)
        moving_levers = any(lever[n] != 0.0 for n in LEVERS if n != "drive")
        if self._go is not None and (moving_levers or lever["drive"] != 0.0):
            self._say(t, "operator", f"drive to the work point for {self._go.tree} "
                                     "cancelled: the operator took over")
            self._go = None
        if self._go is None:
            self.chassis.command(t, lever["drive"] * self.chassis.speed, self.dt)
        if b["end"]:
            self.t_complete = t
            self._say(t, "end", "mission complete: the operator ended the run")
        self._head_functions(t, q, b, u[INPUTS.index("feed")] > 0.5)
        if b["work_point"] and self._go is None and self._assist is None:
            self._start_go(t)
        if self._go is not None:
            return self._go_step(t)
        if b["assist"] and self._assist is None:
            self._start_assist(t)
        elif moving_levers and self._assist is not None:
            self._say(t, "operator", f"assist cancelled: the operator took {self._assist} back")
            self._assist = None
        if self._assist is not None:
            self._qdot_cmd[:], self._v_cmd[:] = 0.0, 0.0
            return self._assist_step(t, q, trunks)
        tip = u[INPUTS.index("tip_mode")] > 0.5
        v_want, qdot_want = np.zeros(3), np.zeros(5)
        if tip:
            stick = np.array([lever["vx"], lever["vy"], lever["vz"]])
            v_want = self._vel * stick / max(1.0, float(np.linalg.norm(stick)))  # <= vel
        else:
            for name, i in JOINT_OF.items():
                qdot_want[i] = lever[name] * self._rates[i]
        qdot_want, v_want = self._brake(qdot_want, v_want)
        step = self._rates * self.dt / RAMP_S
        self._qdot_cmd += np.clip(qdot_want - self._qdot_cmd, -step, step)
        dv = v_want - self._v_cmd
        dv_max = self._vel * self.dt / RAMP_S
        self._v_cmd += dv * min(1.0, dv_max / max(float(np.linalg.norm(dv)), 1e-12))
        qdot = self._qdot_cmd.copy()
        if self._v_cmd.any():
            qdot += self.planner.resolver.rates(self._q, self._v_cmd)
        return self._advance(qdot)

    def _brake(self, qdot_want: np.ndarray, v_want: np.ndarray,
               ) -> tuple[np.ndarray, np.ndarray]:
        """The wanted joint rates (rad/s, m/s) and tip velocity (m/s), released where the
        boom, ramped down from its commands now as from a released lever, would stop only
        past a limit: a joint lever before its joint's limit, every lever and the tip before
        a pose :meth:`_blocked` (in tip mode a joint at its limit stops there, the others
        go on). So a limit stops the boom over up to ``RAMP_S``, as a lever does,
        not within one period from full speed: such a step in the valve commands rings the
        full-fidelity boom's hydraulic modes (the held pitch joint's loop chatters). A
        reversed lever is kept: it brakes as fast."""
        joint, tip = self._qdot_cmd, np.zeros(5)
        if self._v_cmd.any():
            tip = self.planner.resolver.rates(self._q, self._v_cmd)
        t_joint = RAMP_S * np.abs(joint) / np.maximum(self._rates, 1e-12)
        t_tip = RAMP_S * float(np.linalg.norm(self._v_cmd)) / max(self._vel, 1e-12)
        # this period and the next, then the ramp's braking distance with BRAKE_MARGIN
        q_stop = self._q + (joint + tip) * 2 * self.dt + (joint * t_joint + tip * t_tip) * (
            1.0 + BRAKE_MARGIN) / 2
        lo, hi = self.kin.joint_limits[:, 0], self.kin.joint_limits[:, 1]
        past = (q_stop < lo) | (q_stop > hi)
        blocked = self._blocked(np.minimum(np.maximum(q_stop, lo), hi))
        on = qdot_want * joint > 0.0  # still driven towards the limit
        qdot_want = np.where((past | blocked) & on, 0.0, qdot_want)
        if blocked and float(v_want @ self._v_cmd) > 0.0:
            v_want = np.zeros(3)
        return qdot_want, v_want

    def _blocked(self, q: np.ndarray) -> bool:
        """Whether joints ``q`` put a cylinder past its stroke or the claws below ground."""
        kin = self.kin
        c = kin.to_cylinders(q)
        claws = kin.forward(q)[2, 3] - float(self.control.get("hang_length", 1.2))
        return bool(np.any(c < kin.cylinder_limits[:, 0]) or np.any(c > kin.cylinder_limits[:, 1])
                    or claws < self.ground_z + 0.05)

    def _advance(self, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The desired joints one period on at ``qdot``: a joint stops at its limit; a pose
        :meth:`_blocked` is not taken (held)."""
        lo, hi = self.kin.joint_limits[:, 0], self.kin.joint_limits[:, 1]
        q_new = np.minimum(np.maximum(self._q + qdot * self.dt, lo), hi)
        qdot = np.where((q_new <= lo) | (q_new >= hi), 0.0, qdot)
        if self._blocked(q_new):
            return self._q.copy(), np.zeros(5)
        self._q = q_new
        return q_new.copy(), qdot

    # ------------------------------------------------------------------ work point
    def _start_go(self, t: float) -> None:
        """The drive to the next work point (:mod:`cosim.control.work_point`)."""
        found = next_work_point(self, t)
        if isinstance(found, str):
            self._say(t, "operator", f"work point: {found}")
            return
        name, pose = found
        self._qdot_cmd[:], self._v_cmd[:] = 0.0, 0.0
        self._go = WorkPointGo(name, pose, self.stow_move(self._q))
        self._say(t, "drive", f"drive to ({pose.x:.2f}, {pose.y:.2f}) m for {name}: boom to "
                              "the transport pose")

    def _go_step(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        q_des, qdot, arrived = self._go.step(self, t)
        self._q = q_des.copy()
        if arrived:
            self._pose = self.chassis.pose(t)
            self.visited.append((t, self._pose))
            self._say(t, "drive", f"arrived at ({self._pose.x:.2f}, {self._pose.y:.2f}) m, "
                                  f"the work point for {self._go.tree}")
            self._go = None
        return q_des, qdot

    # ------------------------------------------------------------------ assist
    def _start_assist(self, t: float) -> None:
        """The autonomous capture of the nearest standing tree within reach."""
        head = self._pose.to_world(self.kin.forward(self._q)[:3, 3])
        found = None
        for tree in sorted(self.stand.standing(self.felled),
                           key=lambda tr: math.hypot(tr.x - head[0], tr.y - head[1])):
            target = self.capture_target(tree.name, np.zeros((0, 4)))
            if self.kin.reachability(target, locked=self.held, tol=1e-3):
                found = tree.name
                break
        if found is None:
            self._say(t, "operator", "assist: no standing tree within reach from here")
            return
        self._assist, self._arrived_at = found, None
        self.planner.begin(self._q)
        self._say(t, "capture", f"capture {found}: assist")

    def _assist_step(self, t: float, q: np.ndarray, trunks: np.ndarray,
                     ) -> tuple[np.ndarray, np.ndarray]:
        name = self._assist
        target = self.capture_target(name, trunks)
        try:
            q_des, qdot, arrived = self.planner.step(target)
        except LimitError as exc:
            self._say(t, "operator", f"assist stopped: {exc}")
            self._assist = None
            return self._q.copy(), np.zeros(5)
        self._q = q_des.copy()
        if arrived:
            self._arrived_at = t if self._arrived_at is None else self._arrived_at
            err = float(np.linalg.norm(self.kin.forward(q)[:3, 3] - target))
            tol = float(self.control.get("settle_tol", 0.05))
            if err < tol or t - self._arrived_at > float(self.control.get("settle_timeout", 3)):
                self.capture_errors.append(err)
                self._say(t, "capture", f"captured {name}: tip error {err:.3f} m")
                self._assist = None
                self._grip(t, q)
        return q_des, qdot

    # ------------------------------------------------------------------ head
    def _claws(self, q: np.ndarray) -> np.ndarray:
        """The claws' centre (m, world) at measured joints ``q``."""
        tip = self._pose.to_world(self.kin.forward(q)[:3, 3])
        return tip - np.array([0.0, 0.0, float(self.control.get("hang_length", 1.2))])

    def _grip(self, t: float, q: np.ndarray) -> None:
        claws = self._claws(q)
        tol = float(self.control.get("grip_tol", 0.10))
        for tree in self.stand.standing(self.felled):
            if not tree.ground_z < claws[2] < tree.ground_z + tree.height:
                continue
            axis = tree.point_at_height(float(claws[2]))
            d = math.hypot(axis[0] - claws[0], axis[1] - claws[1])
            if d <= tol + tree.radius:
                self.gripped = tree.name
                self._say(t, "operator", f"gripped {tree.name}: axis {d:.3f} m from the claws")
                return
        self._say(t, "operator", "grip: no stem between the claws")

    def _head_functions(self, t: float, q: np.ndarray, b: dict[str, bool], feed: bool) -> None:
        if b["grip"]:
            if self.gripped is None:
                self._grip(t, q)
            elif self.gripped in self.felled:
                self._say(t, "operator", f"released {self.gripped}: {self.load_mass:.0f} kg "
                                         "dropped")
                self._drop()
            else:
                self._say(t, "operator", f"opened the claws on {self.gripped}")
                self.gripped = None
        if b["fell"] and self.gripped is not None and self.gripped not in self.felled:
            tree = self.stand.by_name(self.gripped)
            self.felled.add(tree.name)
            self.fed = 0.0
            self.load_mass = tree.mass(float(self.control.get("trunk_density", 800.0)))
            self._say(t, "fell", f"felled {tree.name}: {self.load_mass:.0f} kg in the head")
            if self.on_load is not None:
                self.on_load(self.load_mass, tree)
        if feed and self.gripped in self.felled:
            self._feed(t, self.stand.by_name(self.gripped))

    def _feed(self, t: float, tree: Tree) -> None:
        """Feed the stem one period; a log cut at each ``LOG_LENGTH``, the stem processed
        when its top is thinner than ``MIN_TOP``."""
        self.fed += FEED_SPEED * self.dt
        butt = tree.ground_z + float(self.control.get("grip_height", 0.9))
        top_z = butt + len(self.logs_of(tree.name)) * LOG_LENGTH + LOG_LENGTH
        if self.fed < (len(self.logs_of(tree.name)) + 1) * LOG_LENGTH:
            return
        d_top = _diameter_at(tree, top_z)
        if d_top < MIN_TOP:
            self._say(t, "process", f"processed: {self.load_mass:.0f} kg of logs dropped "
                                    f"({len(self.logs_of(tree.name))} logs of {tree.name})")
            self._drop()
            return
        d_butt = _diameter_at(tree, top_z - LOG_LENGTH)
        volume = math.pi * LOG_LENGTH * (d_butt**2 + d_butt * d_top + d_top**2) / 12.0
        head = self._claws(self._q)
        log = {"tree": tree.name, "t_s": t, "assortment": "log",
               "pile_m": [round(float(head[0]), 3), round(float(head[1]), 3), tree.ground_z],
               "z0_m": top_z - LOG_LENGTH - tree.ground_z, "length_m": LOG_LENGTH,
               "butt_diameter_m": round(d_butt, 4), "top_diameter_m": round(d_top, 4),
               "volume_m3": round(volume, 5)}
        self.logs.append(log)
        self._say(t, "process", f"log {len(self.logs_of(tree.name))} of {tree.name}: "
                                f"{LOG_LENGTH:g} m, top {d_top * 100:.0f} cm, {volume:.3f} m^3",
                  {"log": {k: v for k, v in log.items() if k != "t_s"}})

    def logs_of(self, name: str) -> list[dict[str, Any]]:
        """The logs cut from tree ``name``."""
        return [g for g in self.logs if g["tree"] == name]

    def _drop(self) -> None:
        self.load_mass, self.gripped, self.fed = 0.0, None, 0.0
        if self.on_load is not None:
            self.on_load(0.0, None)


def _diameter_at(tree: Tree, z: float) -> float:
    """The stem's diameter (m) at height ``z`` (m, world): a cone from the breast-height
    diameter at 1.3 m to zero at the top."""
    h = z - tree.ground_z
    return max(0.0, tree.dbh * (tree.height - h) / max(tree.height - 1.3, 1e-6))
