"""The FMU adapter through the master: equality with fmpy.simulate_fmu, rollback, port maps
and units, and every bad FMU input as one clear error (exit code 2 from the CLI)."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.cli import main
from cosim.errors import ModelError, SimulationError
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import MasterOptions, simulate
from cosim.master.python_components import PiecewiseConstant
from cosim.system import System

PARAMS = {"p_A0": 5e6, "p_B0": 3e6, "omega_v": 0.0}
U_TIMES, U_VALUES = [0.0, 0.05, 0.12], [0.0, 0.4, -0.2]
H, T_END = 1e-3, 0.2


@pytest.fixture(scope="module", params=["2.0", "3.0"])
def cylinder(request) -> str:
    return str(fmu_path("HydraulicCylinder", request.param))


def test_master_run_equals_simulate_fmu(cylinder: str) -> None:
    s = System()
    s.add(PiecewiseConstant("valve", U_TIMES, U_VALUES))
    s.add(FMUComponent("cyl", cylinder, parameters=PARAMS))
    s.connect("valve.u -> cyl.u")
    rec = simulate(s, MasterOptions(step=H), T_END).recorder
    # fmpy applies u(t) at each communication point t: a step signal switching at U_TIMES
    t_in = np.repeat(U_TIMES, 2)[1:]
    sig = np.array(list(zip(np.append(t_in, T_END), np.repeat(U_VALUES, 2), strict=True)),
                   dtype=[("time", float), ("u", float)])  # fmt: skip
    ref = simulate_fmu(cylinder, stop_time=T_END, step_size=H, output_interval=H, input=sig,
                       start_values=PARAMS, output=["F", "p_A", "p_B"], fmi_type="CoSimulation")
    assert np.allclose(rec.time, ref["time"], rtol=0, atol=1e-12)
    assert np.ptp(ref["p_A"]) > 1e6  # the valve sequence really moves the pressures
    for name in ("F", "p_A", "p_B"):
        err = np.max(np.abs(rec[f"cyl.{name}"] - ref[name]) / np.maximum(1.0, np.abs(ref[name])))
        assert err < 1e-9, (name, err)


def test_rollback_repeats_a_step_exactly(cylinder: str) -> None:
    c = FMUComponent("cyl", cylinder, parameters=PARAMS)
    c.setup(0.0)
    c.set_inputs(np.array([0.5, 0.45, 0.01]))
    c.do_step(0.0, 0.01)
    state = c.get_state()
    c.do_step(0.01, 0.01)
    first = c.get_outputs()
    c.set_state(state)
    c.do_step(0.01, 0.01)
    assert np.array_equal(c.get_outputs(), first)
    assert not np.allclose(first, c.get_outputs() * 0.0)
    c.free_state(state)
    c.terminate()
    c.terminate()  # safe twice


def test_port_map_and_unit_scaling(cylinder: str) -> None:
    """A vendor FMU said to work in bar and mm: our SI values are scaled both ways."""
    plain = FMUComponent("a", cylinder, parameters={"p_A0": 50.0})  # raw FMU values
    mapped = FMUComponent("b", cylinder, parameters={"pA_init": 5e6},  # Pa -> 50 "bar"
                          port_map={"pressure_A": "p_A", "pA_init": "p_A0", "x": "s"},
                          units={"pressure_A": "bar", "pA_init": "bar", "x": "mm"})
    assert mapped.outputs[mapped.output_index("pressure_A")].unit == "Pa"
    assert mapped.inputs[mapped.input_index("x")].unit == "m"
    outs = []
    for comp, s in ((plain, 0.45), (mapped, 0.45e-3)):  # both FMUs get the raw value 0.45
        comp.setup(0.0)
        comp.set_inputs(np.array([0.0, s, 0.0]))
        comp.do_step(0.0, 1e-3)
        outs.append(comp.get_outputs())
        comp.terminate()
    k_plain, k_mapped = outs[0][plain.output_index("k_h")], outs[1][mapped.output_index("k_h")]
    assert k_mapped == pytest.approx(k_plain, rel=1e-12)
    p_plain = outs[0][plain.output_index("p_A")]
    assert outs[1][mapped.output_index("pressure_A")] == pytest.approx(1e5 * p_plain, rel=1e-12)


def test_nan_output_stops_run_naming_component_signal_time(tmp_path, cylinder: str) -> None:
    s = System()
    s.add(PiecewiseConstant("valve", [0.0, 0.01], [0.0, np.nan]))
    s.add(FMUComponent("cyl", cylinder, parameters=PARAMS))
    s.connect("valve.u -> cyl.u")
    with pytest.raises(SimulationError, match=r"valve.u is not finite at t = 0.011 s"):
        simulate(s, MasterOptions(step=H), T_END, out_dir=tmp_path)
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "failed" and "valve.u" in info["failure"]
    assert info["components"]["cyl"]["guid"] and len(info["components"]["cyl"]["sha256"]) == 64
    rows = (tmp_path / "signals.csv").read_text().splitlines()
    assert len(rows) == 1 + 11  # header, t = 0 ... 0.01 s: what was computed before failing


def test_fmu_error_is_reported_with_component_and_exit_2(tmp_path, capsys, cylinder) -> None:
    comp = FMUComponent("cyl", cylinder, parameters={"D_rod": 0.2})  # wider than the bore
    with pytest.raises(SimulationError, match="cyl: FMU .* failed to initialise at t = 0 s"):
        comp.setup(0.0)
    comp.terminate()
    system = tmp_path / "sys.toml"
    system.write_text(f'[simulation]\nstop_time = 0.1\n[components.cyl]\nfmu = "{cylinder}"\n'
                      "parameters = { D_rod = 0.2 }\n")
    assert main(["simulate", str(system), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cyl: FMU" in err[0], err
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "failed"


def _zip(path, members: dict[str, bytes]) -> str:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return str(path)


def _bad_fmus(tmp_path) -> dict[str, tuple[str, str]]:
    good = zipfile.ZipFile(fmu_path("HydraulicCylinder"))
    md = good.read("modelDescription.xml")
    corrupt = tmp_path / "corrupt.fmu"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip archive")
    return {
        "missing": (str(tmp_path / "nothere.fmu"), "not found"),
        "corrupt": (str(corrupt), "not a valid zip"),
        "escape": (_zip(tmp_path / "escape.fmu", {"modelDescription.xml": md,
                                                  "../../evil.txt": b"x"}), "escapes"),
        "absolute": (_zip(tmp_path / "abs.fmu", {"modelDescription.xml": md,
                                                 "/tmp/evil.txt": b"x"}), "escapes"),
    }  # fmt: skip


@pytest.mark.parametrize("case", ["missing", "corrupt", "escape", "absolute"])
def test_bad_fmu_is_one_line_error_and_exit_2(tmp_path, capsys, case: str) -> None:
    path, needle = _bad_fmus(tmp_path)[case]
    with pytest.raises(ModelError, match=needle):
        FMUComponent("cyl", path)
    system = tmp_path / "sys.toml"
    system.write_text(f'[simulation]\nstop_time = 0.1\n[components.cyl]\nfmu = "{path}"\n')
    assert main(["simulate", str(system), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # a missing file is found by the system file's check, before the FMU is loaded
    expected = f"fmu = '{path}': no such file" if case == "missing" else needle
    assert len(err) == 1 and expected in err[0], err
    assert not (tmp_path / "run").exists() or case != "missing"  # no folder made for it


def test_input_start_values_drive_an_unconnected_fmu(cylinder: str) -> None:
    s = System()
    s.add(FMUComponent("cyl", cylinder, parameters=PARAMS, start={"u": 0.4}))
    rec = simulate(s, MasterOptions(step=H), 0.05).recorder
    assert rec["cyl.Q_A"][-1] > 1e-4  # the open valve feeds chamber A (m3/s)
    with pytest.raises(ModelError, match="not an input"):
        FMUComponent("cyl", cylinder, start={"p_A": 1.0})


def test_unknown_fmu_parameter_and_bad_port_map() -> None:
    with pytest.raises(ModelError, match="no parameter 'D_pist'"):
        FMUComponent("cyl", fmu_path("HydraulicCylinder"), parameters={"D_pist": 0.1})
    with pytest.raises(ModelError, match="does not have"):
        FMUComponent("cyl", fmu_path("HydraulicCylinder"), port_map={"x": "position"})


def test_python_reference_cylinder_matches_the_fmu() -> None:
    """HydraulicCylinderPy (RK4) and the FMU configured like it (lift_boom.toml: ideal spool,
    no friction): same pressures for a valve sequence at a moving piston."""
    from cosim.master.python_components import HydraulicCylinderPy
    from cosim.system import load_system

    _, data = load_system("lift_boom.toml")
    fmu_params = data["components"]["cyl"]["parameters"]
    py_params = {k: fmu_params[k] for k in ("D_piston", "D_rod", "stroke", "V_dead_A",
                                             "V_dead_B", "beta", "p_S", "p_T", "Q_nom",
                                             "dp_nom", "p_A0", "p_B0")}  # fmt: skip
    results = []
    for cyl in (FMUComponent("cyl", fmu_path("HydraulicCylinder"), parameters=fmu_params),
                HydraulicCylinderPy("cyl", s0=0.5, max_substep=1e-4, **py_params)):
        s = System()
        s.add(PiecewiseConstant("valve", [0.0, 0.05, 0.15], [0.0, 0.3, -0.2]))  # pressures stay
        # within (0, p_S): no cavitation or relief, where the FMU models more than the reference
        s.add(PiecewiseConstant("v", [0.0, 0.05, 0.15], [0.0, 0.05, -0.05], port="s_dot",
                                unit="m/s"))  # fmt: skip
        s.add(cyl)
        s.connect("valve.u -> cyl.u")
        s.connect("v.s_dot -> cyl.s_dot")
        s.add(PiecewiseConstant("pos", [0.0, 0.1, 0.2], [0.5, 0.52, 0.5], port="s", unit="m"))
        s.connect("pos.s -> cyl.s")
        results.append(simulate(s, MasterOptions(step=1e-3), 0.3).recorder)
    fmu, py = results
    assert np.ptp(py["cyl.p_A"]) > 5e6
    for name in ("cyl.p_A", "cyl.p_B", "cyl.F", "cyl.k_h"):
        scale = np.max(np.abs(fmu[name]))
        assert np.max(np.abs(fmu[name] - py[name])) < 1e-3 * scale, name  # FMU tol 1e-6
