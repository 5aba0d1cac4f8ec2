"""The boom's joint locks: a lock constraint per actuator holding it at a value, for the
statics (the initial holding forces) and a rigid, locked boom, and taking them out again
(mixed into :class:`cosim.mechanics.model.BoomModel`)."""

from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from cosim.errors import SimulationError
from cosim.mechanics.layout import LINEAR_CYLINDERS
from cosim.mechanics.rigid_body import rotation_z

_HEAD_STATIC_STIFFNESS = 1e8  # N m/rad, head pins, only during static solutions
_OUT = exu.OutputVariableType
_CURRENT = exu.ConfigurationType.Current


class JointLocks:
    """The joint locks and statics of :class:`~cosim.mechanics.model.BoomModel`."""

    def _add_locks(self) -> None:
        """The lock constraints, the last objects of the system (so that deleting them
        renumbers nothing else): a distance constraint per cylinder and, for the slew, a
        joint constraining only the rotation about the slew axis. They exist only while
        locked: switched off they would still be 10 of the 146 unknowns of every Newton
        step (5 % of the mission's instructions at 10 ms)."""
        mbs = self.mbs
        for i, (ba, la, bb, lb) in self.cyl_ends.items():
            items = [self.body[ba], self.body[bb]]
            self.locks[i] = mbs.CreateDistanceConstraint(
                name=f"lock_{LINEAR_CYLINDERS[i]}", itemNumbers=items, localPosition0=la,
                localPosition1=lb, distance=1.0, show=False)  # (lock sets the distance)
        markers = [mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=self.body[b],
                                                     localHT=exu.HT(rotation=R, translation=t)))
                   for b, R, t in self._slew_lock_frames]
        self._slew_lock_marker = markers[1]
        self.locks[1] = mbs.AddObject(eii.ObjectJointGeneric(
            name="lock_slew", markerNumbers=markers, constrainedAxes=[0, 0, 0, 0, 0, 1],
            visualization=eii.VObjectJointGeneric(show=False)))

    def _reassemble(self) -> None:
        """Assemble the changed system, keeping the bodies' state (coordinates, velocities,
        time); the solver starts anew at the next step."""
        sd, cur, ini = self.mbs.systemData, _CURRENT, exu.ConfigurationType.Initial
        x, v, t = sd.GetODE2Coordinates(cur), sd.GetODE2Coordinates_t(cur), sd.GetTime(cur)
        self.finish()
        self.mbs.Assemble()
        for config in (ini, cur):
            sd.SetODE2Coordinates(x, config)
            sd.SetODE2Coordinates_t(v, config)
        sd.SetTime(t, cur)
        self._moves += 1
        self._jacobian_stale = True

    def lock(self, c: np.ndarray) -> None:
        """Hold every actuator at ``c`` (L_AB, theta2, L_CM, L_DE, d5) by constraints (added
        to the system at the first call)."""
        c = np.asarray(c, dtype=float)
        if not self.locks:
            self._add_locks()
            self._reassemble()
        set_par = self.mbs.SetObjectParameter
        for i in LINEAR_CYLINDERS:
            set_par(self.locks[i], "distance", float(c[i] + (self.hi_offset if i == 4 else 0.0)))
        R, t = self._slew_lock_frame
        self.mbs.SetMarkerParameter(self._slew_lock_marker, "localHT", exu.HT(
            rotation=R @ rotation_z(-(c[1] - self.q0[1])), translation=t))
        self._jacobian_stale = True

    def unlock(self) -> None:
        """Release the actuator locks (the actuators are then force elements only): the
        lock constraints leave the system."""
        if not self.locks:
            return
        for obj in sorted(self.locks.values(), key=int, reverse=True):
            self.mbs.DeleteObject(obj, deleteDependentItems=True, suppressWarnings=True)
        self.locks = {}
        self._reassemble()

    def _static_lock_forces(self) -> np.ndarray:
        """Actuator forces / torque (N, N m; pushing positive) that the locks exert after a
        static solution (the static solver's multipliers are positive in compression)."""
        out = np.empty(5)
        for i in LINEAR_CYLINDERS:
            out[i] = float(self.mbs.GetObjectOutput(self.locks[i], _OUT.Force))
        out[1] = -float(self.mbs.GetObjectOutput(self.locks[1], _OUT.TorqueLocal)[2])
        return out

    def solve_static(self, head_swing: tuple[float, float] = (0.0, 0.0)) -> None:
        """Static equilibrium from the current state; it becomes the initial state, at rest.

        The static solver sees no stiffness in the head's pins (gravity acts at the nodes;
        the pendulum stiffness comes from constraint curvature, which its Jacobian omits, and
        nothing resists the rotator), so stiff springs hold the shackle pin and the
        perpendicular pin at their build-pose angles plus ``head_swing`` (rad), the rotator
        at its build angle. At the build pose with zero swing the head hangs freely at rest
        and the springs carry no moment.
        """
        self.finish()
        offsets = dict(zip(self._head_pins, (*head_swing, 0.0), strict=True))
        set_par = self.mbs.SetObjectParameter
        for pin in self._head_pins:
            set_par(self.dampers[pin], "stiffness", _HEAD_STATIC_STIFFNESS)
            set_par(self.dampers[pin], "offset", offsets[pin])
        try:
            ok = exu.SolveStatic(self.mbs, self.settings, updateInitialValues=True)
        except exu.SolverError:
            ok = False
        finally:
            for pin in self._head_pins:
                set_par(self.dampers[pin], "stiffness", 0.0)
                set_par(self.dampers[pin], "offset", 0.0)
        if not ok:
            raise SimulationError("static solution of the boom failed (a pose outside the "
                                  "linkage's range, or unbalanced actuators)")
        n = self.mbs.systemData.ODE2Size()
        self.mbs.systemData.SetODE2Coordinates_t(np.zeros(n), exu.ConfigurationType.Initial)
        self._moves += 1

    def hold(self) -> np.ndarray:
        """Static initialisation at the build pose, the head hanging at rest: returns the
        holding forces (N, N m; from the lock constraints' reactions) and applies them."""
        c = self.kin.to_cylinders(self.q0)
        self.set_actuators(np.zeros(5), np.zeros(5), c)
        self.lock(c)
        self.solve_static()
        forces = self._static_lock_forces()
        self.unlock()
        self.set_actuators(forces, np.zeros(5), c)
        return forces
