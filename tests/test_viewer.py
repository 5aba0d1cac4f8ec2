"""The replay page of ``cosim view``: its scene data against the kinematics, the
page in headless Chromium (offline, no console error, the expected bodies, screenshots
that change where the boom moved, felled trees falling), a sweep case and a run that
failed part-way, the video, and bad input."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from viewer_browser import chromium, kinematic_run, open_page

from cosim.cli import main
from cosim.errors import RunError
from cosim.kinematics import CYLINDER_POINTS, BoomKinematics
from cosim.mechanics.data import MOVING_BODIES, MechanicsData
from cosim.mission import run_mission
from cosim.viewer.page import write_page
from cosim.viewer.replay import replay_scene

STOP = 12.0  # s: capture, felling (at about 9 s) and the start of the drag


@pytest.fixture(scope="module")
def browser():
    yield from chromium()


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return kinematic_run(tmp_path_factory, "viewer", STOP)


@pytest.fixture(scope="module")
def page_file(short_run: Path) -> Path:
    return write_page(replay_scene(short_run), short_run / "view.html")


def _pose(flat: list[float], k: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = flat[7 * k:7 * k + 3]
    T[:3, :3] = Rotation.from_quat(flat[7 * k + 3:7 * k + 7]).as_matrix()
    return T


def test_scene_is_the_forward_kinematics_of_the_recorded_joints(short_run: Path) -> None:
    """Every pin placed from the page's body poses lands where the kinematics puts it for
    the recorded joints (so the cylinders' pin-to-pin lengths are the linkage's), and the
    tip is the hanging point."""
    data = replay_scene(short_run)
    kin = BoomKinematics.from_toml("harvester.toml")
    fr, pins = data["frames"], data["machine"]["pins"]
    q = np.asarray(fr["q"]).reshape(-1, 5)
    assert np.ptp(q[:, 2]) > 0.05 and len(fr["t"]) == pytest.approx(STOP * 10 + 1, abs=1)
    for k in (0, len(q) // 2, len(q) - 1):
        truth = kin.points_world(q[k])
        for name, pin in pins.items():
            body = pin["body"]
            T = np.eye(4) if body == "chassis" else _pose(fr["bodies"][body], k)
            p = T[:3, :3] @ pin["xyz"] + T[:3, 3]
            assert p == pytest.approx(truth[name], abs=1e-3), (name, k)
        lengths = kin.cylinder_lengths_world(q[k])
        for name, (a, b) in CYLINDER_POINTS.items():
            assert np.linalg.norm(truth[b] - truth[a]) == pytest.approx(lengths[name])
        assert fr["tip"][3 * k:3 * k + 3] == pytest.approx(kin.forward(q[k])[:3, 3], abs=1e-3)


def test_body_boxes_have_the_machine_files_inertia(short_run: Path) -> None:
    """Each body's box is the solid box of its mass data: m (b^2 + c^2) / 12 = I_xx ..."""
    boxes = replay_scene(short_run)["machine"]["bodies"]
    mech = MechanicsData.from_toml("harvester.toml")
    assert set(boxes) == set(MOVING_BODIES)
    for name, box in boxes.items():
        a, b, c = box["size"]
        m = mech.bodies[name].mass
        inertia = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        assert inertia == pytest.approx(np.diag(mech.bodies[name].inertia), rel=0.01), name
        assert box["centre"] == pytest.approx(mech.bodies[name].com)


