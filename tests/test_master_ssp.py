"""SSP: export the FMU part of a system, import it back (same results to 1e-12), and
read an .ssd with an external .ssv parameter file as other tools write them."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import ModelError
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import MasterOptions, simulate
from cosim.master.python_components import PiecewiseConstant
from cosim.master.ssp import export_ssp, import_ssp
from cosim.system import System

PARAMS = {"p_A0": 5e6, "p_B0": 3e6, "D_piston": 0.12}


def with_valve(system: System) -> System:
    system.add(PiecewiseConstant("valve", [0.0, 0.02], [0.0, 0.5]))
    system.connect("valve.u -> a.u")
    return system


def fmu_pair() -> System:
    s = System("pair")
    s.add(FMUComponent("a", fmu_path("HydraulicCylinder"), parameters=PARAMS))
    s.add(FMUComponent("b", fmu_path("HydraulicCylinder"), port_map={"valve": "u"},
                       units={"valve": "%"}))  # fmt: skip
    # b's valve said to be in %: exported as a linear transformation, factor 100, offset 10
    s.connect("a.x_v -> b.valve", offset=0.1)
    return s


def test_export_import_round_trip_gives_identical_run(tmp_path) -> None:
    original = with_valve(fmu_pair())
    left_out = export_ssp(original, tmp_path / "pair.ssp", stop_time=0.1)
    assert left_out == ["component valve", "connection valve.u -> a.u"]
    with zipfile.ZipFile(tmp_path / "pair.ssp") as zf:
        names = zf.namelist()
        ssd = zf.read("SystemStructure.ssd").decode()
    assert "resources/a_HydraulicCylinder.fmu" in names
    assert 'endConnector="u"' in ssd and 'factor="100.0" offset="10.0"' in ssd
    imported, data = import_ssp(tmp_path / "pair.ssp")
    assert data["simulation"]["stop_time"] == 0.1
    assert imported.components["a"].parameters["D_piston"] == 0.12
    opts = MasterOptions(step=1e-3)
    ra = simulate(original, opts, 0.1).recorder
    rb = simulate(with_valve(imported), opts, 0.1).recorder
    assert np.ptp(ra["b.p_A"]) > 1e5  # b really moves through the connection
    for name in ("a.p_A", "b.p_A", "b.F"):
        np.testing.assert_allclose(rb[name], ra[name], rtol=1e-12, err_msg=name)


def test_import_ssd_with_ssv_file_and_cli(tmp_path) -> None:
    fmu = fmu_path("HydraulicCylinder")
    (tmp_path / "p.ssv").write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
        ' version="1.0" name="p"><ssv:Parameters>'
        '<ssv:Parameter name="cyl.p_A0"><ssv:Real value="7e6"/></ssv:Parameter>'
        '<ssv:Parameter name="cyl.p_B0"><ssv:Integer value="2000000"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>")
    (tmp_path / "sys.ssd").write_text(
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
        'SystemStructureDescription" version="1.0" name="one"><ssd:System name="root">'
        f'<ssd:Elements><ssd:Component name="cyl" source="{fmu}"><ssd:ParameterBindings>'
        '<ssd:ParameterBinding source="p.ssv" prefix="cyl."/></ssd:ParameterBindings>'
        '</ssd:Component></ssd:Elements></ssd:System>'
        '<ssd:DefaultExperiment startTime="0" stopTime="0.05"/></ssd:SystemStructureDescription>')
    system, data = import_ssp(tmp_path / "sys.ssd")
    assert system.components["cyl"].parameters["p_A0"] == 7e6
    assert system.components["cyl"].parameters["p_B0"] == 2e6
    assert main(["simulate", str(tmp_path / "sys.ssd"), "--out", str(tmp_path / "run"),
                 "--step", "0.01"]) == 0  # fmt: skip
    header, *rows = (tmp_path / "run" / "signals.csv").read_text().splitlines()
    assert len(rows) == 6 and "cyl.p_A [Pa]" in header
    assert float(rows[0].split(",")[header.split(",").index("cyl.p_A [Pa]")]) == pytest.approx(7e6)


def test_ssv_values_of_each_kind() -> None:
    """A parameter set as other tools write it: Real, Integer and Boolean values (a
    Boolean as 1.0 / 0.0); a value of another kind (String) is not a number we take."""
    import xml.etree.ElementTree as ET

    from cosim.master.ssp import NS, _values

    pset = ET.fromstring(
        f'<ssv:ParameterSet xmlns:ssv="{NS["ssv"]}" version="1.0" name="p"><ssv:Parameters>'
        '<ssv:Parameter name="a"><ssv:Real value="1.5"/></ssv:Parameter>'
        '<ssv:Parameter name="n"><ssv:Integer value="3"/></ssv:Parameter>'
        '<ssv:Parameter name="on"><ssv:Boolean value="true"/></ssv:Parameter>'
        '<ssv:Parameter name="off"><ssv:Boolean value="false"/></ssv:Parameter>'
        '<ssv:Parameter name="s"><ssv:String value="x"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>")
    assert _values(pset) == {"a": 1.5, "n": 3.0, "on": 1.0, "off": 0.0}


def test_ssp_bad_input(tmp_path) -> None:
    with pytest.raises(ModelError, match="not found"):
        import_ssp(tmp_path / "none.ssp")
    with zipfile.ZipFile(tmp_path / "empty.ssp", "w") as z:
        z.writestr("README.txt", "no system here")
    with pytest.raises(ModelError, match="no SystemStructure.ssd at its root"):
        import_ssp(tmp_path / "empty.ssp")
    (tmp_path / "bad.ssd").write_text("<not xml")
    with pytest.raises(ModelError, match="cannot read XML"):
        import_ssp(tmp_path / "bad.ssd")
    s = System()
    s.add(PiecewiseConstant("valve", [0.0], [0.0]))
    with pytest.raises(ModelError, match="no FMU components"):
        export_ssp(s, tmp_path / "x.ssp")
