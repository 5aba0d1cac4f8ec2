"""Rigid-body kinematics of the boom's Exudyn bodies in plain numpy: rotations from Euler
parameters, angular velocities, the linear forms the read-out's one matrix product is built
of (:class:`BodyState`, :class:`Snapshot`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def axes_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector along ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class BodyState:
    """Current state of one body: ``p`` centre of mass (m), ``R`` rotation (body to world),
    ``v`` (m/s), ``w`` angular velocity (rad/s, world)."""

    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    w: np.ndarray

    def point(self, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and velocity (m/s) of a body point given in the node frame."""
        r = self.R @ local
        w = self.w
        return self.p + r, self.v + np.array([w[1] * r[2] - w[2] * r[1],
                                              w[2] * r[0] - w[0] * r[2],
                                              w[0] * r[1] - w[1] * r[0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (stacked over leading axes); np.cross is slow for small arrays."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


_SKEW_ROWS, _SKEW_COLS = np.array([2, 1, 0, 2, 1, 0]), np.array([1, 2, 2, 0, 0, 1])
_SKEW_COMP, _SKEW_SIGN = np.array([0, 0, 1, 1, 2, 2]), np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def euler_parameters_to_rotation(e: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) from unit Euler parameters (n, 4) = (e0, e1, e2, e3):
    R = (2 e0^2 - 1) I + 2 ev ev^T + 2 e0 skew(ev)."""
    e0, ev = e[:, 0], e[:, 1:]
    R = 2.0 * ev[:, :, None] * ev[:, None, :]
    R[:, _SKEW_ROWS, _SKEW_COLS] += 2.0 * e0[:, None] * ev[:, _SKEW_COMP] * _SKEW_SIGN
    R[:, [0, 1, 2], [0, 1, 2]] += (2.0 * e0 * e0 - 1.0)[:, None]
    return R


def angular_velocity(e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
    """World angular velocities (n, 3) from Euler parameters and their rates (n, 4):
    omega = 2 (e0 ev' - e0' ev + ev x ev')."""
    ev, dv = e[:, 1:], e_dot[:, 1:]
    return 2.0 * (e[:, :1] * dv - e_dot[:, :1] * ev + _cross(ev, dv))


_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]] = 1.0
_LEVI_CIVITA[[0, 2, 1], [2, 1, 0], [1, 0, 2]] = -1.0


def rotation_form(local: np.ndarray) -> np.ndarray:
    """Symmetric B (16, 3) with R(e) @ local = (e e^T).ravel() @ B - local for unit Euler
    parameters e (R as in :func:`euler_parameters_to_rotation`, quadratic in e); its rate is
    (2 e' e^T).ravel() @ B."""
    B = np.zeros((4, 4, 3))
    B[0, 0] = 2.0 * local
    B[1:, 1:] = 2.0 * np.eye(3)[:, None, :] * local[None, :, None]
    B[0, 1:] = 2.0 * np.einsum("cij,j->ic", _LEVI_CIVITA, local)
    return (0.5 * (B + B.transpose(1, 0, 2))).reshape(16, 3)


#: W (16, 3) with the world angular velocity of :func:`angular_velocity` = (2 e' e^T).ravel() @ W
OMEGA_FORM = np.zeros((4, 4, 3))
OMEGA_FORM[1:, 0], OMEGA_FORM[0, 1:] = np.eye(3), -np.eye(3)
OMEGA_FORM[1:, 1:] = np.einsum("cij->jic", _LEVI_CIVITA)
OMEGA_FORM = OMEGA_FORM.reshape(16, 3)


def skew(a: np.ndarray) -> np.ndarray:
    """The matrix of a x (.)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class Snapshot:
    """States of all bodies (world frame) as arrays: ``p`` centres of mass (n, 3) (m), ``R``
    rotations (n, 3, 3), ``v`` (m/s), ``w`` angular velocities (rad/s); the chassis is the
    last row (at rest at the origin)."""

    def __init__(self, index: dict[str, int], p: np.ndarray, R: np.ndarray, v: np.ndarray,
                 w: np.ndarray) -> None:
        self.index = index
        self.p = np.vstack([p, np.zeros(3)])
        self.R = np.concatenate([R, np.eye(3)[None]])
        self.v = np.vstack([v, np.zeros(3)])
        self.w = np.vstack([w, np.zeros(3)])

    def __getitem__(self, name: str) -> BodyState:
        i = self.index[name]
        return BodyState(self.p[i], self.R[i], self.v[i], self.w[i])
