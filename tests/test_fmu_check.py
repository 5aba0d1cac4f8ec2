"""``cosim fmus check`` (cosim.hydraulics.check) catches a vendor cylinder mapped
with a sign missing and names the fix; ``cosim fmus info`` (cosim.fmi.info) lists what an FMU
offers."""

from __future__ import annotations

from pathlib import Path

import pytest
from vendor_fmus import build_test_fmu

from cosim.errors import ModelError
from cosim.fmi.info import describe
from cosim.hydraulics.build import fmu_path
from cosim.hydraulics.check import check_cylinder

GOOD = {"u": "valveCommand", "s": {"name": "rodPosition", "scale": -1, "offset": 0.8},
        "s_dot": {"name": "rodVelocity", "scale": -1}, "F": {"name": "rodForce", "scale": -1}}


@pytest.fixture(scope="module")
def vendor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("VendorCylinder", tmp_path_factory.mktemp("vendor"), "vendor_cylinder")


def test_ours_and_the_mapped_vendor_pass(vendor: Path) -> None:
    ours = check_cylinder(fmu_path("HydraulicCylinder"))
    assert len(ours) == 5 and all(f.ok for f in ours), "\n".join(map(str, ours))
    theirs = check_cylinder(vendor, GOOD, stroke=0.8)
    assert len(theirs) == 4 and all(f.ok for f in theirs), "\n".join(map(str, theirs))


def test_a_missing_sign_is_caught_with_the_fix(vendor: Path) -> None:
    no_f = check_cylinder(vendor, {**GOOD, "F": "rodForce"}, stroke=0.8)
    assert not no_f[0].ok and "F: scale = -1" in no_f[0].detail
    no_v = check_cylinder(vendor, {**GOOD, "s_dot": "rodVelocity"}, stroke=0.8)
    assert no_v[0].ok and not no_v[1].ok and "s_dot: scale = -1" in no_v[1].detail
    with pytest.raises(ModelError, match=r"no u, s, s_dot, F \(output\) through the port map"):
        check_cylinder(vendor)


def test_info_lists_ports_units_and_parameters(vendor: Path) -> None:
    text = describe(vendor)
    assert "FMI 2.0 co-simulation" in text and "canGetAndSetFMUstate True" in text
    assert "rodPosition                  Real        [mm], start 400" in text
    assert "faultMode                    Integer     [1] = 0" in text


MAP = """stroke = 0.8
[port_map]
u = "valveCommand"
s = {{ name = "rodPosition", scale = -1, offset = 0.8 }}
s_dot = {{ name = "rodVelocity", scale = -1 }}
F = {F}
"""


def test_cosim_fmus_check_exit_codes(vendor: Path, tmp_path: Path, capsys) -> None:
    """Through the command line: exit 0 with the right map, 1 with the force's sign missing
    (the fix printed), 2 for a file that is not there."""
    from cosim.cli import main

    good, bad = tmp_path / "good.toml", tmp_path / "bad.toml"
    good.write_text(MAP.format(F='{ name = "rodForce", scale = -1 }'))
    bad.write_text(MAP.format(F='"rodForce"'))
    assert main(["fmus", "check", str(vendor), "--map", str(good)]) == 0
    assert main(["fmus", "check", str(vendor), "--map", str(bad)]) == 1
    assert "F: scale = -1" in capsys.readouterr().out
    assert main(["fmus", "check", str(tmp_path / "none.fmu")]) == 2
    assert main(["fmus", "info", str(vendor)]) == 0
    assert "rodPosition" in capsys.readouterr().out


