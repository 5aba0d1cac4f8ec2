"""The boom's read-out map, compiled (:func:`cosim.jit.njit`): the quadratic coordinates z
of the Exudyn state and the measured vectors ``z @ map`` with their dot products
(:class:`cosim.mechanics.readout.Readout`).

The map is 97 % zeros: it travels by its columns' non-zeros (:func:`sparse_columns`), so a
read-out sums a few hundred products instead of the dense 2 x 191 x 75 one.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit


def sparse_columns(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The non-zeros of ``m`` (rows, columns) column by column: each column's start in the
    next two (columns + 1,), their row indices and their values."""
    rows, cols = np.nonzero(m.T)  # column-major: the column, then the row in it
    start = np.searchsorted(rows, np.arange(m.shape[1] + 1))
    return start.astype(np.int64), cols.astype(np.int64), np.ascontiguousarray(m.T[rows, cols])


@njit
def read_vectors(xv: np.ndarray, gather_e: np.ndarray, ref_e: np.ndarray,
                 gather_p: np.ndarray, start: np.ndarray, rows: np.ndarray,
                 values: np.ndarray, dot_a: np.ndarray, dot_b: np.ndarray, y: np.ndarray,
                 d: np.ndarray) -> None:
    """From the state ``xv`` (coordinates, then velocities): into ``y`` (2, columns) the
    measured vectors ``z @ map`` (values, then rates) of the map given by
    :func:`sparse_columns`, and into ``d`` the dot products of ``y``'s 3-vectors (rows of
    ``y`` reshaped (-1, 3)) ``dot_a[k]`` and ``dot_b[k]``. z (2, 16 bodies + 3 bodies + 1):
    per body b the products e_i e_j of its Euler parameters e (and 2 e'_i e_j of their
    rates' part tangent to the unit sphere), the centres of mass (``gather_p``) and 1; ``e``
    is ``xv[gather_e] + ref_e`` (2, bodies, 4)."""
    nb = gather_e.shape[1]
    nq = 16 * nb
    z = np.zeros((2, nq + gather_p.shape[1] + 1))
    z[0, z.shape[1] - 1] = 1.0
    e = np.empty((2, 4))
    for b in range(nb):
        for r in range(2):
            for i in range(4):
                e[r, i] = xv[gather_e[r, b, i]] + ref_e[r, b, i]
        s = e[0, 0] * e[1, 0] + e[0, 1] * e[1, 1] + e[0, 2] * e[1, 2] + e[0, 3] * e[1, 3]
        for i in range(4):  # the rates' tangent part, as in omega
            e[1, i] = (e[1, i] - e[0, i] * s) * 2.0
        for r in range(2):
            for i in range(4):
                for j in range(4):
                    z[r, 16 * b + 4 * i + j] = e[r, i] * e[0, j]
    for r in range(2):
        for k in range(gather_p.shape[1]):
            z[r, nq + k] = xv[gather_p[r, k]]
    for c in range(start.shape[0] - 1):
        for r in range(2):
            acc = 0.0
            for n in range(start[c], start[c + 1]):
                acc += z[r, rows[n]] * values[n]
            y[r, c] = acc
    flat = y.reshape(-1)
    for k in range(dot_a.shape[0]):
        a, b = 3 * dot_a[k], 3 * dot_b[k]
        d[k] = flat[a] * flat[b] + flat[a + 1] * flat[b + 1] + flat[a + 2] * flat[b + 2]


@njit
def _wrap_near(angle: float, centre: float) -> float:
    """``cosim.kinematics.linkage.wrap_near_one``: ``angle`` (rad) within pi of ``centre``."""
    return centre + (angle - centre + math.pi) % (2.0 * math.pi) - math.pi


@njit
def _spans(xv: np.ndarray, gather_e: np.ndarray, ref_e: np.ndarray, gather_p: np.ndarray,
           start: np.ndarray, rows: np.ndarray, values: np.ndarray, dot_a: np.ndarray,
           dot_b: np.ndarray, layout: np.ndarray, out: np.ndarray,
           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`read_vectors`' vectors and dot products, returned, and from them the four
    cylinders' lengths (m) and rates (m/s) into their actuator slots (``layout``) of
    ``out``."""
    y, d = np.empty((2, start.shape[0] - 1)), np.empty(dot_a.shape[0])
    read_vectors(xv, gather_e, ref_e, gather_p, start, rows, values, dot_a, dot_b, y, d)
    for j in range(4):
        slot = layout[j]
        length = math.sqrt(d[j])
        out[slot] = length
        out[5 + slot] = d[4 + j] / length
    return y, d


@njit
def read_out(xv: np.ndarray, gather_e: np.ndarray, ref_e: np.ndarray, gather_p: np.ndarray,
             start: np.ndarray, rows: np.ndarray, values: np.ndarray, dot_a: np.ndarray,
             dot_b: np.ndarray, layout: np.ndarray, offsets: np.ndarray, q_last: np.ndarray,
             out: np.ndarray) -> None:
    """All 23 measurements of :meth:`cosim.mechanics.readout.Readout.readout` into ``out``
    from :func:`read_vectors`' vectors and dot products: the cylinders' lengths (the
    square roots of their spans' squares) and rates, the joint angles from their frames'
    axes (each within pi of ``q_last``), d5, the head's centre, swing angles and velocity.
    ``layout``: the cylinders' actuator slots (4,), then the rows of the head's centre and of
    its rate in the vectors; ``offsets``: the D-H angle offsets of theta1..theta4 (4,), d5's
    offset and the extension cylinder's (m)."""
    y, d = _spans(xv, gather_e, ref_e, gather_p, start, rows, values, dot_a, dot_b, layout,
                  out)
    for j in range(4):
        out[10 + j] = _wrap_near(math.atan2(d[12 + j], d[8 + j]) - offsets[j], q_last[j])
    out[14] = d[16] - offsets[4]
    out[4] -= offsets[5]
    out[1], out[6] = out[11], d[17]
    n_ex = math.sqrt(d[18])
    flat = y.reshape(-1)
    head, head_rate = 3 * layout[4], 3 * layout[5]
    for a in range(3):
        out[15 + a] = flat[head + a]
        out[20 + a] = flat[head_rate + a]
    out[18] = math.atan2(-d[20] / n_ex, d[21])
    out[19] = math.atan2(d[19] / n_ex, d[21])


@njit
def read_actuators(xv: np.ndarray, gather_e: np.ndarray, ref_e: np.ndarray,
                   gather_p: np.ndarray, start: np.ndarray, rows: np.ndarray,
                   values: np.ndarray, dot_a: np.ndarray, dot_b: np.ndarray,
                   layout: np.ndarray, offsets: np.ndarray, q_last: np.ndarray,
                   out: np.ndarray) -> None:
    """The actuators' values and rates (10,) of :func:`read_out` into ``out`` from the
    actuators' map alone (its vectors: the four cylinder spans, the column's and pitch
    frame's axes of the slew angle, the slew rate)."""
    _, d = _spans(xv, gather_e, ref_e, gather_p, start, rows, values, dot_a, dot_b, layout,
                  out)
    out[4] -= offsets[5]
    out[1] = _wrap_near(math.atan2(d[9], d[8]) - offsets[1], q_last[1])
    out[6] = d[10]
