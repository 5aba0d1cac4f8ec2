"""Reading the boom's Exudyn state out: body snapshots, the joints, the actuators' lengths and
rates, the head, the tool point and the mechanical energy, all outputs in one (sparse, compiled)
matrix product (mixed into :class:`cosim.mechanics.model.BoomModel`)."""

from __future__ import annotations

import exudyn as exu
import numpy as np

from cosim.mechanics.readout_kernel import (
    read_actuators,
    read_out,
    sparse_columns,
)
from cosim.mechanics.rigid_body import (
    OMEGA_FORM,
    Snapshot,
    angular_velocity,
    euler_parameters_to_rotation,
    rotation_form,
    skew,
)

_CURRENT = exu.ConfigurationType.Current


class Readout:
    """The state read-out of :class:`~cosim.mechanics.model.BoomModel`."""

    def _index_nodes(self) -> None:
        """Coordinate indices and reference coordinates of all body nodes (after Assemble)."""
        self._names = list(self.node)
        self._ltg = np.array([self.mbs.GetNodeODE2Index(self.node[n]) + np.arange(7)
                              for n in self._names])
        self._ref = np.array([self.mbs.GetNodeParameter(self.node[n], "referenceCoordinates")
                              for n in self._names])

    def snapshot(self) -> Snapshot:
        """Current state of every body (world frame), read in one pass."""
        sd = self.mbs.systemData
        c = self._ref + sd.GetODE2Coordinates(_CURRENT)[self._ltg]
        c_t = sd.GetODE2Coordinates_t(_CURRENT)[self._ltg]
        return Snapshot(self._index, c[:, :3], euler_parameters_to_rotation(c[:, 3:]),
                        c_t[:, :3], angular_velocity(c[:, 3:], c_t[:, 3:]))

    def _prepare_readout(self) -> None:
        """The read-out as one linear map (after the bodies exist): every measured vector
        (cylinder spans, body axes, angular velocity, head point) is ``z @ map`` with
        z = (e_b e_b^T of every body b, centres of mass, 1), and its rate is ``z' @ map`` with
        z' = (2 e_b' e_b^T, velocities of the centres, 0)."""
        self._index = {n: i for i, n in enumerate(self._names)} | {"chassis": len(self._names)}
        nb, n2 = len(self._names), self.mbs.systemData.ODE2Size()
        self._nquad = 16 * nb
        # gathers from (coordinates, velocities): Euler parameters and their rates; positions
        # and velocities of the centres of mass
        self._gather_e = np.stack((self._ltg[:, 3:], n2 + self._ltg[:, 3:]))
        self._gather_p = np.stack((self._ltg[:, :3].ravel(), n2 + self._ltg[:, :3].ravel()))
        self._ref_e = np.stack((self._ref[:, 3:], np.zeros((nb, 4))))
        n_z = 19 * nb + 1  # rows of the map: z's entries

        def const(v: np.ndarray) -> np.ndarray:
            m = np.zeros((n_z, 3))
            m[-1] = v
            return m

        def rot(body: str, local: np.ndarray) -> np.ndarray:
            """The body-fixed vector ``local`` in the world frame."""
            if body == "chassis":
                return const(local)
            m, i = const(-local), self._index[body]
            m[16 * i:16 * i + 16] = rotation_form(np.asarray(local, dtype=float))
            return m

        def point(body: str, local: np.ndarray) -> np.ndarray:
            """The body point ``local`` (node frame) in the world frame."""
            m = rot(body, local)
            if body != "chassis":
                i = self._index[body]
                m[self._nquad + 3 * i:self._nquad + 3 * i + 3] = np.eye(3)
                m[-1] += self._ref[i, :3]
            return m

        def omega(body: str) -> np.ndarray:
            """Angular velocity (in the rate row only)."""
            m, i = const(np.zeros(3)), self._index[body]
            m[16 * i:16 * i + 16] = OMEGA_FORM
            return m

        ex, ey, ez = np.eye(3)
        chain = ["pitch", "column", "main", "jib"]
        base = self.kin.base[:3, :3]
        perp = np.eye(3) - np.outer(self.up, self.up)
        com = {n: self.mech.bodies[n].com for n in ("jib", "extension")}
        pin = rot("extension", self._pin_local)
        vectors = {
            "cyl": [point(b, lb) - point(a, la)
                    for a, la, b, lb in (self.cyl_ends[i] for i in sorted(self.cyl_ends))],
            "x_child": [rot(b, ex) for b in chain],
            "x_parent": [const(base[:, 0])] + [rot(b, ex) for b in chain[:3]],
            "y_parent": [const(base[:, 1])] + [rot(b, ey) for b in chain[:3]],
            "z_jib": [rot("jib", ez)],
            "o45": [point("extension", -com["extension"]) - point("jib", -com["jib"])],
            "z_pitch": [rot("pitch", ez)],
            "w_slew": [omega("column") - omega("pitch")],
            "ex": [pin @ perp],
            "ey": [pin @ (skew(self.up) @ perp).T],
            "u": [rot("head", self._up_local)],
            "up": [const(self.up)],
            "head": [point("head", np.zeros(3))],
        }
        first, k = {}, 0
        for name, vs in vectors.items():
            first[name], k = k, k + len(vs)
        self._map = np.hstack([m for vs in vectors.values() for m in vs])
        self._head_row, self._head_rate_row = first["head"], k + first["head"]

        def pairs(a: str, b: str, n: int = 1, rate: bool = False) -> list[tuple[int, int]]:
            """Dot products of vectors ``a`` with vectors (or rates) ``b``."""
            return [(first[a] + j, first[b] + j + (k if rate else 0)) for j in range(n)]

        dots = (pairs("cyl", "cyl", 4) + pairs("cyl", "cyl", 4, rate=True)
                + pairs("x_parent", "x_child", 4) + pairs("y_parent", "x_child", 4)
                + pairs("z_jib", "o45") + pairs("z_pitch", "w_slew", rate=True)
                + pairs("ex", "ex") + pairs("u", "ex") + pairs("u", "ey") + pairs("u", "up"))
        self._dot_a, self._dot_b = np.array(dots).T
        self._cyl_slots = sorted(self.cyl_ends)
        self._theta_offsets, self._d5_offset = self.kin.dh[:4, 0].tolist(), float(self.kin.dh[4, 1])
        self._layout = np.array([*self._cyl_slots, self._head_row, self._head_rate_row])
        self._offsets = np.array([*self._theta_offsets, self._d5_offset, self.hi_offset])
        # the actuators alone (the force laws' s, s_dot at every solver step): cylinder
        # spans and rates, the slew angle from the column's x axis, the slew rate
        act = [first["cyl"] + j for j in range(4)] + [
            first["x_child"] + 1, first["x_parent"] + 1, first["y_parent"] + 1,
            first["z_pitch"], first["w_slew"]]
        self._map_act = self._map[:, [3 * v + c for v in act for c in range(3)]]
        n_act = len(act)
        self._dot_act_a, self._dot_act_b = np.array(
            [(j, j) for j in range(4)] + [(j, n_act + j) for j in range(4)]
            + [(5, 4), (6, 4), (7, n_act + 8)]).T
        self._sparse, self._sparse_act = sparse_columns(self._map), sparse_columns(self._map_act)

    def readout(self) -> np.ndarray:
        """All measurements at once (23,): actuator values s (L_AB, theta2, L_CM, L_DE, d5;
        m, rad) from the attachment points, their rates s_dot, joint encoders q (theta1..
        theta4 rad, d5 m), head centre of mass (m), swing angles (rad), head velocity (m/s).

        Joint angles from R_prev^T R_i = Rz(theta_i + offset) Rx(alpha_i), whose first column
        is R_prev^T (x axis of body i); the slew rate is the relative angular velocity about
        the slew axis; swing angles of the head's rotator axis u against the vertical."""
        sd = self.mbs.systemData
        xv = np.concatenate((sd.GetODE2Coordinates(_CURRENT), sd.GetODE2Coordinates_t(_CURRENT)))
        read = np.empty(23)
        read_out(xv, self._gather_e, self._ref_e, self._gather_p, *self._sparse, self._dot_a,
                 self._dot_b, self._layout, self._offsets, self._q_last, read)
        self._act_read = (self._moves, read[:10].tolist())
        self._q_last = read[10:15].copy()
        return read

    def joints(self) -> np.ndarray:
        """Joint encoders (theta1..theta4 rad, d5 m) measured from the body poses."""
        return self.readout()[10:15]

    def actuators(self) -> tuple[np.ndarray, np.ndarray]:
        """Actuator values s (m, rad) and rates s_dot (m/s, rad/s) as in :meth:`readout`,
        computing only these (a third of its cost), or the last read-out's while the state
        has not moved since."""
        s, s_dot = self._law_inputs()
        return np.array(s), np.array(s_dot)

    def _law_inputs(self) -> tuple[list[float] | np.ndarray, list[float] | np.ndarray]:
        """:meth:`actuators` as sequences of floats (the force laws' s, s_dot before a solver
        step; :func:`cosim.mechanics.readout_kernel.read_actuators`); not to be modified."""
        moves, read = self._act_read
        if moves == self._moves:
            return read[:5], read[5:]
        sd, out = self.mbs.systemData, np.empty(10)
        xv = np.concatenate((sd.GetODE2Coordinates(_CURRENT), sd.GetODE2Coordinates_t(_CURRENT)))
        read_actuators(xv, self._gather_e, self._ref_e, self._gather_p, *self._sparse_act,
                       self._dot_act_a, self._dot_act_b, self._layout, self._offsets,
                       self._q_last, out)
        return out[:5], out[5:]

    def head(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Head centre of mass (m), swing angles (rad) and head velocity (m/s), world frame.

        Swing angles of the head's rotator axis against the vertical: ``swing_pin`` is the
        rotation about the horizontal direction of the tip pin (swinging in the boom plane),
        ``swing_side`` the rotation about the horizontal normal to it (sideways swing).
        """
        r = self.readout()
        return r[15:18], r[18:20], r[20:23]

    def tool_point(self) -> np.ndarray:
        """World position (m) of the head's hanging point, from the extension body."""
        ext = self.snapshot()["extension"]
        return ext.point(self._tool_local)[0]

    def mechanical_energy(self) -> float:
        """Kinetic plus gravitational potential energy of all bodies (J), zero level at z=0
        of the world frame."""
        energy = 0.0
        snap = self.snapshot()
        for name, data in self.data.items():
            st = snap[name]
            shift = data.com - self.head_data.com if name == "head" else np.zeros(3)
            p, v = st.point(shift)
            w_local = st.R.T @ st.w
            energy += 0.5 * data.mass * v @ v + 0.5 * w_local @ data.inertia @ w_local
            energy -= data.mass * self.gravity @ p
        return energy
