"""Head-relative servoing of a capture's final approach (the paper's steps 2-4 and 9 closed
on the head's own laser, not on the encoders).

The laser on the head reports each trunk relative to the head's point, ``(u, v)`` forward
and left in the head's frame (:mod:`cosim.sensing.component`). The machine knows its head
from the encoders and the head link's swing sensor: ``h``, the tip of the boom's forward
kinematics plus the swing's offset of the head from below it (:func:`swing_offset`, zero
where the head is taken as plumb), heading ``q2`` (the rotator keeps the head along the
slew plane). A measurement places the trunk at ``m = h(t_s) + R(q2(t_s)) (u, v)`` in the
chassis frame, ``t_s`` the time of its returns: whatever the boom's deflection and the
head's swing, ``m`` is the point the head estimate must reach for the real head to sit on
the trunk. The hand-over from the boom-frame plan (the stand's designation) happens at the
first scan that sees the designated trunk (:func:`pick_trunk`) within ``handover`` (m) of
the head; from there the capture's target is the mean of ``m`` over the last ``average``
(s) of scans; once the planned tip is slower than :data:`SLOW` the mean is of all the scans
taken since (a scan at speed carries the lag between the encoders and the laser), each
placed with the one radius all of the trunk's scans fit (:func:`common_radius_centre`). After
arrival the target is trimmed by the head's remaining offset from it (``trim_rate``, 1/s:
the boom's tracking error), and the capture holds once, over the last ``window`` (s), the
head estimate stayed within ``capture_tol`` (m) of the target and moved slower than
``still_speed`` (m/s) on average: the scans fix where the trunk is, the encoders and the
swing sensor how the head moved since, free of the range noise.

The hanging head's swing can also be damped with the boom (:func:`swing_velocity`): the
tip moves toward where the head has swung, at ``swing_gain`` (m/s per rad of swing), a
lighter option than the model-predictive crane control of Kalmari et al.; a capture's
planned joints can go through a zero-vibration shaper of the swing period (:class:`ZVShaper`).
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections import deque
from dataclasses import dataclass, field
from itertools import islice

import numpy as np

from cosim.control.shaper_kernel import zv_step
from cosim.kinematics import BoomKinematics

#: planned tip speed (m/s) below which the scans are the final approach's own
SLOW = 0.1
#: the capture holds only once the target's standard uncertainty is below this fraction of
#: the capture tolerance (a target from few or scattered scans is not yet the trunk)
CERTAIN = 0.5
#: largest trim of the target (m, each of x and y): the boom's tracking error, not a new
#: target
TRIM_MAX = 0.05


def pick_trunk(xy: list, radii: list[float], guess: np.ndarray, radius: float,
               match: float, r_tol: float) -> int | None:
    """Which detected trunk is the designated one: the index of the trunk placed at ``xy``
    (m, rows x, y) nearest ``guess`` (m, x, y first) among those within ``match`` (m) of it
    whose radius ``radii`` (m) is within ``r_tol`` (relative) of ``radius`` (m); a fit so
    far off in radius is another stem or a biased arc. None if there is none."""
    gx, gy = float(guess[0]), float(guess[1])
    best, k_best = match, None
    for k, ((x, y), r) in enumerate(zip(xy, radii, strict=True)):
        d = math.hypot(x - gx, y - gy)
        if d < best and abs(r - radius) <= r_tol * radius:  # a NaN placement: never
            best, k_best = d, k
    return k_best


@dataclass
class HeadServo:
    """The final approach on the laser's head-relative trunk measurements."""

    kin: BoomKinematics
    hang: float = 1.25
    handover: float = 1.0
    average: float = 1.0
    window: float = 0.5
    capture_tol: float = 0.005
    still_speed: float = 0.02
    #: the swing angles' lever arms to the head's point (m; :func:`swing_offset`): 0 for
    #: a head taken as plumb
    arms: tuple[float, float] = (0.0, 0.0)
    #: rate (1/s) at which the tip's command is trimmed by the head's remaining offset from
    #: the target after arrival: the boom's tracking error (its valves' and pressure
    #: feedback's give) taken out
    trim_rate: float = 1.0
    #: the hanging head's swing period (s): the capture holds only once the swing's
    #: amplitude (its offset and rate, :func:`swing_offset`) is below ``swing_tol`` (m)
    #: too; 0: not judged
    swing_period: float = 0.0
    swing_tol: float = 0.005
    #: the scanner's distance (m) behind the head's point along its heading: each beam to
    #: the trunk starts there
    mount: float = 0.0
    #: encoder head estimates: time (s), x, y (m, chassis frame), heading (rad)
    _history: deque = field(default_factory=lambda: deque(maxlen=400))
    #: their times (s), as a sequence to bisect
    _times: deque = field(default_factory=lambda: deque(maxlen=400))
    #: the estimates recorded since the start (the history keeps the last 400)
    _recorded: int = 0
    #: the last scan not taken: its rows, the other inputs of :meth:`measure` (the
    #: reference point, the last sample's time) and the oldest record (counted from the
    #: first) that placed a row
    _unseen: tuple | None = None
    #: the last scan's rows and the newest row's time (s)
    _newest: tuple = (None, -math.inf)
    #: the designated trunk's scans: time (s), m x, y (m), head-to-trunk in {0} x, y (m),
    #: 1 if the planned tip was slower than SLOW then, the fitted radius (m), the beam's
    #: unit direction from the scanner to the trunk in {0} x, y
    samples: list[tuple[float, ...]] = field(default_factory=list)
    target: np.ndarray | None = None  # the averaged m (m, chassis frame)
    trim: np.ndarray = field(default_factory=lambda: np.zeros(2))  # added to it (m)
    #: the target's own standard uncertainty (m, :func:`common_radius_centre`): the capture
    #: holds only once it is below :data:`CERTAIN` times ``capture_tol``
    target_sigma: float = math.inf

    def begin(self) -> None:
        """A new capture: not handed over yet."""
        self.samples, self.target, self.target_sigma = [], None, math.inf
        self.trim = np.zeros(2)

    @property
    def command(self) -> np.ndarray:
        """The tip's target (m, x, y, chassis frame): the averaged trunk, trimmed."""
        return self.target + self.trim

    def settle(self, dt: float) -> None:
        """After arrival, one control period ``dt`` (s): the trim integrates the head
        estimate's offset from the target at :attr:`trim_rate`, up to :data:`TRIM_MAX`."""
        if self.target is not None and self._history:
            offset = self.target - np.array(self._history[-1][1:3])
            trim = self.trim + self.trim_rate * dt * offset  # (np.clip: several times slower)
            self.trim = np.minimum(np.maximum(trim, -TRIM_MAX), TRIM_MAX)

    @property
    def engaged(self) -> bool:
        """True once the final approach closes on the laser."""
        return self.target is not None

    def record(self, t: float, q: np.ndarray, swing: list[float] | None = None,
               tip: np.ndarray | None = None) -> None:
        """The encoder head estimate at ``t`` (s) from joints ``q`` (their hanging point
        ``tip`` in m, where known) and, where the head has a swing sensor, its swing angles
        ``swing`` (rad; :func:`swing_offset` with :attr:`arms`)."""
        x, y, _ = (self.kin.tip(q) if tip is None else tip).tolist()
        heading = float(q[1])
        ox, oy = swing_xy(swing, heading, self.arms) if swing is not None else (0.0, 0.0)
        self._history.append((t, x + ox, y + oy, heading, ox, oy))
        self._times.append(t)
        self._recorded += 1

    def _nearest(self, t: float) -> int:
        """The index of the recorded encoder head estimate nearest ``t`` (of equally near
        ones, the oldest; the recorded times increase): the first recorded at ``t`` or later
        or the one before it, then back over equally near ones."""
        times = self._times
        k = bisect_left(times, t)
        if k == len(times) or (k > 0 and not abs(times[k - 1] - t) > abs(times[k] - t)):
            k -= 1
        best = abs(times[k] - t)
        while k > 0 and not abs(times[k - 1] - t) > best:
            k -= 1
            best = abs(times[k] - t)
        return k

    def measure(self, rows: np.ndarray, guess: np.ndarray, radius: float, match: float,
                radius_tol: float, speed: float = 0.0) -> bool:
        """Take the scan ``rows`` (:data:`cosim.sensing.component.SLOT` columns) of the
        designated trunk: the row placed nearest ``guess`` (x, y; m, chassis frame; the
        filtered target once engaged) that :func:`pick_trunk` takes with ``match`` (m),
        ``radius`` (m) and ``radius_tol`` (relative); ``speed`` (m/s) is the planned tip's.
        True if it was a new scan of it."""
        if not len(rows) or not self._history:
            return False
        if self.samples:
            newest = self._newest
            if rows is not newest[0] or rows.flags.writeable:  # (read-only: the same scan)
                self._newest = newest = (rows, float(rows[:, 7].max()))
            if newest[1] <= self.samples[-1][0]:
                return False  # the laser holds its last scan
        ref = self.target if self.target is not None else np.asarray(guess[:2], float)
        inputs = (float(ref[0]), float(ref[1]), radius, match, radius_tol, self.mount,
                  self.handover, self.target is None,
                  self.samples[-1][0] if self.samples else -math.inf)
        unseen = self._unseen
        if unseen is not None and rows is unseen[0] and inputs == unseen[1] and \
                unseen[2] >= self._recorded - len(self._times):
            return False  # the same scan, placed from the same (kept) records, not taken
        placed = []  # per row: time, m x, y, head-to-trunk x, y, beam x, y
        used = self._recorded  # the oldest record placing a row (counted from the first)
        for _, _, _, _, u, v, _, t_s in rows.tolist():
            k = self._nearest(t_s)
            used = min(used, self._recorded - len(self._times) + k)
            _, hx, hy, yaw, _, _ = self._history[k]
            c, sn = math.cos(yaw), math.sin(yaw)
            dx, dy = c * u - sn * v, sn * u + c * v
            bu, bv = u + self.mount, v  # from the scanner, in the head's frame
            b = math.hypot(bu, bv) or 1.0
            placed.append((t_s, hx + dx, hy + dy, dx, dy,
                           (c * bu - sn * bv) / b, (sn * bu + c * bv) / b))
        k = pick_trunk([p[1:3] for p in placed], rows[:, 3].tolist(), ref, radius, match,
                       radius_tol)
        # a scan not taken gives the same answer to the same inputs until a newer record
        # would place a row nearer (none while the newest is past every row's time) or the
        # oldest record used leaves the history
        if self._times[-1] >= max(p[0] for p in placed):
            self._unseen = (rows, inputs, used)
        if k is None or (self.samples and placed[k][0] <= self.samples[-1][0]):
            return False
        t_s, mx, my, dx, dy, bx, by = placed[k]
        if self.target is None and math.hypot(dx, dy) > self.handover:
            return False  # still on the boom-frame plan
        self._unseen = None
        self.samples.append((t_s, mx, my, dx, dy, float(speed < SLOW), float(rows[k, 3]),
                             bx, by))
        slow = [smp for smp in self.samples if smp[5] > 0]
        recent = slow or [smp for smp in self.samples if smp[0] >= t_s - self.average]
        self.target, self.target_sigma = common_radius_centre(np.array(recent),
                                                              np.array(self.samples)[:, 6])
        return True

    def still(self, t: float) -> tuple[bool, float, float]:
        """Whether the head is on the trunk and still at ``t`` (s): over the last
        :attr:`window`, every head estimate within :attr:`capture_tol` of the target (the
        laser's trunk, averaged over scans since the planned tip slowed) and its path
        shorter than :attr:`still_speed` times the window. The scans fix where the trunk
        is, the encoders and the swing sensor how the head moves since (its motion free of
        the range noise); with a :attr:`swing_period`, the swing's amplitude below
        :attr:`swing_tol` as well (a head swinging through the trunk is not on it), and the
        target's own uncertainty below :data:`CERTAIN` times :attr:`capture_tol`.
        Returns (held, largest head-to-trunk distance in m, the head's mean speed in
        m/s)."""
        slow = [smp[0] for smp in self.samples if smp[5] > 0]
        if self.target is None or len(slow) < 3 or slow[-1] - slow[0] < self.window:
            return False, math.inf, math.inf
        # the records since the window's start (their times increase; np.diff's steps)
        k = bisect_left(self._times, t - self.window - 1e-9)
        if len(self._times) - k < 2:
            return False, math.inf, math.inf
        rows = np.array(list(islice(self._history, k, None)))
        path, swing = rows[:, :3], rows[:, 4:6]
        dist = float(np.hypot(*(path[:, 1:3] - self.target).T).max())
        steps = path[1:, 1:3] - path[:-1, 1:3]
        speed = float(np.hypot(steps[:, 0], steps[:, 1]).sum() / (path[-1, 0] - path[0, 0]))
        held = dist < self.capture_tol and speed < self.still_speed \
            and self.target_sigma < CERTAIN * self.capture_tol
        if held and self.swing_period > 0:  # amplitude from offset and rate (1/omega),
            # the rate over the window (a step's difference is the sensor's jitter)
            rate = (swing[-1] - swing[0]) / (path[-1, 0] - path[0, 0])
            amp = math.hypot(float(np.hypot(*swing.T).max()),
                             float(np.hypot(*rate)) * self.swing_period / (2 * math.pi))
            held = amp < self.swing_tol
        return held, dist, speed


