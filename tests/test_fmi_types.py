"""Every numeric FMI type through the FMU adapter and the master, with small FMUs of our own
in C: tests/data/typed_fmi3 (FMI 3: Float32, Int8, UInt64, Boolean, Enumeration and String
parameters, Float64 arrays, a resources folder, a termination request) and the vendor
cylinder (FMI 2 Integer and Boolean outputs, an Integer parameter)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.errors import ModelError
from cosim.fmi import make_fmu
from cosim.fmi.fmu import FMUComponent, TerminationRequested
from cosim.master.algorithm import MasterOptions
from cosim.master.python_components import PiecewiseConstant
from cosim.master.recorder import simulate
from cosim.system import System


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("typed")
    return {"typed": build_test_fmu("TypedFMI3", d, "typed_fmi3"),
            "vendor": build_test_fmu("VendorCylinder", d, "vendor_cylinder")}


def test_fmi3_types_arrays_resources_through_the_master(fmus: dict[str, Path]) -> None:
    c = FMUComponent("t", fmus["typed"], {"gain": 0.5, "mode": 3, "label": "hello"})
    assert [p.name for p in c.inputs] == ["x[1]", "x[2]", "x[3]", "f32_in", "i8_in", "u64_in",
                                          "flag_in"]  # fmt: skip
    assert c.inputs[2].start == 3.0 and c.text_parameters == {"label": "hello"}
    s = System("typed")
    s.add(c)
    drive = {"x[3]": [4.0, -1.0], "f32_in": [1.5, 2.5], "i8_in": [-7, 300],
             "u64_in": [2.0**40, -5.0], "flag_in": [1.0, 0.0]}
    for k, (name, values) in enumerate(drive.items()):
        s.add(PiecewiseConstant(f"src{k}", [0.0, 0.5], values, port="y"))
        s.connect(f"src{k}.y -> t.{name}")
    signals = [f"t.{p.name}" for p in c.outputs]
    res = simulate(s, MasterOptions(step=0.1), stop=1.0, signals=signals)
    r = res.recorder
    assert res.status == "completed"
    last = {p.name: r[f"t.{p.name}"][-1] for p in c.outputs}
    early = {p.name: r[f"t.{p.name}"][3] for p in c.outputs}  # t = 0.3 s: the first values
    assert [early["y[1]"], early["y[2]"], early["y[3]"]] == [0.5, 1.0, 2.0]  # gain x
    assert last["y[3]"] == -0.5 and early["f32_out"] == 3.0 and last["f32_out"] == 5.0
    assert early["i8_out"] == -7 and last["i8_out"] == 127  # held within Int8
    assert early["u64_out"] == 2.0**40 and last["u64_out"] == 0  # held within UInt64
    assert early["flag_out"] == 0.0 and last["flag_out"] == 1.0  # not flag_in
    assert last["mode_out"] == 30 and last["label_len"] == 5  # Enumeration, String params
    assert last["resource_ok"] == 1.0  # resources/data.txt read through the resource path
    assert last["counter"] == 10
    assert res.info["components"]["t"]["text_parameters"] == {"label": "hello"}


def test_termination_requested(fmus: dict[str, Path]) -> None:
    """The step that ends where the FMU asks to stop stands (its outputs are recorded);
    the run ends at the next step, at that time."""
    for isolate in (False, True):
        c = make_fmu("t", fmus["typed"], {"stop_after": 0.3}, isolate=isolate)
        c.setup(0.0)
        try:
            for k in range(3):
                assert c.do_step(0.1 * k, 0.1)
            assert c.get_outputs()[c.output_index("counter")] == 3
            with pytest.raises(TerminationRequested, match="requested to end the simulation "
                                                           r"at t = 0\.3 s") as exc:
                c.do_step(0.3, 0.1)
            assert exc.value.t == pytest.approx(0.3)
        finally:
            c.terminate()


def test_fmi2_integer_and_boolean(fmus: dict[str, Path]) -> None:
    c = FMUComponent("cyl", fmus["vendor"], {"faultMode": 0})
    outs = [p.name for p in c.outputs]
    assert outs[-2:] == ["stepCount", "atEndStop"] and "faultMode" in c.parameters
    c.setup(0.0)
    try:
        u = np.array([p.start for p in c.inputs])
        u[c.input_index("rodPosition")] = 0.0  # fully extended: at the end stop
        c.set_inputs(u)
        for k in range(3):
            c.do_step(0.01 * k, 0.01)
        y = dict(zip(outs, c.get_outputs(), strict=True))
    finally:
        c.terminate()
    assert y["stepCount"] == 3 and y["atEndStop"] == 1.0


def test_bad_typed_parameters(fmus: dict[str, Path]) -> None:
    with pytest.raises(ModelError, match=r"parameter 'gain': 'high' is not a number"):
        FMUComponent("t", fmus["typed"], {"gain": "high"})
    with pytest.raises(ModelError, match=r"has no parameter 'Label'"):
        FMUComponent("t", fmus["typed"], {"Label": "x"})


def test_termination_request_ends_the_run_completed(fmus: dict[str, Path]) -> None:
    """Through the master: the run ends at the request, ``completed``, with what the FMU
    said in run.json; the rows up to the last accepted step are kept, the step that ended at
    the request among them (its outputs, computed by the FMU, are not dropped)."""
    s = System("stop")
    s.add(FMUComponent("t", fmus["typed"], {"stop_after": 0.3}))
    res = simulate(s, MasterOptions(step=0.1), 1.0)
    assert res.status == "completed" and res.failure is None
    assert res.info["terminated"]["t_s"] == pytest.approx(0.3)
    assert "requested to end the simulation" in res.info["terminated"]["reason"]
    assert res.recorder.time[-1] == pytest.approx(0.3)
    assert res.recorder["t.counter"][-1] == 3


def test_adaptive_step_refuses_an_fmu_with_a_fixed_step(fmus: dict[str, Path]) -> None:
    c = FMUComponent("t", fmus["typed"], {})
    c.can_vary_step = False  # as an FMU declaring canHandleVariableCommunicationStepSize false
    s = System("fixed")
    s.add(c)
    with pytest.raises(ModelError, match="t cannot vary its communication step"):
        simulate(s, MasterOptions(step=0.1, adaptive=True, step_min=1e-3, step_max=0.2), 1.0)
