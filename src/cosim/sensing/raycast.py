"""The laser's ray casting, compiled (:func:`cosim.jit.njit`): a whole scan's beams
(:func:`cast_scan`: their directions and origins in {0}, each ray's first hit on the ground
plane or on a stand's trunks, finite cylinders, and a beam's echo from its centre and edge
rays).

The loops visit each (ray, trunk) pair once and keep the nearest entry, as the NumPy
broadcast over all pairs did (the same formulas, products summed in the same order), without
its (trunks, 3, rays) temporaries; a trunk whose nearest point lies beyond the scanner's
range from every ray's origin is skipped.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit


@njit
def first_hits(o: np.ndarray, d: np.ndarray, ground_z: float, cylinders: np.ndarray,
               ids: np.ndarray, near: np.ndarray, rng: np.ndarray, hit: np.ndarray) -> None:
    """Each ray ``o[:, i] + t d[:, i]`` (``o``, ``d`` (3, n), ``d`` unit, {0}; t > 0 in m):
    the distance to its first hit into ``rng`` (n,; inf: none) and what it hit into ``hit``
    (n,; -1 the ground plane ``z = ground_z``, ``ids[k]`` the trunk of row k of
    ``cylinders`` where ``near[k]``, -2 none). ``cylinders`` (k, 8): base x, y, z (m),
    radius (m), height along the axis (m), unit axis x, y, z. Of equally near hits the
    last trunk's counts, and a trunk's over the ground."""
    n = o.shape[1]
    for i in range(n):
        ox, oy, oz = o[0, i], o[1, i], o[2, i]
        dx, dy, dz = d[0, i], d[1, i], d[2, i]
        best, what = math.inf, -2
        if dz * (ground_z - oz) > 0:
            best, what = (ground_z - oz) / dz, -1
        for k in range(cylinders.shape[0]):
            if not near[k]:
                continue
            ax, ay, az = cylinders[k, 5], cylinders[k, 6], cylinders[k, 7]
            wx, wy, wz = ox - cylinders[k, 0], oy - cylinders[k, 1], oz - cylinders[k, 2]
            wa = ax * wx + ay * wy + az * wz  # along the axis, base to ray origin
            px, py, pz = wx - wa * ax, wy - wa * ay, wz - wa * az  # normal to the axis
            # |d_p|^2 t^2 + 2 (d . w_p) t + |w_p|^2 - r^2 = 0, |d_p|^2 = 1 - (d . a)^2
            da = ax * dx + ay * dy + az * dz
            dw = px * dx + py * dy + pz * dz
            a2 = 1.0 - da * da
            r = cylinders[k, 3]
            q = dw * dw - a2 * ((px * px + py * py + pz * pz) - r * r)  # discriminant / 4
            if not (q >= 0 and a2 > 1e-12):
                continue
            t = (-dw - math.sqrt(q)) / a2
            h = wa + t * da  # entry height along the axis
            if t > 0 and 0 <= h <= cylinders[k, 4] and t <= best:
                best, what = t, ids[k]
        rng[i], hit[i] = best, what


@njit
def echo(r_all: np.ndarray, h_all: np.ndarray, rng: np.ndarray, hit: np.ndarray) -> None:
    """A beam's echo from its rays' first hits ``r_all`` (m) and ``h_all`` (rays, n): what
    the nearest ray hit (the first of equally near) into ``hit`` (n,), and into ``rng``
    (n,) the mean range of the rays that hit it with a finite range (inf: none)."""
    for i in range(r_all.shape[1]):
        first = 0
        for j in range(1, r_all.shape[0]):
            if r_all[j, i] < r_all[first, i]:
                first = j
        what = h_all[first, i]
        total, count = 0.0, 0
        for j in range(r_all.shape[0]):
            if h_all[j, i] == what and math.isfinite(r_all[j, i]):
                total += r_all[j, i]
                count += 1
        hit[i] = what
        rng[i] = total / count if count else math.inf


@njit
def _near(o: np.ndarray, cylinders: np.ndarray, lean_reach: np.ndarray, max_range: float,
          near: np.ndarray) -> None:
    """Into ``near`` (k,): the trunks whose box about the axis (radius, plus the lean's
    reach ``lean_reach`` over the height; m) comes within ``max_range`` of the rays'
    origins ``o`` (3, n) (a square about the last origin, grown by the others' spread)."""
    n = o.shape[1]
    ox, oy = o[0, n - 1], o[1, n - 1]
    spread = 0.0
    for i in range(n):
        spread = max(spread, abs(o[0, i] - ox), abs(o[1, i] - oy))
    reach = max_range + spread
    for k in range(cylinders.shape[0]):
        near[k] = max(abs(cylinders[k, 0] - ox), abs(cylinders[k, 1] - oy)) <= \
            reach + cylinders[k, 3] + lean_reach[k]


@njit
def _rotate(R: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``out = R @ v`` for ``v`` (3, n), each entry summed along k in order."""
    for i in range(v.shape[1]):
        for r in range(3):
            out[r, i] = R[r, 0] * v[0, i] + R[r, 1] * v[1, i] + R[r, 2] * v[2, i]


@njit
def cast_scan(R: np.ndarray, o: np.ndarray, velocity: np.ndarray, dirs: np.ndarray,
              t_beam: np.ndarray, edge_dirs: np.ndarray, edge_shifts: np.ndarray,
              cylinders: np.ndarray, ids: np.ndarray, lean_reach: np.ndarray, ground_z: float,
              max_range: float, rng: np.ndarray, hit: np.ndarray, d: np.ndarray) -> None:
    """One scan from a sensor at rotation ``R`` (3, 3) and position ``o`` (3,; m, {0}) at
    its end, moving at ``velocity`` (3,; m/s) while its beams swept (each ``t_beam`` (n,; s)
    before the end): into ``d`` (3, n) the beams' directions ``R dirs`` ({0}) and into
    ``rng``, ``hit`` (n,) their echoes (:func:`echo`) from the centre rays and the edge
    rays of directions ``edge_dirs`` (e, 3, n) and exit offsets ``edge_shifts`` (e, 3, n)
    in the sensor frame (e = 0: the centre rays' first hits), against the trunks
    ``cylinders`` (k, 8; :func:`first_hits`) named ``ids`` (k,) with ``lean_reach`` (k,; m)
    and the ground plane ``z = ground_z``."""
    n, rays = dirs.shape[1], 1 + edge_dirs.shape[0]
    _rotate(R, dirs, d)
    origins = np.empty((3, n))
    for i in range(n):
        for r in range(3):
            origins[r, i] = o[r] + velocity[r] * t_beam[i]
    near = np.empty(cylinders.shape[0], np.bool_)
    r_all, h_all = np.empty((rays, n)), np.empty((rays, n), np.int64)
    ray_o, ray_d = np.empty((3, n)), np.empty((3, n))
    for j in range(rays):
        if j == 0:
            _near(origins, cylinders, lean_reach, max_range, near)
            first_hits(origins, d, ground_z, cylinders, ids, near, r_all[0], h_all[0])
            continue
        _rotate(R, edge_shifts[j - 1], ray_o)
        for i in range(n):
            for r in range(3):
                ray_o[r, i] += origins[r, i]
        _rotate(R, edge_dirs[j - 1], ray_d)
        _near(ray_o, cylinders, lean_reach, max_range, near)
        first_hits(ray_o, ray_d, ground_z, cylinders, ids, near, r_all[j], h_all[j])
    if rays == 1:
        for i in range(n):
            rng[i], hit[i] = r_all[0, i], h_all[0, i]
    else:
        echo(r_all, h_all, rng, hit)


@njit
def place_returns(rng: np.ndarray, hit: np.ndarray, d: np.ndarray, o: np.ndarray,
                  min_range: float, max_range: float, noise: np.ndarray, drop: np.ndarray,
                  dropout: float) -> None:
    """The scan's measured returns from :func:`cast_scan`'s echoes: ``rng`` (n,; m) NaN and
    ``hit`` -2 (no return) beyond ``max_range`` or nearer than ``min_range``, plus the range
    ``noise`` (n,; m; none if empty), NaN where ``drop`` (n,; none if empty) is below
    ``dropout``; into ``d`` (3, n; the beams' directions) the returns' points, the direction
    times the range from ``o`` (3,; m)."""
    noisy, dropping = noise.shape[0] > 0, drop.shape[0] > 0
    for i in range(rng.shape[0]):
        r = rng[i]
        if r > max_range or r < min_range:
            r, hit[i] = np.nan, -2
        if noisy:
            r += noise[i]
        if dropping and drop[i] < dropout:
            r = np.nan
        rng[i] = r
        for c in range(3):
            d[c, i] = d[c, i] * r + o[c]
