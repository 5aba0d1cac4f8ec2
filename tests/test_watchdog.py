"""The watchdog (cosim.master.watchdog), the run status vocabulary and exit codes, and the
recorder's envelopes of the bonded hydraulic signals."""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import ModelError, UnstableRun
from cosim.master import MasterOptions, simulate
from cosim.master.algorithm import BondEnergy
from cosim.master.watchdog import UnstableWarning, Watchdog, WatchdogOptions
from cosim.paths import model_file
from cosim.run_system import run_file
from cosim.status import EXIT_CODES, failure_status, worst
from cosim.studies.sweep import Sweep, run_sweep
from cosim.system import PowerBond, load_system, system_from_dict

LIFT = model_file("lift_boom.toml")


def lift_variant(tmp_path: Path, algorithm: str = "gauss-seidel", mode: str = "auto",
                 step: float = 2e-3, stop: float = 10.0, extra: str = "",
                 name: str = "lift") -> Path:
    """A copy of models/lift_boom.toml with another algorithm, bond stiffness mode, step,
    stop time and extra TOML."""
    text = LIFT.read_text()
    bond = 'bonds = [{ mechanics = "boom", actuator = "lift", hydraulics = "cyl" }]'
    assert bond in text
    text = text.replace(bond, bond.replace(' }]', f', mode = "{mode}" }}]'))
    text = text.replace('algorithm = "gauss-seidel"', f'algorithm = "{algorithm}"')
    text = text.replace("step = 2e-3 ", f"step = {step!r} ").replace(
        "stop_time = 10.0", f"stop_time = {stop!r}")
    path = tmp_path / f"{name}_{algorithm}_{mode}_{step:g}.toml"
    path.write_text(text + extra)
    return path


def run_json(folder: Path) -> dict:
    return json.loads((folder / "run.json").read_text())


# ---------------------------------------------------------------- whole runs, CLI


def test_chattering_jacobi_run_is_unstable_with_exit_3(tmp_path: Path, capsys) -> None:
    """Plain Jacobi (no interface stiffness) at 10 ms on the lift boom creates energy at
    the bond and rings up: `cosim simulate` stops it, exits 3 and says where and when;
    what ran is written."""
    path = lift_variant(tmp_path, "jacobi", "none", 1e-2)
    out = tmp_path / "jac"
    assert main(["simulate", str(path), "--out", str(out)]) == EXIT_CODES["unstable"] == 3
    err = capsys.readouterr().err
    assert "unstable" in err and "watchdog" in err and "Traceback" not in err
    info = run_json(out)
    assert info["status"] == "unstable"
    trip = info["watchdog"]["trips"][0]
    assert trip["where"] in ("boom.lift", "cyl.F", "cyl.p_A", "cyl.p_B", "boom.s_dot_lift")
    assert trip["where"] in info["failure"] and trip["check"] in info["failure"]
    assert abs(trip["value"]) > abs(trip["limit"])
    # the run stopped at the trip (within one check window), well before its stop time
    window = info["watchdog"]["window_steps"] * 1e-2
    assert info["t_end_s"] < 10.0 and abs(info["t_end_s"] - trip["t_s"]) <= window
    with (out / "signals.csv").open() as f:
        rows = list(csv.reader(f))
    assert float(rows[-1][0]) == pytest.approx(info["t_end_s"])  # the last step is kept
    # the coupling really went wrong: Jacobi created energy at the bond
    energy = info["coupling_energy"][0]
    assert energy["residual_J"] > 0.1 * abs(energy["hydraulics_work_J"])


