"""The HydraulicCylinder FMU's relief valve, end cushions and end stops, through the FMU
adapter (removing them from the C sources must not go unnoticed by the suite).

Each test drives the FMU (FMI 2.0 and 3.0) into the regime where the feature acts and
checks it against physics, with a control run that switches the feature off by its
*parameter* (``p_relief`` at its maximum, ``s_cushion = 0``, ``k_stop = 0``), so the
assertion is shown to depend on the feature and not to hold anyway.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path

VERSIONS = ("2.0", "3.0")


def _cylinder(version: str, **params: float) -> FMUComponent:
    comp = FMUComponent("cyl", fmu_path("HydraulicCylinder", version), parameters=params)
    comp.setup(0.0)
    return comp


def _areas(p: dict[str, float]) -> tuple[float, float]:
    return math.pi / 4 * p["D_piston"] ** 2, math.pi / 4 * (p["D_piston"] ** 2 - p["D_rod"] ** 2)


def _squeeze(version: str, **params: float) -> tuple[np.ndarray, dict[str, float]]:
    """Valve shut (u = 0), the piston pushed in at 5 cm/s for 1.5 s from s = 0.6 m: chamber A
    is compressed. Returns p_A (Pa) after every 1 ms step and the FMU's parameters."""
    c = _cylinder(version, **params)
    ip = [p.name for p in c.outputs].index("p_A")
    h, v, s0 = 1e-3, -0.05, 0.6
    out = np.empty(1500)
    try:
        for k in range(out.size):
            t = k * h
            c.set_inputs(np.array([0.0, s0 + v * t, v]))
            assert c.do_step(t, h)
            out[k] = c.get_outputs()[ip]
        return out, dict(c.parameters)
    finally:
        c.terminate()


@pytest.mark.parametrize("version", VERSIONS)
def test_relief_valve_opens_at_its_setting_and_caps_the_pressure(version: str) -> None:
    """The port relief valve is fully open (Q_nom) at 1.05 p_relief (variables.toml); the
    squeeze displaces a_A |s_dot| = 0.77 l/s, 31 % of Q_nom = 2.5 l/s, so on a linear
    opening the pressure settles at p_relief (1 + 0.05 x 0.31) = 1.0154 p_relief: asserted
    within [1.0, 1.03] p_relief (the upper bound is half-way to full opening at 1.05).

    Control: with the relief set out of reach, the same squeeze drives p_A past 2 p_relief
    (closed-chamber compression, beta_eff ~ 1 GPa over a 7.7 l chamber losing 75 cm3)."""
    p_a, par = _squeeze(version)
    p_r = par["p_relief"]
    a_a, _ = _areas(par)
    share = a_a * 0.05 / par["Q_nom"]
    assert 0.2 < share < 0.5  # the squeeze's flow is within the valve's range (see docstring)
    expected = p_r * (1 + 0.05 * share)
    assert p_a.max() <= 1.03 * p_r, p_a.max() / p_r
    assert p_a.max() >= p_r, p_a.max() / p_r  # it reached the setting: the relief capped it
    # it settles at the valve's linear characteristic (0.5 % of p_relief: its rounding)
    assert abs(p_a[-200:].mean() - expected) < 5e-3 * p_r, (p_a[-200:].mean() / p_r, expected / p_r)
    assert np.ptp(p_a[-200:]) < 1e-3 * p_r  # and holds it: a steady flow through the valve

    closed, _ = _squeeze(version, p_relief=1.5e8)
    assert closed.max() > 2 * p_r, closed.max() / p_r
    # below the setting both runs are the same compression
    below = p_a < 0.9 * p_r
    assert np.allclose(p_a[below], closed[below], rtol=1e-6)


def _drive_into_end(version: str, **params: float) -> dict[str, np.ndarray | float]:
    """A 2 t mass on the cylinder, valve fully open (u = 1) from s = 0.75 m at rest, pushed
    into the extended end for 1.5 s (semi-implicit Euler at 0.2 ms; the end stop's
    sqrt(k_stop / m) = 224 rad/s gives 0.045 rad a step)."""
    c = _cylinder(version, **params)
    names = [p.name for p in c.outputs]
    h, m, s, v = 2e-4, 2000.0, 0.75, 0.0
    n = int(1.5 / h)
    rec = {k: np.empty(n) for k in ("s", "v", "F", "p_A", "p_B")}
    try:
        for k in range(n):
            c.set_inputs(np.array([1.0, s, v]))
            assert c.do_step(k * h, h)
            o = c.get_outputs()
            v += h * o[names.index("F")] / m
            s += h * v
            rec["s"][k], rec["v"][k] = s, v
            for key in ("F", "p_A", "p_B"):
                rec[key][k] = o[names.index(key)]
        return {**rec, **{k: float(x) for k, x in c.parameters.items()}}
    finally:
        c.terminate()


def _at(run: dict, position: float) -> float:
    """Piston velocity when it first passes ``position``."""
    s = run["s"]
    i = int(np.argmax(s >= position))
    assert s[i] >= position, "the piston never got there"
    return float(run["v"][i])


@pytest.mark.parametrize("version", VERSIONS)
def test_cushion_decelerates_the_piston_before_the_stop(version: str) -> None:
    """Flow-limited at ~0.35 m/s when it enters the 20 mm cushion, the piston meets the
    cushion's damping rising linearly to d_cushion = 500 kN s/m: it reaches the end at
    about 0.69 of its entry speed (0.24 / 0.35 m/s, measured); asserted below 0.85. Without
    the cushion (control, s_cushion = 0) it reaches the end at its entry speed (asserted
    above 0.95: only the rising pressure in A's shrinking flow can slow it)."""
    run = _drive_into_end(version)
    stroke, sc = run["stroke"], run["s_cushion"]
    entry, end = _at(run, stroke - sc), _at(run, stroke)
    assert entry > 0.2  # it arrives at speed
    assert end < 0.85 * entry, (entry, end)
    free = _drive_into_end(version, s_cushion=0.0)
    assert _at(free, stroke) > 0.95 * _at(free, stroke - sc)


@pytest.mark.parametrize("version", VERSIONS)
def test_end_stop_holds_the_piston_at_the_stroke_end(version: str) -> None:
    """At rest against the extended end, the stop's spring k_stop carries the pressure force:
    s - stroke = (p_A a_A - p_B a_B) / k_stop (3.2 mm at supply pressure; friction and
    cushion vanish at rest). Asserted within 2 % of that penetration (the residual velocity
    of the settling mass, |v| < 1 mm/s, is asserted too). Control: with k_stop = 0 the
    piston goes on past the end (by more than 10 cm in the same time)."""
    run = _drive_into_end(version)
    a_a, a_b = _areas(run)
    stroke, k = run["stroke"], run["k_stop"]
    tail = slice(-500, None)  # the last 0.1 s
    assert np.abs(run["v"][tail]).max() < 1e-3
    pen = run["s"][tail] - stroke
    f_p = run["p_A"][tail] * a_a - run["p_B"][tail] * a_b
    assert np.all(pen > 0) and np.allclose(pen, f_p / k, rtol=0.02), (pen[-1], f_p[-1] / k)
    assert run["s"].max() < stroke + 1.5 * f_p[-1] / k  # no big overshoot either: the cushion
    free = _drive_into_end(version, k_stop=0.0)
    assert free["s"][-1] > stroke + 0.1