def common_radius_centre(samples: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, float]:
    """The trunk's centre (m, x, y) and its standard uncertainty (m) from scans ``samples`` (rows as
    :attr:`HeadServo.samples`): each scan's centre moved along its beam to where the median
    of ``radii`` (m: the fitted radii of every scan of this trunk, the approach's too)
    would put it, then :func:`robust_mean`. One trunk has one radius, and on a near arc a
    fit fixes the surface's range far better than its curvature: along the beam a scan's
    centre moves with its radius (correlation 0.996 at the capture's range). The radius
    does not lag with the head's motion as a position does, so the scans taken on the way
    in fix it too. The uncertainty combines the kept centres' scatter over their number
    and the median radius's (1.25 times the radii's spread over the root of their number);
    infinite from fewer than three scans."""
    centres = samples[:, 1:3] - (samples[:, 6] - median(radii.tolist()))[:, None] \
        * samples[:, 7:9]
    kept = centres[_kept(centres)]
    if len(kept) < 3 or len(radii) < 3:
        return robust_mean(centres), math.inf
    var = float(_sample_var(kept).sum()) / len(kept) \
        + (1.25 * math.sqrt(_sample_var(radii))) ** 2 / len(radii)
    return np.add.reduce(kept, axis=0) / len(kept), math.sqrt(var)