def test_good_run_completes_with_exit_0_and_every_check_below_its_limit(tmp_path: Path,
                                                                         ) -> None:  # fmt: skip
    out = tmp_path / "gs"
    assert main(["simulate", str(LIFT), "--out", str(out)]) == 0
    info = run_json(out)
    assert info["status"] == "completed" and info["failure"] is None
    wd = info["watchdog"]
    assert wd["enabled"] and wd["trips"] == [] and info["t_end_s"] == pytest.approx(10.0)
    checks = wd["checks"]
    e = checks["energy"]["boom.lift"]
    assert e["gross_work_J"] > 1e4  # the boom lifted and lowered: real work crossed the bond
    assert e["abs"]["value_J"] < e["abs"]["limit_J"]
    assert e["signed"]["value_J"] < e["signed"]["limit_J"]
    for name in ("cyl.p_A", "cyl.p_B"):
        p = checks["pressure"][name]
        assert p["lower_Pa"] < p["min_Pa"] <= p["max_Pa"] < p["upper_Pa"] and not p["steps_out"]
    for name in ("cyl.F", "boom.s_dot_lift"):
        assert checks["oscillation"][name]["worst"] < checks["oscillation"][name]["limit"]


def test_a_chamber_pressure_out_of_its_range_trips_the_pressure_check(tmp_path: Path) -> None:
    """The lift boom holding still (its B chamber at p_B0 = 2 MPa, A at 5 MPa) with the
    watchdog's lower bound p_min raised to 3 MPa: p_B is below it at every step, so the
    pressure check (and no other) trips on cyl.p_B at its 6th time out (pressure_steps = 5
    of the last 50 allowed): t = 0.01 s, the start counted; with the value and the bound;
    the run is unstable, exit 3."""
    path = lift_variant(tmp_path, stop=1.0, extra="\n[watchdog]\np_min = 3e6\n")
    text = path.read_text()
    path.write_text(text.replace("values = [0.0, 0.3,", "values = [0.0, 0.0,"))
    out = tmp_path / "p"
    code = main(["simulate", str(path), "--out", str(out)])
    info = run_json(out)
    trips = info["watchdog"]["trips"]
    assert [(t["check"], t["where"]) for t in trips] == [("pressure", "cyl.p_B")], trips
    assert trips[0]["t_s"] == pytest.approx(5 * 2e-3)
    assert trips[0]["limit"] == 3e6 and trips[0]["value"] == pytest.approx(2e6, rel=1e-3)
    assert info["status"] == "unstable" and code == 3


def test_warn_goes_on_but_the_run_is_still_unstable(tmp_path: Path, capsys) -> None:
    path = lift_variant(tmp_path, "jacobi", "none", 1e-2, stop=1.5)
    out = tmp_path / "warn"
    assert main(["simulate", str(path), "--out", str(out), "--on-unstable", "warn"]) == 3
    info = run_json(out)
    assert info["status"] == "unstable" and info["failure"] is None
    assert info["t_end_s"] == pytest.approx(1.5)  # it went on to the stop time
    trips = info["watchdog"]["trips"]
    assert trips and all(t["action"] == "warn" for t in trips)
    assert len({(t["check"], t["where"]) for t in trips}) == len(trips)  # each once
    assert len(info["warnings"]) == len(trips)
    assert capsys.readouterr().err.count("cosim: warning: watchdog") == len(trips)
    # the same from a [watchdog] table in the system file
    path = lift_variant(tmp_path, "jacobi", "none", 1e-2, stop=1.5, name="table",
                        extra='\n[watchdog]\non_unstable = "warn"\n')
    res = run_file(path, out_dir=tmp_path / "table")
    assert res.status == "unstable" and res.failure is None and res.warnings
    assert run_json(tmp_path / "table")["watchdog"]["options"]["on_unstable"] == "warn"


def _system_and_options(path: Path):
    system, data = load_system(path)
    sim = data["simulation"]
    return system, MasterOptions(step=sim["step"], algorithm=sim["algorithm"])


def test_unstable_run_raises_unstable_run_naming_the_check(tmp_path: Path) -> None:
    path = lift_variant(tmp_path, "jacobi", "none", 1e-2)
    with pytest.raises(UnstableRun, match=r"watchdog: .* check tripped on .* at t = ") as err:
        simulate(*_system_and_options(path), stop=10.0, out_dir=tmp_path / "raise")
    assert err.value.status == "unstable" and err.value.trip["t_s"] < 10.0
    assert run_json(tmp_path / "raise")["status"] == "unstable"


