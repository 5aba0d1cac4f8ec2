"""The compiled kernels (:mod:`cosim.jit`) against independent references, within the
tolerances docs/performance.md states: the laser's first hits against a cast in each trunk's
own frame, the circle fits against SciPy's least squares, the D-H frames against the
products of the D-H transforms, the damped rates against NumPy's solve, the linkage kernels
against the Python laws, and the kinematic mission with the kernels compiled against the same
kernels run as Python."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

from cosim.kinematics import BoomKinematics
from cosim.kinematics.dh import dh_transform
from cosim.sensing.raycast import first_hits
from cosim.sensing.trunks import fit_circle, fit_circle_ranges


@pytest.fixture(scope="module")
def kin() -> BoomKinematics:
    return BoomKinematics.from_toml("harvester.toml")


def _basis(axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit ``axis``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return np.column_stack([e1, np.cross(axis, e1), axis])


def _reference_cast(o: np.ndarray, d: np.ndarray, cylinders: np.ndarray, ground_z: float,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """First hits by the quadratic in each cylinder's own frame (axis = z)."""
    rng, hit = np.full(o.shape[1], np.inf), np.full(o.shape[1], -2)
    for i in range(o.shape[1]):
        if d[2, i] * (ground_z - o[2, i]) > 0:
            rng[i], hit[i] = (ground_z - o[2, i]) / d[2, i], -1
        for k, (bx, by, bz, r, height, ax, ay, az) in enumerate(cylinders):
            R = _basis(np.array([ax, ay, az]))
            ol, dl = R.T @ (o[:, i] - [bx, by, bz]), R.T @ d[:, i]
            a = dl[0] ** 2 + dl[1] ** 2
            b = 2 * (ol[0] * dl[0] + ol[1] * dl[1])
            c = ol[0] ** 2 + ol[1] ** 2 - r * r
            if a < 1e-12 or b * b - 4 * a * c < 0:
                continue
            t = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
            if t > 0 and 0 <= ol[2] + t * dl[2] <= height and t <= rng[i]:
                rng[i], hit[i] = t, 10 + k
    return rng, hit


def test_first_hits_equal_a_cast_in_each_trunks_frame() -> None:
    """Random leaning trunks and rays from random points: the same thing hit by every ray
    and its range within 1e-9 m."""
    gen = np.random.default_rng(4)
    k, n = 6, 400
    axis = np.column_stack([gen.normal(0, 0.15, (k, 2)), np.ones(k)])
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    cylinders = np.column_stack([gen.uniform(-4, 4, (k, 2)), np.zeros(k),
                                 gen.uniform(0.05, 0.4, k), gen.uniform(3, 20, k), axis])
    o = np.vstack([gen.uniform(-6, 6, (2, n)), gen.uniform(0.2, 3, n)])
    d = gen.normal(size=(3, n)) * [[1], [1], [0.3]]
    d /= np.linalg.norm(d, axis=0)
    rng, hit = np.empty(n), np.empty(n, np.int64)
    first_hits(o, d, 0.0, cylinders, np.arange(10, 10 + k), np.ones(k, bool), rng, hit)
    ref_rng, ref_hit = _reference_cast(o, d, cylinders, 0.0)
    assert (ref_hit >= 10).sum() > 25 and (ref_hit == -1).sum() > 50
    assert np.array_equal(hit, ref_hit)
    hits = np.isfinite(ref_rng)
    assert np.array_equal(np.isfinite(rng), hits)
    assert np.abs(rng[hits] - ref_rng[hits]).max() < 1e-9


