"""The paper's mission end to end at kinematic fidelity (ideal actuators), and its errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.control.planner import LimitError
from cosim.errors import ModelError, SimulationError
from cosim.mission import load_scenario, run_mission
from cosim.sensing.stand import load_stand


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory):
    return run_mission(out_dir=tmp_path_factory.mktemp("mission"), fidelity="kinematic")


@pytest.mark.timeout(300)  # sets the fixture up: the 54 s mission with its laser (10-60 s)
def test_mission_runs_all_phases_in_order(mission) -> None:
    sc = load_scenario("mission.toml")
    entered = [e.kind for e in mission.supervisor.events if e.message.split()[0] in
               ("capture", "fell", "drag", "process", "move:")]
    assert entered == [p["kind"] for p in sc["phase"]]
    assert mission.supervisor.t_complete is not None
    assert mission.supervisor.t_complete < sc["simulation"]["stop_time"]
    for name in ("signals.csv", "run.json", "events.json", "report.md", "joints.png",
                 "cylinders.png", "path.png", "joint_rates.png"):
        assert (mission.folder / name).is_file(), name
    info = json.loads((mission.folder / "run.json").read_text())
    assert info["status"] == "completed"


def test_captures_end_at_the_trunks(mission) -> None:
    """At each capture's end the measured tip is above the true trunk at grip height
    (target rebuilt here from the stand file and the scenario, not from the supervisor):
    1.6 cm (aspen1) and 1.9 cm (aspen2, leaning) achieved; bounded by the planner's
    arrival tolerance ``tol`` (3 cm, 1.6x the worst): the planner stops its tip within tol
    of the laser's target, whose own error is millimetres (tests/test_mutations_mission.py,
    which also catches a biased target: along the approach a bias is partly absorbed by
    the arrival within tol, so it need not show here)."""
    sc = load_scenario("mission.toml")
    stand = load_stand(sc["machine"]["stand"])
    c = sc["control"]
    rec = mission.result.recorder
    t = rec.time
    tip = np.array([mission.kin.forward(qk)[:3, 3] for qk in
                    np.column_stack([rec[f"boom.q{i}"] for i in range(1, 6)])])
    ends = [e for e in mission.supervisor.events if e.message.startswith("captured")]
    assert len(ends) == 2
    for e in ends:
        tree = stand.by_name(e.message.split()[1].rstrip(":"))
        target = tree.point_at_height(c["grip_height"]) + [0, 0, c["hang_length"]]
        k = int(np.searchsorted(t, e.t))
        assert np.linalg.norm(tip[k] - target) < c["tol"]
    # the final approaches closed on the head's laser: a scan a fix, 10 Hz, from the
    # hand-over (1 m) to the captures' ends (about 4 s each)
    assert mission.supervisor.laser_fixes > 40


def test_joint_rates_and_held_pitch(mission) -> None:
    rec = mission.result.recorder
    q = np.column_stack([rec[f"boom.q{i}"] for i in range(1, 6)])
    qdot = np.gradient(q, rec.time, axis=0)
    limits = mission.kin.joint_rate_limits
    assert np.all(np.abs(qdot).max(axis=0) <= limits)  # the mission's own check, exactly
    assert np.ptp(q[:, 0]) < 1e-9  # the pitch joint is held, as in the paper
    assert np.abs(qdot[:, 1]).max() > 0.05  # the slew really moved


def test_unreachable_tree_is_reported_before_running(tmp_path: Path) -> None:
    far = tmp_path / "stand.toml"
    far.write_text('[[tree]]\nname = "aspen1"\nx = 12.5\ny = 1.0\ndbh = 0.25\nheight = 18.0\n'
                   '[[tree]]\nname = "aspen2"\nx = 5.0\ny = -3.0\ndbh = 0.25\nheight = 18.0\n')
    with pytest.raises(LimitError, match=r"'aspen1'.*out of reach.*move the chassis"):
        run_mission(out_dir=tmp_path / "out", overrides={"machine.stand": str(far)})
    cli = subprocess.run([sys.executable, "-m", "cosim", "run", "--out", str(tmp_path / "o2"),
                          "--set", f'machine.stand="{far}"'], capture_output=True, text=True)
    assert cli.returncode == 2 and "Traceback" not in cli.stderr
    # the CLI's check finds it before the run folder: the tree, its distance and the reach
    assert "tree = 'aspen1' stands 12.5 m from the slew axis, beyond the boom's reach" \
        in cli.stderr and not (tmp_path / "o2").exists()


def test_bad_scenario_inputs(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="unknown key 'nope'"):
        run_mission(out_dir=tmp_path, overrides={"control.nope": 1})
    bad = tmp_path / "bad.toml"
    bad.write_text("[machine]\n")
    with pytest.raises(ModelError, match="lacks"):
        load_scenario(bad)


def test_a_run_can_end_soon_after_the_mission_and_is_the_same_run_until_then(
        mission, tmp_path: Path) -> None:
    """``simulation.end_after_complete``: the run ends that long after the last phase,
    completed, and every recorded row before is the run to the stop time's."""
    short = run_mission(out_dir=tmp_path / "short", fidelity="kinematic", plots=False,
                        overrides={"simulation.end_after_complete": 1.5})
    t_complete = mission.supervisor.t_complete
    assert short.supervisor.t_complete == t_complete
    info = json.loads((short.folder / "run.json").read_text())
    assert info["status"] == "completed"
    assert info["t_end_s"] == pytest.approx(t_complete + 1.5, abs=0.011)
    assert info["terminated"]["reason"].startswith("the mission is complete")
    long_rec, short_rec = mission.result.recorder, short.result.recorder
    n = len(short_rec.time) - 1  # its last row is its end, on the rows' 20 ms grid or not
    assert short_rec.time[n] == pytest.approx(info["t_end_s"], abs=1e-9)
    assert np.array_equal(long_rec.time[:n], short_rec.time[:n])
    assert long_rec.time[n - 1] < short_rec.time[n] <= long_rec.time[n] < long_rec.time[-1] - 5
    for name in ("boom.q2", "boom.head_x", "ctrl.u_main", "laser.trunk0_x"):
        assert np.array_equal(long_rec[name][:n], short_rec[name][:n], equal_nan=True), name
    assert [e.as_dict() for e in short.supervisor.events] == \
        [e.as_dict() for e in mission.supervisor.events]
    with pytest.raises(ModelError, match="end_after_complete"):
        run_mission(out_dir=tmp_path / "bad", overrides={"simulation.end_after_complete": -1})