def test_oscillation_check_alone_catches_the_chatter(tmp_path: Path) -> None:
    """With the energy and pressure checks out of the way, the oscillation check finds the
    chatter of plain Jacobi at 20 ms in a bonded signal, at a period of a few steps. (At
    10 ms the chambers' cavitation bounds the coupling's instability to a limit cycle of
    about 11 steps, a resolved oscillation that this check rightly passes and the energy and
    pressure checks stop.)"""
    path = lift_variant(tmp_path, "jacobi", "none", 2e-2)
    opts = WatchdogOptions(energy_rtol=1e9, energy_signed_rtol=1e9, p_min=-np.inf,
                           relief_margin=1e9)
    res = simulate(*_system_and_options(path), stop=10.0, watchdog=opts,
                   raise_on_failure=False)  # fmt: skip
    assert res.status == "unstable", res.failure
    trip = res.watchdog["trips"][0]
    assert trip["check"] == "oscillation" and trip["where"] in ("cyl.F", "boom.s_dot_lift")
    assert res.watchdog["checks"]["oscillation"][trip["where"]]["roughness"] > 0.8
    # the same checks see nothing on Gauss-Seidel at 2 ms
    good = simulate(*_system_and_options(LIFT), stop=10.0, watchdog=opts)
    assert good.status == "completed"
    assert max(v["worst"] for v in good.watchdog["checks"]["oscillation"].values()) < 0.1


def test_watchdog_only_watches(tmp_path: Path) -> None:
    """Signals and bond energies are bit-identical with the watchdog on and off (it reads
    the master's energy mid-run; the sums stay in step order)."""
    runs = []
    for dog in (True, False):
        system, _ = load_system(LIFT)
        runs.append(simulate(system, MasterOptions(step=5e-3), 4.0, watchdog=dog))
    on, off = runs
    assert on.watchdog["enabled"] and not off.watchdog["enabled"]
    assert on.energy == off.energy
    for name in on.recorder.names:
        np.testing.assert_array_equal(on.recorder[name], off.recorder[name])


# ---------------------------------------------------------------- envelopes


@pytest.mark.parametrize("interval", [0.01, 0.3])
def test_envelopes_hold_the_per_step_extremes(tmp_path: Path, interval: float) -> None:
    """Rows every 10 ms (5 macro steps) or 0.3 s (150 steps, more than the recorder's block)
    carry the min and max of the bonded hydraulic signals over their steps: the same as a
    run recorded at every step."""
    system, data = load_system(LIFT)
    opts = MasterOptions(step=2e-3)
    stop = 3.003  # not a multiple of the interval: the last step gets a row of its own
    coarse = simulate(system, opts, stop, interval=interval,
                      out_dir=tmp_path / "coarse").recorder  # fmt: skip
    system, _ = load_system(LIFT)
    fine = simulate(system, opts, stop, interval=None).recorder
    assert coarse.envelope_names == ["cyl.F", "cyl.p_A", "cyl.p_B"]
    assert fine.envelope_names == []
    assert coarse.time[-1] == pytest.approx(fine.time[-1]) == pytest.approx(3.002)
    tf, tc = fine.time, coarse.time
    # each row stands for the steps after the previous row, up to and including its own
    owner = np.searchsorted(tc, tf - 1e-12)
    assert np.all(np.diff(owner) >= 0) and owner[-1] == tc.size - 1
    for name in coarse.envelope_names:
        v = fine[name]
        lo = np.minimum.reduceat(v, np.flatnonzero(np.diff(owner, prepend=-1)))
        hi = np.maximum.reduceat(v, np.flatnonzero(np.diff(owner, prepend=-1)))
        np.testing.assert_array_equal(coarse[f"{name}:min"], lo)
        np.testing.assert_array_equal(coarse[f"{name}:max"], hi)
        assert np.all(coarse[f"{name}:min"] <= coarse[name])
        assert np.all(coarse[name] <= coarse[f"{name}:max"])
        # the envelope shows what the rows alone miss
        assert coarse[f"{name}:max"].max() == v.max() and coarse[f"{name}:min"].min() == v.min()
        assert np.any(coarse[f"{name}:max"] - coarse[f"{name}:min"] > 0)
    with (tmp_path / "coarse" / "signals.csv").open() as f:
        header = next(csv.reader(f))
    assert "cyl.p_A:min [Pa]" in header and "cyl.p_A:max [Pa]" in header
    table = np.loadtxt(tmp_path / "coarse" / "signals.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, header.index("cyl.F:max [N]")], coarse["cyl.F:max"],
                               rtol=1e-11)  # fmt: skip


