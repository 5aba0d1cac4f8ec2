"""What an FMU refuses, in this process (the worker's own reports are in
test_fmu_isolation.py): a non-finite input or input derivative (our HydraulicCylinder
checks them), an error from doStep or a NaN output (the vendor test FMU's faultMode). Each
is one message naming the FMU, the call, the signal and the time."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.errors import ModelError, SimulationError
from cosim.fmi import make_fmu
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import MasterOptions, simulate
from cosim.system import System


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def _cylinder(version: str) -> tuple[FMUComponent, np.ndarray]:
    c = FMUComponent("cyl", fmu_path("HydraulicCylinder", version))
    c.setup(0.0)
    return c, np.array([p.start for p in c.inputs], dtype=float)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_a_non_finite_input_is_refused_by_name(version: str) -> None:
    c, x = _cylinder(version)
    x[[p.name for p in c.inputs].index("s_dot")] = np.inf
    with pytest.raises(SimulationError) as e:
        c.set_inputs(x)
    assert str(e.value).startswith(f"cyl: FMU {c.path.name} returned error from set inputs "
                                   "(non-finite s_dot) at t = 0 s; the FMU said: ")
    assert "s_dot = inf is not finite" in str(e.value)


def test_a_non_finite_input_derivative_is_refused_by_name() -> None:
    c, x = _cylinder("2.0")
    c.set_inputs(x)
    der = np.zeros(x.size)
    der[[p.name for p in c.inputs].index("s_dot")] = np.inf
    with pytest.raises(SimulationError) as e:
        c.set_input_derivatives(der)
    assert str(e.value).startswith("cyl: FMU HydraulicCylinder.fmu returned error from set "
                                   "input derivatives at t = 0 s; the FMU said: ")
    assert "derivative of input s_dot is not finite" in str(e.value)
    with pytest.raises(ModelError, match="cyl: input derivative order 3 not supported"):
        c.set_input_derivatives(np.zeros(x.size), order=3)


@pytest.mark.parametrize(("mode", "adaptive", "what"), [
    (3, False, "cyl: FMU VendorCylinder.fmu returned error from doStep at t = 0.1 s; the FMU "
               "said: internal solver failure (fault injection)"),
    (3, True, "cyl: FMU VendorCylinder.fmu returned error from doStep at t = 0.1 s"),
    (4, False, "cyl.rodForce is not finite at t = 0.11 s"),
])  # fmt: skip
def test_a_failing_step_ends_the_run_with_one_message(vendor: Path, mode: int, adaptive: bool,
                                                      what: str) -> None:
    """In this process, on the master's fast step (fixed step) and its general one
    (adaptive): the run fails at the faulty step with the results before it."""
    s = System("fault")
    s.add(make_fmu("cyl", vendor, {"faultMode": mode, "faultTime": 0.1},
                   start={"valveCommand": 0.3, "rodVelocity": 0.0}, isolate=False))  # fmt: skip
    opts = MasterOptions(step=0.01, adaptive=adaptive, step_max=0.01, step_min=1e-3)
    res = simulate(s, opts, stop=0.3, raise_on_failure=False)
    assert res.status == "failed" and len(re.findall(re.escape(what), res.failure)) == 1, \
        res.failure
    assert res.recorder.time[-1] == pytest.approx(0.1)  # the step from 0.1 s failed


def test_an_fmu_of_scheduled_execution_only_is_refused_saying_so(tmp_path: Path) -> None:
    """An FMI 3 FMU with only ``<ScheduledExecution>`` (the Reference FMUs' Clocks): the
    message says what it has and that cosim does not run it."""
    import zipfile

    fmu = tmp_path / "Clocks.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml",
                    '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion='
                    '"3.0" modelName="Clocks" instantiationToken="{C5F142BA}">\n'
                    ' <ScheduledExecution modelIdentifier="Clocks"/>\n <ModelVariables>\n'
                    '  <Float64 name="time" valueReference="0" causality="independent" '
                    'variability="continuous"/>\n </ModelVariables>\n <ModelStructure/>\n'
                    '</fmiModelDescription>\n')
    with pytest.raises(ModelError, match=r"declares neither co-simulation nor Model Exchange "
                                         r"\(only FMI 3 Scheduled Execution, which cosim does "
                                         r"not run\); ask for an export"):
        FMUComponent("clocks", fmu)
