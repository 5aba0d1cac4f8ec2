"""Paper step 8: work points chosen from the reach, checked by the inverse kinematics; a
tree beyond the reach is captured after a chassis move (kinematic fidelity); bad work
points, stands and marks are refused before anything runs."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.control.relocation import ReachMap, WorkPointPlanner, check_work_points
from cosim.errors import ModelError
from cosim.kinematics import BoomKinematics
from cosim.mechanics.chassis import Pose
from cosim.mission.productivity import metrics_from_folder
from cosim.paths import models_dir
from cosim.sensing.stand import Stand, StripRoad, Tree
from cosim.sensing.standgen import StandSpec, generate_stand
from cosim.sensing.volume import stem_volume

GRIP, HANG = 0.9, 1.25
Q0 = np.array([0.0, 0.0, 1.0, -2.4, 0.05])


@pytest.fixture(scope="module")
def kin() -> BoomKinematics:
    return BoomKinematics.from_toml("harvester.toml")


@pytest.fixture(scope="module")
def reach(kin: BoomKinematics) -> ReachMap:
    return ReachMap.build(kin, Q0, (0,), GRIP + HANG)


def _capture_point(t: Tree) -> np.ndarray:
    return np.array([t.x, t.y, GRIP + HANG])


def test_chosen_work_points_reach_their_target_by_inverse_kinematics(kin, reach) -> None:
    """For trees of a generated stand, the chosen work point is on the road and reaches
    the target (the full inverse kinematics with every joint and cylinder limit, which
    the reach map only approximates), so a point that reaches no marked tree is never
    chosen; a tree beyond every point's reach gets none."""
    stand = generate_stand(StandSpec(length=30.0, width=18.0, density=800.0, seed=5))
    planner = WorkPointPlanner(reach, stand.road, margin=0.3)
    pts = np.array([_capture_point(t) for t in stand.trees])
    rng = np.random.default_rng(0)
    current = Pose(0.0, 0.0, 0.0)
    for k in rng.choice(len(pts), 8, replace=False):
        others = np.delete(pts, k, axis=0)
        pose = planner.choose(pts[k], others, current)
        assert pose is not None
        assert abs(stand.road.offset([pose.x, pose.y])) < 1e-9
        assert 0.0 <= stand.road.station([pose.x, pose.y]) <= stand.road.length + 1e-9
        r = kin.reachability(pose.to_base(pts[k]), Q0, locked=(0,), tol=1e-3)
        assert r, (k, pose, r.blocking)
        # no candidate reaching the target reaches more of the others
        n_best = planner.reachable_from(pose, others).sum()
        assert all(planner.reachable_from(p, others).sum() <= n_best
                   for p in planner.candidates() if planner.reachable_from(p, pts[k:k + 1])[0])
        current = pose
    far = np.array([15.0, 14.0, GRIP + HANG])  # 14 m beside the road: beyond the boom
    assert planner.choose(far, pts, current) is None


def test_listed_work_points_in_order_and_useless_ones_refused(reach) -> None:
    trees = [Tree("a", 5.0, 4.0, 0.2, 18.0), Tree("b", 25.0, -4.0, 0.2, 18.0)]
    stand = Stand(trees, "test", StripRoad((0.0, 0.0), (30.0, 0.0)))
    points = [Pose(0.0, 0.0, 0.0), Pose(22.0, 0.0, 0.0)]
    planner = WorkPointPlanner(reach, None, points, margin=0.3)
    assert planner.choose(_capture_point(trees[1]), np.zeros((0, 3)), points[0]) == points[1]
    check_work_points(points, stand, reach, GRIP, 0.3, 1.0, "s.toml")
    with pytest.raises(ModelError, match=r"work point #2 .* no marked tree is within reach"):
        check_work_points([points[0], Pose(60.0, 0.0, 0.0)], stand, reach, GRIP, 0.3, 1.0,
                          "s.toml")
    with pytest.raises(ModelError, match=r"work point #1 .* from the stem of a"):
        check_work_points([Pose(5.2, 4.0, 0.0)], stand, reach, GRIP, 0.3, 1.0, "s.toml")