def test_envelope_folds_long_intervals() -> None:
    """An interval of many more steps than the recorder's block still gets exact extremes."""
    system, _ = load_system(LIFT)
    coarse = simulate(system, MasterOptions(step=2e-3), 2.0, interval=0.5).recorder
    system, _ = load_system(LIFT)
    fine = simulate(system, MasterOptions(step=2e-3), 2.0, interval=None).recorder
    assert coarse.time.tolist() == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])
    for k in range(1, 5):  # 250 steps per row
        sel = (fine.time > coarse.time[k - 1] + 1e-9) & (fine.time <= coarse.time[k] + 1e-9)
        assert coarse["cyl.p_A:max"][k] == fine["cyl.p_A"][sel].max()
        assert coarse["cyl.p_A:min"][k] == fine["cyl.p_A"][sel].min()


# ---------------------------------------------------------------- checks on made-up signals


def _stub(p_relief: float | None = 2.0e7):
    """A stand-in for a Master with one bond: outputs hyd.F, hyd.p_A, hyd.p_B, mech.s_x,
    mech.s_dot_x; ``energy`` returns the bond's BondEnergy (set it from the test)."""
    energy = BondEnergy("mech.x")
    params = {} if p_relief is None else {"p_relief": p_relief}
    return SimpleNamespace(
        signal_names=["hyd.F", "hyd.p_A", "hyd.p_B", "mech.s_x", "mech.s_dot_x"],
        signal_units=["N", "Pa", "Pa", "m", "m/s"], signal_nominal=[None] * 5,
        bonds=[SimpleNamespace(bond=PowerBond("mech", "x", "hyd"), f_out=0, s_out=3, hyd=0)],
        units=[SimpleNamespace(comp=SimpleNamespace(name="hyd", parameters=params))],
        energy=lambda: [energy], bond_energy=energy)


def _feed(dog: Watchdog, y: np.ndarray, h: float = 2e-3) -> None:
    for k, row in enumerate(y):
        dog.record(k * h, row)
    dog.finish()


def _signals(n: int, h: float = 2e-3) -> np.ndarray:
    """A smooth lift: force 1e5 N with a 20 kN, 10 Hz swing, pressures 10 / 5 MPa."""
    t = np.arange(n) * h
    y = np.zeros((n, 5))
    y[:, 0] = 1e5 + 2e4 * np.sin(2 * np.pi * 10 * t)
    y[:, 1], y[:, 2] = 1e7, 5e6
    y[:, 4] = 0.05 * np.sin(2 * np.pi * 0.5 * t)
    y[:, 3] = 0.5 + np.cumsum(y[:, 4]) * h
    return y


