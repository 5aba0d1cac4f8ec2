"""A third party's cylinder FMU (tests/data/vendor_cylinder: its own C model, names, units
and signs: valve in %, rod position in mm as retraction from full extension, velocity as its
rate, rod force in kN positive pulling, pressures in bar, no k_h) swapped in through the
hydraulics file alone: port maps with unit, sign and offset, parameters under its names."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import build_test_fmu

from cosim.errors import ModelError
from cosim.fmi.fmu import FMUComponent
from cosim.mission import run_mission
from cosim.paths import load_toml

MAP = """port_map = { u = "valveCommand", \
s = { name = "rodPosition", scale = -1, offset = "stroke" }, \
s_dot = { name = "rodVelocity", scale = -1 }, F = { name = "rodForce", scale = -1 }, \
p_A = "pressureCap", p_B = "pressureRod", D_piston = "boreDiameter", D_rod = "rodDiameter", \
stroke = "strokeLength", p_S = "supplyPressure", p_T = "tankPressure", Q_nom = "ratedFlow", \
dp_nom = "ratedPressureDrop", beta = "oilBulkModulus", p_relief = "reliefPressure", \
omega_v = "valveNaturalFrequency", zeta_v = "valveDamping", p_A0 = "capPressureStart", \
p_B0 = "rodPressureStart" }
fmu_parameters = { deadVolumeCap = 0.8, deadVolumeRod = "0.8 l" }"""


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def _hydraulics(tmp: Path, fmu: Path, table: str) -> Path:
    text = Path(load_toml("hydraulics.toml")[1]).read_text()
    old = '[actuator.main]\nfmu = "HydraulicCylinder"'
    assert old in text
    out = tmp / "hydraulics_vendor.toml"
    out.write_text(text.replace(old, f'[actuator.main]\nfmu = "{fmu}"\n{table}'))
    return out


def test_vendor_conventions_map_to_ours(vendor: Path) -> None:
    """Through the map the vendor's pulling kN force at a retraction in mm reads as our
    pushing N at an extension in m; parameters convert from our SI names to its units."""
    stroke = 0.8
    c = FMUComponent("cyl", vendor, {"supplyPressure": 200, "boreDiameter": "0.14 m",
                                     "reliefPressure": "30 MPa"},
                     port_map={"u": "valveCommand", "F": {"name": "rodForce", "scale": -1},
                               "p_S": "supplyPressure", "p_A": "pressureCap",
                               "s": {"name": "rodPosition", "scale": -1, "offset": stroke},
                               "s_dot": {"name": "rodVelocity", "scale": -1}})  # fmt: skip
    assert c.parameters["p_S"] == pytest.approx(200e5)  # its name, its unit (bar)
    c.parameters["p_S"] = 24e6  # ours, SI: 240 bar
    assert [p.unit for p in c.inputs] == ["1", "m", "m/s"]
    nominal = {p.name: p.nominal for p in c.outputs}  # its 150 kN pulling: 1.5e5 N, ours
    assert nominal["F"] == pytest.approx(1.5e5) and nominal["p_A"] is None
    assert c.changed_parameters()["boreDiameter"] == pytest.approx(140.0)  # mm
    c.setup(0.0)
    try:
        c.set_inputs(np.array([1.0, 0.2, 0.0]))  # full extend command, 0.2 m out: 600 mm in
        assert c._np_in[:3].tolist() == pytest.approx([100.0, 600.0, 0.0])
        for k in range(100):
            c.do_step(k * 0.01, 0.01)
        y = dict(zip([p.name for p in c.outputs], c.get_outputs(), strict=False))
    finally:
        c.terminate()
    A = np.pi / 4 * 0.14**2
    assert y["p_A"] == pytest.approx(24e6, rel=1e-3)  # bar -> Pa, at supply
    assert y["F"] > 0.9 * 24e6 * A  # pushes: positive in our convention


def test_bad_maps_and_units_named(vendor: Path) -> None:
    with pytest.raises(ModelError, match=r"cyl: units entry 'p_A': unknown unit 'Bar'"):
        FMUComponent("cyl", vendor, units={"p_A": "Bar"})
    with pytest.raises(ModelError, match=r"port_map entry 's': unknown unit 'MM'"):
        FMUComponent("cyl", vendor, port_map={"s": {"name": "rodPosition", "unit": "MM"}})
    with pytest.raises(ModelError, match=r"unknown key 'sign'"):
        FMUComponent("cyl", vendor, port_map={"F": {"name": "rodForce", "sign": -1}})
    with pytest.raises(ModelError, match=r"parameter 'supplyPressure': unknown unit 'Bar'"):
        FMUComponent("cyl", vendor, {"supplyPressure": "210 Bar"})
    with pytest.raises(ModelError, match=r"does not have.*rodForce"):
        FMUComponent("cyl", vendor, port_map={"F": "force"})
    for entry in ({"scale": 0}, {"scale": float("nan")}, {"offset": 10**400}):
        with pytest.raises(ModelError, match=r"port_map entry 'F': scale and offset must be "
                                             r"finite numbers, the scale not 0"):
            FMUComponent("cyl", vendor, port_map={"F": {"name": "rodForce", **entry}})


def _trajectory(x: np.ndarray) -> np.ndarray:
    """Means of ``x`` over 0.1 s (5 rows of 20 ms, about three periods of the extension's
    28 Hz stick-slip): the motion without the limit cycle's phase."""
    return np.convolve(x, np.ones(5) / 5, mode="valid")


