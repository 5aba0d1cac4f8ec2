"""Input extrapolation (``MasterOptions.extrapolation`` 0, 1, 2) through the FMU adapter,
FMI 2.0 and 3.0 (the adapter's input-derivative path).

1. A signal path: a quadratic source u(t) = 0.2 + 0.5 t - 0.3 t^2 drives the
   HydraulicCylinder's valve, Jacobi at 10 ms (the source is never stepped before the FMU,
   so its inputs are extrapolated). Reference: the FMU's spool, x'' = w^2 (u - x) - 2 z w x'
   (variables.toml: w = 62.83 rad/s, z = 0.9), solved by scipy at rtol 1e-11 with the exact
   u(t). FMI 2 takes the polynomial as input derivatives; FMI 3 (no input derivatives in
   co-simulation) gets, for an input with direct feedthrough (u -> x_v), the polynomial's
   value at the end of the step (algorithm.py's module docstring).
2. The lift boom with losses (a power bond) against its monolithic Radau reference
   (tests/lift_boom_reference.py).
"""

from __future__ import annotations

import copy
import warnings

import lift_boom_reference as lbr
import numpy as np
import pytest
from clock_source import ClockSource
from scipy.integrate import solve_ivp

from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import MasterOptions, simulate
from cosim.paths import model_file
from cosim.system import System, system_from_dict

C = (0.2, 0.5, -0.3)  # u(t) = C0 + C1 t + C2 t^2, within the valve's -1..1 over 1 s
H = 0.01
W, Z = 62.83, 0.9


def u_exact(t):
    return C[0] + C[1] * t + C[2] * t * t


class Quadratic(ClockSource):
    """u(t) at the end of each step; no inputs."""

    def __init__(self) -> None:
        super().__init__("src", "u", "1")

    def value(self, t: float) -> float:
        return u_exact(t)


@pytest.fixture(scope="module")
def spool_ref():
    sol = solve_ivp(lambda t, y: [y[1], W * W * (u_exact(t) - y[0]) - 2 * Z * W * y[1]],
                    (0.0, 1.0), [0.0, 0.0], rtol=1e-11, atol=1e-13, dense_output=True)  # fmt: skip
    return lambda t: sol.sol(t)[0]


class Spy:
    """Records what the master hands the FMU (set_inputs, set_input_derivatives)."""

    def __init__(self, monkeypatch) -> None:
        self.inputs: list[np.ndarray] = []
        self.derivatives: list[tuple[int, np.ndarray]] = []
        set_inputs, set_der = FMUComponent.set_inputs, FMUComponent.set_input_derivatives

        def rec_inputs(comp, values):
            self.inputs.append(np.array(values, float))
            return set_inputs(comp, values)

        def rec_der(comp, values, order=1):
            self.derivatives.append((order, np.array(values, float)))
            return set_der(comp, values, order)

        monkeypatch.setattr(FMUComponent, "set_inputs", rec_inputs)
        monkeypatch.setattr(FMUComponent, "set_input_derivatives", rec_der)


def _signal_run(version: str, order: int):
    s = System("signal")
    s.add(Quadratic())
    s.add(FMUComponent("cyl", fmu_path("HydraulicCylinder", version)))
    s.connect("src.u -> cyl.u")
    res = simulate(s, MasterOptions(step=H, algorithm="jacobi", extrapolation=order), 1.0)
    return res.recorder.time, res.recorder["cyl.x_v"]


def _late_error(t, x, ref) -> float:
    """Max |x_v - reference| after 0.2 s: the start-up (no input history for the first
    steps) has decayed by exp(-z w 0.2) = 1e-5 by then."""
    m = t > 0.2
    return float(np.max(np.abs(x[m] - ref(t[m]))))


def test_fmi2_order1_takes_the_extrapolated_slope_and_is_second_order(spool_ref,
                                                                       monkeypatch) -> None:
    """Order 1: the FMU gets, at each step start, the source's last value and the slope
    through its last two values (1e-12), and follows the quadratic to 2.5e-5 (the line's
    miss of the quadratic over a step, |C2| H^2 = 3e-5, filtered by the spool); asserted
    below 1e-4 (the error of a line through the last two values is |C2| H^2 at the step
    end, 2 |C2| H^2 = 6e-5 at most). Order 0 (the value held over the step, a lag of H/2
    at a slope of up to 0.5/s: 2.5e-3) is above 1e-3."""
    spy = Spy(monkeypatch)
    t, x = _signal_run("2.0", 1)
    e1 = _late_error(t, x, spool_ref)
    assert e1 < 1e-4, e1
    ders = [d for order, d in spy.derivatives if order == 1]
    assert len(ders) >= 99  # one per step (the first steps may have no history yet)
    ui = [v[0] for v in spy.inputs[-len(ders):]]
    tk = t[-len(ders) - 1:-1]  # each step's start time
    np.testing.assert_allclose(ui, u_exact(tk), rtol=1e-12)
    slope = (u_exact(tk) - u_exact(tk - H)) / H
    np.testing.assert_allclose([d[0] for d in ders][2:], slope[2:], rtol=1e-9)
    t0, x0 = _signal_run("2.0", 0)
    assert _late_error(t0, x0, spool_ref) > 1e-3


def test_fmi2_order2_sends_first_derivatives_only(spool_ref, monkeypatch) -> None:
    """An FMI 2 FMU takes first input derivatives (``max_input_derivative_order`` 1; the
    HydraulicCylinder refuses order 2): at extrapolation order 2 the master sends the
    quadratic's value and slope at each step start and no second derivative, and the FMU
    follows to the accuracy of a line over a step (below 1e-4, as order 1)."""
    spy = Spy(monkeypatch)
    t, x = _signal_run("2.0", 2)
    assert spy.derivatives and all(order == 1 for order, _ in spy.derivatives)
    assert _late_error(t, x, spool_ref) < 1e-4