def test_oscillation_at_the_macro_step_frequency_trips_smooth_motion_does_not() -> None:
    y = _signals(1000)
    dog = Watchdog(_stub())
    _feed(dog, y)  # 10 Hz at 2 ms: 50 steps a period, resolved
    assert not dog.trips
    assert dog.summary()["checks"]["oscillation"]["hyd.F"]["worst"] < 0.05
    # from step 500 on, a growing alternation: the coupling chatters at h
    k = np.arange(1000)
    y[:, 0] += np.where(k >= 500, (-1.0) ** k * 2e3 * 1.05 ** np.maximum(k - 500, 0), 0.0)
    dog = Watchdog(_stub())
    with pytest.raises(UnstableRun, match=r"oscillation check tripped on hyd.F") as err:
        _feed(dog, y)
    trip = err.value.trip
    # soon after the onset (t = 1 s): 2 windows of 32 steps after the swing is 15 % of F
    assert trip["value"] > trip["limit"] and 1.0 < trip["t_s"] < 1.0 + 0.3
    # a small alternation (1 % of the force) is ringing, not chatter
    y = _signals(1000)
    y[:, 0] += (-1.0) ** k * 1e3
    dog = Watchdog(_stub())
    _feed(dog, y)
    osc = dog.summary()["checks"]["oscillation"]["hyd.F"]
    assert not dog.trips and 0.01 < osc["worst"] < osc["limit"] and osc["roughness"] > 0.8


def test_pressure_spikes_pass_pressures_that_keep_leaving_their_range_trip() -> None:
    y = _signals(600)
    y[100:103, 1] = 2.5e7  # a 3-step cushion spike above relief (2e7 * 1.1 = 2.2e7)
    dog = Watchdog(_stub())
    _feed(dog, y)
    p = dog.summary()["checks"]["pressure"]["hyd.p_A"]
    assert not dog.trips and p["steps_out"] == 3 and p["max_Pa"] == 2.5e7
    assert p["upper_Pa"] == pytest.approx(2.2e7)
    # below absolute zero every 6th step (chatter): the 6th time within 50 steps trips
    y = _signals(600)
    bad = np.arange(300, 600, 6)
    y[bad, 2] = -1.5e5
    dog = Watchdog(_stub())
    with pytest.raises(UnstableRun, match=r"pressure check tripped on hyd.p_B") as err:
        _feed(dog, y)
    assert err.value.trip["t_s"] == pytest.approx(bad[5] * 2e-3)
    assert err.value.trip["value"] == -1.5e5 and err.value.trip["limit"] == -1e5
    # without p_relief only the lower bound holds
    y = _signals(600)
    y[:, 1] = 1e9
    dog = Watchdog(_stub(p_relief=None))
    _feed(dog, y)
    assert not dog.trips


def test_energy_error_against_the_gross_work_of_the_bond() -> None:
    y = _signals(2000)
    stub = _stub()
    dog = Watchdog(stub)
    work = np.abs(0.5 * (y[1:, 0] + y[:-1, 0]) * np.diff(y[:, 3]))
    gross_so_far = np.concatenate([[0.0], np.cumsum(work)])
    gross = gross_so_far[-1]
    e = stub.bond_energy
    for k, row in enumerate(y):
        e.residual_abs = 0.3 * gross_so_far[k]  # below 0.5 gross + 100 J
        e.mechanics_work = 0.005 * gross_so_far[k]  # signed: below 0.01 gross + 100 J
        dog.record(k * 2e-3, row)
    dog.finish()
    s = dog.summary()["checks"]["energy"]["mech.x"]
    assert not dog.trips and s["gross_work_J"] == pytest.approx(gross, rel=1e-12)
    assert s["abs"]["worst_ratio"] < 1 and s["signed"]["worst_ratio"] < 1
    # energy created at the bond: the signed residual trips, naming the bond
    stub = _stub()
    dog = Watchdog(stub, WatchdogOptions(on_unstable="warn"))
    e = stub.bond_energy
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for k, row in enumerate(y):  # 5 % of the gross work created: above 1 % + 100 J
            e.mechanics_work = e.residual_abs = 0.05 * gross_so_far[k]
            dog.record(k * 2e-3, row)
    assert [t["check"] for t in dog.trips] == ["energy-signed"]
    assert dog.trips[0]["where"] == "mech.x" and dog.trips[0]["value"] > dog.trips[0]["limit"]
    assert [w.category for w in caught] == [UnstableWarning]
    # nothing is judged before energy_min_time
    stub = _stub()
    dog = Watchdog(stub, WatchdogOptions(energy_min_time=10.0))
    stub.bond_energy.mechanics_work = 1e9
    _feed(dog, y)
    assert not dog.trips


