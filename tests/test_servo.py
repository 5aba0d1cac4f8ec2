"""The capture's head-relative servo helpers: the zero-vibration shaper and the swing
damping direction, against a linear pendulum integrated here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.control.servo import ZVShaper, pick_trunk, swing_offset, swing_velocity

G = 9.81


def _bob_step(d: float, dd: float, a: float, L: float, dt: float) -> tuple[float, float]:
    """One semi-implicit Euler step (``dt``, s) of a pendulum's bob offset ``d`` (m) and its
    rate ``dd`` (m/s) below a suspension accelerating at ``a`` (m/s^2):
    d'' = -(g / L) d - a (the suspension's acceleration swings the bob back)."""
    dd += (-(G / L) * d - a) * dt
    return d + dd * dt, dd


def _residual_swing(shaper: ZVShaper | None, L: float, dt: float = 0.001) -> float:
    """Largest swing (m, bob from below the suspension) 8-12 s after the start of a 1 m
    rest-to-rest move of the suspension at 0.5 m/s, ramped by 0.5 m/s^2 (the capture
    planner's profile), of a pendulum of length ``L`` (m)."""
    v = 0.0  # the suspension's velocity
    d = dd = 0.0  # bob offset from below the suspension, and its rate
    if shaper is not None:
        shaper.begin(np.zeros(1))
    plan = pv = 0.0
    out = []
    for k in range(int(12.0 / dt)):
        left = 1.0 - plan
        pv = min(0.5, pv + 0.5 * dt, math.sqrt(max(2 * 0.5 * left, 0.0)))
        plan = min(1.0, plan + pv * dt)
        target, rate = np.array([plan]), np.array([pv])
        if shaper is not None:
            target, rate = shaper.step(target, rate)
        d, dd = _bob_step(d, dd, (float(rate[0]) - v) / dt, L, dt)
        v = float(rate[0])
        if k * dt > 8.0:
            out.append(abs(d))
    return max(out)


def test_zv_shaper_cancels_the_swing_of_its_period() -> None:
    """A pendulum of period 3.2 s moved rest-to-rest: shaped for its period the residual
    swing is below a tenth of the unshaped one; shaped for a 10 % wrong period it is still
    below a third (the ZV shaper's known sensitivity). Achieved: 0.40 m unshaped, 0.4 mm
    shaped, 62 mm at the wrong period."""
    L = G * (3.2 / (2 * math.pi)) ** 2
    plain = _residual_swing(None, L)
    assert plain > 0.005
    assert _residual_swing(ZVShaper(3.2, 0.001), L) < 0.1 * plain
    assert _residual_swing(ZVShaper(3.2 * 1.1, 0.001), L) < 0.33 * plain


def test_swing_velocity_follows_the_head() -> None:
    """The damping velocity is horizontal, scales with the gain, and points where the head
    swung (:func:`swing_offset`, whose sign the boom's own head checks in
    test_boom_hydraulics): a swing about the tip pin moves the head out along the slew
    plane's radial line, a sideways swing along the pin's axis."""
    heading = 0.4
    radial = np.array([math.cos(heading), math.sin(heading), 0.0])
    pin_axis = np.array([-math.sin(heading), math.cos(heading), 0.0])
    v_pin = swing_velocity((0.05, 0.0), heading, 2.0)
    v_side = swing_velocity((0.0, 0.05), heading, 2.0)
    assert v_pin[2] == 0.0 and v_side[2] == 0.0
    assert abs(v_pin @ pin_axis) < 1e-12 and abs(v_pin @ radial - 2 * math.sin(0.05)) < 1e-12
    assert abs(v_side @ radial) < 1e-12 and abs(v_side @ pin_axis - 2 * math.sin(0.05)) < 1e-12
    assert np.allclose(swing_offset((0.05, 0.0), heading, (1.15, 0.9)), 1.15 * v_pin / 2.0)
    assert np.allclose(swing_offset((0.0, 0.05), heading, (1.15, 0.9)), 0.9 * v_side / 2.0)


def test_pick_trunk_takes_the_nearest_designated_one() -> None:
    """The one trunk-match rule of the laser's world target and of the servo: the nearest
    placed trunk within the match distance whose radius fits; a nearer stem of another
    radius, a NaN placement or none within reach: not taken."""
    guess = np.array([5.0, 2.0, 0.9])
    xy = [(5.05, 2.0), (5.2, 2.1), (float("nan"), 2.0), (6.5, 2.0)]
    radii = [0.20, 0.13, 0.13, 0.13]
    assert pick_trunk(xy, radii, guess, 0.13, 1.0, np.inf) == 0
    assert pick_trunk(xy, radii, guess, 0.13, 1.0, 0.2) == 1  # 0.20 m is another stem
    assert pick_trunk(xy, radii, guess, 0.13, 0.1, 0.2) is None
    assert pick_trunk(xy[2:3], radii[2:3], guess, 0.13, 1.0, np.inf) is None
    assert pick_trunk([], [], guess, 0.13, 1.0, np.inf) is None


def _damped_swing(gain: float, shaper: ZVShaper | None, L: float, dt: float = 0.001) -> float:
    """Largest swing (m) 6-8 s after a pendulum of length ``L`` (m) started 5 cm out,
    its suspension held still by the plan and moved by the damping velocity ``gain`` (m/s
    per rad of swing) toward the bob: added to the plan past the ``shaper`` (None), or fed
    through it (the plan's rate, shaped)."""
    v = x = 0.0  # the suspension's velocity and its damping offset
    d, dd = 0.05, 0.0  # bob offset from below the suspension, and its rate
    if shaper is not None:
        shaper.begin(np.zeros(1))
    out = []
    for k in range(int(8.0 / dt)):
        v_damp = gain * d / L
        if shaper is None:
            rate = v_damp
        else:  # the damping's offset planned, then shaped
            x += v_damp * dt
            rate = float(shaper.step(np.array([x]), np.array([v_damp]))[1][0])
        d, dd = _bob_step(d, dd, (rate - v) / dt, L, dt)
        v = rate
        if k * dt > 6.0:
            out.append(abs(d))
    return max(out)


def test_swing_damping_works_past_the_shaper_not_through_it() -> None:
    """The tip following the head's swing damps it (``gain / L`` per s); the same damping
    fed through a zero-vibration shaper of the swing's period is mostly cancelled by it
    (the shaper passes nothing at that period): so the supervisor adds it after the shaper.
    Achieved (L = 1.63 m, 2.56 s, gain 2 m/s/rad): 5 cm of swing down to 1.0 mm past the
    shaper, 36 mm through it. The shaped motion ends the shaper's ``lag`` after the plan's."""
    period = 2.56
    L = G * (period / (2 * math.pi)) ** 2
    free = _damped_swing(0.0, None, L)
    assert free > 0.045  # undamped: the swing stays
    assert _damped_swing(2.0, None, L) < 0.05 * free
    assert _damped_swing(2.0, ZVShaper(period, 0.001), L) > 0.5 * free
    shaper = ZVShaper(period, 0.01)
    assert shaper.lag == pytest.approx(1.28)
    shaper.begin(np.zeros(1))
    shaped = [float(shaper.step(np.ones(1), np.zeros(1))[0][0]) for _ in range(200)]
    assert shaped[127] == 0.5 and shaped[128] == 1.0  # the plan's step, 1.28 s later


def test_the_hold_waits_for_the_swing_to_die_out() -> None:
    """A head estimate on the target and still holds the capture; with the swing period
    given, only once the swing's amplitude (offset and rate) is below capture_tol too: a
    head held 6 mm off plumb is refused (without the period it is taken), one swinging by
    3 mm at the period is taken."""
    from cosim.control.servo import HeadServo
    from cosim.kinematics import BoomKinematics

    kin = BoomKinematics.from_toml("harvester.toml")
    q = np.array([0.0, 0.3, 0.5, -1.2, 0.6])
    arm, period = 1.15, 2.56

    def held(swing_m: float, omega: float, swing_period: float) -> bool:
        servo = HeadServo(kin, window=0.3, arms=(arm, arm), swing_period=swing_period)
        servo.begin()
        for k in range(101):  # 1 s of control periods
            servo.record(0.01 * k, q, [math.asin(swing_m * math.cos(omega * 0.01 * k) / arm),
                                       0.0])
        servo.samples = [(t, 0.0, 0.0, 0.0, 0.0, 1.0) for t in (0.0, 0.5, 1.0)]
        servo.target = kin.forward(q)[:2, 3] + swing_offset(
            [math.asin(swing_m / arm), 0.0], float(q[1]), (arm, arm))[:2] * (omega == 0.0)
        servo.target_sigma = 0.0  # a certain target: the swing alone decides
        return servo.still(1.0)[0]

    w = 2 * math.pi / period
    assert held(0.006, 0.0, 0.0) and not held(0.006, 0.0, period)
    assert held(0.003, w, period)


def test_robust_mean_leaves_out_strayed_fits() -> None:
    """The servo's target from its scans: a Gaussian scatter's mean (its efficiency, which
    the median lacks: over 2000 draws of 10 the spread is 1.08x the mean's, the median's
    1.19x), with a fit strayed by 30 cm left out."""
    from cosim.control.servo import robust_mean

    rng = np.random.default_rng(3)
    draws = rng.normal(0.0, 0.007, (2000, 10, 2))
    robust = np.array([robust_mean(d) for d in draws])
    assert np.std(robust) < 1.1 * np.std(draws.mean(axis=1))
    assert np.std(np.median(draws, axis=1)) > 1.15 * np.std(draws.mean(axis=1))
    strayed = draws[0].copy()
    strayed[3] = [0.3, -0.2]
    assert np.hypot(*robust_mean(strayed)) < 0.006
    assert np.hypot(*strayed.mean(axis=0)) > 0.03


def test_one_radius_for_all_scans_places_the_trunk_to_millimetres() -> None:
    """Ten captures of a 26 cm stem on the head's point (LMS1xx-class defaults: 12 mm range
    noise; the scanner 0.4 m behind the point), through the laser component and the servo,
    each of 24 scans on the way in and 8 once slow: the targets scatter less than 0.7 times
    as much as the plain robust means of the slow scans' centres (along the beam a fit's
    centre moves with its radius, which the approach's scans fix too: 4x the scans, at
    best half the scatter), and every target is within 5 mm of the true axis (achieved:
    scatter 2.2 mm against 3.7 mm, at worst 3.7 mm off)."""
    from cosim.control.servo import HeadServo, robust_mean
    from cosim.kinematics import BoomKinematics
    from cosim.sensing.component import N_TRUNKS, SLOT, LaserComponent
    from cosim.sensing.laser import LaserScanner
    from cosim.sensing.stand import Stand, Tree

    kin = BoomKinematics.from_toml("harvester.toml")
    q = np.array([0.0, 0.3, 0.5, -1.2, 0.6])
    head = kin.forward(q)[:3, 3]
    axis = head[:2] + [0.003, -0.002]
    laser = LaserComponent("laser", LaserScanner.from_table({"seed": 7}),
                           Stand([Tree("t", *axis, 0.26, 15.0)]), mount_offset=0.4)
    servo = HeadServo(kin, mount=0.4)
    common, plain = [], []
    for capture in range(10):
        servo.begin()
        for k in range(32):
            t = 0.1 * (32 * capture + k)
            servo.record(t, q)
            laser.set_inputs(np.array([*head, q[1]]))
            laser.do_step(t, 0.1)
            rows = np.asarray(laser.get_outputs()[:-1]).reshape(N_TRUNKS, len(SLOT))
            assert servo.measure(rows[rows[:, 3] > 0], axis, 0.13, 0.3, 0.3,
                                 speed=0.5 if k < 24 else 0.0)
        common.append(servo.target - axis)
        plain.append(robust_mean(np.array(servo.samples)[24:, 1:3]) - axis)
    scatter = [math.sqrt(np.linalg.eigvalsh(np.cov(np.array(e).T))[-1]) for e in (common, plain)]
    assert scatter[0] < 0.7 * scatter[1]
    assert np.hypot(*np.array(common).T).max() < 0.005


def test_median_is_numpys() -> None:
    """The servo's median of a list: NumPy's, bit for bit, for odd and even counts, repeats
    and a NaN."""
    from cosim.control.servo import median

    gen = np.random.default_rng(6)
    for n in (1, 2, 3, 8, 21, 40):
        values = gen.normal(0.15, 0.01, n).round(4).tolist()  # (rounded: repeats)
        assert median(values) == float(np.median(values))
    assert math.isnan(median([0.1, math.nan, 0.2]))


def test_a_held_scan_not_taken_is_not_placed_again_unless_its_records_change() -> None:
    """Scans held over many periods before and after the hand-over, their returns before,
    at and after the recorded times, one held until the records it was placed from leave
    the history, some without the trunk: the servo's answers and target equal those of a
    servo that places every scan afresh."""
    from cosim.control.servo import HeadServo
    from cosim.kinematics import BoomKinematics

    kin = BoomKinematics.from_toml("harvester.toml")
    servos = [HeadServo(kin, handover=1.0) for _ in range(2)]
    placed = [0, 0]
    for n, servo in enumerate(servos):  # count the rows placed
        nearest = servo._nearest

        def counted(t: float, n: int = n, nearest=nearest) -> int:
            placed[n] += 1
            return nearest(t)

        servo._nearest = counted
    q = np.array([0.0, 0.1, 0.35, -0.6, 0.4])
    guess = kin.tip(q) + [1.2, 0.1, 0.0]
    answers = [[], []]
    rows = None
    for k in range(900):
        t = 0.01 * k
        q[1] = 0.1 + 0.05 * math.sin(0.5 * t)  # the head turns: placements move with it
        if k % 10 == 0 and not 300 <= k < 750:  # a new scan (a long hold between)
            t_s = t + (-0.05, 0.0, 0.03, -5.0)[k // 10 % 4]  # returns before or after
            u = 1.6 - 0.001 * k  # the trunk nears the head: handed over late in the run
            rows = np.array([[0.0, 0.0, 0.0, 0.12, u, 0.1, 0.0, t_s],
                             [0.0, 0.0, 0.0, 0.3, 0.5, -0.4, 0.0, t_s]])
            if k >= 800 and k % 20:  # after the hand-over, scans without the trunk too
                rows = rows[1:]
            rows.flags.writeable = False
        for n, servo in enumerate(servos):
            servo.record(t, q)
            if n:
                servo._unseen = None  # placed afresh
            answers[n].append((servo.measure(rows, guess, 0.12, 1.0, 0.3),
                               None if servo.target is None else servo.target.tolist()))
    assert answers[0] == answers[1]
    assert any(a[0] for a in answers[0]) and answers[0][-1][1] is not None
    assert placed[0] < 0.6 * placed[1]  # (most held scans not placed again)


def test_sample_variance_is_numpys() -> None:
    """The servo's sample variance of points (n, 2) and of radii (n,): NumPy's ``var`` and
    ``std`` with ddof 1, bit for bit, over counts across NumPy's blocks of eight."""
    from cosim.control.servo import _sample_var

    gen = np.random.default_rng(9)
    for n in range(3, 40):
        points, radii = gen.normal(5.0, 0.01, (n, 2)), gen.normal(0.15, 0.004, n)
        assert np.array_equal(_sample_var(points), np.var(points, axis=0, ddof=1))
        assert math.sqrt(_sample_var(radii)) == float(np.std(radii, ddof=1))


@pytest.mark.parametrize("period", [0.01, 0.02, 0.5])  # half a period: 1, 1 and 25 steps
def test_zv_shaper_ring_is_the_delay_line_bit_for_bit(period: float) -> None:
    """The compiled shaper's ring gives, bit for bit, the delay line's NumPy formulas: half
    the plan, half the plan of ``lag`` ago, whose rate is its difference to the next one."""
    from collections import deque

    rng = np.random.default_rng(7)
    shaper, dt = ZVShaper(period, 0.01), 0.01
    q0 = rng.normal(size=5)
    shaper.begin(q0)
    n = round(shaper.lag / dt)
    past = deque([q0.copy()] * n, maxlen=n)
    for _ in range(80):
        q_des, qdot = rng.normal(size=5), rng.normal(size=5)
        old = past[0]
        past.append(q_des.copy())
        want = 0.5 * (q_des + old), 0.5 * (qdot + (past[0] - old) / dt)
        got = shaper.step(q_des, qdot)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
    with pytest.raises(ValueError, match="begun with 5 joints"):
        shaper.step(np.zeros(3), np.zeros(3))
