"""One control period of the outer loop's joint step, compiled (:func:`cosim.jit.njit`): the
hanging point of the desired joints, the damped least-squares rates for a velocity of it,
limited by one factor to the joints' rate limits (:meth:`BoomKinematics.rates
<cosim.kinematics.boom.BoomKinematics.rates>` and :meth:`~cosim.kinematics.boom.
BoomKinematics.limit_rates`), the joints integrated over the period and checked against
the joint and cylinder ranges: what :class:`cosim.control.planner.CapturePlanner` and
:class:`~cosim.control.planner.PathFollower` do per period, in the same formulas
(``tests/test_kernels.py`` holds them to the Python path).

The kinematics travel as :func:`step_params`'s arrays; a kernel returns :data:`OK` or why it
did not step (the Python path then names the limit in its error)."""

from __future__ import annotations

import math

import numpy as np

from cosim.jit import njit
from cosim.kinematics.chain import damped_rates, dh_frames
from cosim.kinematics.linkage_kernels import cylinders_rates

#: rows of :func:`step_params`'s parameters: the D-H offsets, the revolute flags, the joints'
#: rate limits, their range, their checked range (the range widened by 1e-9 relative) and
#: the cylinders' checked range
THETA0, REVOLUTE, RATE_LIMIT, Q_LO, Q_HI, QB_LO, QB_HI, CB_LO, CB_HI = range(9)
#: what a kernel did: stepped; arrived (:func:`capture_step`); the desired joints outside
#: their checked range; a velocity or rate not finite; a new joint outside its range; a
#: cylinder outside its checked range
OK, ARRIVED, BAD_POSE, NOT_FINITE, JOINT_RANGE, CYLINDER_RANGE = range(6)


def step_params(kin: object) -> tuple[np.ndarray, np.ndarray]:
    """The parameters (9, 5; rows :data:`THETA0` ...) and the D-H chain (7, 4, 4: the rows'
    fixed parts, the base, the tool) of a :class:`~cosim.kinematics.BoomKinematics`."""
    par = np.array([kin._theta0, kin._revolute, kin.joint_rate_limits, *kin.joint_limits.T,
                    *kin._joint_bounds, *kin._cylinder_bounds], dtype=float)
    chain = np.ascontiguousarray(np.concatenate([kin._fixed, kin.base[None], kin.tool[None]]))
    return par, chain


@njit
def pose_frames(q: np.ndarray, par: np.ndarray, chain: np.ndarray, frames: np.ndarray) -> bool:
    """Into ``frames`` (7, 4, 4) the frames of joints ``q`` (5,) (:func:`dh_frames`); False
    (nothing written) where ``q`` is outside its checked range or not finite."""
    for i in range(5):
        if not par[QB_LO, i] <= q[i] <= par[QB_HI, i]:
            return False
    dh_frames(par[THETA0], q, par[REVOLUTE], chain[:5], chain[5], chain[6], frames)
    return True


@njit
def limited_rates(v: np.ndarray, free: np.ndarray, damping: float, par: np.ndarray,
                  frames: np.ndarray, qdot: np.ndarray) -> int:
    """Into ``qdot`` (5,) the rates (rad/s, m/s) for the velocity ``v`` (3,; m/s) of the
    hanging point at the joints whose ``frames`` these are, by damped least squares
    (``damping`` m) on the ``free`` joints, scaled by one factor to the rate limits;
    :data:`NOT_FINITE` where ``v`` or a rate is not finite."""
    for i in range(3):
        if not math.isfinite(v[i]):
            return NOT_FINITE
    damped_rates(frames, free, par[REVOLUTE], damping, v, qdot)
    ratio = 0.0
    for i in range(5):
        if not math.isfinite(qdot[i]):
            return NOT_FINITE
        r = abs(qdot[i]) / par[RATE_LIMIT, i]
        if i == 0 or r > ratio:
            ratio = r
    factor = 1.0 if ratio <= 1.0 else 1.0 / ratio
    for i in range(5):
        qdot[i] = qdot[i] * factor
    return OK


@njit
def rate_step(q: np.ndarray, v: np.ndarray, dt: float, free: np.ndarray, damping: float,
              par: np.ndarray, frames: np.ndarray, linkage: np.ndarray, qdot: np.ndarray,
              q_new: np.ndarray) -> int:
    """Into ``qdot`` (5,) the rates of :func:`limited_rates` for the velocity ``v`` (3,;
    m/s) of the hanging point at joints ``q`` (5,; ``frames`` theirs); into ``q_new`` (5,)
    ``q + qdot dt``; :data:`OK` if that is within the joint range and its cylinders
    (``linkage``) within theirs."""
    done = limited_rates(v, free, damping, par, frames, qdot)
    if done != OK:
        return done
    for i in range(5):
        q_new[i] = q[i] + qdot[i] * dt
        if q_new[i] < par[Q_LO, i] or q_new[i] > par[Q_HI, i]:
            return JOINT_RANGE
    c, rates = np.empty(5), np.empty(5)
    cylinders_rates(linkage, q_new, c, rates)
    for i in range(5):
        if not par[CB_LO, i] <= c[i] <= par[CB_HI, i]:
            return CYLINDER_RANGE
    return OK