def _scenario(tmp_path: Path, stand: str, phases: str, chassis: str, extra: str = "") -> Path:
    """models/mission.toml with another stand, phases and a [chassis] table."""
    text = (models_dir() / "mission.toml").read_text()
    head, rest = text.split("[[phase]]", 1)
    actuators = rest[rest.index("# Inner-loop plant knowledge"):]
    head = head.replace('stand = "stand.toml"', f'stand = "{tmp_path / "stand.toml"}"')
    head = head.replace("q = [0.0, 0.0, 0.55, -1.55, 0.1]", f"q = {Q0.tolist()}")
    (tmp_path / "stand.toml").write_text(stand)
    p = tmp_path / "scenario.toml"
    p.write_text(head + phases + actuators + f"\n[chassis]\n{chassis}\n{extra}")
    tomllib.loads(p.read_text())
    return p


ROAD = "[road]\nstart = [0.0, 0.0]\nend = [30.0, 0.0]\nwidth = 4.0\n"


def test_tree_beyond_reach_is_captured_after_a_chassis_move(tmp_path: Path) -> None:
    """The tree stands 16 m ahead, beyond the boom's 10 m: the supervisor stows the boom,
    drives along the road, rescans and captures it; the truth (the real head against the
    real trunk, both in the world frame) confirms the grip."""
    from cosim.mission import run_mission

    stand = ROAD + ('[[tree]]\nname = "far"\nspecies = "pine"\nx = 16.0\ny = 3.0\n'
                    'dbh = 0.22\nheight = 18.0\n')
    phases = '[[phase]]\nkind = "capture"\ntree = "far"\n\n[[phase]]\nkind = "fell"\n' \
             'duration = 1.0\n\n'
    sc = _scenario(tmp_path, stand, phases, f"speed = 1.5\nacc = 0.6\nq_transport = "
                   f"{Q0.tolist()}\nmargin = 0.4\nrescan = 0.3\n")
    run = run_mission(sc, out_dir=tmp_path / "run", fidelity="kinematic",
                      overrides={"simulation.stop_time": 60.0, "simulation.step": 0.01})
    sup = run.supervisor
    kinds = [e.kind for e in sup.events]
    assert "drive" in kinds and kinds.index("drive") < kinds.index("fell")
    # a moving harvester's figures: the stand map and time shares instead of trees on path
    for png in ("stand_map", "time_shares", "path", "joints", "cylinders", "joint_rates"):
        assert (tmp_path / "run" / f"{png}.png").stat().st_size > 10_000, png
    arrived = next(e for e in sup.events if e.message.startswith("arrived"))
    captured = next(e for e in sup.events if e.message.startswith("captured far"))
    assert arrived.t < captured.t
    pose = sup.chassis.pose(captured.t)
    assert 16.0 - 10.2 < pose.x < 16.0 and pose.y == 0.0  # moved forward, within reach
    assert sup.felled == {"far"}
    caps = run.result.info["mission"]["captures"]
    assert len(caps) == 1 and caps[0]["axis_error_m"] < caps[0]["grip_tol_m"]
    assert run.result.status == "completed", run.result.info["violations"]
    assert sup.element_time["driving"] > 0 and sup.element_time["boom-in"] > 0
    # productivity: the felled stem's volume over the work elements' time, which add up
    # to the mission's time (within a control period each)
    p = run.result.info["productivity"]
    assert p["trees"] == 1 and p["volume_m3"] == stem_volume(0.22, 18.0, "pine")
    assert p["productive_time_s"] == pytest.approx(sup.t_complete, abs=0.05)
    assert sum(p["time_share"].values()) == pytest.approx(1.0)
    assert p["distance_driven_m"] == pytest.approx(pose.x)
    m = metrics_from_folder(tmp_path / "run")
    assert m["m3_per_pmh"] == pytest.approx(p["volume_m3"] * 3600 / p["productive_time_s"])
    assert m["share_driving"] == pytest.approx(sup.element_time["driving"] / sup.t_complete,
                                               rel=0.01)


