"""The coupling judged against a monolithic reference of the same equations.

``models/lift_boom_losses.toml`` (the one-cylinder lift boom with friction, leakage, hose
compliance, spool dynamics, overlap and a lift - hold - lower - hold cycle) co-simulated
with the master's default scheme, against tests/lift_boom_reference.py: the boom and the
FMU's equations (tests/hydref.py) as one stiff ODE, Radau at rtol 1e-10. The reference is
checked first: converged in its tolerance, and, with the losses off, equal to the Exudyn
monolithic reference of tests/test_lift_boom.py (HydraulicActuatorSimple).

Targets: piston position within 1 mm and cap pressure within 5 % of its peak at
a 5 ms macro step, 2 mm and 10 % at 10 ms; the observed convergence order from 2.5, 5 and
10 ms at least about 1. The same targets on lift_boom.toml (no losses), against the same
kind of reference.
"""

from __future__ import annotations

import math
from functools import cache

import hydref
import lift_boom_reference as lbr
import numpy as np
import pytest

from cosim.master import MasterOptions, simulate
from cosim.master.python_components import PiecewiseLinear
from cosim.mechanics.lift_boom import CylinderParameters, LiftBoomParameters
from cosim.system import load_system

# its module fixtures (reference runs) take tens of seconds on a loaded machine
pytestmark = pytest.mark.timeout(300)

MODEL = "lift_boom_losses.toml"
T_END = 10.0
GRID = 1e-4  # s, reference output grid: every macro step of the runs is on it
TARGETS = {5e-3: (1e-3, 0.05), 1e-2: (2e-3, 0.10)}  # H: (position m, p_A / peak p_A)
ORDER_STEPS = (2.5e-3, 5e-3, 1e-2)


@pytest.fixture(scope="module")
def ref() -> dict[str, np.ndarray]:
    return lbr.solve(MODEL, T_END, rtol=1e-10, grid=GRID)


@cache
def _run(h: float, model: str = MODEL) -> tuple[dict[str, np.ndarray], dict, str | None]:
    system, _ = load_system(model)
    res = simulate(system, MasterOptions(step=h), T_END, raise_on_failure=False)
    rec = res.recorder
    status = getattr(res, "status", "completed")  # the watchdog's verdict, where it exists
    failure = res.failure or (None if status == "completed" else status)
    return ({"time": rec.time, "s": rec["boom.s_lift"], "p_A": rec["cyl.p_A"]}, res.energy[0],
            failure)  # fmt: skip


def errors(ref: dict[str, np.ndarray], h: float, model: str = MODEL) -> dict:
    """Max position error (m) and max cap-pressure error over the peak reference cap
    pressure of the default scheme at macro step h (s), the bond energy, the failure (or
    the run's status if not completed)."""
    run, energy, failure = _run(h, model)
    t = run["time"]
    i = np.rint(t / GRID).astype(int)
    assert np.allclose(i * GRID, t, atol=1e-9)  # every macro step is a reference point
    return {"s": float(np.max(np.abs(run["s"] - ref["s"][i]))),
            "p_A": float(np.max(np.abs(run["p_A"] - ref["p_A"][i])) / np.max(ref["p_A"])),
            "energy": energy, "failed": failure}  # fmt: skip


# ---- the reference ---------------------------------------------------------------------


def test_reference_cycle_lifts_holds_lowers_and_stays_off_the_ends(ref) -> None:
    s, t = ref["s"], ref["time"]
    at = {k: s[int(round(k / GRID))] for k in (0.5, 2.9, 4.0, 6.6, 10.0)}
    assert at[2.9] - at[0.5] > 0.15 and at[4.0] - at[2.9] < 1e-3  # lifted, then holds
    assert at[4.0] - at[6.6] > 0.15 and abs(at[10.0] - at[6.6]) < 1e-3  # lowered, holds
    data = lbr.model_data(MODEL)
    stroke = data["components"]["cyl"]["parameters"]["stroke"]
    assert 0.1 < s.min() and s.max() < stroke - 0.1  # cushions are off: the ends not reached
    assert np.max(ref["p_A"]) > 1.2e7 and np.max(ref["p_A"]) < 0.9 * 24e6  # relief shut
    assert abs(ref["x_v"][t > 9.0]).max() < 0.05  # the spool is back in the overlap: shut
    # the ringing after the quick stop decays (friction, leakage, spool damping)
    late = ref["s_dot"][(t > 6.4) & (t < 6.9)], ref["s_dot"][t > 9.0]
    assert np.ptp(late[1]) < 0.02 * np.ptp(late[0])


