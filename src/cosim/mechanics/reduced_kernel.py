"""The reduced boom's per-step arithmetic, compiled (:func:`cosim.jit.njit`): the interface
model of a macro step, the joint springs, the joint forces before every solver step
(:class:`cosim.mechanics.reduced.ReducedBoomModel`) and the jib links' mass matrix and
generalized force (:class:`cosim.mechanics.linkage_inertia.LinkageInertia`).

The macro step's interface terms travel as one array ``w`` (5, 5): its rows are, by actuator,
the push (N, N m), the force rate (N/s, N m/s), the stiffness k (N/m, N m/rad), the damping d
(N s/m, N m s/rad) and the cylinder rate r = dc/dq of the macro step's start (m/rad or 1).
The first four kernels compute what the plain-float code before them did, in the same order
(bit for bit); the links' terms sum their products in another order than NumPy's BLAS did
(the last bits; ``tests/test_kernels.py``).
"""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit
from cosim.kinematics.linkage_kernels import cylinders_rates

#: rows of the interface terms ``w``
PUSH, RATE, K, D, R_MACRO = range(5)


@njit
def interface_start(force: np.ndarray, k: np.ndarray, s0: np.ndarray, d: np.ndarray,
                    s_dot0: np.ndarray, force_rate: np.ndarray, w: np.ndarray) -> bool:
    """A macro step's interface model into ``w``: push ``force + k s0 + d s_dot0``, the
    force rate, k and d (all (5,)); whether k or d changed."""
    changed = False
    for i in range(5):
        w[PUSH, i] = force[i] + k[i] * s0[i] + d[i] * s_dot0[i]
        w[RATE, i] = force_rate[i]
        if k[i] != w[K, i] or d[i] != w[D, i]:
            changed = True
        w[K, i], w[D, i] = k[i], d[i]
    return changed


@njit
def joint_springs(w: np.ndarray, rates: np.ndarray, pin: np.ndarray, joint_damping: float,
                  pin_ratio2: float, P: np.ndarray, D_out: np.ndarray) -> None:
    """The tree's joint P (8,) and D (8,): k r^2 and the pin friction ``pin`` (8,) plus
    d r^2, the jib's with the linkage pins' friction ``joint_damping (1 + pin_ratio2)``,
    with the cylinder rates ``rates`` (5,) of the macro step's start (kept in ``w``)."""
    for i in range(8):
        P[i], D_out[i] = 0.0, pin[i]
    for i in range(5):
        r = rates[i]
        w[R_MACRO, i] = r
        x = r * r
        P[i] = w[K, i] * x
        D_out[i] += w[D, i] * x
    D_out[3] = w[D, 3] * (rates[3] * rates[3]) + joint_damping * (1.0 + pin_ratio2)


@njit
def joint_cylinders(p: np.ndarray, x: np.ndarray, v: np.ndarray, q0: np.ndarray,
                    c: np.ndarray, r: np.ndarray, s_dot: np.ndarray) -> bool:
    """Into ``c``, ``r`` and ``s_dot`` (5,) the cylinder variables (m, rad), their rates
    dc/dq and the actuators' rates r v (m/s, rad/s) at the tree's coordinates ``x`` (from
    ``q0``) and rates ``v`` by the linkage ``p``; False where it cannot be assembled."""
    q = np.empty(5)
    for i in range(5):
        q[i] = x[i] + q0[i]
    cylinders_rates(p, q, c, r)
    for i in range(5):
        s_dot[i] = r[i] * v[i]
    return math.isfinite(c[0] + c[2] + c[3])


@njit
def joint_forces(p: np.ndarray, x: np.ndarray, v: np.ndarray, q0: np.ndarray, h: float,
                 tau: float, w: np.ndarray, f: np.ndarray, x_p: np.ndarray) -> bool:
    """Before a solver step of ``h`` (s) at ``tau`` (s) into the macro step, from the tree's
    coordinates ``x`` (from ``q0``) and rates ``v``: into ``x_p`` the predicted end
    x + h v of the boom joints and into ``f`` the joint forces r (push + rate tau - k c) -
    d (r^2 - r_macro^2) v with c, r of the linkage ``p`` there
    (:func:`cosim.kinematics.linkage_kernels.cylinders_rates`); False where the linkage cannot
    be assembled there."""
    q, c, r = np.empty(5), np.empty(5), np.empty(5)
    for i in range(5):
        x_p[i] = x[i] + h * v[i]
        q[i] = x_p[i] + q0[i]
    cylinders_rates(p, q, c, r)
    if not math.isfinite(c[0] + c[2] + c[3]):
        return False
    for i in range(5):
        ri, rm = r[i], w[R_MACRO, i]
        f[i] = (ri * (w[PUSH, i] + w[RATE, i] * tau - w[K, i] * c[i])
                - w[D, i] * (ri * ri - rm * rm) * v[i])
    return True


@njit
def moved(x: np.ndarray, v: np.ndarray, x_last: np.ndarray, v_last: np.ndarray,
          pose_change: float, rate_change: float) -> bool:
    """Whether a boom joint (the first five of ``x``) moved by more than ``pose_change``
    since ``x_last`` or its rate by more than ``rate_change`` since ``v_last``."""
    for i in range(5):
        if not (abs(x[i] - x_last[i]) <= pose_change and abs(v[i] - v_last[i]) <= rate_change):
            return True
    return False


