"""Property-based tests (hypothesis) of port maps and unit conversions: a
vendor's units, signs and offsets are configuration, so over the whole space of maps the
FMU must see the same raw values as without them, and ours must be the affine image of
its own, ``ours = scale * SI(theirs) + offset``, for values, starts, parameters and rates.

The reference is the same FMU (HydraulicCylinder, FMI 2.0: input and output derivatives)
without a map, driven by the same raw inputs. Tolerance: the adapter computes
``raw = (ours - offset) / factor`` and back; with |offset| up to 1e3 x |factor raw| that
loses up to 1e3 ulp of the raw input, so the outputs may differ by ~1e-12 relative;
1e-9 allowed (the FMU's chambers amplify an input difference by at most their stiffness
over the step, far below that).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cosim.errors import ModelError  # noqa: E402
from cosim.fmi.fmu import FMUComponent  # noqa: E402
from cosim.fmi.portmap import parse_port_map, parse_quantity  # noqa: E402
from cosim.hydraulics.build import fmu_path  # noqa: E402
from cosim.master.units import UNITS, conversion_factor, si_factor  # noqa: E402

SETTINGS = settings(max_examples=20, deadline=None, derandomize=True, database=None)
FMU = fmu_path("HydraulicCylinder")
H, N = 1e-3, 20  # s: 20 steps of 1 ms, the valve opening and the piston squeezed
DIMENSION = {"s": "m", "s_dot": "m/s", "F": "N", "p_A": "Pa", "Q_A": "m3/s", "u": "1"}


def units_of(dimension: str):
    return st.sampled_from(sorted(u for u, (d, _) in UNITS.items() if d == dimension and u))


scales = st.one_of(st.floats(0.1, 10.0), st.floats(-10.0, -0.1))


@st.composite
def port_maps(draw) -> dict[str, dict]:
    """A map for some of the cylinder's ports: each under its own name, a unit of its
    dimension, a scale (either sign) and an offset (SI)."""
    ports = draw(st.lists(st.sampled_from(sorted(DIMENSION)), min_size=1, max_size=6,
                          unique=True))  # fmt: skip
    return {p: {"name": p, "unit": draw(units_of(DIMENSION[p])), "scale": draw(scales),
                "offset": draw(st.floats(-1e3, 1e3))} for p in ports}  # fmt: skip


def raw_inputs(k: int) -> np.ndarray:
    """The FMU's own (u, s, s_dot) at step k: the valve opening, the piston squeezed."""
    return np.array([min(1.0, 0.05 * k), 0.6 - 0.05 * k * H, -0.05])


def drive(comp: FMUComponent, to_ours) -> tuple[np.ndarray, np.ndarray]:
    """Outputs and output rates after each step, the FMU fed raw_inputs as ours; the input
    derivative (ours per s) of s is the FMU's -0.05 m/s through the map's factor."""
    comp.setup(0.0)
    i_s = [p.name for p in comp.inputs].index("s")
    ys, rates = [], []
    try:
        for k in range(N):
            comp.set_inputs(to_ours(raw_inputs(k)))
            der = np.zeros(len(comp.inputs))
            der[i_s] = -0.05 * comp.si_scale("s")
            comp.set_input_derivatives(der, 1)
            assert comp.do_step(k * H, H)
            ys.append(comp.get_outputs())
            rates.append(comp.output_rates(np.arange(len(comp.outputs))))
        return np.array(ys), np.array(rates)
    finally:
        comp.terminate()


@pytest.fixture(scope="module")
def reference() -> tuple[list[str], np.ndarray, np.ndarray]:
    comp = FMUComponent("cyl", FMU)
    names = [p.name for p in comp.outputs]
    return names, *drive(comp, lambda raw: raw)