@njit
def pose_rates(q: np.ndarray, v: np.ndarray, free: np.ndarray, damping: float,
               par: np.ndarray, chain: np.ndarray, frames: np.ndarray,
               qdot: np.ndarray) -> int:
    """Into ``qdot`` (5,) the rates of :func:`limited_rates` for the velocity ``v`` (3,;
    m/s) of the hanging point at joints ``q`` (5,): :meth:`BoomKinematics.rates
    <cosim.kinematics.boom.BoomKinematics.rates>` (damped, position only) then
    :meth:`~cosim.kinematics.boom.BoomKinematics.limit_rates`; :data:`BAD_POSE` where
    ``q`` is outside its checked range."""
    if not pose_frames(q, par, chain, frames):
        return BAD_POSE
    return limited_rates(v, free, damping, par, frames, qdot)


@njit
def capture_step(q: np.ndarray, target: np.ndarray, speed: float, vel: float, acc: float,
                 tol: float, dt: float, free: np.ndarray, damping: float, par: np.ndarray,
                 chain: np.ndarray, frames: np.ndarray, linkage: np.ndarray,
                 qdot: np.ndarray, q_new: np.ndarray) -> tuple[int, float]:
    """One period ``dt`` (s) of the straight approach of the hanging point at joints ``q``
    (5,) to ``target`` (3,; m) at ``speed`` (m/s): :data:`ARRIVED` within ``tol`` (m); else
    the speed ramped by ``acc`` (m/s^2) up to ``vel`` (m/s) and down so that the point can
    stop within the distance, the rates and joints of :func:`rate_step` for it. Returns
    what it did and the new speed (m/s)."""
    if not pose_frames(q, par, chain, frames):
        return BAD_POSE, speed
    e = np.empty(3)
    for i in range(3):
        e[i] = target[i] - frames[6, i, 3]
    dist = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    if dist < tol:
        return ARRIVED, 0.0
    speed = min(vel, speed + acc * dt, math.sqrt(2.0 * acc * dist), dist / dt)
    v = np.empty(3)
    for i in range(3):
        v[i] = speed * e[i] / dist
    return rate_step(q, v, dt, free, damping, par, frames, linkage, qdot, q_new), speed


@njit
def path_step(q: np.ndarray, p_ref: np.ndarray, v_ref: np.ndarray, k_p: float, dt: float,
              free: np.ndarray, damping: float, par: np.ndarray, chain: np.ndarray,
              frames: np.ndarray, linkage: np.ndarray, qdot: np.ndarray,
              q_new: np.ndarray) -> tuple[int, float]:
    """One period ``dt`` (s) along a path: the rates and joints of :func:`rate_step` at
    joints ``q`` (5,) for the path's velocity ``v_ref`` (3,; m/s) plus ``k_p`` (1/s) times
    the hanging point's offset from the path's point ``p_ref`` (3,; m). Returns what it did
    and that offset's length (m)."""
    if not pose_frames(q, par, chain, frames):
        return BAD_POSE, math.nan
    d, v = np.empty(3), np.empty(3)
    for i in range(3):
        d[i] = p_ref[i] - frames[6, i, 3]
        v[i] = v_ref[i] + k_p * d[i]
    dist = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    return rate_step(q, v, dt, free, damping, par, frames, linkage, qdot, q_new), dist


def load_capture_step(par: np.ndarray, chain: np.ndarray, linkage: np.ndarray) -> None:
    """:func:`capture_step` called once on scratch arrays (the middle of the joint range;
    nothing kept), so that numba loads (or compiles) it before a run, not in its first
    control periods."""
    q = 0.5 * (par[Q_LO] + par[Q_HI])
    capture_step(q, np.zeros(3), 0.0, 0.5, 0.5, 0.01, 0.01, np.arange(1, 5), 0.01, par, chain,
                 np.empty((7, 4, 4)), linkage, np.empty(5), np.empty(5))
    pose_rates(q, np.zeros(3), np.arange(1, 5), 0.01, par, chain, np.empty((7, 4, 4)),
               np.empty(5))
