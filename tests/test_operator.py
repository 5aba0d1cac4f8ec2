"""The operator's input mapping (cosim.control.operator): inputs checked, scripts replayed,
the driven chassis, joint and tip mode through the kinematics, grip / fell / feed, a limit's
braking, the command line's errors (kinematic runs of a few seconds); the steps of a live
session and of a replay, and blind levers at full fidelity (a few seconds each)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.control.driven_chassis import DrivenChassis
from cosim.control.live_input import LiveInput
from cosim.control.operator import (
    INPUTS,
    OPERATOR_RATE,
    RAMP_S,
    InputScript,
    input_vector,
    write_script,
)
from cosim.errors import ModelError, UnstableRun
from cosim.mechanics.chassis import Pose
from cosim.mission import load_scenario
from cosim.mission.operated import LIVE_SOLVER_STEP, operator_steps
from cosim.mission.run import run_mission
from cosim.viewer.replay import replay_scene

ROOT = Path(__file__).parents[1]
LIVE = LIVE_SOLVER_STEP


def test_inputs_are_checked_by_name_and_range() -> None:
    u = input_vector({"slew": -0.5, "grip": 1})
    assert u[INPUTS.index("slew")] == -0.5 and u[INPUTS.index("grip")] == 1.0
    with pytest.raises(ModelError, match="'swing' is no operator input"):
        input_vector({"swing": 1})
    with pytest.raises(ModelError, match=r"main = 2 must be a number in \[-1, 1\]"):
        input_vector({"main": 2})
    with pytest.raises(ModelError, match=r"grip = -1 must be a number in \[0, 1\]"):
        input_vector({"grip": -1})


def test_live_input_takes_each_change_in_turn_and_its_log_replays(tmp_path: Path) -> None:
    live = LiveInput()
    live.push({"grip": 1})
    live.push({})  # a short press: both reach the run, one period each
    assert live.at(0.0)[INPUTS.index("grip")] == 1.0
    assert live.at(0.0)[INPUTS.index("grip")] == 1.0  # the same period again: the same
    assert not live.at(0.01).any()
    assert not live.at(0.02).any() and len(live.log) == 2
    steps = {"step_s": 0.01, "solver_step_s": 0.0025}
    write_script(tmp_path / "operator.json", live.log, steps)
    script = InputScript.load(tmp_path / "operator.json")
    for t in (-0.01, 0.0, 0.005, 0.01, 1.0):
        assert np.array_equal(script.at(t), live.at(t) if t >= 0 else np.zeros(len(INPUTS)))
    assert script.steps == steps  # the steps its run ran at, for the replay to start there
    (tmp_path / "steps.json").write_text('{"steps": {"step_s": -1}, "inputs": []}')
    with pytest.raises(ModelError, match="steps = .* needs step_s and solver_step_s in s"):
        InputScript.load(tmp_path / "steps.json")
    (tmp_path / "bad.json").write_text('[{"t": 1}, {"t": 0.5}]')
    with pytest.raises(ModelError, match="the times must ascend"):
        InputScript.load(tmp_path / "bad.json")


def test_driven_chassis_follows_its_speed_command_within_its_acceleration() -> None:
    ch = DrivenChassis(Pose(1.0, 2.0, math.pi / 2), speed=1.0, acc=0.5)
    dt, t = 0.01, 0.0
    for _ in range(400):  # 4 s at full speed ahead, then stop
        ch.command(t, 1.0 if t < 4.0 - 1e-9 else 0.0, dt)
        t += dt
    for _ in range(400):
        ch.command(t, 0.0, dt)
        t += dt
    ts = np.arange(0.0, 8.0, 0.005)
    v = np.array([ch.state(x)[1][1] for x in ts])
    a = np.diff(v) / 0.005
    assert np.abs(a).max() <= 0.5 + 1e-6 and v.max() == pytest.approx(1.0, abs=1e-6)
    pose = ch.pose(8.0)
    assert pose.x == pytest.approx(1.0) and pose.heading == pytest.approx(math.pi / 2)
    # distance: 1 + 2 s at 1 m/s + 1 (the speed-up and the braking, 2 s each)
    assert pose.y - 2.0 == pytest.approx(4.0, abs=0.02)
    assert ch.distance(8.0) == pytest.approx(pose.y - 2.0, abs=1e-9)
    assert not ch.moving(8.0) and ch.moving(3.0)


def _run(tmp_path: Path, rows: list[dict], stop: float, name: str = "r"):
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(rows))
    return run_mission(ROOT / "models" / "mission.toml", tmp_path / name, fidelity="kinematic",
                       plots=False, overrides={"simulation.stop_time": stop},
                       operator=InputScript.load(path))


def _at(run, t: float) -> np.ndarray:
    rec = run.result.recorder
    k = int(np.searchsorted(rec.time, t))
    return np.array([rec[f"boom.q{i}"][k] for i in range(1, 6)])


def test_joint_and_tip_mode_and_the_head_functions(tmp_path: Path) -> None:
    rows = [{"t": 0.2, "input": {"assist": 1}}, {"t": 0.3, "input": {}},
            {"t": 9.0, "input": {"fell": 1}}, {"t": 9.1, "input": {}},
            {"t": 9.5, "input": {"feed": 1}}, {"t": 16.0, "input": {}},
            {"t": 16.5, "input": {"jib": 1}}, {"t": 17.5, "input": {}},
            {"t": 18.5, "input": {"tip_mode": 1, "vy": -1, "vz": 1}}, {"t": 19.5, "input": {}},
            {"t": 21.0, "input": {"end": 1}}]
    run = _run(tmp_path, rows, 25.0)
    kin = run.kin
    # joint mode: the jib alone, at half its rate limit for 1 s
    dq = _at(run, 18.2) - _at(run, 16.5)  # the lever's 1 s, ramps included
    assert dq[3] == pytest.approx(0.5 * kin.joint_rate_limits[3], rel=0.05)
    assert np.abs(dq[[0, 1, 2, 4]]).max() < 1e-4  # (the assist's last settling)
    # ... ramped: half the rate a quarter of a second in, the full rate from half a second
    rec = run.result.recorder
    rate = np.gradient(rec["ctrl.q_des4"], rec.time)
    full = 0.5 * kin.joint_rate_limits[3]
    assert rate[np.searchsorted(rec.time, 16.76)] == pytest.approx(0.5 * full, rel=0.1)
    assert rate[np.searchsorted(rec.time, 17.2)] == pytest.approx(full, rel=0.02)
    # tip mode: along (0, -1, 1) / sqrt(2) at vel within 5 deg, |v| = control.vel
    p0, p1 = (kin.forward(_at(run, t))[:3, 3] for t in (18.5, 20.2))
    d = p1 - p0
    want = np.array([0.0, -1.0, 1.0]) / math.sqrt(2)
    assert math.degrees(math.acos(d @ want / np.linalg.norm(d))) < 5.0
    assert np.linalg.norm(d) == pytest.approx(0.6, rel=0.1)  # 1 s at control.vel = 0.6
    msgs = [e.message for e in run.supervisor.events]
    assert any(m.startswith("captured aspen1") for m in msgs), msgs
    # felled: the stem's mass in the head; fed 6.5 s at 4 m/s: its logs, then processed
    sup = run.supervisor
    assert "aspen1" in sup.felled and sup.logs
    tree = sup.stand.by_name("aspen1")
    assert sum(g["volume_m3"] for g in sup.logs) < math.pi * tree.dbh**2 / 4 * tree.height
    assert all(g["top_diameter_m"] >= 0.07 for g in sup.logs)
    assert any(m.startswith("processed") for m in msgs) and sup.load_mass == 0.0
    assert run.result.status == "completed", run.result.info["violations"]
    report = (run.folder / "report.md").read_text()
    assert "## Operator" in report and f"| logs cut | {len(sup.logs)}," in report
    assert replay_scene(run.folder)["meta"]["operator"]  # its replay's panel says so


def test_the_boom_stops_at_its_limits(tmp_path: Path) -> None:
    run = _run(tmp_path, [{"t": 0.0, "input": {"ext": -1}}], 3.0)
    q = _at(run, 2.9)
    lo = run.kin.joint_limits[4, 0]
    assert q[4] >= lo - 1e-9 and q[4] == pytest.approx(lo, abs=0.02)
    assert run.result.status == "incomplete"  # the operator did not end it


def test_cli_rejects_a_bad_script_and_both_operator_flags(tmp_path: Path) -> None:
    bad = tmp_path / "s.json"
    bad.write_text('[{"t": 0, "input": {"lift": 1}}]')
    base = [sys.executable, "-m", "cosim", "run", "--fidelity", "kinematic", "-q",
            "--out", str(tmp_path / "o")]
    env = {"PYTHONPATH": str(ROOT / "src")}
    r = subprocess.run([*base, "--operator-script", str(bad)], capture_output=True, text=True,
                       env=env)
    assert r.returncode == 2 and "'lift' is no operator input" in r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run([*base, "--operator", "--operator-script", str(bad)],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "give one" in r.stderr


#: levers reversed blindly at full speed, alternate ones each way: the head down onto the
#: ground, the extension into its end stop, then every lever reversed
BLIND = [{"t": 0.2, "input": {"slew": 1, "main": -1, "jib": 1, "ext": -1}},
         {"t": 3.2, "input": {"slew": -1, "main": 1, "jib": -1, "ext": 1}},
         {"t": 4.5, "input": {"end": 1}}]


class Session(InputScript):
    """The same inputs from a source that cannot be replayed (a live page's)."""

    replayable = False


def test_a_limit_stops_the_boom_as_a_released_lever_does(tmp_path: Path) -> None:
    """The blind levers at kinematic fidelity: the claws stop above the ground, the
    extension at its end stop, and the desired rates change by at most one ramp step a
    control period (a full lever to rest over RAMP_S), also where a limit stops them."""
    run = _run(tmp_path, BLIND, 5.0)
    rec, kin = run.result.recorder, run.kin
    q = np.column_stack([rec[f"ctrl.q_des{i}"] for i in range(1, 6)])
    n = int(np.searchsorted(rec.time, 4.5 - 1e-9))  # the rows every 20 ms, until "end"
    rate = np.diff(q[:n], axis=0) / np.diff(rec.time[:n])[:, None]
    periods = round(float(np.diff(rec.time[:n]).max()) / 0.01)  # 10 ms control periods
    ramp_step = OPERATOR_RATE * kin.joint_rate_limits * 0.01 / RAMP_S  # a period's change
    jump = np.abs(np.diff(rate, axis=0)).max(axis=0)
    assert np.all(jump <= periods * ramp_step * (1 + 1e-6)), jump / ramp_step
    claws = [kin.forward(x)[2, 3] - 1.25 for x in q]
    assert 0.05 <= min(claws) < 0.06  # stopped at the ground's margin
    assert q[:, 4].min() == pytest.approx(0.0, abs=1e-9)  # retracted to its end stop


def test_the_steps_of_an_operators_run() -> None:
    """A live session at full or reduced fidelity: the boom's solver at LIVE_SOLVER_STEP at
    most, unless the user set it (then theirs); a recorded script: its run's steps, unless
    the user set them; a hand-written script or a kinematic session: the scenario's."""
    sc = load_scenario(ROOT / "models" / "mission.toml")
    assert sc["simulation"]["solver_step"] > LIVE  # the scenario's 5 ms
    live = Session([], [])
    for fid in ("cosim", "reduced"):
        assert operator_steps(sc, fid, live, True) == {"simulation.solver_step": LIVE}
    assert operator_steps(sc, "kinematic", live, True) == {}
    mine = sc.with_overrides({"simulation.solver_step": 0.004})
    assert operator_steps(mine, "cosim", live, True) == {}  # the user's 4 ms is used
    finer = sc.with_overrides({"simulation.solver_step": 0.001})
    assert operator_steps(finer, "cosim", live, True) == {}
    recorded = InputScript([], [], {"step_s": 0.01, "solver_step_s": LIVE})
    assert operator_steps(sc, "cosim", recorded, False) == {
        "simulation.step": 0.01, "simulation.solver_step": LIVE}
    stepped = sc.with_overrides({"simulation.step": 0.005})  # --step 0.005
    assert operator_steps(stepped, "cosim", recorded, False) == {"simulation.solver_step": LIVE}
    assert operator_steps(sc, "cosim", InputScript([], []), False) == {}


@pytest.mark.timeout(180)
def test_a_live_session_holds_blind_levers_and_its_replay_runs_the_same(
        tmp_path: Path) -> None:
    """A live session at full fidelity runs the boom's solver at 2.5 ms: the blind levers
    (the scenario's 5 ms chatters there) complete. Its operator.json records its steps, so
    its replay starts on the same rung and is the same run, signal for signal."""
    script = tmp_path / "blind.json"
    script.write_text(json.dumps(BLIND))
    live = run_mission(out_dir=tmp_path / "live", fidelity="cosim", plots=False,
                       operator=Session.load(script))
    assert live.result.status == "completed" and live.result.stats.t_end >= 4.5
    info = json.loads((tmp_path / "live" / "run.json").read_text())
    assert (info["refinement"]["step_s"], info["refinement"]["solver_step_s"]) == (0.01, LIVE)
    recorded = InputScript.load(tmp_path / "live" / "operator.json")
    assert recorded.steps == {"step_s": 0.01, "solver_step_s": LIVE}
    replay = run_mission(out_dir=tmp_path / "replay", fidelity="cosim", plots=False,
                         operator=recorded)
    rungs = json.loads((tmp_path / "replay" / "run.json").read_text())["refinement"]["rungs"]
    assert [(r["step_s"], r["solver_step_s"], r["status"]) for r in rungs] == [
        (0.01, LIVE, "completed")]
    a, b = live.result.recorder, replay.result.recorder
    assert a.names == b.names and np.array_equal(a.time, b.time)
    for name in a.names:
        assert np.array_equal(a[name], b[name]), name


@pytest.mark.timeout(300)
def test_a_script_unstable_at_the_default_step_is_run_again_finer(tmp_path: Path) -> None:
    """The blind levers at full fidelity at the scenario's 10 / 5 ms (a live session whose
    user set the solver step): the extension's end stop is not resolved (the watchdog stops
    the run at 3.83 s). A live session cannot be repeated: it stops and names its replay. A
    script can: the run climbs the step ladder like the mission and completes at 5 / 2.5 ms,
    and its error bar comes from the same script at 2 ms."""
    script = tmp_path / "blind.json"
    script.write_text(json.dumps(BLIND))
    with pytest.raises(UnstableRun, match="--operator-script .*operator.json replays"):
        run_mission(out_dir=tmp_path / "live", fidelity="cosim", plots=False,
                    operator=Session.load(script),
                    overrides={"simulation.solver_step": 0.005})  # the user's step is kept
    assert not (tmp_path / "live" / "rungs").exists()  # stopped, not refined
    recorded = InputScript.load(tmp_path / "live" / "operator.json")
    assert recorded.steps == {"step_s": 0.01, "solver_step_s": 0.005}
    run = run_mission(out_dir=tmp_path / "run", fidelity="cosim", plots=False,
                      operator=recorded)
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    first, last = info["refinement"]["rungs"][0], info["refinement"]["rungs"][-1]
    assert (first["step_s"], first["solver_step_s"], first["status"]) == (0.01, 0.005,
                                                                          "unstable")
    assert "watchdog" in first["failure"] and first["t_end_s"] < 4.5
    assert (last["step_s"], last["solver_step_s"], last["status"]) == (0.005, 0.0025,
                                                                       "completed")
    assert run.result.status == "completed" and run.result.stats.t_end >= 4.5
    est = info["error_estimate"]
    assert est["companion"]["status"] == "completed" and est["same_events"]
    for folder in ("run", "run/error_bar"):  # both driven by the script's inputs
        log = json.loads((tmp_path / folder / "operator.json").read_text())["inputs"]
        assert [r["t"] for r in log][:3] == [0.2, 3.2, 4.5]
