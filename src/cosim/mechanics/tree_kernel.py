"""The reduced boom's kinematic tree in the world, compiled (:func:`cosim.jit.njit`): the
links' frames at the tree's coordinates and the read-out computed from them, in place of
reading Exudyn's markers one by one (:class:`cosim.mechanics.reduced.ReducedBoomModel`).

The tree is a chain (link i's parent is link i - 1, link 0's the world) with Exudyn's
``ObjectKinematicTree`` conventions: link i's frame is its parent's, moved by the joint
offset ``off[i]`` (parent frame) and turned by the joint transformation ``rot[i]``, then by
the joint's own motion, a rotation about or a translation along its z axis. The frames
agree with Exudyn's to the last bits (``tests/test_reduced_boom.py``).
"""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit


@njit
def link_frames(rot: np.ndarray, off: np.ndarray, prismatic: int, x: np.ndarray,
                R: np.ndarray, o: np.ndarray) -> None:
    """Into ``R`` (links, 3, 3) and ``o`` (links, 3) the world rotations and origins of the
    links at the joint coordinates ``x`` (links,) (rad; m for link ``prismatic``); ``rot``
    (links, 3, 3) and ``off`` (links, 3): the joint transformations and offsets."""
    Rp, op = np.eye(3), np.zeros(3)
    RA = np.empty((3, 3))
    for i in range(rot.shape[0]):
        for a in range(3):
            o[i, a] = op[a] + Rp[a, 0] * off[i, 0] + Rp[a, 1] * off[i, 1] + Rp[a, 2] * off[i, 2]
            for b in range(3):
                RA[a, b] = (Rp[a, 0] * rot[i, 0, b] + Rp[a, 1] * rot[i, 1, b]
                            + Rp[a, 2] * rot[i, 2, b])
        if i == prismatic:
            for a in range(3):
                o[i, a] += RA[a, 2] * x[i]
                for b in range(3):
                    R[i, a, b] = RA[a, b]
        else:
            c, s = math.cos(x[i]), math.sin(x[i])
            for a in range(3):
                R[i, a, 0] = RA[a, 0] * c + RA[a, 1] * s
                R[i, a, 1] = RA[a, 1] * c - RA[a, 0] * s
                R[i, a, 2] = RA[a, 2]
        Rp, op = R[i], o[i]


@njit
def tree_readout(rot: np.ndarray, off: np.ndarray, prismatic: int, com: np.ndarray,
                 up: np.ndarray, x: np.ndarray, v: np.ndarray, q0: np.ndarray, c: np.ndarray,
                 r: np.ndarray, out: np.ndarray) -> None:
    """The reduced boom's 23 measurements into ``out`` (as
    :meth:`cosim.mechanics.model.BoomModel.readout`) from the tree's coordinates ``x`` (from
    ``q0``) and rates ``v`` and the cylinders' variables ``c`` and rates ``r`` = dc/dq (5,):
    actuator values and rates, joints, the last link's point ``com`` (its frame; the head's
    centre of mass) and its velocity, the swing angles of the last link's z axis (the
    rotator's) about the horizontal of the shackle pin (link 5's z) and across it, ``up``
    the world's up (3,)."""
    n = rot.shape[0]
    R, o = np.empty((n, 3, 3)), np.empty((n, 3))
    link_frames(rot, off, prismatic, x, R, o)
    for i in range(5):
        out[i] = c[i]
        out[5 + i] = r[i] * v[i]
        out[10 + i] = x[i] + q0[i]
    h = n - 1
    p = np.empty(3)
    for a in range(3):
        p[a] = o[h, a] + (R[h, a, 0] * com[0] + R[h, a, 1] * com[1] + R[h, a, 2] * com[2])
        out[15 + a] = p[a]
    vel = np.zeros(3)
    for j in range(n):
        zx, zy, zz = R[j, 0, 2], R[j, 1, 2], R[j, 2, 2]
        if j == prismatic:
            vel[0] += zx * v[j]
            vel[1] += zy * v[j]
            vel[2] += zz * v[j]
        else:
            dx, dy, dz = p[0] - o[j, 0], p[1] - o[j, 1], p[2] - o[j, 2]
            vel[0] += (zy * dz - zz * dy) * v[j]
            vel[1] += (zz * dx - zx * dz) * v[j]
            vel[2] += (zx * dy - zy * dx) * v[j]
    for a in range(3):
        out[20 + a] = vel[a]
    ux, uy, uz = R[h, 0, 2], R[h, 1, 2], R[h, 2, 2]
    px, py, pz = R[5, 0, 2], R[5, 1, 2], R[5, 2, 2]
    ax, ay, az = up[0], up[1], up[2]
    along = px * ax + py * ay + pz * az
    ex, ey, ez = px - along * ax, py - along * ay, pz - along * az  # the pin, horizontal
    n_ex = math.sqrt(ex * ex + ey * ey + ez * ez)
    up_u = ux * ax + uy * ay + uz * az
    side = ux * (ay * ez - az * ey) + uy * (az * ex - ax * ez) + uz * (ax * ey - ay * ex)
    out[18] = math.atan2(-side / n_ex, up_u)  # about the pin; side: u . (up x pin)
    out[19] = math.atan2((ux * ex + uy * ey + uz * ez) / n_ex, up_u)