@SETTINGS
@given(port_maps())
def test_a_port_map_is_invisible_to_the_fmu_and_affine_for_us(reference, pm) -> None:
    names, y_ref, r_ref = reference
    comp = FMUComponent("cyl", FMU, port_map=pm)
    assert [p.name for p in comp.outputs] == names
    factor = {p: si_factor(m["unit"]) * m["scale"] for p, m in pm.items()}
    for p in comp.inputs:  # each port's unit is the SI unit of its map's dimension
        assert UNITS.get(p.unit, ("?",))[0] == UNITS[DIMENSION[p.name]][0] or p.unit == "1"
        assert comp.si_scale(p.name) == pytest.approx(factor.get(p.name, 1.0), rel=1e-15)
    f_in = np.array([factor.get(p.name, 1.0) for p in comp.inputs])
    o_in = np.array([pm.get(p.name, {}).get("offset", 0.0) for p in comp.inputs])
    y, r = drive(comp, lambda raw: f_in * raw + o_in)
    f_out = np.array([factor.get(n, 1.0) for n in names])
    o_out = np.array([pm.get(n, {}).get("offset", 0.0) for n in names])
    scale = np.abs(f_out * y_ref).max(axis=0) + np.abs(o_out) + 1e-300
    assert np.all(np.abs(y - (f_out * y_ref + o_out)) <= 1e-9 * scale), pm
    # rates carry the factor but not the offset (d offset / dt = 0); each on the scale of
    # its output's change over a step too (k_h's rate is ~1e-10 of k_h / H: rounding)
    r_scale = np.abs(f_out * r_ref).max(axis=0) + np.abs(f_out * y_ref).max(axis=0) / H
    assert np.all(np.abs(r - f_out * r_ref) <= 1e-9 * r_scale), pm


@SETTINGS
@given(st.sampled_from(["m", "mm", "cm"]), scales, st.floats(-0.05, 0.05),
       st.floats(0.05, 0.3))  # fmt: skip
def test_mapped_parameter_round_trips_between_our_si_and_their_units(unit, scale, offset,
                                                                     bore) -> None:  # fmt: skip
    """Our ``bore`` (m, SI) is the FMU's ``D_piston`` in ``unit``: given under our name the
    FMU gets (bore - offset) / (factor); given under its name in its unit, or as a
    "value unit" string, we read the same SI bore back."""
    pm = {"bore": {"name": "D_piston", "unit": unit, "scale": scale, "offset": offset}}
    f = si_factor(unit) * scale
    theirs = (bore - offset) / f
    ours = FMUComponent("cyl", FMU, port_map=pm, parameters={"bore": bore})
    assert ours.fmu_name("bore") == "D_piston"
    assert ours.changed_parameters()["D_piston"] == pytest.approx(theirs, rel=1e-12)
    by_their_name = FMUComponent("cyl", FMU, port_map=pm, parameters={"D_piston": theirs})
    assert by_their_name.parameters["bore"] == pytest.approx(bore, rel=1e-12)
    # a "value unit" string is a physical quantity: converted, not mapped (no scale/offset)
    as_text = FMUComponent("cyl", FMU, port_map=pm, parameters={"bore": f"{bore * 1e3!r} mm"})
    assert as_text.parameters["bore"] == pytest.approx(bore, rel=1e-12)


@SETTINGS
@given(st.floats(allow_nan=False, allow_infinity=False), st.sampled_from(sorted(u for u in UNITS
                                                                              if u)))
def test_quantity_strings_round_trip(x, unit) -> None:
    """"<repr(x)> <unit>" parses back to exactly (x, unit), and its SI value is x times the
    unit's factor, as conversion_factor to the dimension's SI unit gives it."""
    value, u = parse_quantity(f"{x!r} {unit}", "t")
    assert value == x and u == unit
    dim = UNITS[unit][0]
    si = next(k for k, (d, f) in UNITS.items() if d == dim and f == 1.0 and k)
    assert conversion_factor(unit, si, "t") * x == pytest.approx(si_factor(unit) * x,
                                                                 rel=1e-15, abs=0.0)


@SETTINGS
@given(st.one_of(st.just(0.0), st.just(math.inf), st.just(-math.inf), st.just(math.nan)),
       st.sampled_from(["scale", "offset"]))
def test_a_degenerate_map_is_refused_naming_the_entry(bad, key) -> None:
    """scale 0 (no inverse) and non-finite scales or offsets: one ModelError naming the
    entry; an offset of 0 is fine."""
    entry = {"name": "rodForce", key: bad}
    if key == "offset" and bad == 0.0:
        assert parse_port_map("vendor", {"F": entry})["F"].offset == 0.0
        return
    with pytest.raises(ModelError, match="port_map entry 'F'"):
        parse_port_map("vendor", {"F": entry})
