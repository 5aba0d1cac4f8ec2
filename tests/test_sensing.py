"""Laser scanner ray casting, trunk extraction, and stand files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.errors import ModelError
from cosim.sensing.component import LaserComponent
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Stand, Tree, load_stand
from cosim.sensing.trunks import extract_trunks, fit_circle


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


def test_fit_circle_recovers_exact_arc() -> None:
    ang = np.linspace(-1.0, 0.8, 25)
    xy = np.column_stack([2.0 + 0.15 * np.cos(ang), -1.0 + 0.15 * np.sin(ang)])
    c, r, rms = fit_circle(xy)
    assert np.allclose(c, [2.0, -1.0], atol=1e-10)
    assert r == pytest.approx(0.15, abs=1e-10)
    assert rms < 1e-10


def test_noise_free_ranges_equal_geometry() -> None:
    """A beam straight at a trunk returns distance-to-centre minus radius."""
    stand = Stand([Tree("t", x=5.0, y=0.0, dbh=0.4, height=20.0)])
    scanner = LaserScanner(sigma=0.0, dropout=0.0, fov=np.deg2rad(10), resolution=np.deg2rad(1))
    scan = scanner.scan(_pose(0.0, 0.0, 1.5), stand)
    mid = np.argmin(np.abs(scan.azimuth))
    assert scan.range[mid] == pytest.approx(5.0 - 0.2, abs=1e-12)
    # every hit point lies on the trunk surface
    on = scan.hit == 0
    d = np.linalg.norm(scan.points_world[on, :2] - [5.0, 0.0], axis=1)
    assert on.sum() > 3 and np.allclose(d, 0.2, atol=1e-9)


def test_nearer_trunk_occludes_the_farther_one() -> None:
    """A beam through two trunks in line returns the nearer one (listed second in the
    stand), beams past its edge the farther one, and beams heading down the ground."""
    stand = Stand([Tree("far", x=6.0, y=0.0, dbh=0.6, height=20.0),
                   Tree("near", x=3.0, y=0.0, dbh=0.2, height=20.0)])
    scanner = LaserScanner(sigma=0.0, dropout=0.0, fov=np.deg2rad(20),
                           resolution=np.deg2rad(0.5), elevations=(0.0, np.deg2rad(-30)))
    scan = scanner.scan(_pose(0.0, 0.0, 1.5), stand)
    flat = scan.elevation == 0.0
    mid = np.flatnonzero(flat)[np.argmin(np.abs(scan.azimuth[flat]))]
    assert scan.hit[mid] == 1 and scan.range[mid] == pytest.approx(3.0 - 0.1, abs=1e-12)
    edge = flat & (np.abs(scan.azimuth) > math.asin(0.1 / 3.0) + 1e-3) \
        & (np.abs(scan.azimuth) < math.asin(0.3 / 6.0) - 1e-3)
    assert edge.sum() >= 2 and np.all(scan.hit[edge] == 0)
    down = ~flat
    assert np.all(scan.hit[down] == -1)
    assert np.allclose(scan.points_world[down, 2], 0.0, atol=1e-12)


def test_extraction_finds_stand_trunks_within_tolerance() -> None:
    """The stand seen from (3, 0, 1.3) m over 270 deg, 20 noise seeds (range noise 5 mm,
    2 % dropouts): every trunk hit by 10 or more beams is found, once. Achieved over the 60
    fits (3 visible trunks, 11-14 hits each, on the visible half of 22-31 cm trunks):
    centre error median 3-5 mm, max 16 mm; radius error mean 0.6 mm, max 13 mm. Asserted:
    median centre error below 1 cm (2x), every centre within 2.5 cm (1.5x), mean radius
    error within 3 mm (an unbiased fit: 5x the achieved, as its spread over 60 fits is
    about 0.5 mm), every radius within 2 cm (1.5x)."""
    stand = load_stand("stand.toml")
    centre_err, radius_err = [], []
    for seed in range(20):
        scanner = LaserScanner(sigma=0.005, dropout=0.02, seed=seed, fov=np.deg2rad(270))
        scan = scanner.scan(_pose(3.0, 0.0, 1.3), stand)
        found = extract_trunks(scan)
        hits = np.bincount(scan.hit[scan.hit >= 0], minlength=len(stand))
        visible = {k for k in range(len(stand)) if hits[k] >= 10}
        assert len(visible) >= 3
        assert len(found) == len(visible)
        for tree in (stand.trees[k] for k in visible):
            est = min(found, key=lambda e: np.linalg.norm(
                e.centre[:2] - tree.point_at_height(1.3)[:2]))  # fmt: skip
            centre_err.append(np.linalg.norm(
                est.centre[:2] - tree.point_at_height(est.centre[2])[:2]))  # fmt: skip
            radius_err.append(est.radius - tree.radius)
    assert np.median(centre_err) < 0.01, np.median(centre_err)
    assert max(centre_err) < 0.025, max(centre_err)
    assert abs(np.mean(radius_err)) < 0.003, np.mean(radius_err)
    assert np.max(np.abs(radius_err)) < 0.02, np.max(np.abs(radius_err))


def test_multilayer_scan_recovers_lean_axis() -> None:
    lean, az = 0.12, 0.7
    stand = Stand([Tree("lean", x=4.0, y=1.0, dbh=0.3, height=20.0, lean=lean, lean_azimuth=az)])
    scanner = LaserScanner(sigma=0.0, dropout=0.0, elevations=tuple(np.deg2rad([-8, 0, 8, 16])))
    est = extract_trunks(scanner.scan(_pose(0.0, 0.0, 1.5, yaw=0.25), stand))
    assert len(est) == 1
    true_axis = stand.trees[0].axis
    angle = math.acos(min(1.0, abs(float(est[0].axis @ true_axis))))
    assert angle < 0.01


def test_ground_only_scan_finds_no_trunk() -> None:
    scanner = LaserScanner(sigma=0.01, elevations=(np.deg2rad(-20),))
    assert extract_trunks(scanner.scan(_pose(0.0, 0.0, 2.0), Stand([]))) == []


def test_stand_file_errors_name_the_input(tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[[tree]]\nx = 1.0\ny = 2.0\nheight = 10.0\n")
    with pytest.raises(ModelError, match=r"\[tree #1\] lacks dbh \(m\)"):
        load_stand(bad)
    neg = tmp_path / "neg.csv"
    neg.write_text("name,x,y,dbh,height\na,1,2,-0.2,10\n")
    with pytest.raises(ModelError, match=r"dbh=-0.2 outside"):
        load_stand(neg)
    with pytest.raises(ModelError, match="not found"):
        load_stand(tmp_path / "missing.toml")


def test_csv_and_toml_stands_agree(tmp_path) -> None:
    stand = load_stand("stand.toml")
    csv = tmp_path / "s.csv"
    rows = ["name,x,y,dbh,height,lean,lean_azimuth"] + [
        f"{t.name},{t.x},{t.y},{t.dbh},{t.height},{t.lean},{t.lean_azimuth}" for t in stand.trees
    ]
    csv.write_text("\n".join(rows) + "\n")
    again = load_stand(csv)
    assert [t.name for t in again.trees] == [t.name for t in stand.trees]
    assert all(np.allclose(a.base, b.base) and a.dbh == b.dbh
               for a, b in zip(again.trees, stand.trees, strict=True))


def test_trunk_estimate_within_its_stated_uncertainty() -> None:
    """A 26 cm stem 0.4 m ahead of an LMS1xx-class scanner (12 mm range noise, 15 mrad
    divergence, 8 mm spot, 0.25 deg), 30 noise seeds: every centre within 3.5 of its own
    standard uncertainties of the true axis, the estimates' spread (worst direction) within
    1.5x the mean stated uncertainty and their mean (the fit's bias) within 2 mm
    (achieved: spread 7.1 mm against 5.4 mm stated, bias 0.4 mm; the geometric fit alone
    was 6-7 mm biased toward the scanner)."""
    tree = Tree("a", 0.4, 0.0, 0.26, 19.0)
    errors, sigmas = [], []
    for seed in range(30):
        scanner = LaserScanner.from_table({"seed": seed})
        est = extract_trunks(scanner.scan(_pose(0.0, 0.0, 1.0), Stand([tree])))
        assert len(est) == 1
        err = est[0].centre[:2] - [tree.x, tree.y]
        assert np.hypot(*err) < 3.5 * est[0].sigma, (seed, err, est[0].sigma)
        errors.append(err)
        sigmas.append(est[0].sigma)
    spread = np.sqrt(np.linalg.eigvalsh(np.cov(np.array(errors).T))[-1])
    assert spread <= 1.5 * np.mean(sigmas)
    assert np.hypot(*np.mean(errors, axis=0)) < 0.002


def test_scanner_blind_inside_min_range_and_head_frame_outputs() -> None:
    """Returns nearer than min_range are none (the bark 5 cm ahead, min_range 6 cm);
    the component's head-frame output (u, v)
    places a trunk 0.5 m ahead and 0.2 m left of the head (scanner mounted 0.4 m behind
    it, heading 0.7 rad) within 1 cm, noise-free."""
    near = Tree("n", 0.1, 0.0, 0.1, 10.0)  # bark 5 cm ahead of the sensor
    scan = LaserScanner(sigma=0.0, dropout=0.0, min_range=0.06).scan(
        _pose(0.0, 0.0, 1.0), Stand([near]))
    ahead = np.argmin(np.abs(scan.azimuth))
    assert not scan.valid[ahead] and np.all(scan.range[scan.valid] >= 0.06)
    assert np.any(scan.valid & (scan.hit == 0))  # the flanks, farther, are seen
    yaw = 0.7
    c, s = np.cos(yaw), np.sin(yaw)
    head = np.array([1.0, 2.0])
    trunk = head + [0.5 * c - 0.2 * s, 0.5 * s + 0.2 * c]
    comp = LaserComponent("laser", LaserScanner(sigma=0.0, dropout=0.0),
                          Stand([Tree("t", *trunk, 0.24, 15.0)]), mount_offset=0.4)
    comp.set_inputs(np.array([*head, 1.0, yaw]))
    comp.do_step(0.0, 0.1)
    out = dict(zip([p.name for p in comp.outputs], comp.get_outputs(), strict=True))
    assert out["trunk0_u"] == pytest.approx(0.5, abs=0.01)
    assert out["trunk0_v"] == pytest.approx(0.2, abs=0.01)
    assert out["trunk0_r"] == pytest.approx(0.12, abs=0.01)


def test_trunk_split_by_an_occluder_is_one_estimate() -> None:
    """A thin stem in front splits a big trunk's arc into two clusters in one layer: they
    are joined into one trunk whose centre is within 2 cm of the true axis, with a finite
    uncertainty (noise-free scan)."""
    big, thin = Tree("big", 2.0, 0.0, 0.5, 18.0), Tree("thin", 1.0, 0.0, 0.04, 8.0)
    scanner = LaserScanner(sigma=0.0, dropout=0.0)
    found = extract_trunks(scanner.scan(_pose(0.0, 0.0, 1.0), Stand([big, thin])))
    near_big = [e for e in found if np.hypot(e.centre[0] - 2.0, e.centre[1]) < 0.3]
    assert len(near_big) == 1
    assert np.hypot(near_big[0].centre[0] - 2.0, near_big[0].centre[1]) < 0.02
    assert np.isfinite(near_big[0].sigma)
