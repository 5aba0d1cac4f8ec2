"""The mission supervisor: the paper's capture / fell / drag / process / move sequence.

Each phase produces, per control period, the desired joints ``q_des`` and joint rates
``q_dot`` for the inner loop, and the mass the head carries (kg). Capture phases close the
loop on the laser's trunk estimate (paper steps 2-9); drag and move phases follow planned
straight and circular tip paths; fell and process phases hold the boom still.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from cosim.control.flow import FlowBudget
from cosim.control.paths import ArcPath, StraightPath
from cosim.control.planner import CapturePlanner, LimitError, PathFollower, RateResolver
from cosim.control.servo import HeadServo, ZVShaper, pick_trunk, swing_velocity
from cosim.errors import ModelError, TerminationRequested
from cosim.kinematics import BoomKinematics
from cosim.sensing.stand import Stand, Tree

PHASE_KINDS = ("capture", "fell", "drag", "process", "move")


@dataclass
class Event:
    """Something the supervisor did: time (s), phase index, kind and a message."""

    t: float
    phase: int
    kind: str
    message: str
    #: what a viewer draws from it (a log's length, diameters, volume, pile position)
    data: dict[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """The event as events.json has it (time s, phase counted from 1, its data)."""
        return {"t": round(self.t, 4), "phase": self.phase + 1, "kind": self.kind,
                "message": self.message, **(self.data or {})}


@dataclass
class MissionSupervisor:
    """Runs the phases of a scenario's ``[[phase]]`` list; see :mod:`cosim.control`."""

    kin: BoomKinematics
    stand: Stand
    phases: list[dict[str, Any]]
    control: dict[str, Any]
    held: tuple[int, ...] = (0,)
    events: list[Event] = field(default_factory=list)
    index: int = -1
    load_mass: float = 0.0
    felled: set[str] = field(default_factory=set)
    laser_fixes: int = 0
    #: the head's swing angles (rad: about the tip pin, sideways) where a sensor gives them
    swing: list[float] | None = None
    #: this control period's measured joints (the array given to :meth:`update`) and their
    #: hanging point (m, {0}; not to be modified), where the caller computed it; None: by
    #: the kinematics
    measured: tuple[np.ndarray, np.ndarray] | None = None
    capture_errors: list[float] = field(default_factory=list)
    t_complete: float | None = None
    #: the run ends this long (s) after the last phase (TerminationRequested); None: it
    #: runs on to the stop time
    end_after_complete: float | None = None
    #: why the mission stopped before its end (a missed capture, the head below ground);
    #: None while it goes on or when it completed
    aborted: str | None = None
    t_aborted: float | None = None  # when it stopped (s)
    #: captures that did not settle within ``settle_tol`` by ``settle_timeout``: time (s),
    #: tree and the measured tip error (m)
    missed: list[tuple[float, str, float]] = field(default_factory=list)
    #: called when the head grips a felled stem (its mass in kg and the tree) or lets go
    #: (0, None): the plant adds or removes the payload
    on_load: Callable[[float, Tree | None], None] | None = None
    #: called about every ``progress_interval`` s of simulated time with the time (s) and a
    #: label of the phase ("2/7 fell"): the command line's progress bar
    on_progress: Callable[[float, str], None] | None = None
    progress_interval: float = 0.25

    #: whether the chassis moves to reach a target (else a target out of reach is an error)
    relocates = False
    phase_kinds: ClassVar[tuple[str, ...]] = PHASE_KINDS

    def __post_init__(self) -> None:
        c = self.control
        dt = float(c.get("dt", 0.01))
        resolver = RateResolver(self.kin, held=self.held)
        common = dict(vel=float(c.get("vel", 0.5)), acc=float(c.get("acc", 0.5)),
                      tol=float(c.get("tol", 0.03)), dt=dt)
        # a capture's own ramp: its shaper (control.shaper_period) cancels the swing it starts
        self.planner = CapturePlanner(resolver, **{**common, "acc": float(c.get(
            "capture_acc", common["acc"]))})
        self.follower = PathFollower(resolver, **common)
        self.dt = dt
        self.servo = HeadServo(self.kin, float(c.get("hang_length", 1.2)),
                               handover=float(c.get("servo_handover", 0.0)),
                               average=float(c.get("servo_average", 1.0)),
                               window=float(c.get("capture_window", 0.5)),
                               capture_tol=float(c.get("capture_tol", 0.005)),
                               still_speed=float(c.get("still_speed", 0.02)),
                               trim_rate=float(c.get("servo_trim_rate", 1.0)),
                               swing_period=float(c.get("shaper_period", 0.0)),
                               swing_tol=float(c.get("swing_tol", c.get("capture_tol",
                                                                        0.005))))
        period = float(c.get("shaper_period", 0.0))
        self.shaper = ZVShaper(period, dt) if period > 0 else None
        #: per capture: the laser's head-to-trunk distance (m), the head's speed by it
        #: (m/s) and the target's standard uncertainty (m) when it held (NaN: by the
        #: encoders; inf: too few scans)
        self.capture_laser: list[tuple[float, float, float]] = []
        #: (tree, grip height in m) -> the stand's trunk axis point there (m, world)
        self._grip_points: dict[tuple[str, float], np.ndarray] = {}
        #: capture targets (their bytes) found within reach (the boom's reach is fixed)
        self._reachable: set[bytes] = set()
        for i, ph in enumerate(self.phases):
            kind = ph.get("kind")
            if kind not in self.phase_kinds:
                raise ModelError(f"phase #{i + 1}: kind {kind!r} unknown (one of "
                                 f"{self.phase_kinds})")
            if kind == "capture" and not self.relocates:
                self.check_reach(ph.get("tree", ""), np.zeros((0, 8)))
            if kind in ("fell", "process") and not float(ph.get("duration", -1)) >= 0:
                raise ModelError(f"phase #{i + 1} ({kind}) needs duration >= 0 s")
            if kind == "drag" and len(ph.get("to", ())) != 3:
                raise ModelError(f"phase #{i + 1} (drag) needs to = [x, y, z] in m")
            if kind == "move" and (len(ph.get("via", ())) != 3 or "arc_to_azimuth" not in ph):
                raise ModelError(f"phase #{i + 1} (move) needs via = [x, y, z] (m) and "
                                 "arc_to_azimuth (rad)")
        self._q_hold = np.zeros(5)
        self._q_damp = np.zeros(5)
        self._t_phase = 0.0
        self._arrived_at: float | None = None
        self._tip_prev: tuple[np.ndarray, float] | None = None
        self._segments: list = []
        self._next_progress = 0.0
        #: the stand's trees, their number and :attr:`ground_z` of them
        self._ground: tuple[list[Tree] | None, int, float] = (None, 0, 0.0)

    # ------------------------------------------------------------------ helpers
    def limit_flow(self, budget: FlowBudget) -> None:
        """Plan joint rates within the supply's flow ``budget`` (a load-sensing pump): a
        short pump makes the mission slower, its paths unchanged."""
        self.planner.resolver.flow = budget

    @property
    def finished(self) -> bool:
        """True once the last phase has ended."""
        return self.index >= len(self.phases)

    @property
    def phase(self) -> dict[str, Any]:
        """The current phase's table."""
        return self.phases[self.index]

    def _log(self, t: float, message: str, data: dict[str, Any] | None = None) -> None:
        kind = self.phase["kind"] if 0 <= self.index < len(self.phases) else "end"
        self.events.append(Event(t, self.index, kind, message, data))

    @property
    def ground_z(self) -> float:
        """Ground height (m, {0}) under the stand: the lowest tree base (0 without trees)."""
        return min((t.ground_z for t in self.stand.trees), default=0.0)

    def _abort(self, t: float, q_hold: np.ndarray, reason: str) -> None:
        """Stop the mission: hold ``q_hold`` (the boom stays where it is) from ``t`` (s)."""
        self.aborted, self.t_aborted = reason, t
        self._q_hold = np.asarray(q_hold, float).copy()
        self._log(t, f"mission stopped: {reason}")

    def _tip(self, q: np.ndarray) -> np.ndarray:
        """The hanging point (m, {0}) at the joints ``q``: :attr:`measured`'s if ``q`` is
        its joints, else by the kinematics."""
        m = self.measured
        return m[1] if m is not None and m[0] is q else self.kin.tip(q)

    def _check_ground(self, t: float, q: np.ndarray) -> bool:
        """True (and the mission stopped) when the claws, ``hang_length`` below the
        measured tip, are below the ground: a broken sensor, a mis-signed actuator or an
        implausible target, never a state to grip or drag from."""
        tip = self._tip(q)
        claws = tip[2] - float(self.control.get("hang_length", 1.2))
        trees = self.stand.trees
        if self._ground[0] is not trees or self._ground[1] != len(trees):  # (its trees are
            self._ground = (trees, len(trees), self.ground_z)  # frozen)
        if claws < self._ground[2]:
            self._abort(t, q, f"head below ground: claws at z = {claws:.2f} m, ground at "
                              f"{self.ground_z:.2f} m (measured tip {np.round(tip, 2).tolist()} m)")
            return True
        return False

    def capture_target(self, tree_name: str, trunks: np.ndarray) -> np.ndarray:
        """Tip target (m, {0}) for gripping ``tree_name``: the boom-frame plan to the
        operator's designation (the stand) until the head's laser hands the final approach
        over to :class:`~cosim.control.servo.HeadServo`; with ``control.servo_handover`` 0
        (the default) the laser's trunk in the world frame instead (rows of detected trunks,
        :data:`cosim.sensing.component.SLOT`; the one placed within
        ``control.laser_match`` (m, default 1.0) of the designation, its radius within
        ``control.laser_radius_tol`` of the stand's, relative)."""
        tree = self.stand.by_name(tree_name)
        c = self.control
        z_grip = tree.ground_z + float(c.get("grip_height", 0.9))
        guess = self._grip_points.get((tree_name, z_grip))
        if guess is None:  # the stand does not change during a run
            guess = self._grip_points[tree_name, z_grip] = tree.point_at_height(z_grip)
        hang = np.array([0.0, 0.0, float(c.get("hang_length", 1.2))])
        match, r_tol = float(c.get("laser_match", 1.0)), float(c.get("laser_radius_tol", np.inf))
        # a fit whose radius is off by more than laser_radius_tol (relative; default: any
        # radius) is another stem or a biased arc, not the designated trunk
        if self.servo.handover <= 0.0:  # no servo: the laser's trunk in the world frame
            return self.to_base(self._laser_centre(trunks, guess, tree.radius, match, r_tol)
                                + hang)
        target = self.to_base(guess + hang)
        if self.servo.measure(trunks, target, tree.radius, match, r_tol, self.planner.speed):
            self.laser_fixes += 1
        if self.servo.target is not None:
            target[:2] = self.servo.command
        return target

    def _laser_centre(self, trunks: np.ndarray, guess: np.ndarray, radius: float,
                      match: float, r_tol: float) -> np.ndarray:
        """The detected trunk (rows of :data:`cosim.sensing.component.SLOT`, world x, y
        first) that :func:`~cosim.control.servo.pick_trunk` takes as the designated one
        near ``guess`` (m, world), at the guess's height; else ``guess``."""
        k = pick_trunk(trunks[:, :2].tolist(), trunks[:, 3].tolist(), guess, radius, match,
                       r_tol)
        if k is None:
            return guess
        self.laser_fixes += 1
        return np.array([trunks[k, 0], trunks[k, 1], guess[2]])

    def to_base(self, p: np.ndarray) -> np.ndarray:
        """A world point (m; stand and laser) in the chassis frame {0}: the same point for
        this stationary chassis (:class:`cosim.control.harvest.HarvestSupervisor` moves)."""
        return p

    def check_reach(self, tree_name: str, trunks: np.ndarray) -> np.ndarray:
        """The capture target of ``tree_name``; :class:`LimitError` naming the blocking
        joint or cylinder limits when the boom cannot reach it from here."""
        target = self.capture_target(tree_name, trunks)
        key = target.tobytes()
        if key in self._reachable:  # (a phase's entry checks the target checked at the start)
            return target
        reach = self.kin.reachability(target, locked=self.held, tol=1e-3)
        if reach:
            self._reachable.add(key)
        else:
            raise LimitError(
                f"tree {tree_name!r}: capture point {np.round(target, 2).tolist()} m is out of "
                f"reach by {reach.error:.2f} m ({'; '.join(reach.blocking)}); move the chassis "
                "closer (paper step 8) or edit the stand file")
        return target

    # ------------------------------------------------------------------ phases
    def _enter(self, t: float, q: np.ndarray) -> None:
        self.index += 1
        self._t_phase, self._arrived_at = t, None
        self._tip_prev: tuple[np.ndarray, float] | None = None
        self._q_hold = self.planner.q_des.copy() if self.index > 0 else q.copy()
        if self.finished:
            self.t_complete = t
            self._log(t, "mission complete")
            return
        ph = self.phase
        kind = ph["kind"]
        tip = self.kin.forward(self._q_hold)[:3, 3]
        if kind == "capture":
            self.servo.begin()
            self._q_damp = np.zeros(5)  # the swing damping's joint offset (rad, m)
            self.planner.tol = float(self.control.get("tol", 0.03))
            self.check_reach(ph["tree"], np.zeros((0, 8)))
            self.planner.begin(self._q_hold)
            if self.shaper is not None:
                self.shaper.begin(self._q_hold)
            self._log(t, f"capture {ph['tree']}: tip at {np.round(tip, 2).tolist()}")
        elif kind == "drag":
            path = StraightPath(tip, np.asarray(ph["to"], float), self.follower.vel,
                                self.follower.acc)
            self._segments = [path]
            self.follower.begin_path(self._q_hold, path)
            self._log(t, f"drag to {ph['to']} ({path.length:.2f} m)")
        elif kind == "move":
            via = np.asarray(ph["via"], float)
            axis = self.kin.frames(self._q_hold)[1][:3, 3]  # on the slew axis z1
            r0 = via - axis
            dphi = float(ph["arc_to_azimuth"]) - math.atan2(r0[1], r0[0])
            line = StraightPath(tip, via, self.follower.vel, self.follower.acc)
            arc = ArcPath(axis, via, dphi, 0.0, self.follower.vel, self.follower.acc)
            self._segments = [line, arc]
            self.follower.begin_path(self._q_hold, line)
            self._log(t, f"move: straight {line.length:.2f} m, arc {math.degrees(dphi):.0f} deg")
        else:
            self._log(t, f"{kind} for {float(ph['duration']):.2f} s")

    def update(self, t: float, q: np.ndarray, trunks: np.ndarray,
               ) -> tuple[np.ndarray, np.ndarray]:
        """Desired joints and joint rates for the control period starting at ``t`` (s),
        from measured joints ``q`` and detected trunks (rows x, y, z, r in m)."""
        if (self.t_complete is not None and self.end_after_complete is not None
                and t >= self.t_complete + self.end_after_complete - 1e-9):
            raise TerminationRequested(f"the mission is complete (t = {self.t_complete:.2f} "
                                       "s)", t)
        if self.on_progress is not None and t >= self._next_progress:
            self._next_progress = t + self.progress_interval
            n = len(self.phases)
            label = ("stopped" if self.aborted else "done" if self.finished else
                     f"{self.index + 1}/{n} {self.phase['kind']}" if self.index >= 0 else "start")
            self.on_progress(t, label)
        try:
            return self._update(t, q, trunks)
        except LimitError as exc:
            kind = self.phase["kind"] if not self.finished else "end"
            self._log(t, f"stopped: {exc}")
            raise LimitError(f"t = {t:.2f} s, phase {self.index + 1} ({kind}): {exc}") from None

    def _update(self, t: float, q: np.ndarray, trunks: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray]:
        if self.index < 0:
            self._enter(t, q)
        if self.finished or self.aborted is not None or self._check_ground(t, q):
            return self._q_hold, np.zeros(5)
        kind = self.phase["kind"]
        if kind in ("fell", "process"):
            if t - self._t_phase >= float(self.phase["duration"]) - 1e-9:
                self._end_hold(t)
                self._enter(t, q)
                return self._update(t, q, trunks)
            return self._q_hold, np.zeros(5)
        if kind == "capture":
            self.servo.record(t, q, self.swing, self._tip(q))
            target = self.capture_target(self.phase["tree"], trunks)
            if self.servo.engaged:  # close on the laser to a fraction of capture_tol
                self.planner.tol = min(self.planner.tol, 0.25 * self.servo.capture_tol)
            q_des, qdot, arrived = self.planner.step(target)
            if self.shaper is not None:  # the swing's excitation cancelled
                q_des, qdot = self.shaper.step(q_des, qdot)
            if arrived and self._arrived_at is None:  # the shaped command arrives later
                self._arrived_at = t + (self.shaper.lag if self.shaper is not None else 0.0)
            shaped = self._arrived_at is not None and t >= self._arrived_at - 1e-9
            if shaped:  # the boom's tracking error trimmed out (not the shaper's lag)
                self.servo.settle(self.dt)
            gain, qdot_swing = float(self.control.get("swing_gain", 0.0)), np.zeros(5)
            if shaped and self.servo.engaged and self.swing is not None and gain:
                # the swing left at the stop damped, past the shaper (which would cancel
                # the damping at the swing's period)
                qdot_swing = self.planner.resolver.rates(
                    q_des + self._q_damp, swing_velocity(self.swing, q[1], gain))
                self._q_damp = self._q_damp + qdot_swing * self.dt
            q_des, qdot = q_des + self._q_damp, qdot + qdot_swing
            if arrived:  # the hold may be met while the shaped command still arrives
                ref = target.copy()  # the trunk, not the command the trim moved off it
                if self.servo.engaged:
                    ref[:2] = self.servo.target
                err, settled = self._tip_settling(t, q, ref)
                laser = (math.nan, math.nan, math.nan)
                if self.servo.engaged:  # on the trunk and still by the head's laser
                    settled, dist, v_head = self.servo.still(t)
                    laser = (dist, v_head, self.servo.target_sigma)
                tol = float(self.control.get("settle_tol", 0.05))
                timeout = float(self.control.get("settle_timeout", 3))
                if settled or (err <= tol and t - self._arrived_at > timeout):
                    self.capture_errors.append(err)
                    self.capture_laser.append(laser)
                    by_laser = (f", head {laser[0]:.3f} m from the trunk by the laser"
                                if math.isfinite(laser[0]) else "")
                    if self.servo.engaged and not settled:  # held by the timeout
                        by_laser += (f" (by the timeout: the laser's target uncertain by "
                                     f"{laser[2] * 1e3:.0f} mm)" if math.isfinite(laser[2])
                                     else " (by the timeout: too few scans to fix the trunk)")
                    self._log(t, f"captured {self.phase['tree']}: tip error {err:.3f} m"
                                 f"{by_laser}")
                    self.planner.q_des = q_des.copy()  # the hold: as last commanded
                    self._enter(t, q)
                elif t - self._arrived_at > timeout:  # a capture that never got there
                    tree = self.phase["tree"]
                    self.missed.append((t, tree, err))
                    self._abort(t, q_des, f"missed {tree}: tip {err:.3f} m from its target "
                                          f"{timeout:g} s after arrival (settle_tol {tol:.3f} m)")
                    return self._q_hold, np.zeros(5)
            return q_des, qdot
        # drag / move: follow the path segments
        q_des, qdot, done = self.follower.step_path()
        if done and len(self._segments) > 1:
            self._segments.pop(0)
            self.follower.begin_path(self.follower.q_des, self._segments[0])
        elif done and self.arrived(t, q):
            self._segments.pop(0)
            self.planner.q_des = self.follower.q_des.copy()
            self._log(t, "path done")
            self._enter(t, q)
        return q_des, qdot

    def _tip_settling(self, t: float, q: np.ndarray, target: np.ndarray) -> tuple[float, bool]:
        """The measured tip's distance (m) from ``target`` (m, {0}) at joints ``q``, and
        whether it has settled there: within ``settle_tol`` and slower than
        ``settle_speed`` since the last call (at ``t``, s)."""
        tip = self._tip(q)
        d = tip - target  # (np.linalg.norm's sqrt(d . d), without its overhead)
        err = math.sqrt(d.dot(d))
        if self._tip_prev is not None and t > self._tip_prev[1]:
            d = tip - self._tip_prev[0]
            speed = math.sqrt(d.dot(d)) / (t - self._tip_prev[1])
        else:
            speed = math.inf
        self._tip_prev = (tip, t)
        return err, (err < float(self.control.get("settle_tol", 0.05))
                     and speed < float(self.control.get("settle_speed", 0.05)))

    def arrived(self, t: float, q: np.ndarray) -> bool:
        """Whether a drag or move whose planned path has ended (at ``t``, s) is done, the
        boom at measured joints ``q``: here at once (the plan's end)."""
        return True

    def _end_hold(self, t: float) -> None:
        kind = self.phase["kind"]
        if kind == "fell":
            tree_name = next((p["tree"] for p in reversed(self.phases[: self.index])
                              if p["kind"] == "capture"), None)
            if tree_name:
                tree = self.stand.by_name(tree_name)
                self.felled.add(tree.name)
                self.load_mass = tree.mass(float(self.control.get("trunk_density", 800.0)))
                self._log(t, f"felled {tree.name}: {self.load_mass:.0f} kg in the head")
                if self.on_load is not None:
                    self.on_load(self.load_mass, tree)
        elif kind == "process":
            self._log(t, f"processed: {self.load_mass:.0f} kg of logs dropped")
            self.load_mass = 0.0
            if self.on_load is not None:
                self.on_load(0.0, None)