def test_options_are_checked() -> None:
    with pytest.raises(ModelError, match="on_unstable"):
        WatchdogOptions.from_table({"on_unstable": "ignore"})
    with pytest.raises(ModelError, match="unknown keys"):
        WatchdogOptions.from_table({"energy_tol": 1.0})
    with pytest.raises(ModelError, match="pressure_steps"):
        WatchdogOptions(pressure_steps=50).check()


# ---------------------------------------------------------------- statuses


def test_failure_messages_map_to_unstable_or_failed() -> None:
    assert failure_status("boom: Exudyn step at t = 1 s, h = 0.01 s failed: Newton") == "unstable"
    assert failure_status("cyl.p_A is not finite at t = 2 s", ["boom", "cyl"]) == "unstable"
    assert failure_status("valve.u is not finite at t = 2 s", ["boom", "cyl"]) == "failed"
    assert failure_status("cyl: FMU x.fmu returned error from doStep at t = 1 s") == "failed"
    assert worst(["completed", "incomplete", "completed-with-violations"]) == "incomplete"
    assert worst(["unstable", "failed", "completed"]) == "failed"
    assert worst([]) == "completed"


def lift_case(case: dict, out_dir: Path) -> dict:
    """A sweep case: the lift boom with the case's algorithm, bond mode and step."""
    _, data = load_system(LIFT)
    data["bonds"][0]["mode"] = case["mode"]
    system = system_from_dict(data, LIFT.parent)
    res = simulate(system, MasterOptions(step=case["step"], algorithm=case["algorithm"]),
                   2.0, out_dir=out_dir)  # raises UnstableRun when the watchdog trips
    return {"s_end_m": float(res.recorder["boom.s_lift"][-1]), "status": res.status}


def test_sweep_rows_carry_the_run_status(tmp_path: Path) -> None:
    sweep = Sweep({"algorithm": ["gauss-seidel", "jacobi"], "mode": ["auto", "none"],
                   "step": [2e-3, 1e-2]}, mode="zip")
    res = run_sweep(lift_case, sweep, tmp_path, executor="serial")
    good, bad = res.rows
    assert good["status"] == "completed" and good["error"] == "" and good["s_end_m"] > 0
    assert bad["status"] == "unstable" and "UnstableRun" in bad["error"]
    assert res.failed == [bad] and res.status == "unstable"
    with res.path.open() as f:
        assert [r["status"] for r in csv.DictReader(f)] == ["completed", "unstable"]
    assert run_json(tmp_path / "case0001")["status"] == "unstable"