@pytest.mark.parametrize("order", (1, 2))
def test_fmi3_gets_the_extrapolated_end_value(order: int, spool_ref, monkeypatch) -> None:
    """FMI 3: no input derivatives are sent; each step's input is the order-``order``
    polynomial through the source's last values, at the step end (1e-12). Held over the
    step, that value leads by H/2: the error is that of order 0 with the sign reversed,
    2.0e-3 achieved, below the H/2 x max slope 0.5/s = 2.5e-3 asserted."""
    spy = Spy(monkeypatch)
    t, x = _signal_run("3.0", order)
    assert not spy.derivatives
    ui = np.array([v[0] for v in spy.inputs[-(len(t) - 1):]])
    ts = t[:-1]  # step starts
    past = [u_exact(ts - k * H) for k in range(order + 1)]
    expected = 2 * past[0] - past[1] if order == 1 else 3 * past[0] - 3 * past[1] + past[2]
    k0 = order + 1  # from here on the master has the history the polynomial needs
    np.testing.assert_allclose(ui[k0:], expected[k0:], rtol=1e-12)
    assert _late_error(t, x, spool_ref) < 2.5e-3


# ---- the lift boom --------------------------------------------------------------------

MODEL = "lift_boom_losses.toml"
T_END = 4.0  # s: the lift (0.5-2.7 s), the stop and the hold after it
TARGETS = {5e-3: (1e-3, 0.05), 1e-2: (2e-3, 0.10)}  # targets: position m, p_A / peak p_A


@pytest.fixture(scope="module")
def lift_ref():
    return lbr.solve(MODEL, T_END, rtol=1e-9, grid=1e-4)


@pytest.fixture(scope="module")
def lift_ref_full():
    return lbr.solve(MODEL, 10.0, rtol=1e-9, grid=1e-4)


def _lift(version: str, h: float, order: int, t_end: float = T_END):
    data = copy.deepcopy(lbr.model_data(MODEL))
    data["components"]["cyl"]["fmu"] = str(fmu_path("HydraulicCylinder", version))
    system = system_from_dict(data, model_file(MODEL).parent)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(system, MasterOptions(step=h, extrapolation=order), t_end,
                        raise_on_failure=False)  # fmt: skip


def _errors(res, ref) -> tuple[float, float]:
    rec = res.recorder
    i = np.rint(rec.time / 1e-4).astype(int)
    return (float(np.max(np.abs(rec["boom.s_lift"] - ref["s"][i]))),
            float(np.max(np.abs(rec["cyl.p_A"] - ref["p_A"][i])) / np.max(ref["p_A"])))


CASES = [(v, o) for v in ("2.0", "3.0") for o in (1, 2)]


@pytest.mark.parametrize(("version", "order"), CASES)
def test_extrapolated_lift_boom_is_never_reported_good_when_it_is_not(version, order,
                                                                     lift_ref) -> None:
    """Whatever extrapolation does to the bond, a run is ``completed`` only within the
    coupling's targets at 5 ms; otherwise its status says so (the watchdog or a failure)."""
    res = _lift(version, 5e-3, order)
    ds, dp = _errors(res, lift_ref)
    max_s, max_p = TARGETS[5e-3]
    if ds > max_s or dp > max_p:
        assert res.status != "completed", (res.status, ds, dp)


@pytest.mark.parametrize(("version", "order"), CASES)
def test_extrapolated_lift_boom_within_targets_or_refused(version, order, lift_ref) -> None:
    """Either the master refuses the option for a bonded FMU before the first step, or the
    run meets the coupling's targets at 5 ms (1 mm, 5 % of the peak cap pressure). Achieved:
    FMI 2 0.28 mm / 0.87 %, FMI 3 0.051 mm / 0.51 % (orders 1 and 2 alike: the bond force is
    not extrapolated, the interface model predicts it; the valve command is a ramp)."""
    from cosim.errors import ModelError

    try:
        res = _lift(version, 5e-3, order)
    except ModelError:
        return
    ds, dp = _errors(res, lift_ref)
    assert res.status == "completed", res.failure
    assert ds <= TARGETS[5e-3][0] and dp <= TARGETS[5e-3][1], (ds, dp)


@pytest.mark.parametrize("h", sorted(TARGETS))
def test_order0_lift_boom_fmi2_and_fmi3_agree_within_targets(h: float,
                                                             lift_ref_full) -> None:
    """The whole 10 s cycle (lift, hold, lower with its quick stop, hold). Order 0: FMI 2
    achieves 0.007 / 0.025 mm and 0.11 / 0.44 % at 5 / 10 ms, FMI 3 (no input ramps: FMI 3
    takes no input derivatives, so the FMU sees s and s_dot constant over each step)
    0.018 mm / 0.23 % at 5 ms and 0.062 mm / 0.96 % at 10 ms (its force belongs to the step's
    mean velocity; the master moves it to the boom's along d_h), ``completed``: the coupling's
    targets hold for both versions at 5 and 10 ms."""
    max_s, max_p = TARGETS[h]
    for version in ("2.0", "3.0"):
        res = _lift(version, h, 0, 10.0)
        ds, dp = _errors(res, lift_ref_full)
        assert res.status == "completed" and ds <= max_s and dp <= max_p, (version, ds, dp)