def test_failure_mid_run_keeps_partial_results(tmp_path: Path) -> None:
    """A drag target beyond reach stops the run at the limit; what ran is kept."""
    text = (Path(load_scenario("mission.toml").path)).read_text()
    far = tmp_path / "far.toml"
    far.write_text(text.replace("to = [4.0, 5.0, 2.6]", "to = [11.5, 5.0, 2.6]"))
    with pytest.raises(SimulationError, match=r"phase 3 \(drag\).*extension would leave"):
        run_mission(far, out_dir=tmp_path / "out", fidelity="kinematic")
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "failed" and "drag" in info["failure"]
    assert (tmp_path / "out" / "signals.csv").stat().st_size > 10_000
    assert "failed" in (tmp_path / "out" / "report.md").read_text()


class _Recorded:
    """A stand-in for a recorder: time (s) and recorded signals by name."""

    def __init__(self, t: np.ndarray, signals: dict[str, np.ndarray]) -> None:
        self.time, self._signals = t, signals

    def __getitem__(self, name: str) -> np.ndarray:
        return self._signals[name]


def _with_head(mission, head: np.ndarray):
    """The mission's run with its recorded head path replaced by ``head`` (rows x y z, m)."""
    import dataclasses

    rec = mission.result.recorder
    t = rec.time
    signals = {f"boom.head_{c}": head[:, j] for j, c in enumerate("xyz")}
    result = dataclasses.replace(mission.result, recorder=_Recorded(t, signals))
    return dataclasses.replace(mission, result=result)