def _sample_var(x: np.ndarray) -> np.ndarray | float:
    """``np.var(x, axis=0, ddof=1)`` in its own operations (its sums, the deviations'
    squares), without its argument handling (tens of us a call)."""
    n = len(x)
    d = x - np.add.reduce(x, axis=0, keepdims=True) / n
    return np.add.reduce(d * d, axis=0) / (n - 1)


def robust_mean(points: np.ndarray, cut: float = 2.5) -> np.ndarray:
    """The mean (m) of ``points`` (n, 2; m) less those farther from their median (x and y
    apart) than ``cut`` times the points' median distance from it: a fit that strayed
    (centimetres to decimetres, at a high range noise) is left out, while of a Gaussian
    scatter only about 1 % is (most of the mean's efficiency kept: the scans' errors have
    heavier tails than a Gaussian's, which a wider cut let in)."""
    keep = _kept(points, cut)
    return points[keep].mean(axis=0) if keep.any() else np.median(points, axis=0)


def _kept(points: np.ndarray, cut: float = 2.5) -> np.ndarray:
    """Which ``points`` (n, 2; m) :func:`robust_mean` keeps: those within ``cut`` times
    the points' median distance from their median."""
    dist = np.hypot(*(points - [median(x) for x in points.T.tolist()]).T)
    return dist <= cut * median(dist.tolist())


