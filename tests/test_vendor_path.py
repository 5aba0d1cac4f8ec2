"""The vendor path's rough edges, each found with a third party's cylinder FMU
(tests/data/vendor_cylinder) and now fixed: its log messages with their arguments, also from
a worker process; the port map in run.json; an FMU without a binary for this platform
refused at loading, naming the platforms it has; ``fmus check`` leaving no unpacked folder
when the FMU fails; a dimensionless unit written "-"; the README's vendor example."""

from __future__ import annotations

import re
import tempfile
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.errors import ModelError, SimulationError
from cosim.fmi import make_fmu
from cosim.fmi.info import describe
from cosim.hydraulics.actuators import actuator_spec
from cosim.hydraulics.check import check_cylinder
from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import simulate
from cosim.master.units import conversion_factor
from cosim.paths import repo_root
from cosim.system import System

F_MAP = {"F": {"name": "rodForce", "unit": "kN", "scale": -1}}


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def test_fmi2_messages_keep_their_arguments(vendor: Path) -> None:
    """The FMU logs ("%s", message): the text, not the format, in the failure."""
    bad = {"boreDiameter": 50.0, "rodDiameter": 80.0}  # mm: bore below the rod
    for isolate in (False, True):
        c = make_fmu("cyl", vendor, bad, isolate=isolate)
        with pytest.raises(SimulationError, match="the FMU said: boreDiameter must exceed "
                                                  "rodDiameter") as exc:
            c.setup(0.0)
        assert "%s" not in str(exc.value)
        c.terminate()


def test_worker_messages_and_port_map_reach_run_json(vendor: Path) -> None:
    """A worker-process FMU failing mid-run: what it said and its port map in run.json."""
    s = System("fault")
    s.add(make_fmu("cyl", vendor, {"faultMode": 3, "faultTime": 0.02}, isolate=True,
                   port_map=F_MAP))  # fmt: skip
    res = simulate(s, MasterOptions(step=0.01), 0.1, raise_on_failure=False, watchdog=False)
    assert res.status == "failed"
    info = res.info["components"]["cyl"]
    assert info["isolated"] is True
    assert info["messages"] == ["internal solver failure (fault injection)"]
    assert info["port_map"] == {"F": {"name": "rodForce", "unit": "kN", "scale": -1.0,
                                      "offset": 0.0}}  # fmt: skip
    assert np.isfinite(res.recorder.time).all()


def _without_binary(vendor: Path, dest: Path) -> Path:
    out = dest / "VendorCylinder.fmu"
    with zipfile.ZipFile(vendor) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            name = item.filename.replace("/linux64/", "/win64/").replace(".so", ".dll")
            zout.writestr(name, zin.read(item.filename))
    return out


def test_no_binary_for_this_platform_is_refused_when_loading(vendor: Path,
                                                             tmp_path: Path) -> None:
    assert "platforms: linux64" in describe(vendor)
    other = _without_binary(vendor, tmp_path)
    with pytest.raises(ModelError, match=r"VendorCylinder.fmu has no binary for this platform "
                                         r"\(binaries/linux64/VendorCylinder.so is missing; it "
                                         r"has win64\)"):
        make_fmu("cyl", other)


def test_info_describes_an_fmu_without_a_binary_for_this_platform(vendor: Path,
                                                                  tmp_path: Path) -> None:
    """``cosim fmus info`` of a vendor's Windows-only export: its ports, to write the port
    map with, and that it cannot run here."""
    text = describe(_without_binary(vendor, tmp_path))
    assert ("platforms: win64 (no binaries/linux64/VendorCylinder.so: it cannot run on this "
            "platform)") in text
    assert re.search(r"rodForce +Real +\[kN\]", text)


def test_fmus_check_leaves_no_folder_when_the_fmu_fails(vendor: Path) -> None:
    def folders() -> set[Path]:
        return set(Path(tempfile.gettempdir()).glob("cosim_*_cylinder_*"))

    before = folders()
    with pytest.raises(SimulationError, match="boreDiameter must exceed rodDiameter"):
        check_cylinder(vendor, {"u": "valveCommand", "s": "rodPosition", "s_dot": "rodVelocity",
                                "F": "rodForce"}, {}, {"boreDiameter": 50.0}, stroke=0.8)
    assert folders() == before


def test_dimensionless_dash_unit_connects() -> None:
    assert conversion_factor("-", "1", "a.y -> b.u") == 1.0
    assert conversion_factor("%", "-", "a.y -> b.u") == pytest.approx(0.01)


def test_readme_vendor_example_is_valid_and_complete() -> None:
    """The vendor example of docs/fmi.md parses as TOML and has every key the loader needs;
    the README's shorter one is the same example, cut (each of its values as there)."""
    pattern = r"```toml\n(\[actuator\.main\]\nfmu = \"Acme/.*?)```"
    examples = {}
    for page in ("docs/fmi.md", "README.md"):
        block = re.search(pattern, (repo_root() / page).read_text(), re.S)
        assert block is not None, f"{page}: the vendor example ([actuator.main] fmu = Acme/...)"
        examples[page] = tomllib.loads(block.group(1))
    data = examples["docs/fmi.md"]
    table = data["actuator"]["main"]
    for key in ("D_piston", "D_rod", "Q_nom", "dp_nom", "port_map"):
        assert key in table, key
    short = examples["README.md"]["actuator"]["main"]
    assert {k: v for k, v in table.items() if k in short and k != "port_map"} == {
        k: v for k, v in short.items() if k != "port_map"}
    assert short["port_map"].items() <= table["port_map"].items()
    spec = actuator_spec({"common": {"p_S": 2.1e7}, **data}, "main", np.array([1.2, 2.0]),
                         5e4)  # fmt: skip
    assert spec.adapter["port_map"]["s"]["offset"] == pytest.approx(0.8)  # offset = "stroke"


def test_a_reversed_force_sign_is_named_by_the_hold_phase(vendor: Path, capfd) -> None:
    """Without initial pressures the hold phase drives F to the holding force through the
    valve; with F's sign missing from the map it drives F away, and says which sign."""
    port_map = {"u": "valveCommand", "s": {"name": "rodPosition", "scale": -1, "offset": 0.8},
                "s_dot": {"name": "rodVelocity", "scale": -1}, "F": "rodForce"}
    settle = {"input": "u", "output": "F", "target": 1e5, "scale": 3e5, "time": 0.3}
    c = make_fmu("cyl", vendor, port_map=port_map, settle=settle)
    c.setup(0.0)
    c.terminate()
    err = capfd.readouterr().err
    assert "moved away from the target" in err and "F: scale = -1" in err
    assert c.settle_report["sign_reversed"] is True
