"""What a stem in the head leaves of the crane's speed and acceleration (the planner's
limits with a payload, at every fidelity).

**Holding forces** (virtual work). The gravity potential of the boom's bodies, the hanging
head and the payload, ``U(q) = -sum m_b g . p_b(q)`` (``p_b`` the centre of mass in {0}; the
head and the payload at the tool point, the head's hanging pin), has the generalised force
``Q_j = dU/dq_j`` that actuator ``j`` must supply to hold the pose (central differences),
so its cylinder force is ``F_j = Q_j / (dc_j/dq_j)`` (N; N m for the slew), positive where
it pushes (chamber A holds it).

**Speed** (the valve's flow against the load). A section at full opening passes
``Q = K sqrt(p_S - p_in)`` into its inlet chamber (the orifice law, ``K = Q_nom /
sqrt(dp_nom)`` of the hydraulics file), the inlet pressure being what holds ``F`` with the
outlet at the tank pressure ``p_T``: extending ``p_in = (F + p_T A_B) / A_A``, retracting
``p_in = (p_T A_A - F) / A_B``, not below ``p_T``. So the actuator's speed is at most
``c_dot_max = K sqrt(p_S - p_in) / A_in``: a heavy stem far out, whose moment takes most of
the supply's pressure, leaves the lifting sections little flow; where ``p_in >= p_S`` they
cannot lift it at all (:data:`MIN_SPEED_SHARE` of the no-load speed is kept, the operator
easing the stem along the ground). The planner scales its joint rates by one factor so
that no actuator exceeds ``c_dot_max`` (:meth:`CraneLoad.rate_scale`); a path's clock
slows with it, so the tip stays on its path and arrives later.

**Acceleration** (the stem's inertia on the slew). The slew's torque at full pressure,
``T = (p_S - p_T) a_slew`` (``a_slew`` m^3/rad), over the inertia about the slew axis of the
boom, the head (at the tool point) and the stem (a rod of the tree's length across the
head, ``m (r^2 + L^2/12)``, as the multibody plant attaches it) gives the tip's tangential
acceleration ``a = T r / I_z`` (:meth:`CraneLoad.slew_acc`); a drag's path accelerates at
no more than that.

Sources: the orifice law and the load pressures are textbook valve-controlled cylinder
hydraulics (e.g. H. E. Merritt (1967), Hydraulic Control Systems, ch. 5); the sizes are the
hydraulics file's and the masses the machine file's ``[mechanics]`` (both ASSUMED for a
medium harvester crane). docs/harvest.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.hydraulics.actuators import chamber_areas
from cosim.kinematics import BoomKinematics
from cosim.mechanics.data import MOVING_BODIES, MechanicsData

#: an actuator whose load takes the whole supply pressure still moves at this share of its
#: no-load speed (the stem's top eased along the ground; ASSUMED)
MIN_SPEED_SHARE = 0.05
#: joint step (rad, m) of the central differences of the gravity potential
_DQ = 1e-5
#: the actuator speeds are evaluated again when a joint has moved this far (rad, m) since
#: (they vary smoothly with the pose; this keeps the planner's period cheap)
REEVALUATE = 0.01


@dataclass
class CraneLoad:
    """The crane's hydraulic limits with a payload (module docstring): the kinematics
    ``kin``, the mass data ``mech``, per actuator (joint order) the chamber areas ``a_A``,
    ``a_B`` (m^2; m^3/rad for the slew) and the valves' ``K`` (m^3/s/sqrt(Pa)), the supply
    and tank pressures ``p_S``, ``p_T`` (Pa)."""

    kin: BoomKinematics
    mech: MechanicsData
    a_A: np.ndarray
    a_B: np.ndarray
    K: np.ndarray
    p_S: float
    p_T: float
    _last: tuple[np.ndarray, float, tuple[np.ndarray, np.ndarray]] | None = field(
        default=None, repr=False)

    @classmethod
    def from_files(cls, kin: BoomKinematics, mech: MechanicsData, hyd: dict[str, Any],
                   actuators: tuple[str, ...]) -> CraneLoad:
        """From a loaded hydraulics file ``hyd`` (``[common]`` under ``[actuator.<a>]``)."""
        common = hyd.get("common", {})
        specs = [{**common, **hyd["actuator"][a]} for a in actuators]
        areas = np.array([chamber_areas(hyd, a) for a in actuators])
        K = np.array([float(s["Q_nom"]) / np.sqrt(float(s["dp_nom"])) for s in specs])
        return cls(kin, mech, areas[:, 0], areas[:, 1], K, float(common.get("p_S", 24e6)),
                   float(common.get("p_T", 0.0)))

    def _potential(self, q: np.ndarray, m_tool: float) -> float:
        """Gravity potential (J) of the boom's bodies and ``m_tool`` (kg) at the tool point."""
        frames = self.kin.body_frames(q)
        g = -self.mech.gravity
        u = sum(b.mass * float(g @ (frames[n][:3, :3] @ b.com + frames[n][:3, 3]))
                for n, b in self.mech.bodies.items())
        return u + m_tool * float(g @ self.kin.forward(q)[:3, 3])

    def holding_forces(self, q: np.ndarray, payload: float) -> np.ndarray:
        """Actuator forces (5,) (N; N m for the slew) holding the boom, the head and a
        ``payload`` (kg) in the head at joints ``q``, positive where the actuator pushes."""
        m_tool = self.mech.total_head_mass() + payload
        lo, hi = self.kin.joint_limits[:, 0], self.kin.joint_limits[:, 1]
        Q = np.zeros(5)
        for j in range(5):
            a, b = q.copy(), q.copy()
            a[j], b[j] = max(q[j] - _DQ, lo[j]), min(q[j] + _DQ, hi[j])
            Q[j] = (self._potential(b, m_tool) - self._potential(a, m_tool)) / (b[j] - a[j])
        return Q / self.kin.cylinder_rates(q)

    def actuator_speeds(self, q: np.ndarray, payload: float) -> tuple[np.ndarray, np.ndarray]:
        """Largest actuator speeds (5,) (m/s; rad/s) at full valve opening, extending and
        retracting, against the holding forces with ``payload`` (kg) at joints ``q``."""
        F = self.holding_forces(q, payload)
        out = []
        for p_in, area in (((F + self.p_T * self.a_B) / self.a_A, self.a_A),
                           ((self.p_T * self.a_A - F) / self.a_B, self.a_B)):
            dp = self.p_S - np.maximum(p_in, self.p_T)
            free = self.K * np.sqrt(self.p_S - self.p_T) / area  # no load: p_in = p_T
            out.append(np.maximum(self.K * np.sqrt(np.maximum(dp, 0.0)) / area,
                                  MIN_SPEED_SHARE * free))
        return out[0], out[1]

    def rate_scale(self, q: np.ndarray, q_dot: np.ndarray, payload: float) -> float:
        """The factor (0..1] that brings joint rates ``q_dot`` (rad/s, m/s) at joints ``q``
        within the actuator speeds the ``payload`` (kg) leaves (evaluated again once a joint
        has moved :data:`REEVALUATE` since the last evaluation)."""
        c_dot = self.kin.cylinder_rates(q) * np.asarray(q_dot, float)
        last = self._last
        if last is None or last[1] != payload or float(np.max(np.abs(q - last[0]))) > REEVALUATE:
            self._last = last = (np.array(q, float), payload, self.actuator_speeds(q, payload))
        up, down = last[2]
        limit = np.where(c_dot >= 0.0, up, down)
        ratio = float(np.max(np.abs(c_dot) / limit))
        return 1.0 if ratio <= 1.0 else 1.0 / ratio

    def slew_acc(self, q: np.ndarray, payload: float, length: float) -> float:
        """Tangential acceleration (m/s^2) of the tool point the slew's full torque gives
        with a stem of ``payload`` (kg) and ``length`` (m) across the head at joints ``q``."""
        frames = self.kin.body_frames(q)
        axis = self.kin.frames(q)[1][:3, 3]
        I_z = 0.0
        for name in MOVING_BODIES:
            b, F = self.mech.bodies[name], frames[name]
            c = F[:3, :3] @ b.com + F[:3, 3] - axis
            I_z += float((F[:3, :3] @ b.inertia @ F[:3, :3].T)[2, 2]) + b.mass * (c[0]**2
                                                                                  + c[1]**2)
        tip = self.kin.forward(q)[:3, 3] - axis
        r2 = float(tip[0] ** 2 + tip[1] ** 2)
        I_z += (self.mech.total_head_mass() + payload) * r2 + payload * length**2 / 12.0
        torque = (self.p_S - self.p_T) * float(self.a_A[1])
        return torque * np.sqrt(r2) / I_z
