"""SSP: export the FMU part of a system, import it back (same results to 1e-12), and
read an .ssd with an external .ssv parameter file as other tools write them."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import ModelError
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import MasterOptions, simulate
from cosim.master.python_components import PiecewiseConstant
from cosim.master.ssp import NS, export_ssp, import_ssp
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
    # SSP 1.0: a ParameterSet has the required attributes version and name
    psets = ET.fromstring(ssd).findall(".//ssv:ParameterSet", NS)
    assert [(p.get("version"), p.get("name")) for p in psets] == [("1.0", "a_parameters")]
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
    from cosim.master.ssp import _values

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


NESTED = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
  xmlns:osp="https://opensimulationplatform.com/xsd/OspModelDescription" version="1.0" name="n">
 <ssd:System name="top">
  <ssd:Elements>
   <ssd:Component name="a" source="resources/DecayCS.fmu">
    <ssd:Connectors>
     <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
     <ssv:ParameterSet version="1.0" name="a"><ssv:Parameters>
      <ssv:Parameter name="k"><ssv:Real value="2"/></ssv:Parameter>
     </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
   </ssd:Component>
   <ssd:System name="tail">
    <ssd:Connectors>
     <ssd:Connector name="in" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors>
    <ssd:Elements>
     <ssd:Component name="b" type="application/x-fmu-sharedlibrary" source="resources/DecayCS.fmu">
      <ssd:Connectors>
       <ssd:Connector name="u" kind="input"><ssc:Real{unit}/></ssd:Connector></ssd:Connectors>
      <ssd:ParameterBindings><ssd:ParameterBinding source="resources/b.ssv">
       <ssd:ParameterMapping><ssm:ParameterMapping>
        <ssm:MappingEntry source="rate" target="k">
         <ssc:LinearTransformation factor="2.5" offset="0"/></ssm:MappingEntry>
       </ssm:ParameterMapping></ssd:ParameterMapping></ssd:ParameterBinding></ssd:ParameterBindings>
     </ssd:Component>
     <ssd:Component name="c" type="application/x-fmu-sharedlibrary" source="resources/DecayCS.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
     <ssd:Connection startConnector="in" endElement="b" endConnector="u">
      <ssc:LinearTransformation factor="2" offset="0"/></ssd:Connection>
     <ssd:Connection startElement="b" startConnector="x" endElement="c" endConnector="u"/>
    </ssd:Connections>
   </ssd:System>
  </ssd:Elements>
  <ssd:Connections>
   <ssd:Connection startElement="a" startConnector="x" endElement="tail" endConnector="in">
    <ssc:LinearTransformation factor="0.5" offset="0.1"/></ssd:Connection>
  </ssd:Connections>
 </ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="1">
  <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
   <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.05"/></osp:Algorithm>
  </ssc:Annotation></ssd:Annotations>
 </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
 version="1.0" name="b"><ssv:Parameters>
 <ssv:Parameter name="rate"><ssv:Real value="2"/></ssv:Parameter>
 <ssv:Parameter name="x0"><ssv:Real value="0"/></ssv:Parameter></ssv:Parameters>
</ssv:ParameterSet>
"""


def test_nested_systems_flattened_with_composed_transformations(tmp_path) -> None:
    """A system inside the system (another tool's layout): components ``tail_b``, ``tail_c``;
    a.x reaches b.u through the subsystem's connector, the two transformations composed
    (2 (0.5 x + 0.1) = x + 0.2); b's k = 2.5 x its .ssv's "rate" through a parameter mapping;
    the step from libcosim's annotation."""
    from vendor_fmus import build_test_fmu

    (tmp_path / "resources").mkdir()
    build_test_fmu("DecayCS", tmp_path / "resources", "decay_fmi1_cs")
    (tmp_path / "resources" / "b.ssv").write_text(SSV)
    (tmp_path / "n.ssd").write_text(NESTED.replace("{unit}", ""))
    system, run = import_ssp(tmp_path / "n.ssd")
    assert set(system.components) == {"a", "tail_b", "tail_c"}
    assert run["simulation"] == {"start_time": 0.0, "stop_time": 1.0, "step": 0.05}
    (conn,) = [c for c in system.connections if c.dst == "tail_b"]
    assert (conn.src, conn.src_port, conn.scale, conn.offset) == ("a", "x", 1.0, 0.2)
    res = simulate(system, MasterOptions(step=0.05, algorithm="jacobi"), 1.0)
    x_a, x_b = res.recorder["a.x"], res.recorder["tail_b.x"]
    assert np.allclose(x_a, np.exp(-2.0 * res.recorder.time), atol=1e-12)
    for k in range(len(x_b) - 1):  # b: exact over each step with u = x_a + 0.2 held (Jacobi)
        u = x_a[k] + 0.2
        assert x_b[k + 1] == pytest.approx(u + (x_b[k] - u) * np.exp(-5.0 * 0.05), rel=1e-12)
    (tmp_path / "bad.ssd").write_text(NESTED.replace("{unit}", ' unit="bar"'))
    with pytest.raises(ModelError, match=r"connector b.u has unit 'bar', its FMU variable '1'"):
        import_ssp(tmp_path / "bad.ssd")


def test_an_ssp_unpacks_where_a_killed_process_s_folder_is_cleared(tmp_path) -> None:
    """An SSP's folder is named after its process like the FMUs' (``cosim_<pid>_*``), so a
    process killed before its atexit leaves one that the next process's sweep of stale
    folders removes (``cosim_ssp_*`` folders piled up in /tmp)."""
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from cosim.fmi import files

    export_ssp(fmu_pair(), tmp_path / "pair.ssp", stop_time=0.1)
    code = ("import os, sys; from pathlib import Path; from cosim.master.ssp import import_ssp; "
            "import_ssp(Path(sys.argv[1])); import tempfile; "
            "print(*Path(tempfile.gettempdir()).glob(f'cosim_{os.getpid()}_ssp_*')); "
            "sys.stdout.flush(); os._exit(9)")  # killed: no atexit
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "pair.ssp")],
                         capture_output=True, text=True, check=False).stdout.split()
    assert len(out) == 1 and Path(out[0]).is_dir(), out
    assert Path(out[0]).parent == Path(tempfile.gettempdir())
    files._STALE_CHECKED = False
    assert Path(out[0]) in files.remove_stale_folders() and not Path(out[0]).exists()