def _short_mission(tmp_path: Path, phases: int = 2) -> Path:
    """mission.toml with only its first ``phases`` phases (capture, fell)."""
    head, *blocks = model_file("mission.toml").read_text().split("\n[[phase]]")
    tail = blocks[-1][blocks[-1].index("\n[control.actuators"):]  # tables after the phases
    text = head + "".join(f"\n[[phase]]{b}" for b in blocks[:phases]) + "\n" + tail
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_mission_statuses_and_exit_codes(tmp_path: Path) -> None:
    """At kinematic fidelity: a short mission is completed (0); with a capture tolerance it
    cannot meet (the encoders' settle_tol: the head servo off, whose laser hold would end
    the capture first) it is completed-with-violations (1); cut by the stop time incomplete (5);
    the sweep row of the cut one says so too."""
    scenario = str(_short_mission(tmp_path))
    base = ["run", "--scenario", scenario, "--fidelity", "kinematic", "--set",
            "simulation.stop_time=15.0"]
    assert main([*base, "--out", str(tmp_path / "ok")]) == 0
    assert run_json(tmp_path / "ok")["status"] == "completed"
    assert "Status: **completed**" in (tmp_path / "ok" / "report.md").read_text()
    assert main([*base, "--out", str(tmp_path / "tol"), "--set", "control.settle_tol=0.001",
                 "--set", "control.servo_handover=0"]) == 1
    info = run_json(tmp_path / "tol")
    assert info["status"] == "completed-with-violations"
    assert any("settle_tol" in v for v in info["violations"])
    report = (tmp_path / "tol" / "report.md").read_text()
    assert "completed-with-violations" in report and "**violation**" in report
    assert main([*base, "--out", str(tmp_path / "cut"), "--set",
                 "simulation.stop_time=6.0"]) == 5
    assert run_json(tmp_path / "cut")["status"] == "incomplete"
    from cosim.studies.mission import mission_case

    res = run_sweep(mission_case, Sweep({"simulation.stop_time": [6.0]},
                                        fixed={"scenario": scenario, "fidelity": "kinematic"}),
                    tmp_path / "sweep", executor="serial")  # fmt: skip
    assert [r["status"] for r in res.rows] == ["incomplete"] and res.status == "incomplete"


def test_unstable_mission_through_cosim_run(tmp_path: Path, capsys) -> None:
    """The full-fidelity mission with plain Jacobi at 10 ms rings up at once: `cosim run`
    without its step ladder stops it, exits 3, and run.json, report.md and signals.csv say
    what happened."""
    out = tmp_path / "jacobi"
    code = main(["run", "--step", "0.01", "--set", 'simulation.algorithm="jacobi"',
                 "--set", "simulation.stop_time=4.0", "--set", "simulation.refine=[]",
                 "--out", str(out)])
    assert code == 3
    err = capsys.readouterr().err
    assert err.startswith("cosim: unstable: mission unstable: watchdog:") and "Traceback" not in err
    info = run_json(out)
    trip = info["watchdog"]["trips"][0]
    bonded = info["watchdog"]["bonds"]
    names = set(bonded) | {n for b in bonded.values() for n in (b["force"], b["rate"],
                                                                *b["pressures"])}
    assert info["status"] == "unstable" and trip["where"] in names
    assert trip["t_s"] <= info["t_end_s"] < 4.0
    report = (out / "report.md").read_text()
    assert "Status: **unstable**" in report and "**tripped**" in report
    table = np.loadtxt(out / "signals.csv", delimiter=",", skiprows=1)
    assert table[-1, 0] == pytest.approx(info["t_end_s"])


def test_unstable_on_every_rung_through_cosim_run(tmp_path: Path, capsys) -> None:
    """The same mission on a one-rung ladder (5 ms, where plain Jacobi rings up too): a line
    on stderr for the rung, exit 3 naming the finest step, both rungs' results kept."""
    out = tmp_path / "jacobi"
    code = main(["run", "--step", "0.01", "--set", 'simulation.algorithm="jacobi"',
                 "--set", "simulation.stop_time=4.0", "--set", "simulation.refine=[0.005]",
                 "--out", str(out), "--no-plots"])
    assert code == 3
    err = capsys.readouterr().err
    assert "cosim: unstable at 10 / 5 ms (watchdog:" in err
    assert "running again at 5 / 2.5 ms" in err and "Traceback" not in err
    assert "mission unstable at 5 / 2.5 ms, the finest step tried: watchdog:" in err
    info = run_json(out)
    assert info["status"] == "unstable" and info["options"]["step"] == 0.005
    assert info["refinement"]["finest_unstable"]
    assert [r["status"] for r in info["refinement"]["rungs"]] == ["unstable", "unstable"]
    assert run_json(out / "rungs" / "step-10ms")["options"]["step"] == 0.01
    assert "## Steps (refined" in (out / "report.md").read_text()
