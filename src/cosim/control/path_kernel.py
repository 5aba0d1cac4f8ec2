"""A tip path's sample and one period of following it, compiled (:func:`cosim.jit.njit`):
:meth:`cosim.control.paths.Path.sample` of a straight line or an arc from its
:attr:`~cosim.control.paths.Path.kernel_params`, in the same operations, and the period of
:class:`cosim.control.planner.PathFollower` on it (:func:`cosim.kinematics.step_kernel.
path_step`)."""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit
from cosim.kinematics.step_kernel import Q_HI, Q_LO, path_step

#: the kinds of :attr:`~cosim.control.paths.Path.kernel_params` (its first entry)
STRAIGHT, ARC = 0.0, 1.0


@njit
def path_sample(path: np.ndarray, t: float, p: np.ndarray, v: np.ndarray) -> None:
    """Into ``p`` (3,) the point (m) and into ``v`` (3,) the velocity (m/s) at time ``t``
    (s) of the path ``path`` (kind, length L in m, vel in m/s, acc in m/s^2, duration T in
    s, then a straight line's start, end - start and unit tangent, or an arc's start
    azimuth in rad, start height, centre x, y and radius in m, swept angle in rad and rise
    dz in m)."""
    L, vel, a, T = path[1], path[2], path[3], path[4]
    vmax = min(vel, math.sqrt(L * a))  # the trapezoidal speed profile: arc length l, speed
    ta = vmax / a
    if t <= 0:
        l, sp = 0.0, 0.0
    elif t >= T:
        l, sp = L, 0.0
    elif t < ta:
        l, sp = 0.5 * a * t * t, a * t
    elif t > T - ta:
        r = T - t
        l, sp = L - 0.5 * a * r * r, a * r
    else:
        l, sp = 0.5 * a * ta * ta + vmax * (t - ta), vmax
    f = l / L if L > 0 else 0.0
    if path[0] == STRAIGHT:
        for i in range(3):
            p[i] = path[5 + i] + path[8 + i] * f
            v[i] = sp * path[11 + i]
        return
    phi0, z0, cx, cy, radius, angle, dz = path[5], path[6], path[7], path[8], path[9], \
        path[10], path[11]
    phi = phi0 + angle * f
    p[0], p[1], p[2] = cx + radius * math.cos(phi), cy + radius * math.sin(phi), z0 + dz * f
    tx, ty = -math.sin(phi) * radius * angle, math.cos(phi) * radius * angle
    n = math.sqrt(tx * tx + ty * ty + dz * dz)
    if n > 0:
        v[0], v[1], v[2] = sp * (tx / n), sp * (ty / n), sp * (dz / n)
    else:
        v[0], v[1], v[2] = 0.0, 0.0, 0.0


@njit
def follow_step(path: np.ndarray, t: float, q: np.ndarray, k_p: float, dt: float,
                free: np.ndarray, damping: float, par: np.ndarray, chain: np.ndarray,
                frames: np.ndarray, linkage: np.ndarray, qdot: np.ndarray,
                q_new: np.ndarray) -> tuple[int, float]:
    """:func:`~cosim.kinematics.step_kernel.path_step` at the path's sample at ``t`` (s)."""
    p_ref, v_ref = np.empty(3), np.empty(3)
    path_sample(path, t, p_ref, v_ref)
    return path_step(q, p_ref, v_ref, k_p, dt, free, damping, par, chain, frames, linkage,
                     qdot, q_new)


def load_follow_step(par: np.ndarray, chain: np.ndarray, linkage: np.ndarray) -> None:
    """:func:`follow_step` called once on scratch arrays (a point of a straight line at the
    middle of the joint range; nothing kept), so that numba loads (or compiles) it before a
    run."""
    q = 0.5 * (par[Q_LO] + par[Q_HI])
    line = np.array([STRAIGHT, 1.0, 0.5, 0.5, 3.0, *np.zeros(3), 1.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    follow_step(line, 0.1, q, 1.0, 0.01, np.arange(1, 5), 0.01, par, chain,
                np.empty((7, 4, 4)), linkage, np.empty(5), np.empty(5))