def median(values: list[float]) -> float:
    """NumPy's median of ``values`` (the middle one, or the mean of the middle two), by
    sorting a list: several times faster than ``np.median`` on a few dozen values."""
    n = len(values)
    if n == 0 or any(v != v for v in values):  # none, or a NaN: NumPy's own answer
        return float(np.median(values))
    s, m = sorted(values), n // 2
    return s[m] if n % 2 else (s[m - 1] + s[m]) / 2.0


def swing_offset(swing: tuple[float, float] | list[float], heading: float,
                 arms: tuple[float, float]) -> np.ndarray:
    """Horizontal offset (m, chassis frame; z = 0) of the head's point from below its
    hanging point, from the swing angles ``swing_pin`` (about the tip pin, whose horizontal
    axis is normal to the slew plane of azimuth ``heading``, rad) and ``swing_side`` (about
    the horizontal normal to it), as :meth:`cosim.mechanics.readout.Readout.head` defines
    them; ``arms`` (m): the point's distances below the tip pin and below the shackle's
    second pin (:attr:`cosim.mechanics.data.MechanicsData.swing_arms`). A swing about the
    pin moves the head along the slew plane's radial line, a sideways swing along the pin."""
    return np.array([*swing_xy(swing, heading, arms), 0.0])


def swing_xy(swing: tuple[float, float] | list[float], heading: float,
             arms: tuple[float, float]) -> tuple[float, float]:
    """:func:`swing_offset`'s x and y (m), in plain floats."""
    pin, side = swing
    c, s = math.cos(heading), math.sin(heading)
    a, b = arms[0] * math.sin(pin), arms[1] * math.sin(side)
    return a * c - b * s, a * s + b * c


