"""The controller's inner loop for one control period, compiled (:func:`cosim.jit.njit`): the
cylinder variables of the desired and the measured joints, each valve's rate limit and the
PIDs (:class:`cosim.control.controller.BoomController`), in the Python code's operations and
order."""

from __future__ import annotations

import numpy as np

from cosim.control.pid_kernel import pid_step
from cosim.jit import njit
from cosim.kinematics.linkage_kernels import cylinders_rates, min_rates
from cosim.kinematics.step_kernel import pose_frames

#: rows of :func:`inner_loop`'s ``par``
RATE_LIMIT, LAG, K_V = range(3)


@njit
def measure_joints(q_in: np.ndarray, limits: np.ndarray, par: np.ndarray, chain: np.ndarray,
                   frames: np.ndarray, q: np.ndarray, tip: np.ndarray) -> bool:
    """Into ``q`` (5,): the encoders ``q_in`` (5,) clipped to the joint ranges ``limits``
    (5, 2) (a NaN stays, as in NumPy's minimum and maximum); into ``tip`` (3,) the hanging
    point's position (m) at them (:func:`~cosim.kinematics.step_kernel.pose_frames` with
    ``par`` and ``chain``, into the scratch ``frames``). False (no tip) where a joint is
    not finite."""
    for i in range(5):
        v = q_in[i]
        if limits[i, 0] > v:
            v = limits[i, 0]
        if limits[i, 1] < v:
            v = limits[i, 1]
        q[i] = v
    if not pose_frames(q, par, chain, frames):
        return False
    for i in range(3):
        tip[i] = frames[6, i, 3]
    return True


@njit
def inner_loop(q: np.ndarray, q_des: np.ndarray, qdot: np.ndarray, h: float,
               par: np.ndarray, bounds: np.ndarray, linkage: np.ndarray, limits: np.ndarray,
               gains: np.ndarray, pid_state: np.ndarray, started: bool, work: np.ndarray,
               u_max: np.ndarray, out: np.ndarray) -> bool:
    """One period ``h`` (s) of the inner loop at the measured joints ``q`` (5,) for the
    desired joints ``q_des`` (5,) and rates ``qdot`` (5,): into ``out[:5]`` the valve
    commands (1), into ``out[5:10]`` ``q_des``, into ``u_max`` (5,) each command's bound.

    A valve's bound is the command whose no-load speed K_v u is its joint's rate limit near
    ``q``: the smallest dc/dq within the travel at the limit, either way, over the period and
    the actuator's lag 2 zeta_h / omega_h (the spool follows the command that late, so the
    joint has moved on that far), at most 1. The PID's correction, whose integral keeps the
    lag it learnt while the planner accelerated, then cannot drive a joint past the limit the
    planner's rates keep. The PIDs (:func:`~cosim.control.pid_kernel.pid_step`, ``gains``,
    ``pid_state`` updated) act on the cylinder variables' error with the feedforward
    dc/dq(q_des) ``qdot``. ``par`` (3, 5): the joints' rate limits, the lags (s) and K_v;
    ``bounds`` (2, 5) the joints' checked range, ``limits`` (5, 2) their range, ``linkage``
    :func:`~cosim.kinematics.linkage_kernels.pack`'s, ``work`` (8, 5) a scratch. False
    (nothing written) where ``q`` or ``q_des`` is outside ``bounds`` or not finite."""
    for i in range(5):
        if not (bounds[0, i] <= q_des[i] <= bounds[1, i] and bounds[0, i] <= q[i] <= bounds[1, i]):
            return False
    c_des, r_des, c_meas, r_meas = work[0], work[1], work[2], work[3]
    reach, slowest, e, rate_ref = work[4], work[5], work[6], work[7]
    cylinders_rates(linkage, q_des, c_des, r_des)
    cylinders_rates(linkage, q, c_meas, r_meas)
    for i in range(5):
        reach[i] = par[RATE_LIMIT, i] * (h + par[LAG, i])
    min_rates(linkage, q, reach, limits, r_meas, slowest)
    for i in range(5):
        v = slowest[i] * par[RATE_LIMIT, i] / par[K_V, i]
        u_max[i] = 1.0 if v > 1.0 else v  # (NumPy's minimum: a NaN stays)
        e[i] = c_des[i] - c_meas[i]
        rate_ref[i] = r_des[i] * qdot[i]
        out[5 + i] = q_des[i]
    pid_step(gains, pid_state, started, e, h, rate_ref, u_max, out[:5])
    return True


@njit
def force_feedback(F: np.ndarray, k: np.ndarray, h: float, tau_hp: float, omega_h: np.ndarray,
                   K_v: np.ndarray, started: bool, F_lp: np.ndarray, u_max: np.ndarray,
                   out: np.ndarray) -> None:
    """One period ``h`` (s) of the valves' high-pass filtered force feedback on the commands
    ``out[:5]`` (1): the actuator forces ``F`` (5,; N, N m) low-passed with ``tau_hp`` (s)
    into ``F_lp`` (from ``F`` itself where not ``started``), each command less
    ``omega_h / (K_v k) (F - F_lp)`` with the locked stiffness ``k`` (5,; N/m, N m/rad; none
    where it is not positive or ``omega_h`` (rad/s) is 0), kept within ``u_max`` (5,), in
    the Python code's operations and order (its ``min`` and ``max``)."""
    for i in range(5):
        f = F[i]
        lp = F_lp[i] if started else f
        lp = lp + (f - lp) * h / (tau_hp + h)
        F_lp[i] = lp
        k_i = k[i]
        gain = omega_h[i] / (K_v[i] * (1e-9 if 1e-9 > k_i else k_i)) if k_i > 0 else 0.0
        v = out[i] - gain * (f - lp)
        m = u_max[i]
        if -m > v:
            v = -m
        out[i] = m if m < v else v