@njit
def linkage_terms(r: np.ndarray, r_rate: np.ndarray, angle: np.ndarray,
                  angle_rate: np.ndarray, frame3: np.ndarray, axes: np.ndarray,
                  origins: np.ndarray, q_dot: np.ndarray, mass: np.ndarray,
                  inertia: np.ndarray, gravity: np.ndarray, A_last: np.ndarray, dt: float,
                  A: np.ndarray, M: np.ndarray, force_out: np.ndarray) -> None:
    """The two jib links' Jacobians into ``A`` (12, 5) (per link the rows of J_v, then
    J_w), the mass matrix A^T W A into ``M`` (5, 5) and the generalized force A^T force
    into ``force_out`` (5,) (weight, gyroscopic torques and, where ``dt`` > 0, the velocity
    products -W (A - A_last) q_dot / dt) of :meth:`LinkageInertia.terms`; ``r``, ``r_rate``,
    ``angle``, ``angle_rate``: :meth:`LinkageInertia.planar`; W: per link m I and its inertia
    ``inertia[k]`` (link frame) turned into the world."""
    R3 = frame3[:3, :3]
    for i in range(12):
        for j in range(5):
            A[i, j] = 0.0
    Iw = np.empty((2, 3, 3))
    Rk, tmp = np.empty((3, 3)), np.empty((3, 3))
    for k in range(2):
        p = np.empty(3)
        for a in range(3):
            p[a] = r[k, 0] * R3[a, 0] + r[k, 1] * R3[a, 1] + r[k, 2] * R3[a, 2] + frame3[a, 3]
        for j in range(3):
            ax = axes[j]
            dx, dy, dz = p[0] - origins[j, 0], p[1] - origins[j, 1], p[2] - origins[j, 2]
            A[6 * k, j] = ax[1] * dz - ax[2] * dy
            A[6 * k + 1, j] = ax[2] * dx - ax[0] * dz
            A[6 * k + 2, j] = ax[0] * dy - ax[1] * dx
            for a in range(3):
                A[6 * k + 3 + a, j] = ax[a]
        for a in range(3):
            A[6 * k + a, 3] = (r_rate[k, 0] * R3[a, 0] + r_rate[k, 1] * R3[a, 1]
                               + r_rate[k, 2] * R3[a, 2])
            A[6 * k + 3 + a, 3] = angle_rate[k] * R3[a, 2]
        c, s = math.cos(angle[k]), math.sin(angle[k])
        for a in range(3):  # R = R3 Rz(angle)
            Rk[a, 0] = R3[a, 0] * c + R3[a, 1] * s
            Rk[a, 1] = -R3[a, 0] * s + R3[a, 1] * c
            Rk[a, 2] = R3[a, 2]
        for a in range(3):
            for b in range(3):
                tmp[a, b] = (Rk[a, 0] * inertia[k, 0, b] + Rk[a, 1] * inertia[k, 1, b]
                             + Rk[a, 2] * inertia[k, 2, b])
        for a in range(3):
            for b in range(3):
                Iw[k, a, b] = tmp[a, 0] * Rk[b, 0] + tmp[a, 1] * Rk[b, 1] + tmp[a, 2] * Rk[b, 2]
    force = np.empty(12)
    for k in range(2):
        w = np.zeros(3)
        for a in range(3):
            for j in range(5):
                w[a] += A[6 * k + 3 + a, j] * q_dot[j]
        lx = Iw[k, 0, 0] * w[0] + Iw[k, 0, 1] * w[1] + Iw[k, 0, 2] * w[2]
        ly = Iw[k, 1, 0] * w[0] + Iw[k, 1, 1] * w[1] + Iw[k, 1, 2] * w[2]
        lz = Iw[k, 2, 0] * w[0] + Iw[k, 2, 1] * w[1] + Iw[k, 2, 2] * w[2]
        for a in range(3):
            force[6 * k + a] = mass[k] * gravity[a]
        force[6 * k + 3] = w[2] * ly - w[1] * lz
        force[6 * k + 4] = w[0] * lz - w[2] * lx
        force[6 * k + 5] = w[1] * lx - w[0] * ly
        if dt > 0.0:
            dA = np.zeros(6)
            for i in range(6):
                for j in range(5):
                    dA[i] += (A[6 * k + i, j] - A_last[6 * k + i, j]) * q_dot[j]
            for a in range(3):
                force[6 * k + a] -= mass[k] * dA[a] / dt
                force[6 * k + 3 + a] -= (Iw[k, a, 0] * dA[3] + Iw[k, a, 1] * dA[4]
                                         + Iw[k, a, 2] * dA[5]) / dt
    for i in range(5):
        acc = 0.0
        for n in range(12):
            acc += A[n, i] * force[n]
        force_out[i] = acc
        for j in range(5):
            acc = 0.0
            for k in range(2):
                for a in range(3):
                    acc += mass[k] * A[6 * k + a, i] * A[6 * k + a, j]
                    for b in range(3):
                        acc += A[6 * k + 3 + a, i] * Iw[k, a, b] * A[6 * k + 3 + b, j]
            M[i, j] = acc
