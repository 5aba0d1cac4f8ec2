"""The adapter's paths for a vendor FMU without our outputs and parameters, in this process
(the vendor test FMU of tests/data/vendor_cylinder): the finite-difference slope ``k_h``
while the piston moves, against two plain FMU instances stepped by the test, and the hold
phase that brings the force to a target before the start, its report and its warnings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.fmi.fmu import FMUComponent

GOOD = {"u": "valveCommand", "s": {"name": "rodPosition", "scale": -1, "offset": 0.8},
        "s_dot": {"name": "rodVelocity", "scale": -1}, "F": {"name": "rodForce", "scale": -1}}
SLOPE = {"output": "k_h", "of": "F", "by": "s_dot"}
H = 5e-3  # s


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def _step(c: FMUComponent, x: list[float], n: int = 3) -> np.ndarray:
    """``n`` steps of H at inputs ``x`` (u, s m, s_dot m/s) from t = 0: the outputs."""
    for k in range(n):
        c.set_inputs(np.array(x))
        assert c.do_step(k * H, H)
    return c.get_outputs()


@pytest.mark.parametrize("dv", [1e-3, 5e-3])
def test_the_slope_at_speed_is_the_difference_of_two_plain_steps(vendor: Path, dv: float) -> None:
    """Piston moving out at 0.05 m/s, valve at 0.3: k_h = -(F(s_dot + dv) - F(s_dot)) /
    (dv H) of the last step, as two instances without the slope give it from the same
    state; the nominal step after the rollback is the plain one, bit for bit."""
    x = [0.3, 0.4, 0.05]
    c = FMUComponent("cyl", vendor, port_map=GOOD, slope={**SLOPE, "dv": dv})
    plain, pushed = (FMUComponent("cyl", vendor, port_map=GOOD) for _ in range(2))
    for comp in (c, plain, pushed):
        comp.setup(0.0)
    try:
        y = _step(c, x)  # three steps, the slope measured on each
        f_nominal = _step(plain, x)[plain.output_index("F")]
        _step(pushed, x, 2)  # two steps as c made them, the third with s_dot + dv
        pushed.set_inputs(np.array([x[0], x[1], x[2] + dv]))
        assert pushed.do_step(2 * H, H)
        f_pushed = pushed.get_outputs()[pushed.output_index("F")]
    finally:
        for comp in (c, plain, pushed):
            comp.terminate()
    i_f, i_k = c.output_index("F"), c.output_index("k_h")
    assert c.outputs[i_k].unit == "N/m" and len(c.outputs) == len(plain.outputs) + 1
    assert y[i_f] == f_nominal
    k_ref = -(f_pushed - f_nominal) / (dv * H)
    assert k_ref > 1e6 and y[i_k] == pytest.approx(k_ref, rel=1e-9)
    assert c.slope_report["negative"] == 0 and c.slope_report["min"] is None


@pytest.mark.parametrize("target", [5e4, 1e5])
def test_the_hold_phase_reaches_its_target_and_says_nothing(vendor: Path, target: float,
                                                            capsys) -> None:  # fmt: skip
    c = FMUComponent("cyl", vendor, port_map=GOOD, start={"s": 0.4},
                     settle={"input": "u", "output": "F", "target": target, "scale": 2e5,
                             "time": 1.0})  # fmt: skip
    c.setup(0.0)
    try:
        f = c.get_outputs()[c.output_index("F")]
    finally:
        c.terminate()
    r = c.settle_report
    assert (r["output"], r["target"], r["time_s"]) == ("F", target, 1.0)
    assert r["reached"] == f and abs(f - target) < 1e-3 * target and r["error"] == f - target
    assert "sign_reversed" not in r and capsys.readouterr().err == ""


def test_a_hold_phase_that_moves_away_names_the_sign_to_fix(vendor: Path, capsys) -> None:
    """F mapped without its sign: the loop opens the valve the wrong way, F goes away from
    the target; the report says so and the warning names the ports' scale = -1 fix."""
    c = FMUComponent("cyl", vendor, port_map={**GOOD, "F": "rodForce"}, start={"s": 0.4},
                     settle={"input": "u", "output": "F", "target": 5e4, "scale": 2e5,
                             "time": 1.0})  # fmt: skip
    c.setup(0.0)
    c.terminate()
    r = c.settle_report
    assert r["sign_reversed"] is True and r["reached"] < 0.0
    err = capsys.readouterr().err
    assert err.startswith("warning: cyl: the hold phase of FMU VendorCylinder.fmu brought F to ")
    assert "not 50000; it moved away from the target as u opened towards it: the FMU's F or u " \
           "has the opposite sign to ours (F: scale = -1 or u: scale = -1 in its port map" in err


def test_a_hold_phase_too_short_to_arrive_is_reported_without_blaming_a_sign(
        vendor: Path, capsys) -> None:  # fmt: skip
    c = FMUComponent("cyl", vendor, port_map=GOOD, start={"s": 0.4},
                     settle={"input": "u", "output": "F", "target": 1e5, "scale": 2e5,
                             "time": 0.02, "hold": 0.0, "gain": 0.5})  # fmt: skip
    c.setup(0.0)
    c.terminate()
    r = c.settle_report
    assert r["sign_reversed"] is False and 0.0 < r["reached"] < 0.99e5
    err = capsys.readouterr().err
    assert "brought F to" in err and "not 100000" in err and "opposite sign" not in err


def test_a_slope_negative_from_the_start_names_the_sign_to_fix(vendor: Path, capsys) -> None:
    """F mapped without its sign: the finite-difference k_h is negative at the first step;
    the warning names F and s_dot and the port map fix (it named only the value)."""
    c = FMUComponent("cyl", vendor, port_map={**GOOD, "F": "rodForce"}, slope=SLOPE,
                     start={"s": 0.4})
    c.setup(0.0)
    c.set_inputs(np.array([0.0, 0.4, 0.0]))
    c.do_step(0.0, 0.01)
    c.terminate()
    assert c.slope_report["negative"] == 1
    err = capsys.readouterr().err
    assert "k_h of FMU VendorCylinder.fmu is negative" in err
    assert "negative from the start, F or s_dot has the opposite sign to ours (scale = -1 in " \
           "its port map; cosim fmus check tests the map)" in err
