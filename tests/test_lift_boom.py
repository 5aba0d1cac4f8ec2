"""One-cylinder lift boom: Exudyn mechanics + HydraulicCylinder FMU (ideal spool, no
friction) co-simulated, against the same machine built monolithically in Exudyn with
HydraulicActuatorSimple. Pressure errors are relative to the largest reference pressure."""

from __future__ import annotations

import lift_boom_reference as lbr
import numpy as np
import pytest

from cosim.master import Master, MasterOptions, simulate
from cosim.mechanics.lift_boom import CylinderParameters, LiftBoomParameters
from cosim.paths import model_file
from cosim.system import load_system, system_from_dict

# its module fixtures (reference runs) take tens of seconds on a loaded machine
pytestmark = pytest.mark.timeout(300)

T_END = 10.0


@pytest.fixture(scope="module")
def setup():
    system, data = load_system("lift_boom.toml")
    valve = data["components"]["valve"]["parameters"]
    cp = data["components"]["cyl"]["parameters"]
    boom = LiftBoomParameters()
    cyl = CylinderParameters(D_piston=cp["D_piston"], D_rod=cp["D_rod"], stroke=cp["stroke"],
                             V_dead_A=cp["V_dead_A"], V_dead_B=cp["V_dead_B"], beta=cp["beta"],
                             p_S=cp["p_S"], p_T=cp["p_T"], Q_nom=cp["Q_nom"],
                             dp_nom=cp["dp_nom"], p_B0=cp["p_B0"])  # fmt: skip
    # the system file's initial pressure holds the boom still
    assert cp["p_A0"] == pytest.approx(cyl.p_A0(boom.holding_force()), abs=1e-2)
    ref = lbr.exudyn(boom, cyl, valve["times"], valve["values"], T_END, step=1e-4)
    return ref


def errors(ref, step: float, algorithm: str = "gauss-seidel", t_end: float = T_END,
           stiffness: str = "auto", watchdog: bool = True):
    _, data = load_system("lift_boom.toml")
    data["bonds"][0]["mode"] = stiffness
    system = system_from_dict(data, model_file("lift_boom.toml").parent)
    res = simulate(system, MasterOptions(step=step, algorithm=algorithm), t_end,
                   raise_on_failure=False, watchdog=watchdog)  # fmt: skip
    rec = res.recorder
    t = rec.time
    out = {"failed": res.failure is not None, "energy": res.energy[0]}
    out["s"] = np.max(np.abs(rec["boom.s_lift"] - np.interp(t, ref["time"], ref["s"])))
    for p in ("p_A", "p_B"):
        scale = np.max(np.abs(ref[p]))
        out[p] = np.max(np.abs(rec[f"cyl.{p}"] - np.interp(t, ref["time"], ref[p]))) / scale
    return out


def test_reference_moves_and_is_converged(setup) -> None:
    ref = setup
    assert np.ptp(ref["s"]) > 0.1 and np.ptp(ref["p_A"]) > 5e6  # the sequence lifts and lowers
    boom, cyl = LiftBoomParameters(), CylinderParameters()
    coarse = lbr.exudyn(boom, cyl, [0.0, 0.5, 2.5], [0.0, 0.3, 0.0], 3.0, step=2e-4)
    fine = {k: v[: coarse["time"].size * 2 - 1 : 2] for k, v in ref.items()}
    assert np.max(np.abs(coarse["s"] - fine["s"])) < 1e-4  # 0.1 mm: a reference for 1 mm


def test_cosim_2ms_within_tenths_of_a_mm_and_percent(setup) -> None:
    """Consistent coupling at 2 ms: achieved 0.059 mm, p_A 0.24 % (p_B alike) of the peak,
    net coupling energy 1.6 J and step-by-step |residual| 5.2 J of 152 J through the bond
    (1.1 % and 3.4 %); bounded at 2.5x and 2x: 0.15 mm, 0.6 %, 2 %, 7 %."""
    e = errors(setup, 2e-3)
    assert not e["failed"]
    assert e["s"] < 1.5e-4, e
    assert e["p_A"] < 0.006 and e["p_B"] < 0.006, e
    en = e["energy"]
    assert abs(en["residual_J"]) < 0.02 * abs(en["hydraulics_work_J"]), en
    assert en["residual_abs_J"] < 0.07 * abs(en["hydraulics_work_J"]), en


def test_cosim_10ms_stable_within_a_mm(setup) -> None:
    """At 10 ms: achieved 0.34 mm and p_A 4.2 % of the peak (the lossless boom rings for
    ever: phase drift); bounded at 1 mm (the coupling's target: 2 mm) and 8 % (target: 10 %)."""
    e = errors(setup, 1e-2)
    assert not e["failed"] and e["s"] < 1e-3 and e["p_A"] < 0.08, e