@pytest.mark.parametrize(("old", "new", "needle"), [
    ("stroke = 0.8", "strok = 0.8", "unknown key 'strok' in the top level; did you mean "
                                    "'stroke'?"),
    ("[port_map]", "[port_mapp]", "did you mean 'port_map'?"),
    ('u = "valveCommand"', 'uu = "valveCommand"', "unknown name 'uu' in [port_map]; did you "
                                                  "mean 'u'?"),
    ("stroke = 0.8", 'stroke = "0.8 m"', 'stroke = "0.8 m": needs a finite number in m'),
    ("stroke = 0.8", "stroke = -0.8", "stroke = -0.8: out of range"),
])
def test_a_careless_map_file_is_one_line_naming_its_key(vendor: Path, tmp_path: Path, capsys,
                                                        old: str, new: str,
                                                        needle: str) -> None:
    """A misspelt key of the map file was ignored (``strok``: the test ran on 0.5 m and
    blamed ``s``'s sign), a stroke in words was a bare float() error."""
    from cosim.cli import main

    text = MAP.format(F='{ name = "rodForce", scale = -1 }')
    assert old in text
    (tmp_path / "map.toml").write_text(text.replace(old, new, 1))
    assert main(["fmus", "check", str(vendor), "--map", str(tmp_path / "map.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cosim: error: ") and needle in err and len(err.splitlines()) == 1


def test_a_mirrored_position_is_caught_and_blamed_on_s(vendor: Path) -> None:
    """``s`` mapped without its sign and offset reads the rod from the other end: the other
    checks cannot see it (mid-stroke is symmetric); the end stops can, and name s."""
    mirrored = check_cylinder(vendor, {**GOOD, "s": "rodPosition"}, stroke=0.8)
    failed = [f for f in mirrored if not f.ok]
    assert [f.check for f in failed] == ["position direction (end stops, 2 % beyond each end)"]
    assert 's = { scale = -1, offset = "stroke" }' in failed[0].detail


def test_s_reversed_without_offset_is_not_blamed_on_f_or_u(vendor: Path) -> None:
    no_offset = check_cylinder(vendor, {**GOOD, "s": {"name": "rodPosition", "scale": -1}},
                               stroke=0.8)
    inside = next(f for f in no_offset if f.check.startswith("position inside"))
    assert not inside.ok and "s is outside the FMU's stroke" in inside.detail
    assert not any("F: scale = -1" in f.detail or "u: scale = -1" in f.detail
                   for f in no_offset)  # fmt: skip
    assert all("fix s first" in f.detail for f in no_offset[:2])


def test_offset_stroke_in_a_check_map(vendor: Path, tmp_path: Path) -> None:
    """``offset = "stroke"`` as in hydraulics.toml: the stroke given, or the FMU's own
    stroke parameter mapped (strokeLength, 800 mm)."""
    s_map = {"name": "rodPosition", "scale": -1, "offset": "stroke"}
    given = check_cylinder(vendor, {**GOOD, "s": s_map}, stroke=0.8)
    assert all(f.ok for f in given), "\n".join(map(str, given))
    mapped = check_cylinder(vendor, {**GOOD, "s": s_map, "stroke": "strokeLength"})
    assert all(f.ok for f in mapped), "\n".join(map(str, mapped))
    with pytest.raises(ModelError, match='offset = "stroke" needs the stroke'):
        check_cylinder(vendor, {**GOOD, "s": s_map})
    from cosim.cli import main

    good = tmp_path / "stroke.toml"
    good.write_text(MAP.replace("offset = 0.8", 'offset = "stroke"').format(
        F='{ name = "rodForce", scale = -1 }'))  # fmt: skip
    assert main(["fmus", "check", str(vendor), "--map", str(good)]) == 0


def test_a_rotary_actuator_is_refused_naming_its_units(capsys) -> None:
    """Our slew FMU (s in rad, F in N.m) through the cylinder test failed its stiffness
    check with advice to change k_h's unit: it is refused as what it is, exit 2."""
    from cosim.cli import main

    with pytest.raises(ModelError, match=r"a rotary actuator \(s in rad, s_dot in rad/s, F in "
                                         r"N\.m\); this test is for linear cylinders"):
        check_cylinder(fmu_path("HydraulicSlew"))
    assert main(["fmus", "check", str(fmu_path("HydraulicSlew"))]) == 2
    assert "FAIL" not in capsys.readouterr().out