def test_vendor_cylinder_swapped_into_the_mission(vendor: Path, tmp_path: Path,
                                                  capfd: pytest.CaptureFixture[str]) -> None:
    """The main cylinder replaced by the vendor's through hydraulics.toml alone (in a worker
    process): same start (force balance), same joint trajectories within what the two
    models' physics explain (over the whole mission: joints within 0.3 % of their travel,
    force within 2.4 % of its peak; see the README). The joints are compared as 0.1 s means
    (:func:`_trajectory`): from 1.5 s the extension stick-slips at 28 Hz, and the phase of
    that limit cycle is moved by round-off (pointwise the extension sat at 0.78 of the bound;
    taking the unused lock constraints out of the boom's system moved it to 1.04)."""
    swapped = _hydraulics(tmp_path, vendor, MAP + "\nisolate = true")  # in a worker process
    common = {"simulation.stop_time": 2.0}
    ours = run_mission(out_dir=tmp_path / "ours", fidelity="cosim", plots=False,
                       overrides=common)
    theirs = run_mission(out_dir=tmp_path / "theirs", fidelity="cosim", plots=False,
                         overrides={**common, "machine.hydraulics": str(swapped)})
    assert "k_h by the adapter's rolled-back finite difference" in capfd.readouterr().err
    comp = theirs.result.info["components"]["cyl_main"]
    assert "VendorCylinder" in comp["fmu"] and comp["source"]["dropped_parameters"] == []
    assert comp["isolated"] is True
    assert comp["slope"]["negative"] == 0
    assert "ctrl.k_main" not in theirs.result.info["unconnected_inputs"]  # force feedback on
    assert ours.result.info["status"] == theirs.result.info["status"]
    r1, r2 = ours.result.recorder, theirs.result.recorder
    assert r2["cyl_main.F"][0] == pytest.approx(r1["cyl_main.F"][0], rel=1e-9)  # no jerk
    for q in ("boom.q2", "boom.q3", "boom.q4", "boom.q5"):
        assert np.ptp(r1[q]) > 1e-3, q
        assert np.max(np.abs(_trajectory(r1[q] - r2[q]))) < 0.02 * np.ptp(r1[q]), q
    F1, F2 = r1["cyl_main.F"], r2["cyl_main.F"]
    assert np.max(np.abs(F1 - F2)) < 0.01 * np.max(np.abs(F1))
    # the vendor FMU without initial pressures: the hold phase before t = 0 balances it
    no_p0 = MAP.replace(', p_A0 = "capPressureStart", p_B0 = "rodPressureStart"', "")
    assert "capPressureStart" not in no_p0
    held = run_mission(out_dir=tmp_path / "held", fidelity="cosim", plots=False,
                       overrides={**common, "machine.hydraulics": str(
                           _hydraulics(tmp_path, vendor, no_p0))})  # fmt: skip
    info = held.result.info["components"]["cyl_main"]
    assert {"p_A0", "p_B0"} <= set(info["source"]["dropped_parameters"])
    assert any("hold phase" in x for x in info["source"]["lost"])
    r3 = held.result.recorder
    assert info["settle"]["reached"] == pytest.approx(r1["cyl_main.F"][0], rel=1e-4)
    assert r3["cyl_main.F"][0] == pytest.approx(r1["cyl_main.F"][0], rel=1e-4)  # no jerk
    for q in ("boom.q2", "boom.q3", "boom.q4", "boom.q5"):
        assert np.max(np.abs(_trajectory(r1[q] - r3[q]))) < 0.02 * np.ptp(r1[q]), q