def test_jacobi_goes_unstable_where_gauss_seidel_is_accurate(setup, record_property) -> None:
    """Plain Jacobi (zero-order hold both ways, no interface stiffness) on the first lift
    (3 s): the smallest step of the sweep where it fails (position error above 5 mm) is
    recorded; Gauss-Seidel at that step stays within 1 mm. The watchdog is off: the runs go
    on to show the energy Jacobi creates (test_watchdog.py: it stops them as unstable)."""
    sweep = (1e-3, 2e-3, 3e-3, 5e-3)
    errs = [errors(setup, h, "jacobi", t_end=3.0, stiffness="none", watchdog=False)
            for h in sweep]  # fmt: skip
    bad = [h for h, e in zip(sweep, errs, strict=True) if e["failed"] or e["s"] > 5e-3]
    unstable = min(bad) if bad else None
    record_property("jacobi_unstable_step_s", unstable)
    print(f"plain Jacobi fails from a macro step of {unstable} s; position errors "
          + ", ".join(f"{h * 1e3:g} ms: {e['s'] * 1e3:.2f} mm" for h, e in zip(sweep, errs,
                                                                              strict=True)))
    assert unstable is not None and unstable > sweep[0]
    gs = errors(setup, unstable, t_end=3.0)
    assert not gs["failed"] and gs["s"] < 1e-3, gs
    # the coupling energy residual shows it: Jacobi creates energy at the bond
    jac = errs[sweep.index(unstable)]["energy"]
    assert jac["residual_J"] > 0.2 * abs(jac["mechanics_work_J"]), jac
    assert abs(gs["energy"]["residual_J"]) < 0.01 * abs(gs["energy"]["hydraulics_work_J"]), gs


def test_boom_rollback_repeats_a_step_exactly() -> None:
    from cosim.mechanics.lift_boom import ExudynLiftBoom

    boom = ExudynLiftBoom("boom")
    boom.setup(0.0)
    boom.set_inputs(np.array([1.1 * boom.geometry.holding_force(), 3e7, 1e4]))
    for k in range(5):
        boom.do_step(k * 2e-3, 2e-3)
    state = boom.get_state()
    boom.do_step(0.01, 2e-3)
    first = boom.get_outputs()
    boom.set_state(state)
    boom.do_step(0.01, 2e-3)
    assert first[1] > 1e-4 and np.array_equal(boom.get_outputs(), first)


def test_finite_difference_stiffness_matches_the_fmus_k_h(setup) -> None:
    """The master's linearisation (perturbed FMU step + rollback) for FMUs without k_h
    agrees with the FMU's own locked-cylinder stiffness, and keeps the run accurate."""
    _, data = load_system("lift_boom.toml")
    data["bonds"][0]["mode"] = "finite-difference"
    system = system_from_dict(data, model_file("lift_boom.toml").parent)
    master = Master(system, MasterOptions(step=2e-3))
    k_fd: list[float] = []
    k_h = master.signal_index("cyl.k_h")

    class Probe:
        def record(self, t: float, y: np.ndarray) -> None:
            k_fd.append((master.bonds[0].k, y[k_h]))

    master.run(0.0, 3.0, Probe())
    k = np.array(k_fd[10:])
    assert np.all(np.abs(k[:, 0] / k[:, 1] - 1.0) < 0.05), k[np.argmax(np.abs(k[:, 0] / k[:, 1]))]
    assert master.stats.do_steps["cyl"] == 2 * master.stats.steps


def test_interface_stiffness_keeps_large_steps_stable(setup) -> None:
    """At a 40 ms macro step plain Gauss-Seidel creates energy and drifts away; with the
    FMU's k_h fed to the mechanics the boom stays within 10 mm (the watchdog off: with k_h
    the pressure error is 34 % at this step, which it reports as unstable)."""
    with_k = errors(setup, 4e-2, watchdog=False)
    plain = errors(setup, 4e-2, stiffness="none", watchdog=False)
    assert not with_k["failed"] and with_k["s"] < 1e-2, with_k
    assert plain["failed"] or plain["s"] > 5e-2, plain
    assert abs(with_k["energy"]["residual_J"]) < 0.1 * abs(plain["energy"]["residual_J"])


def test_adaptive_step_with_fmu_rollback_holds_the_accuracy(setup) -> None:
    """Adaptive macro step (FMU and Exudyn state rollback; the bond forces' deviation from
    the interface model and the bond energy residual as error): 1 mm and 2% with a varying
    step. The force error is relative to the largest force (40 kN), so rtol 1e-3 allows
    40 N a step: the lossless boom rings forever and keeps every phase error."""
    system, _ = load_system("lift_boom.toml")
    opts = MasterOptions(step=1e-3, adaptive=True, rtol=1e-3, atol_units={"N": 10.0, "J": 1e-2},
                         step_max=0.04, step_min=1e-5)  # fmt: skip
    res = simulate(system, opts, T_END)
    rec, ref = res.recorder, setup
    assert res.stats.rejected > 0 and res.stats.forced == 0
    assert res.stats.h_max > 20 * res.stats.h_min
    assert np.max(np.abs(rec["boom.s_lift"] - np.interp(rec.time, ref["time"], ref["s"]))) < 1e-3
    for p in ("p_A", "p_B"):
        err = np.max(np.abs(rec[f"cyl.{p}"] - np.interp(rec.time, ref["time"], ref[p])))
        assert err < 0.02 * np.max(np.abs(ref[p])), p