def _arc(gen: np.random.Generator, points: int, sigma: float,
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Returns on the near side of a trunk seen from a scanner: points (n, 2), the
    scanner, the centre, the radius (m)."""
    centre, radius = gen.uniform(-3, 3, 2), gen.uniform(0.08, 0.3)
    scanner = centre + gen.uniform(2, 6) * np.array([1.0, 0.0])
    ang = gen.uniform(-1.0, 1.0, points)
    xy = centre + radius * np.column_stack([np.cos(ang), np.sin(ang)])
    beam = (xy - scanner) / np.linalg.norm(xy - scanner, axis=1)[:, None]
    return xy + beam * gen.normal(0, sigma, points)[:, None], scanner, centre, radius


def _distances(p: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The points' distances (m) from the circle p = (x, y, r)."""
    return np.hypot(*(xy - p[:2]).T) - p[2]


def _along_beams(p: np.ndarray, xy: np.ndarray, scanner: np.ndarray) -> np.ndarray:
    """The returns' ranges less the range along each beam to the circle p = (x, y, r) (m)."""
    rng = np.hypot(*(xy - scanner).T)
    w = p[:2] - scanner
    proj = (xy - scanner) / rng[:, None] @ w
    return rng - (proj - np.sqrt(p[2] ** 2 - w @ w + proj ** 2))


def test_circle_fits_equal_scipys_least_squares() -> None:
    """The geometric fit and the fit on the ranges against SciPy's least squares on the same
    residuals: a sum of squares as small (within 1e-9 relative), centre and radius within
    1e-5 m (a short noisy arc leaves the centre loosely fixed along the beams; the range
    fit's Gauss-Newton stops at a 1 um step), and the range fit's uncertainty that of the
    covariance from SciPy's Jacobian at its solution within 1e-3 relative."""
    gen = np.random.default_rng(2)
    lsq = {"xtol": 1e-15, "ftol": 1e-15, "gtol": 1e-15}
    for _ in range(20):
        xy, scanner, centre, radius = _arc(gen, int(gen.integers(12, 40)), 0.01)

        c, r, rms = fit_circle(xy)
        ref = least_squares(_distances, [*centre, radius], args=(xy,), **lsq)
        res = _distances(np.r_[c, r], xy)
        assert res @ res <= (ref.fun @ ref.fun) * (1 + 1e-9)
        assert np.abs(np.r_[c, r] - ref.x).max() < 1e-5
        assert rms == pytest.approx(math.sqrt(np.mean(res ** 2)), rel=1e-12)
        c2, r2, sigma = fit_circle_ranges(xy, scanner, c, r, iterations=20)
        ref = least_squares(_along_beams, [*c, r], args=(xy, scanner), **lsq)
        res = _along_beams(np.r_[c2, r2], xy, scanner)
        assert res @ res <= (ref.fun @ ref.fun) * (1 + 1e-9)
        assert np.abs(np.r_[c2, r2] - ref.x).max() < 1e-5
        cov = np.linalg.inv(ref.jac.T @ ref.jac)[:2, :2] * (ref.fun @ ref.fun) / (len(xy) - 3)
        assert sigma == pytest.approx(math.sqrt(np.linalg.eigvalsh(cov)[-1]), rel=1e-3)


def test_frames_and_damped_rates_equal_numpys(kin: BoomKinematics) -> None:
    """Over random poses: the frames the products of the D-H transforms (NumPy) within
    1e-13 m (the tool's points of all poses in one call equal to each pose's), the damped
    rates J^T (J J^T + lambda^2 I)^-1 v by NumPy's solve within 1e-12 relative."""
    gen = np.random.default_rng(3)
    lo, hi = kin.joint_limits.T
    free = [1, 2, 3, 4]
    poses = gen.uniform(lo, hi, (200, 5))
    points = kin.tool_points(poses)  # all at once: each pose's forward, bit for bit
    assert all((points[k] == kin.forward(q)[:3, 3]).all() for k, q in enumerate(poses))
    for q in poses:
        T = kin.base
        for i, (theta, d, a, alpha) in enumerate(kin.dh):
            rev = kin.joint_types[i] == "R"
            T = T @ dh_transform(theta + q[i] * rev, d + q[i] * (not rev), a, alpha)
        assert np.abs(kin.frames(q)[6] - T @ kin.tool).max() < 1e-13
        v = gen.normal(0, 0.5, 3)
        J = kin.jacobian(q)[:3, free]
        ref = J.T @ np.linalg.solve(J @ J.T + 0.01**2 * np.eye(3), v)
        got = kin.rates(q, v, damping=0.01, locked=(0,))
        assert got[0] == 0.0
        assert np.abs(got[free] - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0)


def test_linkage_kernels_equal_the_python_laws(kin: BoomKinematics) -> None:
    """Cylinders, their rates, the inverse and the slowest transmission nearby: the scalar
    Python laws (:mod:`cosim.kinematics.linkage`) within 1e-14 (m, rad, m/rad)."""
    gen = np.random.default_rng(5)
    lo, hi = kin.joint_limits.T
    laws = {0: kin.pitch_law, 2: kin.main_law, 3: kin.jib_law}
    for q in gen.uniform(lo, hi, (300, 5)):
        c, rates = kin.cylinder_state(q)
        for i, law in laws.items():
            assert np.abs(np.array(law.length_rate(q[i])) - [c[i], rates[i]]).max() < 1e-14
        back = kin.to_joints(c)
        assert abs(back[0] - kin.pitch_law.angle_one(c[0], kin._mid[0])) < 1e-14
        assert abs(back[3] - kin.jib_law.angle_one(c[3], kin._psi_mid, kin._mid[3])) < 1e-14
        reach = gen.uniform(0, 0.3, 5)
        slowest = kin.min_cylinder_rates(q, reach)
        for i, law in laws.items():
            a, b = kin.joint_limits[i]
            ref = min(abs(law.length_rate(min(max(x, a), b))[1])
                      for x in (q[i] - reach[i], q[i], q[i] + reach[i]))
            assert abs(slowest[i] - ref) < 1e-14
        assert slowest[1] == slowest[4] == 1.0


def _mission(out: Path, env: dict[str, str]) -> tuple[dict[str, np.ndarray], list]:
    """The first 7 s of the kinematic mission run by ``cosim run`` in a process with ``env``
    added: its joints' and head's signals and its events."""
    import pyarrow.parquet as pq

    subprocess.run([sys.executable, "-m", "cosim", "run", "--fidelity", "kinematic",
                    "--set", "simulation.stop_time=7", "--no-plots", "--quiet", "--out",
                    str(out)], env={**os.environ, **env}, check=False)  # exit 5: incomplete
    table = pq.read_table(out / "signals.parquet")
    signals = {name: table.column(name).to_numpy() for name in table.column_names
               if name.startswith(("time", "boom.q", "boom.head_"))}
    return signals, json.loads((out / "events.json").read_text())


@pytest.mark.timeout(300)
def test_kinematic_mission_compiled_equals_the_kernels_run_as_python(tmp_path: Path) -> None:
    """The kinematic mission's first 7 s (the approach, the laser's final approach, the
    capture) with the kernels compiled and with the same kernels run as plain Python
    (``NUMBA_DISABLE_JIT=1``): joints within 1e-12 rad (m), the head within 1e-9 m, the same
    events."""
    compiled, events = _mission(tmp_path / "compiled", {})
    python, python_events = _mission(tmp_path / "python", {"NUMBA_DISABLE_JIT": "1"})
    assert compiled.keys() == python.keys() and len(compiled) == 9
    assert np.array_equal(compiled["time [s]"], python["time [s]"])
    for name, values in compiled.items():
        assert np.abs(values - python[name]).max() < (1e-12 if ".q" in name else 1e-9), name
    assert events == python_events and any(e["kind"] == "capture" for e in events)


def test_pairwise_sum_is_numpys_sum_bit_for_bit() -> None:
    from cosim.jit import pairwise_sum

    rng = np.random.default_rng(3)
    for n in [*range(1, 140), 255, 256, 257, 1000, 4099]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-4, 4, n)
        lo = int(rng.integers(0, min(3, n)))
        assert pairwise_sum(a, lo, n - lo) == float(a[lo:].sum())
        assert pairwise_sum(a, lo, n - lo) / (n - lo) == float(a[lo:].mean())


