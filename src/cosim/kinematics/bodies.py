"""The boom's bodies and points in the world: body frames, linkage points, joint axes and
cylinder lengths of a pose (mixed into :class:`cosim.kinematics.boom.BoomKinematics`)."""

from __future__ import annotations

import numpy as np

from cosim.kinematics.dh import rot_z
from cosim.kinematics.layout import CYLINDER_POINTS, PIN_AXIS_FRAME


class BodyPoses:
    """The bodies and points of :class:`~cosim.kinematics.boom.BoomKinematics`."""

    def linkage_state(self, q: np.ndarray) -> dict[str, float]:
        """Internal linkage angles (rad) about z3, in the main-boom frame {3}.

        ``psi_GJ``: direction of link G->J (x axis of body link_GJ); ``psi_JK``: direction of
        link J->K (x axis of body link_JK); ``phi_AO1B``, ``phi_CO3M``: the cosine-law angles.
        """
        q = self.check_joints(q)
        s = self.jib_law.state(q[3])
        return {
            "psi_GJ": float(s["psi"]),
            "psi_JK": float(s["chi"]),
            "phi_AO1B": float(self.pitch_law.phi(q[0])),
            "phi_CO3M": float(self.main_law.phi(q[2])),
        }

    def body_frames(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World pose (4, 4) of every body frame; points_local are given in these frames.

        chassis = {0}; pitch, column, main, jib, extension = D-H frames 1..5; link_GJ has its
        origin at G and x towards J, link_JK its origin at J and x towards K, both z = z3.
        """
        F = self.frames(q)
        s = self.jib_law.state(q[3])
        main = F[3]
        link_GJ = rot_z(float(s["psi"]))
        link_GJ[:2, 3] = self.jib_law.G
        link_JK = rot_z(float(s["chi"]))
        link_JK[:2, 3] = s["J"]
        return {
            "chassis": np.eye(4),
            "pitch": F[1],
            "column": F[2],
            "main": main,
            "jib": F[4],
            "extension": F[5],
            "link_GJ": main @ link_GJ,
            "link_JK": main @ link_JK,
        }

    def points_world(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World {0} coordinates (3,) (m) of every linkage point and pivot at joints q."""
        frames = self.body_frames(q)
        return {
            n: frames[b][:3, :3] @ self.points_local[n] + frames[b][:3, 3]
            for n, b in self.point_body.items()
        }

    def joint_axes_world(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Unit axis (3,) in {0} of every revolute pin in :data:`PINS` and of the extension slide.

        The positive sense is the one of the D-H joint that the pin belongs to (z_{i-1});
        key "extension" is the sliding direction of the extension (z4).
        """
        F = self._frames(q)
        axes = {pin: F[f][:3, 2].copy() for pin, f in PIN_AXIS_FRAME.items()}
        axes["extension"] = F[4][:3, 2].copy()
        return axes

    def cylinder_lengths_world(self, q: np.ndarray) -> dict[str, float]:
        """Distance (m) between the two end points of every cylinder in :data:`CYLINDER_POINTS`."""
        p = self.points_world(q)
        return {n: float(np.linalg.norm(p[b] - p[a])) for n, (a, b) in CYLINDER_POINTS.items()}
