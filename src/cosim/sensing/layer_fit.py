"""One scan layer's trunk circles, compiled (:func:`cosim.jit.njit`): the layer's returns cut
into clusters where consecutive returns lie more than ``gap`` apart, each cluster less its edge
returns fitted with a circle (:func:`cosim.sensing.range_fit.circle_fit`) and, where radius and
residual pass, refined on the ranges (:func:`cosim.sensing.range_fit.range_fit`), as
:func:`cosim.sensing.trunks.extract_trunks` describes. The circles' heights and beam times are
NumPy's means (:func:`cosim.jit.pairwise_sum`), so the kernel gives the circles the Python
loop gave; an edge trim is the ceiling of a distance ratio whose last bit may differ from
Python's ``math.dist``.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit, pairwise_sum
from cosim.sensing.range_fit import circle_fit, range_fit

#: columns of a circle row: centre x, y, z (m), radius (m), rms (m), points, centre
#: uncertainty (m), mean beam time (s)
CIRCLE_COLUMNS = 8


@njit
def _edge_trim(pts: np.ndarray, a: int, b: int, origin: np.ndarray, az_step: float,
               divergence: float, spot: float) -> int:
    """Returns at each end of the cluster ``pts[:, a:b]`` (m) a beam footprint covers partly:
    half the footprint (divergence x range + spot) over the beam spacing ``az_step`` (rad)
    x range, the range the mean of the two ends' from ``origin`` (m)."""
    if az_step <= 0.0 or divergence + spot == 0.0:
        return 0
    dist = 0.0
    for k in (a, b - 1):
        dx, dy, dz = pts[0, k] - origin[0], pts[1, k] - origin[1], pts[2, k] - origin[2]
        dist += math.sqrt(dx * dx + dy * dy + dz * dz)
    dist /= 2.0
    if dist <= 0.0:
        return 0
    return int(math.ceil(0.5 * (divergence * dist + spot) / (az_step * dist)))


@njit
def layer_circles(pts: np.ndarray, t_beam: np.ndarray, origin: np.ndarray, az_step: float,
                  divergence: float, spot: float, gap: float, min_points: int, r_min: float,
                  r_max: float, max_rms: float, out: np.ndarray) -> int:
    """Circles of one layer's returns ``pts`` (3, n; m, in beam order) with beam times
    ``t_beam`` (n; s) seen from the scanner at ``origin`` (3; m) into the rows of ``out``
    (at least n // min_points + 1, :data:`CIRCLE_COLUMNS`); returns their number."""
    n = pts.shape[1]
    count, a = 0, 0
    for i in range(1, n + 1):
        if i < n:
            dx, dy = pts[0, i] - pts[0, i - 1], pts[1, i] - pts[1, i - 1]
            dz = pts[2, i] - pts[2, i - 1]
            if not (dx * dx + dy * dy) + dz * dz > gap * gap:
                continue
        b = i  # the cluster a..b (less its edges) ends here
        trim = _edge_trim(pts, a, b, origin, az_step, divergence, spot)
        lo, hi = a + trim, b - trim
        a = b
        if hi - lo < min_points:
            continue
        m = hi - lo
        xy = np.empty((m, 2))
        for k in range(m):
            xy[k, 0], xy[k, 1] = pts[0, lo + k], pts[1, lo + k]
        cx, cy, r, rms = circle_fit(xy, 10)
        if not (r_min <= r <= r_max and rms <= max_rms):
            continue
        cx, cy, r, sigma = range_fit(xy, origin[0], origin[1], cx, cy, r, 3, 0.3)
        row = out[count]
        row[0], row[1], row[2] = cx, cy, pairwise_sum(pts[2], lo, m) / m
        row[3], row[4], row[5], row[6] = r, rms, m, sigma
        row[7] = pairwise_sum(t_beam, lo, m) / m
        count += 1
    return count
