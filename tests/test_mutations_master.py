"""The master's step order for power bonds and the SSP linear transformations
(reversing the bond order or scaling the imported SSP factor by 0.1 once went unnoticed).

- A power bond needs the mechanics stepped before the hydraulics in each macro step: the FMU
  then sees the displacement the boom made over the step (the consistent interface model).
  Judged on the lift boom with losses against its monolithic Radau reference
  (tests/lift_boom_reference.py), with the components defined in either order.
- An SSP connection's LinearTransformation acts on the FMUs' own units. Exported, it is read
  back by fmpy's SSP reader (a second tool); imported, it must give the SI connection it came
  from, and the destination must follow it where it does not saturate (a spool position).
"""

from __future__ import annotations

import copy
import dataclasses
from functools import cache

import lift_boom_reference as lbr
import numpy as np
import pytest

from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path
from cosim.master import Master, MasterOptions, simulate
from cosim.master.component import Component, Port
from cosim.master.python_components import PiecewiseConstant
from cosim.master.ssp import export_ssp, import_ssp
from cosim.paths import model_file
from cosim.system import System, system_from_dict

MODEL = "lift_boom_losses.toml"
T_END = 4.0  # s: the lift (0.5-2.7 s) and the hold after it
GRID = 1e-4
H = 5e-3


@pytest.fixture(scope="module")
def ref() -> dict[str, np.ndarray]:
    return lbr.solve(MODEL, T_END, rtol=1e-9, grid=GRID)


def _system(order: tuple[str, ...]) -> System:
    data = copy.deepcopy(lbr.model_data(MODEL))
    data["components"] = {k: data["components"][k] for k in order}
    return system_from_dict(data, model_file(MODEL).parent)


@cache
def _run(order: tuple[str, ...]) -> tuple[list[list[str]], dict[str, np.ndarray], dict]:
    system = _system(order)
    names = list(system.components)
    schedule = [[names[i] for i in unit] for unit in Master(system, MasterOptions(step=H)).schedule]
    res = simulate(_system(order), MasterOptions(step=H), T_END)
    rec = res.recorder
    return schedule, {"time": rec.time, "s": rec["boom.s_lift"], "p_A": rec["cyl.p_A"]}, \
        res.energy[0]


ORDERS = (("valve", "boom", "cyl"), ("cyl", "valve", "boom"))


@pytest.mark.parametrize("order", ORDERS, ids=["boom-first", "cyl-first"])
def test_bond_steps_mechanics_before_hydraulics(order: tuple[str, ...]) -> None:
    schedule = _run(order)[0]
    flat = [n for unit in schedule for n in unit]
    assert flat.index("boom") < flat.index("cyl"), schedule
    # the valve feeds the cylinder's u straight through (x_v, k_h depend on it): before it
    assert flat.index("valve") < flat.index("cyl"), schedule