def test_the_extension_slides_inside_the_jib(short_run: Path) -> None:
    """The inner tube drawn for the extension lies inside the jib's box across the slide
    axis at both of its limits, and its length out of the jib's collar grows by the
    extension's travel (the jib and extension frames of the kinematics)."""
    machine = replay_scene(short_run)["machine"]
    tel, jib = machine["telescope"], machine["bodies"]["jib"]
    kin = BoomKinematics.from_toml("harvester.toml")
    inner_c, inner_s = np.array(tel["inner"]["centre"]), np.array(tel["inner"]["size"])
    lo, hi = kin.joint_limits[4]
    out = []
    for q5 in (lo, hi):
        q = kin.joint_limits.mean(axis=1)
        q[4] = q5
        f = kin.body_frames(q)
        T = np.linalg.inv(f["jib"]) @ f["extension"]  # the extension in the jib's frame
        corners = np.array([inner_c + 0.5 * inner_s * np.array([i, j, k])
                            for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        c_jib = corners @ T[:3, :3].T + T[:3, 3]
        axis = int(np.argmax(np.ptp(c_jib, axis=0)))  # the slide axis: the tube's length
        across = [i for i in range(3) if i != axis]
        j_lo = np.array(jib["centre"]) - 0.5 * np.array(jib["size"])
        j_hi = np.array(jib["centre"]) + 0.5 * np.array(jib["size"])
        assert np.all(c_jib[:, across] > j_lo[across]) and np.all(c_jib[:, across] < j_hi[across])
        out.append(c_jib[:, axis].max() - tel["collar"]["centre"][axis])
    assert out[1] - out[0] == pytest.approx(hi - lo, abs=1e-3)
    bands = np.array(tel["bands"])
    assert len(bands) >= 4 and np.all(np.abs(bands - inner_c) <= 0.5 * inner_s + 1e-9)


def test_page_is_offline_error_free_and_holds_the_boom(browser, page_file: Path,
                                                       short_run: Path) -> None:
    size = page_file.stat().st_size
    assert size < 1.5e6  # three.js (0.69 MB) and 121 frames
    page = open_page(browser, page_file.as_uri())
    try:
        names = set(page.evaluate("cosim.objects()"))
        expected = {f"body:{b}" for b in MOVING_BODIES} | {"head", "head:head", "head:shackle",
                                                            "path:planned", "path:actual",
                                                            "laser:scan"}
        expected |= {f"cyl:{c}:{p}" for c in CYLINDER_POINTS for p in ("barrel", "rod")}
        expected |= {f"tree:{t}" for t in ("aspen1", "aspen2", "aspen3", "birch1")}
        assert expected <= names, expected - names
        assert page.evaluate("cosim.duration()") == pytest.approx(STOP, abs=0.02)
        # the page's pins are the kinematics' (checked above) as three.js places them
        kin = BoomKinematics.from_toml("harvester.toml")
        data = replay_scene(short_run)
        k = 60
        page.evaluate(f"cosim.seek({data['frames']['t'][k]})")
        q = np.asarray(data["frames"]["q"]).reshape(-1, 5)[k]
        for pin in ("M", "E", "I", "K"):
            assert page.evaluate(f"cosim.worldPosition('pin:{pin}')") == \
                pytest.approx(kin.points_world(q)[pin], abs=2e-3)
        # felled at about 9 s: standing before, tipped over in the head after
        page.evaluate("cosim.seek(5)")
        standing = page.evaluate("cosim.worldPosition('crown:aspen1')")
        page.evaluate(f"cosim.seek({STOP})")
        fallen = page.evaluate("cosim.worldPosition('crown:aspen1')")
        assert standing[2] > 10.0 and fallen[2] < 5.0
        assert page.evaluate("cosim.visible('tree:aspen1')")
        assert "felled aspen1" in page.inner_text("#panel") or \
            "drag" in page.inner_text("#phase")
        assert page.errors == []
        assert all(u.startswith(("file:", "blob:")) for u in page.requests), page.requests
    finally:
        page.close()


def _png(data: bytes) -> np.ndarray:
    import imageio.v3 as iio

    return iio.imread(io.BytesIO(data))[..., :3].astype(int)


def test_screenshots_change_where_the_boom_moved(browser, page_file: Path,
                                                 tmp_path: Path) -> None:
    """Between 0.5 s and 6 s (the capture) the pixels that change lie where the moving
    parts (boom, cylinders, head, tip trail, laser) were drawn at either time; the trees,
    the ground and the carrier stay."""
    page = open_page(browser, page_file.as_uri())
    try:
        canvas = page.locator("#view canvas")
        shots, boxes = [], []
        for t in (0.5, 6.0):
            page.evaluate(f"cosim.seek({t})")
            png = canvas.screenshot()
            (tmp_path / f"view-{t:g}s.png").write_bytes(png)
            shots.append(_png(png))
            boxes.append(page.evaluate("cosim.screenBox()"))
        assert page.errors == []
    finally:
        page.close()
    changed = np.abs(shots[0] - shots[1]).sum(axis=2) > 30
    h, w = changed.shape
    inside = np.zeros_like(changed)
    for x0, y0, x1, y1 in boxes:
        inside[max(int(y0) - 3, 0):min(int(y1) + 4, h),
               max(int(x0) - 3, 0):min(int(x1) + 4, w)] = True
    assert changed.sum() > 0.02 * inside.sum()  # the boom moved visibly
    assert changed[~inside].sum() <= 0.01 * changed.sum()
    assert not changed[:, : int(min(b[0] for b in boxes)) - 4].any()  # left of it: static


def test_replay_of_a_sweep_case(browser, tmp_path: Path) -> None:
    from cosim.studies.mission import mission_case
    from cosim.studies.sweep import Sweep, run_sweep

    sweep = Sweep(parameters={"control.vel": [0.9]},
                  fixed={"fidelity": "kinematic", "simulation.stop_time": 4.0})
    res = run_sweep(mission_case, sweep, tmp_path / "sweep", executor="serial")
    case = tmp_path / "sweep" / "case0000"
    assert res.rows[0]["status"] == "incomplete"
    html = tmp_path / "case1.html"
    assert main(["view", str(case), "--out", str(html), "--no-open"]) == 0
    page = open_page(browser, html.as_uri())
    try:
        assert "sweep case 0: simulation.stop_time = 4, control.vel = 0.9" in \
            page.inner_text("#notes")
        assert page.evaluate("cosim.duration()") == pytest.approx(4.0, abs=0.02)
        assert page.errors == []
    finally:
        page.close()


def test_replay_of_a_run_that_failed_part_way(browser, tmp_path: Path) -> None:
    """A vendor cylinder FMU that returns an error from doStep at 1 s: the run is
    failed, its folder has what was computed, and the page shows that and says why."""
    from test_vendor_fmu import MAP, _hydraulics
    from vendor_fmus import build_test_fmu

    fmu = build_test_fmu("VendorCylinder", tmp_path, "vendor_cylinder")
    table = MAP.replace('deadVolumeRod = "0.8 l" }',
                        'deadVolumeRod = "0.8 l", faultMode = 3, faultTime = 1.0 }')
    hyd = _hydraulics(tmp_path, fmu, table)
    with pytest.raises(RunError):
        run_mission(out_dir=tmp_path / "run", plots=False,
                    overrides={"machine.hydraulics": str(hyd), "simulation.stop_time": 3.0})
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "failed"
    html = tmp_path / "failed.html"
    assert main(["view", str(tmp_path / "run"), "--out", str(html), "--no-open"]) == 0
    page = open_page(browser, html.as_uri())
    try:
        assert page.evaluate("cosim.duration()") == pytest.approx(1.0, abs=0.03)
        assert "failed" in page.inner_text("#status")
        assert "doStep" in page.inner_text("#notes")
        page.evaluate("cosim.seek(0.9)")
        assert page.inner_text("#pressures").count("–") == 0  # pressures recorded
        assert page.errors == []
    finally:
        page.close()


def test_video_and_stills(browser, page_file: Path, tmp_path: Path) -> None:
    """At 8x and 10 frames/s, 12 s of run make 16 frames of 640x360 that change over
    time, and one still per phase reached plus the end; the joints' plot in the corner has
    its time cursor at the run's start in the first frame and at its end in the last;
    a kinematic run has no pressures to plot."""
    from cosim.errors import CosimError
    from cosim.viewer.video import render_video

    events = json.loads((page_file.parent / "events.json").read_text())
    v = render_video(page_file, tmp_path / "run.mp4", events, speed=8.0, fps=10.0,
                     size=(640, 360), browser=browser, pip="joints")
    frames = _frames(v.path)
    assert frames.shape[1:] == (360, 640, 3) and len(frames) == v.frames == 16
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1.0
    # the plot: 0.3 of the width (192 x 86 px) 12 px from the right, 10 px from the bottom;
    # its plot area 44 px from its left and 10 px from its right, the cursor the whitest
    # column there
    w, h = 192, 86
    x0, y0 = 640 - 12 - w, 360 - 10 - h
    cursor = [int(np.argmax(f[y0 + 32:y0 + h - 20, x0:x0 + w].min(axis=2).mean(axis=0)))
              for f in (frames[0], frames[-1])]
    assert cursor[0] == pytest.approx(44, abs=3) and cursor[1] == pytest.approx(w - 10, abs=3)
    with pytest.raises(CosimError, match="--pip pressures: the run recorded no chamber"):
        render_video(page_file, tmp_path / "p.mp4", events, size=(640, 360), browser=browser,
                     pip="pressures", stills=False)
    assert [p.name for p in v.stills] == ["run-phase1-capture.png", "run-phase2-fell.png",
                                         "run-phase3-drag.png", "run-end.png"]
    assert all(p.stat().st_size > 10_000 for p in v.stills)


def _frames(path: Path) -> np.ndarray:
    import imageio.v2 as imageio

    with imageio.get_reader(path) as r:
        return np.array([f for f in r])


def test_view_of_what_is_no_run_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    assert main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "is not a run folder" in err and "Traceback" not in err
    (tmp_path / "results.csv").write_text("case,status\n")
    (tmp_path / "case0000").mkdir()
    (tmp_path / "case0000" / "run.json").write_text("{}")
    assert main(["view", str(tmp_path)]) == 2
    assert "a sweep's folder; give one of its cases, e.g." in capsys.readouterr().err
    run = tmp_path / "case0000"
    (run / "signals.csv").write_text("time [s],src.v [m/s]\n0,1\n")
    assert main(["view", str(run)]) == 2
    assert "no boom joints" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "nowhere")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_a_driving_chassis_carries_the_boom() -> None:
    """Where the harvester drives, the bodies are placed by the recorded chassis pose: the
    tip is the chassis' transform of the hanging point, the carrier's own pose follows, and
    the pins keep their distances (the same boom, moved rigidly)."""
    from cosim.mechanics.chassis import Pose
    from cosim.viewer.scene import BoomScene

    scene = BoomScene.from_files("harvester.toml", "stand.toml", {})
    kin = scene.kin
    q = np.array([[0.0, 0.4, 0.5, -1.2, 0.6], [0.0, -0.3, 0.8, -1.6, 0.2]])
    pose = [Pose(12.0, -3.0, 0.7), Pose(14.5, -1.0, 1.1)]
    sig = {f"boom.q{i + 1}": q[:, i] for i in range(5)}
    sig.update({"boom.chassis_x": np.array([p.x for p in pose]),
                "boom.chassis_y": np.array([p.y for p in pose]),
                "boom.chassis_heading": np.array([p.heading for p in pose]),
                "boom.scan_yaw": np.array([p.heading + qk[1]
                                           for p, qk in zip(pose, q, strict=True)])})
    fr = scene.frames(np.array([0.0, 1.0]), sig)
    assert set(fr["bodies"]) == {"chassis", *MOVING_BODIES}
    for k in range(2):
        assert fr["tip"][3 * k:3 * k + 3] == pytest.approx(
            pose[k].to_world(kin.forward(q[k])[:3, 3]), abs=1e-3)
        assert _pose(fr["bodies"]["chassis"], k) == pytest.approx(pose[k].matrix, abs=1e-4)
        assert fr["yaw"][k] == pytest.approx(pose[k].heading + q[k, 1])
        M = _pose(fr["bodies"]["main"], k)[:3, :3] @ kin.points_local["M"] + \
            _pose(fr["bodies"]["main"], k)[:3, 3]
        C = _pose(fr["bodies"]["column"], k)[:3, :3] @ kin.points_local["C"] + \
            _pose(fr["bodies"]["column"], k)[:3, 3]
        assert np.linalg.norm(M - C) == pytest.approx(
            kin.cylinder_lengths_world(q[k])["L_CM"], abs=1e-3)


def test_a_run_json_of_the_wrong_shape_or_a_file_is_one_line_for_view_and_compare(
        tmp_path: Path, capsys) -> None:
    """run.json valid JSON but no object, events.json no list of events, a file given as
    the folder and a sweep's folder: one line each, exit 2, from `cosim view` and from
    `cosim compare` (a list in run.json was an AttributeError traceback in both)."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text("[1, 2]")
    (run / "events.json").write_text("[]")
    joints = ",".join(f"boom.q{i} [rad]" for i in range(1, 6))
    (run / "signals.csv").write_text(f"time [s],{joints}\n0,0,0,0,0,0\n")
    for args in (["view", str(run), "--no-open"], ["compare", str(run), str(run)]):
        assert main(args) == 2, args
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "Traceback" not in err, err
        assert "run.json" in err and "list" in err, err
    (run / "run.json").write_text('{"mission": {"complete": false}}')
    (run / "events.json").write_text('{"t": 1}')
    assert main(["compare", str(run), str(run)]) == 2
    assert "events.json: not a run's events.json (it holds a dict)" in capsys.readouterr().err
    a_file = tmp_path / "s24.toml"
    a_file.write_text("")
    for args in (["view", str(a_file), "--no-open"], ["compare", str(a_file), str(run)]):
        assert main(args) == 2
        assert f"{a_file}: a file, not a folder; give a run folder" in capsys.readouterr().err
    (tmp_path / "results.csv").write_text("case,status\n")
    assert main(["compare", str(tmp_path), str(run)]) == 2
    assert "a sweep's folder; give one of its cases, e.g." in capsys.readouterr().err