@pytest.mark.parametrize("case, message", [
    ("empty", "has no marked tree to harvest"),
    ("unreachable", "no marked tree of the stand is within the boom's reach"),
    ("in_stem", "from the stem of t1"),
])
def test_bad_harvest_inputs_end_with_one_line(tmp_path: Path, capsys, case: str,
                                              message: str) -> None:
    trees = {"empty": [("t1", 5.0, 4.0, "false")], "unreachable": [("t1", 5.0, 16.0, "true")],
             "in_stem": [("t1", 5.0, 4.0, "true")]}[case]
    stand = ROAD + "".join(f'[[tree]]\nname = "{n}"\nx = {x}\ny = {y}\ndbh = 0.2\n'
                           f'height = 17.0\nmarked = {m}\n' for n, x, y, m in trees)
    points = "work_points = [[5.1, 4.0]]\n" if case == "in_stem" else ""
    phases = '[[phase]]\nkind = "capture"\ntree = "next"\n\n'
    sc = _scenario(tmp_path, stand, phases, points, "[harvest]\ncycle = true\n")
    out = tmp_path / "out"
    code = main(["run", "--scenario", str(sc), "--fidelity", "kinematic", "--out", str(out),
                 "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (out / "run.json").exists()


def test_the_operator_drives_to_the_planned_work_point(tmp_path: Path) -> None:
    """The operator's work-point button (paper steps 1 and 8): the tree 16 m ahead is out of
    reach; the boom goes to the transport pose, the chassis drives along the road within
    its speed and acceleration and stops at the planner's work point, from which the
    assist captures the tree (the truth: the real head against the stand's trunk)."""
    import json

    from cosim.control.operator import InputScript
    from cosim.mission import run_mission

    stand = ROAD + ('[[tree]]\nname = "far"\nspecies = "pine"\nx = 16.0\ny = 3.0\n'
                    'dbh = 0.22\nheight = 18.0\n')
    sc = _scenario(tmp_path, stand, '[[phase]]\nkind = "capture"\ntree = "far"\n\n',
                   f"speed = 1.5\nacc = 0.6\nq_transport = {Q0.tolist()}\nmargin = 0.4\n")
    rows = [{"t": 0.2, "input": {"work_point": 1}}, {"t": 0.3, "input": {}},
            {"t": 10.0, "input": {"assist": 1}}, {"t": 10.1, "input": {}},
            {"t": 23.0, "input": {"fell": 1}}, {"t": 23.1, "input": {}},
            {"t": 23.5, "input": {"end": 1}}]
    (tmp_path / "script.json").write_text(json.dumps(rows))
    run = run_mission(sc, tmp_path / "run", fidelity="kinematic", plots=False,
                      overrides={"simulation.stop_time": 30.0},
                      operator=InputScript.load(tmp_path / "script.json"))
    sup, kin = run.supervisor, run.kin
    ctrl = tomllib.loads(sc.read_text())["control"]
    reach = ReachMap.build(kin, Q0, (0,), ctrl["grip_height"] + ctrl["hang_length"])
    want = WorkPointPlanner(reach, StripRoad((0.0, 0.0), (30.0, 0.0), 4.0), margin=0.4).choose(
        np.array([16.0, 3.0, ctrl["grip_height"] + ctrl["hang_length"]]), np.zeros((0, 3)),
        Pose(0.0, 0.0, 0.0))
    assert want is not None and 16.0 - 10.2 < want.x < 16.0
    arrived = next(e for e in sup.events if e.message.startswith("arrived at"))
    pose = sup.chassis.pose(arrived.t)
    assert (pose.x, pose.y) == pytest.approx((want.x, want.y), abs=1e-9)
    ts = np.arange(0.0, 30.0, 0.01)
    v = np.array([sup.chassis.state(t)[1][0] for t in ts])
    assert v.max() <= 1.5 + 1e-9 and np.abs(np.diff(v) / 0.01).max() <= 0.6 + 1e-6
    assert np.abs(v[ts >= arrived.t]).max() < 1e-9  # it stays there
    rec = run.result.recorder
    k = int(np.searchsorted(rec.time, arrived.t))
    q = np.array([rec[f"boom.q{i}"][k] for i in range(1, 6)])
    assert q == pytest.approx(Q0, abs=1e-6)  # driven in the transport pose
    caps = run.result.info["mission"]["captures"]
    assert [c["tree"] for c in caps] == ["far"] and caps[0]["t_s"] > arrived.t
    assert caps[0]["axis_error_hold_max_m"] < caps[0]["grip_tol_m"]
    assert sup.felled == {"far"} and run.result.status == "completed"
    p = run.result.info["productivity"]
    assert p["distance_driven_m"] == pytest.approx(want.x)
    assert [w["x_m"] for w in p["work_points"]] == pytest.approx([0.0, want.x])