def test_vendor_fmu_without_our_parameters(vendor: Path, tmp_path: Path) -> None:
    """Without mapping our parameter names the vendor FMU still loads: [common] keys and
    initial pressures it lacks are not sent, and the run reports what it lost."""
    swapped = _hydraulics(tmp_path, vendor, MAP.split(", D_piston")[0] + " }")
    run = run_mission(out_dir=tmp_path / "run", fidelity="cosim", plots=False,
                      overrides={"simulation.stop_time": 0.05,
                                 "machine.hydraulics": str(swapped)})
    src = run.result.info["components"]["cyl_main"]["source"]
    assert {"p_A0", "p_B0", "p_relief", "omega_v", "p_S"} <= set(src["dropped_parameters"])
    assert any("initial chamber pressures" in x for x in src["lost"])
    report = (tmp_path / "run" / "report.md").read_text()  # what it lacks, its map
    assert "## FMUs from other tools" in report
    row = next(line for line in report.splitlines() if line.startswith("| cyl_main |"))
    assert "no initial chamber pressures" in row and "s = rodPosition x-1 + 0.9" in row


def test_system_file_vendor_with_slope(vendor: Path) -> None:
    """In a system file: the vendor FMU mapped, with k_h by the adapter's finite difference
    (the locked stiffness of its chambers: positive, of the order of beta A^2 / V)."""
    from cosim.system import system_from_dict

    data = {"components": {"cyl": {
        "fmu": str(vendor), "slope": {"output": "k_h", "of": "F", "by": "s_dot"},
        "port_map": {"u": "valveCommand", "F": {"name": "rodForce", "scale": -1},
                     "s": {"name": "rodPosition", "scale": -1, "offset": 0.8},
                     "s_dot": {"name": "rodVelocity", "scale": -1}}}}}  # fmt: skip
    c = system_from_dict(data).component("cyl")
    c.setup(0.0)
    try:
        c.do_step(0.0, 0.005)
        k = c.get_outputs()[c.output_index("k_h")]
    finally:
        c.terminate()
    A, a = np.pi / 4 * 0.125**2, np.pi / 4 * (0.125**2 - 0.07**2)  # its defaults, half-way
    k_locked = 1.6e9 * (A**2 / (0.8e-3 + A * 0.4) + a**2 / (0.8e-3 + a * 0.4))  # 6.9e7 N/m
    # measured 1.16e8: at rest its Coulomb friction's tanh slope (300 N per 1 mm/s) counts
    # as stiffness over the step, 300 tanh(1) / (1 mm/s 5 ms) = 4.6e7 N/m
    assert 1.0 < k / k_locked < 2.5
