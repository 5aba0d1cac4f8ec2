"""The capture's head-relative servo helpers: the zero-vibration shaper and the swing
damping direction, against a linear pendulum integrated here."""

from __future__ import annotations

import math

import numpy as np

from cosim.control.servo import ZVShaper, pick_trunk, swing_offset, swing_velocity

G = 9.81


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
        a = (float(rate[0]) - v) / dt
        v = float(rate[0])
        # d'' = -(g / L) d - a (the suspension's acceleration swings the bob back)
        dd += (-(G / L) * d - a) * dt
        d += dd * dt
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
