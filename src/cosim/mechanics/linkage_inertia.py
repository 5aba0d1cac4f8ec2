"""The jib linkage's two links folded into the reduced boom's joint coordinates.

In :class:`cosim.mechanics.reduced.ReducedBoomModel` the rocker G-J and the coupler J-K are
no bodies of the kinematic tree: their pose is a function of the joints through the four-bar
(:class:`cosim.kinematics.linkage.JibLinkage`), in the main-boom frame {3} a planar motion of
theta4 alone. Their kinetic energy ``T = 1/2 q_dot^T M_L(q) q_dot`` with

    M_L = sum over links of  m J_v^T J_v + J_w^T I_w J_w

(J_v, J_w: the Jacobians (3, 5) of the link's centre of mass and angular velocity in the
world, I_w its inertia about the centre of mass in the world) enters Lagrange's equations as
``M_L q_ddot`` plus the velocity products ``J_v^T m J_v' q_dot + J_w^T (I_w J_w' q_dot +
w x I_w w)``, and their weight as ``J_v^T m g``. :class:`LinkageInertia` evaluates these at a
pose; the reduced model puts M_L into the mass matrix (implicit) and the rest into a
generalized force, both renewed at every macro step. J_v' q_dot is the change of J_v q_dot
since the last evaluation over its time (first order; the velocity products are below 1e-3 of
the links' weight in the mission, see docs/fidelity.md).
"""

from __future__ import annotations

import math

import numpy as np

from cosim.errors import SimulationError
from cosim.kinematics.boom import BoomKinematics
from cosim.mechanics.data import BodyData
from cosim.mechanics.reduced_kernel import linkage_terms


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of ``a`` (..., 3) with ``b`` of the same or a broadcast shape, along
    the last axis (numpy's is slow on small arrays)."""
    out = np.empty(b.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


class LinkageInertia:
    """Mass matrix, generalized forces and pin-rate ratios of the two jib links.

    ``kin``: the boom kinematics (its jib four-bar); ``links``: the mass data of ``link_GJ``
    and ``link_JK`` (centre of mass and inertia in the link frames of
    :meth:`BoomKinematics.body_frames`: origin G resp. J, x towards J resp. K, z = z3).
    """

    def __init__(self, kin: BoomKinematics, links: dict[str, BodyData]) -> None:
        self.law = kin.jib_law
        self.links = [links["link_GJ"], links["link_JK"]]
        self._com = [link.com.tolist() for link in self.links]
        self._mass = np.array([link.mass for link in self.links])
        self._inertia = np.array([link.inertia for link in self.links])
        self._A_last: np.ndarray | None = None
        self._t_last = 0.0

    def planar(self, theta4: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """In frame {3} at jib angle ``theta4`` (rad): the links' centres of mass r (2, 3) (m),
        their d/dtheta4 (2, 3) (m/rad), their angles (2,) about z3 (rad) and d/dtheta4 (2,)."""
        motion = self.law.links_motion(theta4)
        if motion is None:
            raise SimulationError(f"the jib linkage cannot be assembled at theta4 = {theta4}")
        psi, jx, jy, chi, psi_dot, jx_dot, jy_dot, chi_dot = motion
        r, r_rate = np.empty((2, 3)), np.empty((2, 3))
        gx, gy = self.law.G.tolist()
        for k, (ox, oy, a, a_dot, ox_dot, oy_dot) in enumerate((
                (gx, gy, psi, psi_dot, 0.0, 0.0), (jx, jy, chi, chi_dot, jx_dot, jy_dot))):
            cx, cy, cz = self._com[k]
            c, s = math.cos(a), math.sin(a)
            ux, uy = c * cx - s * cy, s * cx + c * cy  # the centre from the link's origin
            r[k] = ox + ux, oy + uy, cz
            r_rate[k] = ox_dot - a_dot * uy, oy_dot + a_dot * ux, 0.0
        return r, r_rate, np.array([psi, chi]), np.array([psi_dot, chi_dot])

    def reset(self) -> None:
        """Forget the last Jacobians (after a restored state: no velocity products from
        a jump)."""
        self._A_last = None

    def terms(self, t: float, q: np.ndarray, q_dot: np.ndarray, axes: np.ndarray,
              origins: np.ndarray, frame3: np.ndarray,
              gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The links' mass matrix M_L (5, 5), generalized force (5,) (weight and velocity
        products; N, N m) and the rate ratios (3,) d(pin angle)/dtheta4 of the pins G (rocker
        on the main boom), J (coupler on the rocker), K (jib on the coupler) at time ``t``
        (s), joints ``q``, rates ``q_dot``; ``axes``, ``origins`` (3, 3): world axes and
        points of the joints theta1..theta3; ``frame3`` (4, 4): the world pose of the
        main-boom frame {3}; ``gravity`` (3,) (m/s^2). Compiled
        (:func:`cosim.mechanics.reduced_kernel.linkage_terms`)."""
        r, r_rate, angle, angle_rate = self.planar(float(q[3]))
        A, M, force = np.empty((12, 5)), np.empty((5, 5)), np.empty(5)
        last = self._A_last
        dt = t - self._t_last if last is not None and t > self._t_last else 0.0
        linkage_terms(r, r_rate, angle, angle_rate, np.ascontiguousarray(frame3, dtype=float),
                      np.ascontiguousarray(axes, dtype=float),
                      np.ascontiguousarray(origins, dtype=float),
                      np.ascontiguousarray(q_dot[:5], dtype=float), self._mass, self._inertia,
                      np.ascontiguousarray(gravity, dtype=float), A if last is None else last,
                      dt, A, M, force)
        self._A_last, self._t_last = A, t
        psi_dot, chi_dot = angle_rate.tolist()
        return M, force, np.array([psi_dot, chi_dot - psi_dot, 1.0 - chi_dot])

    def energy(self, q: np.ndarray, q_dot: np.ndarray, axes: np.ndarray, origins: np.ndarray,
               frame3: np.ndarray, gravity: np.ndarray) -> float:
        """Kinetic plus gravitational potential energy (J) of the two links (zero level at
        z = 0 of the world frame)."""
        r, r_rate, angle, angle_rate = self.planar(float(q[3]))
        R3, o3 = frame3[:3, :3], frame3[:3, 3]
        w3 = axes.T @ q_dot[:3]  # (a plain loop: energy is a check, not in the step)
        energy = 0.0
        for k, link in enumerate(self.links):
            p = o3 + R3 @ r[k]
            v = _cross(axes, p - origins).T @ q_dot[:3] + R3 @ r_rate[k] * q_dot[3]
            w = w3 + R3[:, 2] * angle_rate[k] * q_dot[3]
            R = R3 @ _rz(angle[k])
            energy += 0.5 * link.mass * v @ v + 0.5 * w @ (R @ link.inertia @ R.T) @ w
            energy -= link.mass * gravity @ p
        return float(energy)