def test_truth_checks_see_what_the_encoders_do_not(mission) -> None:
    """The ground-truth checks on made-up head paths: exact at the trunk, a grip 0.2 m off
    the axis, the head dipping below the ground, the head through a stem it is not
    gripping; and the recorded kinematic run passes them."""
    from cosim.mission.checks import ground_truth

    rec, sup = mission.result.recorder, mission.supervisor
    t = rec.time
    real = np.column_stack([rec[f"boom.head_{c}"] for c in "xyz"])
    captures, violations = ground_truth(mission)
    assert [c["tree"] for c in captures] == ["aspen1", "aspen2"] and violations == []
    for c in captures:  # the kinematic plant's claws are where its encoders say: within
        assert c["axis_error_m"] < sup.control["tol"]  # tol, as the tip (0.59 / 0.60 cm)
        # the two differ by the laser target's error against the truth: millimetres (5.9
        # against 3.6 mm, 6.0 against 3.1 mm)
        assert c["axis_error_m"] == pytest.approx(c["encoder_error_m"], abs=5e-3)
        assert c["swing_rad"] == 0.0  # the kinematic plant hangs the head plumb
    cap1 = captures[0]["t_s"]
    felled1 = next(e.t for e in sup.events if e.message.startswith("felled aspen1"))
    hold = (t >= cap1) & (t <= felled1)
    aspen1 = sup.stand.by_name("aspen1")
    at_axis = real.copy()
    at_axis[hold, :2] = [aspen1.x, aspen1.y]
    caps, v = ground_truth(_with_head(mission, at_axis))
    assert caps[0]["axis_error_hold_max_m"] < 1e-9 and v == []
    off = at_axis.copy()
    off[hold & (t > cap1 + 1.0), 0] += 0.2  # slips 0.2 m off during the felling
    caps, v = ground_truth(_with_head(mission, off))
    assert caps[0]["axis_error_m"] < 1e-9
    assert abs(caps[0]["axis_error_hold_max_m"] - 0.2) < 1e-9
    assert len(v) == 1 and "aspen1" in v[0] and "grip_tol" in v[0]
    low = real.copy()
    low[len(t) // 2, 2] = -0.3
    v = ground_truth(_with_head(mission, low))[1]
    assert len(v) == 1 and v[0].startswith("head below ground") and "-0.30" in v[0]
    through = real.copy()
    aspen3 = sup.stand.by_name("aspen3")
    k = len(t) // 3
    through[k] = [aspen3.x + 0.05, aspen3.y, 2.0]
    v = ground_truth(_with_head(mission, through))[1]
    assert v == [f"head through the stem of aspen3 at t = {t[k]:.2f} s"]


def test_the_head_servo_brings_the_head_within_a_centimetre(mission) -> None:
    """The default mission's head-relative servo (control.servo_handover = 1 m) closes the
    final approach on the head's laser until the head is within 5 mm of the trunk by it and
    the laser's target is certain to half of that: 4.3 / 3.5 mm from the true axis at
    capture and at worst through the hold achieved at kinematic fidelity; 1 cm asserted
    (without the servo: 1.6 / 3.0 cm)."""
    from cosim.mission.checks import ground_truth

    captures, violations = ground_truth(mission)
    assert [c["tree"] for c in captures] == ["aspen1", "aspen2"] and violations == []
    for c in captures:
        assert max(c["axis_error_m"], c["axis_error_hold_max_m"]) < 0.01
        assert c["laser_error_m"] < mission.supervisor.servo.capture_tol
        assert c["laser_sigma_m"] < 0.5 * mission.supervisor.servo.capture_tol


def test_a_run_and_its_results_do_not_import_pandas_or_scipy(tmp_path: Path) -> None:
    """Start-up cost: a kinematic run with its results read back imports neither pandas
    (pyarrow's table builders and to_numpy would: 0.35 s) nor SciPy's optimize (0.2-0.8 s)."""
    code = ("import sys; from cosim.mission import run_mission; "
            f"r = run_mission(out_dir={str(tmp_path)!r}, plots=False, fidelity='kinematic', "
            "overrides={'simulation.stop_time': 0.3}); "
            "r.result.recorder.time; "
            "print(sorted(m for m in ('pandas', 'scipy.optimize') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "signals.parquet").exists()
