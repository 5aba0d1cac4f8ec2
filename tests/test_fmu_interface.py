"""The hydraulic FMUs' interface outputs for the mechanics' implicit solve: d_h = -dF/ds_dot
(friction slope, viscous friction, cushion damping), checked against a finite difference of
the FMU's own force output at a fixed state (outputs are functions of state and inputs)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ModelError
from cosim.fmi.fmu import FMUComponent
from cosim.hydraulics.build import fmu_path


def force_and_damping(model: str, s: float, v: float, dv: float = 1e-6,
                      **params: float) -> tuple[float, float]:  # fmt: skip
    """Central difference -dF/ds_dot at (s, v) and the FMU's d_h there."""
    c = FMUComponent("a", fmu_path(model), parameters=params)
    c.setup(0.0)
    try:
        names = [p.name for p in c.inputs]
        i_s, i_v = names.index("s"), names.index("s_dot")
        outs = [p.name for p in c.outputs]
        u = np.array([p.start for p in c.inputs])
        u[i_s] = s

        def at(vel: float) -> np.ndarray:
            u[i_v] = vel
            c.set_inputs(u)
            return c.get_outputs()

        f_hi, f_lo = at(v + dv)[outs.index("F")], at(v - dv)[outs.index("F")]
        return -(f_hi - f_lo) / (2 * dv), float(at(v)[outs.index("d_h")])
    finally:
        c.terminate()


@pytest.mark.parametrize("v", [0.05, -0.02, 2e-4, 0.3])
def test_d_h_is_minus_dF_dsdot_mid_stroke(v: float) -> None:
    """Friction (Stribeck + tanh Coulomb + viscous) away from the ends: d_h is its slope,
    up to F_S / v_eps near rest (the regularisation) and b_visc when moving fast."""
    fd, d_h = force_and_damping("HydraulicCylinder", 0.45, v)
    assert d_h >= 0.0
    assert d_h == pytest.approx(max(fd, 0.0), rel=1e-4, abs=1.0)


def test_d_h_includes_the_cushion_only_moving_into_the_end() -> None:
    """Inside the 20 mm cushion at the retracted end (s = 5 mm, weight 0.75): moving in
    (v < 0) adds 0.75 d_cushion, moving out adds nothing."""
    d_cushion, b_visc = 5e5, 2000.0
    fd_in, d_in = force_and_damping("HydraulicCylinder", 0.005, -0.05, d_cushion=d_cushion,
                                    b_visc=b_visc)  # fmt: skip
    fd_out, d_out = force_and_damping("HydraulicCylinder", 0.005, 0.05, d_cushion=d_cushion,
                                      b_visc=b_visc)  # fmt: skip
    assert d_in == pytest.approx(fd_in, rel=1e-4)
    assert d_out == pytest.approx(fd_out, rel=1e-4)
    assert d_in - d_out == pytest.approx(0.75 * d_cushion, rel=1e-3)