def swing_velocity(swing: tuple[float, float] | list[float], heading: float,
                   gain: float) -> np.ndarray:
    """Horizontal tip velocity (m/s, chassis frame) that damps the head's swing: toward
    where the head has swung, ``gain`` (m/s per rad) times the swing (:func:`swing_offset`
    with unit arms). A pendulum whose suspension follows its bob so, ``x' = gain theta``,
    gets the damping ``gain / L`` (1/s) into ``L theta'' + gain theta' + g theta = 0``."""
    return swing_offset(swing, heading, (gain, gain))


@dataclass
class ZVShaper:
    """Zero-vibration input shaper of the desired joints: half of them now, half as they
    were half a swing ``period`` (s) ago, every control period ``dt`` (s). The two halves'
    swings cancel, so a motion so shaped leaves a pendulum of that period still (Singer and
    Seering's ZV shaper; it lags the motion by a quarter period on average)."""

    period: float
    dt: float
    #: the plans of the last half period, a ring (its oldest row :attr:`_oldest`)
    _past: np.ndarray = field(default_factory=lambda: np.zeros((1, 0)))
    _oldest: int = 0

    def __post_init__(self) -> None:  # the kernel loaded before a run, on scratch arrays
        zv_step(np.zeros((1, 1)), 0, np.zeros(1), np.zeros(1), 1.0, np.empty(1), np.empty(1))

    @property
    def lag(self) -> float:
        """How long (s) the shaped motion goes on after the planned one has ended: the
        delayed half's half period."""
        return max(1, round(0.5 * self.period / self.dt)) * self.dt

    def begin(self, q: np.ndarray) -> None:
        """Start from joints ``q`` (at rest)."""
        n = round(self.lag / self.dt)
        self._past, self._oldest = np.tile(np.asarray(q, float), (n, 1)), 0

    def step(self, q_des: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The shaped (q_des, q_dot) of this period's planned ``q_des`` and ``qdot``: half of
        them, half the plan of half a period ago and its rate
        (:func:`~cosim.control.shaper_kernel.zv_step`)."""
        if self._past.shape[1] != len(q_des) or len(qdot) != len(q_des):
            raise ValueError(f"the shaper was begun with {self._past.shape[1]} joints, "
                             f"stepped with {len(q_des)} and {len(qdot)} rates")
        q_out, qdot_out = np.empty(len(q_des)), np.empty(len(q_des))
        self._oldest = zv_step(self._past, self._oldest, np.asarray(q_des, float),
                               np.asarray(qdot, float), self.dt, q_out, qdot_out)
        return q_out, qdot_out