def test_reference_is_converged(ref) -> None:
    loose = lbr.solve(MODEL, T_END, rtol=1e-8, grid=GRID)
    assert np.max(np.abs(loose["s"] - ref["s"])) < 1e-6  # 1 um
    assert np.max(np.abs(loose["p_A"] - ref["p_A"])) < 1e-5 * np.max(ref["p_A"])


@pytest.fixture(scope="module")
def lossless() -> tuple[dict, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """lift_boom.toml (no losses, ideal spool, valve steps): this reference and Exudyn's
    monolithic HydraulicActuatorSimple (trapezoidal rule, 0.1 ms)."""
    data = lbr.model_data("lift_boom.toml")
    cp, valve = data["components"]["cyl"]["parameters"], data["components"]["valve"]["parameters"]
    cyl = CylinderParameters(**{k: cp[k] for k in (
        "D_piston", "D_rod", "stroke", "V_dead_A", "V_dead_B", "beta", "p_S", "p_T", "Q_nom",
        "dp_nom", "p_B0")})  # fmt: skip
    exu = lbr.exudyn(LiftBoomParameters(), cyl, valve["times"], valve["values"],
                               T_END, step=GRID)  # fmt: skip
    return data, lbr.solve(data, T_END, rtol=1e-10, grid=GRID), exu


def _deviation(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> tuple[float, float, float]:
    i = np.rint(b["time"] / GRID).astype(int)
    return (float(np.max(np.abs(a["s"][i] - b["s"]))),
            *(float(np.max(np.abs(a[p][i] - b[p])) / np.max(np.abs(a[p]))) for p in ("p_A", "p_B")))


def test_reference_without_losses_matches_exudyn(lossless) -> None:
    """Within 0.06 mm and 0.12 % / 0.2 % of peak p_A / p_B: the position difference is the
    FMU's 0.1 bar cracking pressure of the supply check valve (absent in Exudyn's actuator),
    the pressure difference the trapezoidal rule at the valve steps (it shrinks neither
    at 0.05 nor at 0.2 ms)."""
    _, mine, exu = lossless
    ds, dp_a, dp_b = _deviation(mine, exu)
    assert ds < 6e-5 and dp_a < 1.2e-3 and dp_b < 2e-3, (ds, dp_a, dp_b)


def test_reference_without_check_valve_offset_matches_exudyn_closer(lossless, monkeypatch) -> None:
    """The check, relief and make-up valves opening at dp = 0 instead of DP_KINK: the
    position difference to Exudyn drops to about 0.01 mm."""
    data, _, exu = lossless
    monkeypatch.setattr(hydref, "cracked", lambda dp: max(dp, 0.0))
    ds, dp_a, _ = _deviation(lbr.solve(data, T_END, rtol=1e-9, grid=GRID), exu)
    assert ds < 2e-5 and dp_a < 1.2e-3, (ds, dp_a)


# ---- the co-simulation against it ------------------------------------------------------


@pytest.mark.parametrize("h", sorted(TARGETS))
def test_cosim_within_issue_targets(ref, h: float, record_property) -> None:
    e = errors(ref, h)
    record_property("s_error_mm", e["s"] * 1e3)
    record_property("p_A_error_percent", e["p_A"] * 100)
    print(f"H = {h * 1e3:g} ms: s {e['s'] * 1e3:.3f} mm, p_A {e['p_A'] * 100:.2f} %, "
          f"energy {e['energy']}")
    max_s, max_p = TARGETS[h]
    assert not e["failed"], e["failed"]
    assert e["s"] <= max_s and e["p_A"] <= max_p, e
    # the bond creates or destroys little energy against the work it carries
    en = e["energy"]
    assert abs(en["residual_J"]) < 0.02 * en["residual_abs_J"] + 0.01 * abs(
        en["hydraulics_work_J"]) + 5.0, en


def test_cosim_convergence_order(ref, record_property) -> None:
    """Observed order (least-squares slope of log error over log step) at 2.5, 5, 10 ms."""
    errs = [errors(ref, h) for h in ORDER_STEPS]
    assert not any(e["failed"] for e in errs)
    logh = np.log(ORDER_STEPS)
    order = {k: float(np.polyfit(logh, np.log([e[k] for e in errs]), 1)[0]) for k in ("s", "p_A")}
    record_property("order_s", order["s"])
    record_property("order_p_A", order["p_A"])
    print("errors " + ", ".join(f"{h * 1e3:g} ms: {e['s'] * 1e3:.3f} mm / {e['p_A'] * 100:.2f} %"
                                for h, e in zip(ORDER_STEPS, errs, strict=True))
          + f"; order s {order['s']:.2f}, p_A {order['p_A']:.2f}")
    assert order["s"] >= 0.9, order
    assert order["p_A"] >= 0.9, order
    # and each halving of the step gains: no error floor, no instability creeping in
    assert all(a["s"] < b["s"] for a, b in zip(errs, errs[1:], strict=False)), errs


@pytest.mark.parametrize("h", sorted(TARGETS))
def test_cosim_without_losses_within_issue_targets(lossless, h: float, record_property) -> None:
    """The same targets on lift_boom.toml (no losses, valve steps, ringing at 9-10 Hz through
    every hold): the harder case for the pressure, against the same kind of reference."""
    e = errors(lossless[1], h, "lift_boom.toml")
    record_property("s_error_mm", e["s"] * 1e3)
    record_property("p_A_error_percent", e["p_A"] * 100)
    max_s, max_p = TARGETS[h]
    assert not e["failed"], e["failed"]
    assert e["s"] <= max_s and e["p_A"] <= max_p, e


# ---- the valve ramp source -------------------------------------------------------------


def test_piecewise_linear_holds_the_mean_over_each_step() -> None:
    src = PiecewiseLinear("v", [0.0, 0.5, 0.7], [0.0, 0.0, 0.4])
    src.setup(0.0)
    assert src.get_outputs()[0] == 0.0
    t, h, total = 0.0, 0.03, 0.0
    while t < 1.0 - 1e-12:
        src.do_step(t, h)
        total += src.get_outputs()[0] * h
        t += h
    exact = 0.5 * 0.2 * 0.4 + (t - 0.7) * 0.4  # the integral of the ramp and the plateau
    assert total == pytest.approx(exact, rel=1e-12)
    state = src.get_state()
    src.do_step(t, h)
    src.set_state(state)
    assert src.get_outputs()[0] == pytest.approx(0.4)
    assert src.value(0.6) == pytest.approx(0.2) and math.isclose(src.integral(0.5), 0.0)


@pytest.mark.parametrize("h, max_s, max_p", [(5e-3, 4e-5, 0.005), (1e-2, 1e-4, 0.012)])
def test_interface_model_meets_the_lossless_targets(lossless, h: float, max_s: float,
                                                    max_p: float) -> None:
    """The interface model on lift_boom.toml against the monolithic reference: the force
    rate phi taken at the valve command the FMU will step with, and the mechanics ramping
    the bond force F(t) + phi tau through its solver steps (not holding the step's mean):
    0.021 mm / 0.19 % at 5 ms, 0.076 mm / 0.74 % at 10 ms. Holding the mean gave 0.122 mm
    at 10 ms; phi at the previous step's command 0.375 mm / 4.2 % (the consistent-interface
    probe of coupling-notes.md: 0.029 / 0.34 and 0.083 / 1.0)."""
    e = errors(lossless[1], h, "lift_boom.toml")
    assert not e["failed"], e["failed"]
    assert e["s"] <= max_s and e["p_A"] <= max_p, e


def test_schedules_tell_the_adaptive_step_their_switches() -> None:
    """The adaptive step ends its steps on a source's switch times (next_event_time), so
    that no step straddles a valve switch; the FMU and Exudyn components have none."""
    from cosim.master.python_components import PiecewiseConstant

    src = PiecewiseConstant("v", [0.0, 0.5, 2.5], [0.0, 0.3, 0.0])
    assert src.next_event_time(0.0) == 0.5 and src.next_event_time(0.2) == 0.5
    assert src.next_event_time(0.5) == 2.5  # at a switch: the next one
    assert src.next_event_time(3.0) == math.inf
    lin = PiecewiseLinear("v", [0.0, 0.5, 0.7], [0.0, 0.0, 0.4])
    assert lin.next_event_time(0.55) == 0.7  # a corner of the ramp