def test_slew_d_h_in_rotational_units() -> None:
    fd, d_h = force_and_damping("HydraulicSlew", 0.0, 0.1)
    assert d_h > 0.0 and d_h == pytest.approx(fd, rel=1e-4)


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_evaluate_outputs_is_the_force_law_at_the_present_state(fmi_version: str) -> None:
    """``evaluate_outputs`` gives F at trial (s, s_dot) with the chambers' state as it is:
    differences in s_dot are the friction law's (hydref, written from the equations), the
    end stop's spring shows beyond the stroke end, and the inputs are back afterwards (the
    next outputs are those of the inputs last set)."""
    from hydref import Cylinder

    c = FMUComponent("a", fmu_path("HydraulicCylinder", fmi_version))
    c.setup(0.0)
    try:
        assert c.can_evaluate_outputs
        names = [p.name for p in c.inputs]
        ins = np.array([names.index("s"), names.index("s_dot")])
        out = np.array([[p.name for p in c.outputs].index("F")])
        u = np.array([p.start for p in c.inputs])
        u[ins] = 0.4, 0.01
        c.set_inputs(u)
        before = c.get_outputs()
        ref = Cylinder()
        for v in (0.0, 2e-3, 5e-3, -0.02, 0.3):
            dF = (c.evaluate_outputs(ins, np.array([0.4, v]), out)[0]
                  - c.evaluate_outputs(ins, np.array([0.4, 0.01]), out)[0])
            assert dF == pytest.approx(-(ref.friction(v) - ref.friction(0.01)), abs=1e-6)
        s_max = ref.s_max
        beyond = c.evaluate_outputs(ins, np.array([s_max + 1e-3, 0.0]), out)[0]
        at_end = c.evaluate_outputs(ins, np.array([s_max, 0.0]), out)[0]
        assert at_end - beyond == pytest.approx(ref.p["k_stop"] * 1e-3, rel=1e-9)
        assert np.array_equal(c.get_outputs(), before)
    finally:
        c.terminate()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_trial_inputs_never_reach_a_step_rates_or_a_state(fmi_version: str) -> None:
    """After trials of ``evaluate_outputs`` (on one port set, then on another) the FMU steps,
    gives output rates and saves its state with the inputs last set: bit for bit what a twin
    without the trials gives (the set-back is deferred, never skipped)."""
    path = fmu_path("HydraulicCylinder", fmi_version)
    a, b = FMUComponent("a", path), FMUComponent("b", path)
    for c in (a, b):
        c.setup(0.0)
    try:
        names = [p.name for p in a.inputs]
        both = np.array([names.index("s"), names.index("s_dot")])
        valve = np.array([names.index("u")])
        out = np.array([[p.name for p in a.outputs].index("F")])
        u = np.array([p.start for p in a.inputs])
        u[both] = 0.4, 0.01
        u[valve] = 0.3
        for c in (a, b):
            c.set_inputs(u)
        f_0 = a.evaluate_outputs(both, np.array([0.45, -0.2]), out)[0]
        f_1 = a.evaluate_outputs(valve, np.array([-0.9]), out)[0]
        assert f_0 != f_1  # the trials were seen by the FMU
        if a.can_get_output_rates:
            assert np.array_equal(a.output_rates(out), b.output_rates(out))
            a.evaluate_outputs(both, np.array([0.45, -0.2]), out)
        assert a.do_step(0.0, 1e-3) and b.do_step(0.0, 1e-3)
        assert np.array_equal(a.get_outputs(), b.get_outputs())
        a.evaluate_outputs(both, np.array([0.45, -0.2]), out)
        state_a, state_b = a.get_state(), b.get_state()
        assert a.do_step(1e-3, 1e-3) and b.do_step(1e-3, 1e-3)
        a.evaluate_outputs(valve, np.array([-0.9]), out)
        a.set_state(state_a)
        b.set_state(state_b)
        assert a.do_step(1e-3, 1e-3) and b.do_step(1e-3, 1e-3)
        assert np.array_equal(a.get_outputs(), b.get_outputs())
    finally:
        a.terminate()
        b.terminate()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_tolerance_reaches_the_fmus_own_integrator(fmi_version: str) -> None:
    """``tolerance`` is the experiment tolerance of the FMU's adaptive Rosenbrock: opening
    the valve for 50 ms in one step, the chamber pressures approach a 1e-10 solution as the
    tolerance tightens (1e-3, 1e-8), and run.json's metadata names it."""

    def pressures(tol: float | None) -> np.ndarray:
        c = FMUComponent("a", fmu_path("HydraulicCylinder", fmi_version), tolerance=tol)
        c.setup(0.0)
        try:
            names = [p.name for p in c.inputs]
            u = np.array([p.start for p in c.inputs])
            u[[names.index("u"), names.index("s"), names.index("s_dot")]] = 0.8, 0.4, 0.05
            c.set_inputs(u)
            assert c.do_step(0.0, 0.05)
            outs = [p.name for p in c.outputs]
            assert c.metadata().get("tolerance") == tol
            return c.get_outputs()[[outs.index("p_A"), outs.index("p_B")]]
        finally:
            c.terminate()

    ref = pressures(1e-10)
    err_loose, err_tight = (np.abs(pressures(tol) - ref).max() / np.abs(ref).max()
                            for tol in (1e-3, 1e-8))
    assert err_tight < 1e-6 < err_loose < 1e-2  # measured 6e-8 and 1.2e-4
    with pytest.raises(ModelError, match="tolerance = -1.0 must be a relative tolerance"):
        FMUComponent("a", fmu_path("HydraulicCylinder", fmi_version), tolerance=-1.0)


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_metadata_names_the_file_its_digest_and_the_standard(fmi_version: str) -> None:
    """What run.json records of an FMU component: its file, that file's SHA-256 (hashed
    here), its GUID / instantiation token and the FMI version and model it declares."""
    import hashlib

    from fmpy import read_model_description

    path = fmu_path("HydraulicCylinder", fmi_version)
    md = read_model_description(str(path))
    meta = FMUComponent("cyl", path).metadata()
    assert meta["fmu"] == str(path)
    assert meta["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert meta["fmi_version"] == md.fmiVersion and meta["fmi_version"][0] == fmi_version[0]
    assert meta["guid"] == (md.instantiationToken if fmi_version == "3.0" else md.guid)
    assert meta["model_name"] == md.modelName


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_plain_float_force_law_and_rate_are_the_array_calls(fmi_version: str) -> None:
    """The force law's and the force rate's calls on plain floats (``trial_output``,
    ``output_rate``: the FMU's ctypes buffers set and read directly) give bit for bit what
    ``evaluate_outputs`` and ``output_rates`` give, the generic ones of ``Component`` too,
    trials on another port set in between; the outputs are those of the inputs last set."""
    from cosim.master.component import Component

    c = FMUComponent("a", fmu_path("HydraulicCylinder", fmi_version))
    c.setup(0.0)
    try:
        names = [p.name for p in c.inputs]
        i_s, i_v, i_u = names.index("s"), names.index("s_dot"), names.index("u")
        i_f = [p.name for p in c.outputs].index("F")
        u = np.array([p.start for p in c.inputs])
        u[[i_s, i_v, i_u]] = 0.4, 0.01, 0.3
        c.set_inputs(u)
        assert c.do_step(0.0, 1e-3)
        before = c.get_outputs()
        fast, generic = c.trial_output((i_s, i_v), i_f), Component.trial_output(c, (i_s, i_v),
                                                                               i_f)
        for s, v in ((0.45, -0.2), (0.4, 0.0), (0.1, 0.3), (0.45, -0.2)):
            ref = c.evaluate_outputs(np.array([i_s, i_v]), np.array([s, v]), np.array([i_f]))
            c.evaluate_outputs(np.array([i_u]), np.array([-0.9]), np.array([i_f]))
            assert fast(s, v) == generic(s, v) == ref[0]
            assert type(fast(s, v)) is float
        if c.can_get_output_rates:
            rate = c.output_rate(i_f)
            assert rate() == Component.output_rate(c, i_f)() == c.output_rates(
                np.array([i_f]))[0]
        assert np.array_equal(c.get_outputs(), before)
    finally:
        c.terminate()
