"""One control period of the zero-vibration input shaper, compiled (:func:`cosim.jit.njit`):
:class:`cosim.control.servo.ZVShaper`'s step on a ring of the past plans, in the NumPy code's
operations (``tests/test_servo.py`` holds it to them)."""

from __future__ import annotations

import numpy as np

from cosim.jit import njit


@njit
def zv_step(past: np.ndarray, oldest: int, q_des: np.ndarray, qdot: np.ndarray, dt: float,
            q_out: np.ndarray, qdot_out: np.ndarray) -> int:
    """The shaped plan of this period's ``q_des`` and rates ``qdot`` into ``q_out`` and
    ``qdot_out``: half of it, half the plan of half a swing ago, the ``oldest`` row of the
    ring ``past`` (n, m), which ``q_des`` replaces; that plan's rate is the difference to the
    next row over the period ``dt`` (s). Returns the ring's new oldest row."""
    n = past.shape[0]
    nxt = oldest + 1 if oldest + 1 < n else 0
    for i in range(q_des.shape[0]):
        old = past[oldest, i]
        past[oldest, i] = q_des[i]
        rate = (past[nxt, i] - old) / dt
        q_out[i] = 0.5 * (q_des[i] + old)
        qdot_out[i] = 0.5 * (qdot[i] + rate)
    return nxt
