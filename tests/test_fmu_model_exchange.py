"""Model Exchange FMUs stepped by CVODE (cosim.fmi.model_exchange): our hydraulic cylinder
exported for FMI 2.0 and 3.0 Model Exchange (the same C as the co-simulation FMU,
fmus/common/fmi2_me.c, fmi3_me.c)
against the co-simulation FMU, whose own Rosenbrock integrator is independent of CVODE;
tolerance, rollback, isolation and the run record as for co-simulation FMUs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.errors import ModelError
from cosim.fmi import make_fmu
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import MODEL_EXCHANGE, MODEL_EXCHANGE_3, fmu_path


@pytest.fixture(scope="module")
def me_fmu() -> Path:
    return fmu_path("HydraulicCylinder", MODEL_EXCHANGE)


def _drive(c: FMUComponent, n: int = 300, h: float = 1e-3, ramp: bool = False,
           rates: bool = True) -> np.ndarray:
    """A valve step to 0.6 at 0.05 s with the piston moving at 0.05 m/s (with ``ramp``, a
    valve ramp of 20 /s instead, given to the FMU as input derivatives if ``rates``): the
    outputs at every step."""
    c.setup(0.0)
    u = np.array([p.start for p in c.inputs])
    i_u, i_s, i_v = (c.input_index(x) for x in ("u", "s", "s_dot"))
    rows = []
    try:
        for k in range(n):
            t = k * h
            u[i_u], u[i_v], u[i_s] = (0.6 if t >= 0.05 else 0.0), 0.05, 0.3 + 0.05 * t
            if ramp:
                u[i_u] = min(20.0 * t, 0.6)
                rate = np.zeros(len(u))
                rate[i_u], rate[i_s] = (20.0 if 20.0 * (t + h) <= 0.6 else 0.0), 0.05
                c.set_input_derivatives(rate if rates else 0.0 * rate)
            c.set_inputs(u)
            assert c.do_step(t, h)
            rows.append(c.get_outputs()[:3].copy())  # F, p_A, p_B
    finally:
        c.terminate()
    return np.array(rows)


@pytest.mark.parametrize(("me_version", "cs_version"), [(MODEL_EXCHANGE, "2.0"),
                                                         (MODEL_EXCHANGE_3, "3.0")])
def test_model_exchange_cylinder_matches_co_simulation(me_version: str, cs_version: str) -> None:
    me = FMUComponent("cyl", fmu_path("HydraulicCylinder", me_version), tolerance=1e-8)
    assert me.interface == "model-exchange" and me.major == int(cs_version[0])
    assert [p.name for p in me.outputs][:3] == ["F", "p_A", "p_B"]
    assert me.can_get_set_state and me.can_interpolate_inputs and me.can_get_output_rates
    cs = FMUComponent("cyl", fmu_path("HydraulicCylinder", cs_version), tolerance=1e-8)
    y_me, y_cs = _drive(me), _drive(cs)
    assert np.ptp(y_cs[:, 1]) > 1e6  # the step moves the pressures (Pa)
    scale = np.max(np.abs(y_cs), axis=0)
    assert np.max(np.abs(y_me - y_cs) / scale) < 1e-5
    info = me.metadata()
    assert info["interface"] == "model-exchange"
    assert info["integrator"]["solver"] == "CVODE (BDF)" and info["integrator"]["rtol"] == 1e-8
    assert info["integrator"]["states"] == 4 and info["integrator"]["steps"] > 300


def test_model_exchange_output_rates_match_co_simulation(me_fmu: Path) -> None:
    """The stepper's output rates (a central difference along the trajectory, inputs held)
    against the co-simulation FMU's own (fmi2GetRealOutputDerivatives), mid-stroke while
    the pressures rise: dF/dt, dp_A/dt, dp_B/dt within 1e-3."""
    rates = []
    for c in (FMUComponent("cyl", me_fmu, tolerance=1e-9),
              FMUComponent("cyl", fmu_path("HydraulicCylinder"), tolerance=1e-9)):
        assert c.can_get_output_rates
        c.setup(0.0)
        try:
            u = np.array([p.start for p in c.inputs])
            u[c.input_index("u")], u[c.input_index("s")] = 0.3, 0.45
            for k in range(20):
                c.set_inputs(u)
                c.do_step(k * 1e-3, 1e-3)
            rates.append(c.output_rates(np.arange(3)))
            assert np.array_equal(c.output_rates(np.arange(3)), rates[-1])  # no side effect
        finally:
            c.terminate()
    assert abs(rates[1][0]) > 1e6  # N/s: the force is still rising
    assert np.max(np.abs(rates[0] - rates[1]) / np.abs(rates[1])) < 1e-3


def test_model_exchange_interpolates_inputs_as_co_simulation(me_fmu: Path) -> None:
    """Input derivatives (a valve ramp, the piston's motion): the stepper moves the inputs
    along during its steps as the co-simulation FMU does (fmi2SetRealInputDerivatives); the
    two agree far closer than either does with the inputs held."""
    cs = _drive(FMUComponent("cyl", fmu_path("HydraulicCylinder"), tolerance=1e-8), ramp=True)
    me = _drive(FMUComponent("cyl", me_fmu, tolerance=1e-8), ramp=True)
    held = _drive(FMUComponent("cyl", me_fmu, tolerance=1e-8), ramp=True, rates=False)
    scale = np.max(np.abs(cs), axis=0)
    err, err_held = (np.max(np.abs(y - cs) / scale) for y in (me, held))
    assert err < 1e-5 and err_held > 100 * err


def test_model_exchange_tolerance_converges(me_fmu: Path) -> None:
    """The component's tolerance is CVODE's: the error against a tight run falls with it."""
    ref = _drive(FMUComponent("cyl", me_fmu, tolerance=1e-10))
    errs = [np.max(np.abs(_drive(FMUComponent("cyl", me_fmu, tolerance=tol))[:, 1]
                          - ref[:, 1])) for tol in (1e-4, 1e-7)]  # fmt: skip
    assert errs[1] < 0.05 * errs[0]


@pytest.mark.parametrize("version", [MODEL_EXCHANGE, MODEL_EXCHANGE_3])
def test_model_exchange_rollback_and_worker(version: str) -> None:
    """A step repeated after a rollback gives the same outputs, in process and in a worker."""
    for isolate in (False, True):
        c = make_fmu("cyl", fmu_path("HydraulicCylinder", version), isolate=isolate)
        c.setup(0.0)
        try:
            u = np.array([p.start for p in c.inputs])
            u[c.input_index("u")] = 0.5
            c.set_inputs(u)
            c.do_step(0.0, 0.01)
            state = c.get_state()
            c.do_step(0.01, 0.01)
            y1 = c.get_outputs()
            c.set_state(state)
            c.set_inputs(u)
            c.do_step(0.01, 0.01)
            assert np.array_equal(c.get_outputs(), y1)
            c.free_state(state)
        finally:
            c.terminate()


def test_interface_choice(me_fmu: Path) -> None:
    with pytest.raises(ModelError, match="has no co-simulation interface; use interface = "
                                         "'model-exchange'"):
        FMUComponent("cyl", me_fmu, interface="co-simulation")
    with pytest.raises(ModelError, match="interface = 'me'; use one of co-simulation, "
                                         "model-exchange"):
        FMUComponent("cyl", me_fmu, interface="me")


def test_model_exchange_cylinder_swapped_into_the_mission(me_fmu: Path, tmp_path: Path) -> None:
    """The main cylinder as a Model Exchange FMU (CVODE) against the co-simulation FMU
    (its Rosenbrock), both at the hydraulics file's tolerance: the first 2 s of the mission
    with the same joints within 0.5 mrad and the same chamber pressures within 1 %."""
    from test_vendor_fmu import _hydraulics

    from cosim.mission import run_mission

    runs = {}
    for name, fmu, extra in (("cs", "HydraulicCylinder", ""), ("me", me_fmu, "\nisolate = false")):
        (tmp_path / name).mkdir()
        hyd = _hydraulics(tmp_path / name, fmu, extra)
        runs[name] = run_mission(out_dir=tmp_path / name / "run", fidelity="cosim",
                                 plots=False, overrides={"simulation.stop_time": 2.0,
                                                         "machine.hydraulics": str(hyd)})
    r_cs, r_me = runs["cs"].result.recorder, runs["me"].result.recorder
    info = runs["me"].result.info["components"]["cyl_main"]
    assert info["interface"] == "model-exchange" and info["integrator"]["rtol"] == 1e-4
    assert runs["cs"].result.info["status"] == runs["me"].result.info["status"]
    for q in ("boom.q2", "boom.q3", "boom.q4", "boom.q5"):
        assert np.max(np.abs(r_cs[q] - r_me[q])) < 0.5e-3, q
    for p in ("cyl_main.p_A", "cyl_main.p_B"):
        assert np.max(np.abs(r_cs[p] - r_me[p])) < 0.01 * np.max(np.abs(r_cs[p])), p
