"""Building, locating and validating the hydraulic FMUs (cosim.hydraulics.build)."""

from __future__ import annotations

import shutil
import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.errors import CosimError, ModelError
from cosim.hydraulics import build


@pytest.fixture(scope="module")
def built() -> list:
    return build.build_all()


def test_build_all_covers_every_model_and_fmi_version(built):
    names = sorted(p.name for p in built)
    assert names == sorted(
        f"{m}{suffix}.fmu" for m in build.models() for suffix in ("", "_fmi3")
    )
    assert {"HydraulicCylinder", "HydraulicSlew", "HydraulicCrane"} <= set(build.models())


def test_fmpy_validate_reports_no_problem(built):
    assert {p.name: validate_fmu(str(p)) for p in built} == {p.name: [] for p in built}


def test_fmus_ship_their_sources_and_declare_capabilities(built):
    for path in built:
        md = read_model_description(path)
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            cs = ET.fromstring(zf.read("modelDescription.xml")).find("CoSimulation")
        flags = {k.lower().rstrip("s"): v for k, v in cs.attrib.items()}  # FMI 2 / 3 spelling
        for flag in ("canhandlevariablecommunicationstepsize", "cangetandsetfmustate",
                     "canserializefmustate", "providesdirectionalderivative"):
            assert flags[flag] == "true", flag
        assert flags["maxoutputderivativeorder"] == "1"
        assert {"sources/hydcore.c", "sources/engine.c", "sources/model_vars.h"} <= set(names)
        ports = {v.name: v for v in md.modelVariables}
        prefixes = [n[:-1] for n, v in ports.items() if n.endswith("u") and v.causality == "input"]
        assert prefixes == ([""] if "Crane" not in path.name else
                            ["pitch.", "slew.", "main.", "jib.", "ext."])
        for p in prefixes:
            assert all(ports[p + n].causality == "input" for n in ("u", "s", "s_dot"))
            assert all(ports[p + n].causality == "output"
                       for n in ("F", "p_A", "p_B", "Q_A", "Q_B", "P_hyd", "k_h"))
        dimensionless = ("u", "x_v", "x_overlap", "zeta_v", "compensator", "eps_P", "eta_hm",
                         "eta_vol")
        assert all(v.unit for n, v in ports.items() if n.split(".")[-1] not in dimensionless)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake")
def test_sources_rebuild_with_fmpy_cmake(built, tmp_path):
    """The shipped sources/ are enough for another platform: fmpy's CMake build of them gives
    a binary that simulates like ours (FMI 2 cylinder)."""
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary

    fmu = build.fmu_file("HydraulicCylinder")
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(tmp_path / "src", [n for n in zf.namelist() if not n.startswith("binaries")])
    build_platform_binary(tmp_path / "src")
    runs = [simulate_fmu(str(f), stop_time=0.3, start_values={"u": 0.5}, output=["p_A"])
            for f in (fmu, tmp_path / "src")]
    assert runs[1]["p_A"][-1] == pytest.approx(runs[0]["p_A"][-1], rel=1e-9)
    assert runs[0]["p_A"][-1] > 1e7


def test_up_to_date_fmu_is_not_rebuilt(built):
    path = build.fmu_file("HydraulicCylinder")
    before = path.stat().st_mtime_ns
    assert build.fmu_path("HydraulicCylinder") == path
    assert path.stat().st_mtime_ns == before


def test_builds_into_another_folder_on_demand(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_FMU_DIR", str(tmp_path))
    p = build.fmu_path("HydraulicSlew", "3.0")
    assert p == tmp_path / "HydraulicSlew_fmi3.fmu" and validate_fmu(str(p)) == []
    assert not (tmp_path / "build" / "HydraulicSlew_fmi3.log").exists()  # no warning


def test_a_compiler_warning_does_not_stop_the_build(tmp_path, monkeypatch):
    """A compiler that warns where ours does not (here gcc's -Wconversion): the FMU is
    built, what it said kept in the log beside it (a warning used to end the run)."""
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("COSIM_FMU_DIR", str(tmp_path))
    monkeypatch.setenv("CC", f"{build.c_compiler()[0]} -Wconversion")
    p = build.fmu_path("HydraulicSlew", "3.0")
    assert validate_fmu(str(p)) == []
    assert "warning:" in (tmp_path / "build" / "HydraulicSlew_fmi3.log").read_text()


def test_missing_compiler_gives_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_FMU_DIR", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(CosimError, match="no C compiler"):
        build.fmu_path("HydraulicCylinder")


def test_a_broken_compiler_or_folder_is_one_line_naming_the_fix(tmp_path, monkeypatch,
                                                                 capsys):
    """``cosim fmus build`` with CC naming no program, a compiler that fails (its first
    error on the line, the whole output in a log), an FMU folder that cannot be made: one
    line each, exit 2 (they were a bare errno, or a line that stopped at "failed:")."""
    from cosim.cli import main

    monkeypatch.delenv("CC", raising=False)
    cc = build.c_compiler()[0]
    monkeypatch.setenv("COSIM_FMU_DIR", str(tmp_path / "fmus"))
    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    assert main(["fmus", "build", "--force"]) == 2
    assert "no-cc cannot be run (No such file or directory) to build the hydraulic FMUs; " \
           "install gcc or clang, or set the CC environment variable" in capsys.readouterr().err
    monkeypatch.setenv("CC", f"{cc} -include {tmp_path / 'none.h'}")
    assert main(["fmus", "build", "--force"]) == 2
    err = capsys.readouterr().err.strip()
    log = tmp_path / "fmus" / "build" / "HydraulicCrane.log"
    assert len(err.splitlines()) == 1 and "none.h: No such file or directory" in err, err
    assert f"(its command and output: {log})" in err and "none.h" in log.read_text()
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("COSIM_FMU_DIR", str(tmp_path / "file" / "fmus"))
    assert main(["fmus", "build"]) == 2
    assert f"cannot build the FMUs in {tmp_path / 'file' / 'fmus'} (Not a directory); set " \
           "COSIM_FMU_DIR to a writable folder" in capsys.readouterr().err


def test_unknown_model_and_version_are_rejected():
    with pytest.raises(ModelError, match="HydraulicCylinder"):
        build.fmu_path("Hydraulic")
    with pytest.raises(ModelError, match="fmi_version"):
        build.fmu_path("HydraulicCylinder", "1.0")