def test_bond_order_does_not_depend_on_definition_order() -> None:
    a, b = (_run(o)[1] for o in ORDERS)
    for key in ("s", "p_A"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_bond_accuracy_and_per_step_energy_against_the_reference(ref) -> None:
    """Achieved at 5 ms over 4 s (consistent coupling, mechanics first): piston 0.0094 mm,
    cap pressure 0.11 % of its peak, per-step energy error summed |w_mech - w_hyd| 2.1 J
    against 6.7 kJ of work. Asserted at 3x the achieved (0.03 mm, 0.33 %, 0.1 % of the
    work): room for the floating-point spread of Exudyn's and the FMU's solvers across
    platforms, not for a scheme change. Stepping the hydraulics first (the FMU sees the boom
    at rest over the step) gives 1.3 mm, 3.7 % and 62 J: 40-140 times the bound."""
    _, run, energy = _run(ORDERS[0])
    i = np.rint(run["time"] / GRID).astype(int)
    assert np.allclose(i * GRID, run["time"], atol=1e-9)
    ds = float(np.max(np.abs(run["s"] - ref["s"][i])))
    dp = float(np.max(np.abs(run["p_A"] - ref["p_A"][i])) / np.max(ref["p_A"]))
    assert ds < 3e-5, ds
    assert dp < 3.3e-3, dp
    work = abs(energy["hydraulics_work_J"])
    assert work > 5e3  # the lift does work (m g h of the boom and load)
    assert energy["bond"] == "boom.lift"  # run.json's record names its bond
    assert energy["residual_abs_J"] < 1e-3 * work, energy
    assert abs(energy["residual_J"]) <= energy["residual_abs_J"]


# ---- SSP ---------------------------------------------------------------------------------


def _pair() -> System:
    """a's spool position drives b's valve through scale 0.5 and offset 0.1: the SSP
    connection carries factor 0.5 and offset 0.1 (both FMUs' u and x_v are in "1"), and
    b.u = 0.5 a.x_v + 0.1 = 0.35 once a's valve is open at 0.5: inside the valve's range
    (-1..1), so b's spool follows it without saturating."""
    s = System("pair")
    s.add(PiecewiseConstant("valve", [0.0, 0.02], [0.0, 0.5]))
    s.add(FMUComponent("a", fmu_path("HydraulicCylinder")))
    s.add(FMUComponent("b", fmu_path("HydraulicCylinder")))
    s.connect("valve.u -> a.u")
    c = s.connect("a.x_v -> b.u", offset=0.1)
    s.connections[s.connections.index(c)] = dataclasses.replace(c, scale=0.5)
    return s


@pytest.fixture(scope="module")
def ssp_file(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("ssp") / "pair.ssp"
    export_ssp(_pair(), path, stop_time=0.4)
    return str(path)


def test_ssp_transformation_read_back_by_fmpy(ssp_file: str) -> None:
    """fmpy (a second implementation of the standard) validates the exported SSD against
    the SSP 1.0 schemas and reads the connection a.x_v -> b.u with raw_b = 0.5 raw_a + 0.1
    (its ``read_ssd`` drops connection transformations, so its own transformation reader is
    applied to the connection element)."""
    import zipfile

    from fmpy.ssp import ssd as fmpy_ssd
    from lxml import etree

    ssd = fmpy_ssd.read_ssd(ssp_file, validate=True)
    assert {(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in ssd.system.connections} == {("a", "x_v", "b", "u")}  # fmt: skip
    with zipfile.ZipFile(ssp_file) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    (conn,) = root.findall("ssd:System/ssd:Connections/ssd:Connection", namespaces=fmpy_ssd.ns)
    lin = fmpy_ssd._get_transformation(conn)
    assert isinstance(lin, fmpy_ssd.LinearTransformation)
    assert float(lin.factor) == pytest.approx(0.5, rel=1e-12)
    assert float(lin.offset) == pytest.approx(0.1, rel=1e-12)


def test_ssp_import_restores_the_si_connection_and_b_follows_it(ssp_file: str) -> None:
    """Imported, the connection is the one exported (scale 0.5, offset 0.1), and b's spool,
    a second-order lag of 10 Hz with damping 0.9 (settled to 1e-6 in 0.3 s), ends at
    0.5 a.x_v + 0.1 = 0.35: not saturated, so a wrong factor shows (x0.1 gives 0.125)."""
    imported, _ = import_ssp(ssp_file)
    c = next(c for c in imported.connections if (c.src, c.dst) == ("a", "b"))
    assert (c.src_port, c.dst_port) == ("x_v", "u")
    assert c.scale == pytest.approx(0.5, rel=1e-12) and c.offset == pytest.approx(0.1, rel=1e-12)
    imported.add(PiecewiseConstant("valve", [0.0, 0.02], [0.0, 0.5]))
    imported.connect("valve.u -> a.u")
    rec = simulate(imported, MasterOptions(step=1e-3), 0.4).recorder
    assert rec["a.x_v"][-1] == pytest.approx(0.5, abs=1e-6)
    assert rec["b.x_v"][-1] == pytest.approx(0.5 * rec["a.x_v"][-1] + 0.1, abs=1e-6)
    orig = simulate(_pair(), MasterOptions(step=1e-3), 0.4).recorder
    np.testing.assert_allclose(rec["b.x_v"], orig["b.x_v"], rtol=1e-12, atol=1e-15)


class _Stub(Component):
    """Ports only: what the step order is computed from."""

    def __init__(self, name: str, inputs: list[str], outputs: list[str]) -> None:
        super().__init__(name)
        self.inputs = [Port(n, "input") for n in inputs]
        self.outputs = [Port(n, "output", depends_on=()) for n in outputs]  # no feedthrough


def test_bond_rule_orders_mechanics_first_without_feedthrough() -> None:
    """A hydraulic component that declares no feedthrough (a vendor FMU whose outputs list
    no dependencies) gives the step order nothing to go by but the bond: the mechanics must
    still come first, even defined after it (in the lift boom the s -> F feedthrough
    orders them anyway, so this is the case where the bond rule itself decides)."""
    from cosim.master.graph import step_order

    s = System("stubs")
    s.add(_Stub("hyd", ["s", "s_dot"], ["F", "k_h"]))
    s.add(_Stub("mech", ["F_lift", "k_lift"], ["s_lift", "s_dot_lift"]))
    s.bond("mech", "lift", "hyd")
    assert step_order(s, []) == [["mech"], ["hyd"]]


def test_bond_work_of_one_step_against_quadrature() -> None:
    """EnergyBuffer.work over one step: the mechanics receive F - k (s - s0) - d (v - v0)
    over their motion (velocity linear over the step, so s follows from it), the hydraulics
    deliver their mean force over v_in h; both against scipy's quadrature of the same
    integrals (three bonds: spring, damper and both)."""
    from scipy.integrate import quad

    from cosim.master.bonds import EnergyBuffer

    h = 2e-3
    F, k, d = np.array([1e4, -2e3, 5e3]), np.array([3e6, 0.0, 1e6]), np.array([0.0, 4e4, 2e4])
    s0, v0, v1 = np.array([0.2, 0.5, 1.0]), np.array([0.1, -0.3, 0.05]), np.array([0.3, 0.2, -0.1])
    s1 = s0 + h * (v0 + v1) / 2
    f0, f1, v_in = np.array([9e3, -1e3, 4e3]), np.array([1.1e4, -3e3, 6e3]), (v0 + v1) / 2
    q = np.concatenate([F, k, d, v_in, s1, v1, f1])
    w_mech, w_hyd = EnergyBuffer.work(q, np.concatenate([s0, v0, f0]), h)
    for j in range(3):
        def v(t: float, j: int = j) -> float:
            return v0[j] + (v1[j] - v0[j]) * t / h

        def power(t: float, j: int = j) -> float:
            s = s0[j] + v0[j] * t + (v1[j] - v0[j]) * t * t / (2 * h)
            return (F[j] - k[j] * (s - s0[j]) - d[j] * (v(t) - v0[j])) * v(t)

        assert w_mech[j] == pytest.approx(quad(power, 0.0, h)[0], rel=1e-9)
        assert w_hyd[j] == pytest.approx((f0[j] + f1[j]) / 2 * v_in[j] * h, rel=1e-12)
