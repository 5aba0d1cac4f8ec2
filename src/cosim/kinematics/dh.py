"""Standard Denavit-Hartenberg transforms: T = Rz(theta) Tz(d) Tx(a) Rx(alpha)."""

from __future__ import annotations

import numpy as np


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """The 4x4 homogeneous transform of one standard D-H row (angles in rad, lengths in m)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def rot_z(angle: float) -> np.ndarray:
    """The 4x4 rotation about z by ``angle`` (rad)."""
    return dh_transform(angle, 0.0, 0.0, 0.0)


def fixed_part(d: float, a: float, alpha: float) -> np.ndarray:
    """Tz(d) Tx(a) Rx(alpha): the part of a D-H row that follows the rotation about z."""
    return dh_transform(0.0, d, a, alpha)