def test_layer_circles_match_the_numpy_segmentation_and_fits() -> None:
    """A scan of several trunks: the kernel's circles equal those of NumPy's cuts, the
    footprint's edge trim, the Python-called fits and NumPy's means, bit for bit."""
    from cosim.sensing.laser import LaserScanner
    from cosim.sensing.layer_fit import layer_circles
    from cosim.sensing.stand import Stand, Tree

    scanner = LaserScanner(sigma=0.012, divergence=0.015, spot=0.008, scan_time=0.02)
    stand = Stand([Tree(f"t{k}", 2.5 + 0.8 * k, (-1) ** k * (0.4 + 0.3 * k), 0.1 + 0.05 * k,
                        18.0) for k in range(6)])
    pose = np.eye(4)  # pitched a little: the returns' heights vary
    pose[:3, :3] = [[math.cos(0.05), 0.0, math.sin(0.05)], [0.0, 1.0, 0.0],
                    [-math.sin(0.05), 0.0, math.cos(0.05)]]
    pose[2, 3] = 1.2
    scan = scanner.scan(pose, stand, velocity=np.array([0.3, -0.2, 0.05]))
    keep = np.flatnonzero(scan.valid & (scan.points_world[:, 2] > 0.05))
    pts, t_beam = np.ascontiguousarray(scan.points_world[keep].T), scan.t_beam[keep]
    o = scan.sensor_pose[:3, 3]
    step, (div, spot) = scan.azimuth[1] - scan.azimuth[0], scan.footprint
    cuts = (np.flatnonzero((np.diff(pts, axis=1) ** 2).sum(axis=0) > 0.08**2) + 1).tolist()
    expected = []
    for a, b in zip([0, *cuts], [*cuts, pts.shape[1]], strict=True):
        dist = (np.linalg.norm(pts[:, a] - o) + np.linalg.norm(pts[:, b - 1] - o)) / 2
        trim = math.ceil(0.5 * (div * dist + spot) / (step * dist))
        cl = pts[:, a + trim:b - trim]
        if cl.shape[1] < 6:
            continue
        c, r, rms = fit_circle(cl[:2].T)
        if 0.02 <= r <= 0.75 and rms <= 0.03:
            c, r, sigma = fit_circle_ranges(cl[:2].T, o[:2], c, r)
            expected.append([*c, cl[2].mean(), r, rms, cl.shape[1], sigma,
                             t_beam[a + trim:b - trim].mean()])
    rows = np.empty((pts.shape[1] // 6 + 1, 8))
    count = layer_circles(pts, np.ascontiguousarray(t_beam), np.ascontiguousarray(o), step,
                          div, spot, 0.08, 6, 0.02, 0.75, 0.03, rows)
    assert count == len(expected) >= 3
    assert rows[:count].tolist() == expected


def test_a_first_compile_says_so_once_on_a_terminal_and_a_cached_load_says_nothing(
        tmp_path: Path) -> None:
    """A kernel compiled for the first time (an empty numba cache) tells a terminal once; a
    second process loads it from the cache silently; a pipe (a script, a test) hears
    nothing."""
    import pty

    code = "import numpy as np; from cosim.jit import lu3; lu3(np.eye(3)); lu3(2 * np.eye(3))"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def on_a_terminal() -> str:
        out = bytearray()
        pid, fd = pty.fork()
        if pid == 0:  # the child: stdout and stderr are the terminal
            os.execve(sys.executable, [sys.executable, "-c", code], env)
        while True:
            try:
                chunk = os.read(fd, 4096)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            out += chunk
        assert os.waitpid(pid, 0)[1] == 0
        return out.decode()

    first, second = on_a_terminal(), on_a_terminal()
    assert first.count("compiling its kernels") == 1
    assert "compiling" not in second
    piped = subprocess.run([sys.executable, "-c", code], env={
        **env, "NUMBA_CACHE_DIR": str(tmp_path / "other")}, capture_output=True, text=True)
    assert piped.returncode == 0 and piped.stderr == ""


@pytest.mark.parametrize("sigma, dropout", [(0.012, 0.05), (0.0, 0.0), (0.01, 0.0)])
def test_placed_returns_equal_numpys_masks_noise_and_points(sigma: float, dropout: float,
                                                             ) -> None:
    """The scan's returns: out of range -> NaN and hit -2, then noise, then drop-outs, then
    the points d r + o, equal to the same steps in NumPy bit for bit."""
    from cosim.sensing.raycast import place_returns

    gen = np.random.default_rng(5)
    n = 721
    rng0 = gen.uniform(0.0, 20.0, n)
    rng0[::50] = np.inf  # beams that hit nothing
    hit0 = gen.integers(-1, 4, n)
    d0 = gen.normal(size=(3, n))
    o = np.array([1.5, -0.3, 2.0])
    noise = gen.normal(0.0, sigma, n) if sigma else np.empty(0)
    drop = gen.random(n) if dropout else np.empty(0)
    rng, hit, d = rng0.copy(), hit0.copy(), d0.copy()
    lost = np.flatnonzero((rng > 15.0) | (rng < 0.05))
    rng[lost], hit[lost] = np.nan, -2
    if sigma:
        rng += noise
    if dropout:
        rng[drop < dropout] = np.nan
    d *= rng
    d += o[:, None]
    r2, h2, d2 = rng0.copy(), hit0.copy(), d0.copy()
    place_returns(r2, h2, d2, o, 0.05, 15.0, noise, drop, dropout)
    np.testing.assert_array_equal(r2, rng)
    np.testing.assert_array_equal(h2, hit)
    np.testing.assert_array_equal(d2, d)
    assert np.isnan(r2).sum() >= len(lost)
