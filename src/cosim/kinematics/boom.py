"""The harvester boom's kinematics (:class:`BoomKinematics`): loading the machine file, the
joint checks, the D-H chain's forward and differential kinematics, the rate limit and the
inverse position. Its other ideas are their own modules, mixed into it: the linkage set-up
(:mod:`cosim.kinematics.linkage_setup`), the joint <-> cylinder transforms
(:mod:`cosim.kinematics.cylinders`) and the bodies and points in the world
(:mod:`cosim.kinematics.bodies`); the mechanism's tables are :mod:`cosim.kinematics.layout`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from operator import truediv
from pathlib import Path

import numpy as np

from cosim.errors import ModelError
from cosim.kinematics.bodies import BodyPoses
from cosim.kinematics.chain import damped_rates, dh_frames, dh_tool_points
from cosim.kinematics.cylinders import CylinderMap
from cosim.kinematics.dh import fixed_part
from cosim.kinematics.ik import Reach, free_joints, solve_position
from cosim.kinematics.linkage import CosineLaw, JibLinkage
from cosim.kinematics.linkage_kernels import pack
from cosim.kinematics.linkage_setup import LinkageSetup
from cosim.kinematics.names import (
    CYLINDER_NAMES,
    CYLINDER_UNITS,
    JOINT_NAMES,
    JOINT_SYMBOLS,
    JOINT_UNITS,
)
from cosim.kinematics.pose_cache import pose_key, remember
from cosim.kinematics.step_kernel import pose_frames, step_params
from cosim.paths import load_toml
from cosim.tables import number_array


class BoomKinematics(LinkageSetup, CylinderMap, BodyPoses):
    """Kinematics of the 5-joint harvester boom (pitch, slew, main, jib, extension).

    Build with :meth:`from_toml`. Joint vector ``q = (theta1, theta2, theta3, theta4, d5)``
    in (rad, rad, rad, rad, m); cylinder vector ``c = (L_AB, theta2, L_CM, L_DE, d5)`` in
    (m, rad, m, m, m). See the package docstring for frames, bodies and points.
    """

    joint_types = "RRRRP"

    @property
    def joint_rate_limits(self) -> np.ndarray:
        """The joints' rate limits (5,; rad/s, m/s for d5), read-only: assign new ones to
        change them, and the compiled steps' parameters (:func:`step_params`) follow."""
        return self._rate_limits

    @joint_rate_limits.setter
    def joint_rate_limits(self, limits: np.ndarray) -> None:
        self._rate_limits = np.array(limits, dtype=float)
        self._rate_limits.flags.writeable = False
        if hasattr(self, "_chain"):  # (built at the end of __init__)
            self._chain = step_params(self)

    def __init__(self, data: dict, source: str = "<dict>") -> None:
        """Build from the parsed machine file ``data`` (tables [kinematics] and [linkage]);
        ``source`` names it in error messages. Raises ModelError on inconsistent data."""
        kin = data.get("kinematics")
        if not isinstance(kin, dict):
            raise ModelError(f"{source}: missing table [kinematics]")
        where = f"{source} [kinematics]"
        for key, names in (("joints", JOINT_NAMES), ("cylinders", CYLINDER_NAMES)):
            if kin.get(key, list(names)) != list(names):
                raise ModelError(f"{where}.{key} = {kin[key]!r}; this boom needs {list(names)}")
        types = kin.get("joint_types")
        if types != self.joint_types:
            raise ModelError(f"{where}.joint_types = {types!r}; this boom needs 'RRRRP'")
        self.source = source
        self.dh = number_array(kin, "dh", (5, 4), where)
        self.base = number_array(kin, "base", (4, 4), where)
        self.tool = number_array(kin, "tool", (4, 4), where)
        self.joint_limits = number_array(kin, "joint_limits", (5, 2), where)
        self.joint_rate_limits = number_array(kin, "joint_rate_limits", (5,), where)
        self.cylinder_limits = number_array(kin, "cylinder_limits", (5, 2), where)
        for name, lim in (
            ("joint_limits", self.joint_limits),
            ("cylinder_limits", self.cylinder_limits),
        ):
            bad = np.nonzero(lim[:, 0] >= lim[:, 1])[0]
            if bad.size:
                raise ModelError(f"{where}.{name}[{bad[0]}]: lower {lim[bad[0]]} must be < upper")
        for name, T in (("base", self.base), ("tool", self.tool)):
            R = T[:3, :3]
            if not (
                np.allclose(R @ R.T, np.eye(3), atol=1e-9)
                and np.linalg.det(R) > 0
                and np.allclose(T[3], [0.0, 0.0, 0.0, 1.0])
            ):
                raise ModelError(
                    f"{where}.{name} must be a rigid transform (rotation with "
                    "det +1, last row [0, 0, 0, 1])"
                )
        if np.any(self.joint_rate_limits <= 0.0):
            raise ModelError(
                f"{where}.joint_rate_limits must all be > 0, got {self.joint_rate_limits}"
            )
        tol = 1e-9 * np.maximum(1.0, np.abs(self.joint_limits))
        self._joint_bounds = (
            self.joint_limits[:, 0] - tol[:, 0],
            self.joint_limits[:, 1] + tol[:, 1],
        )
        tol = 1e-9 * np.maximum(1.0, np.abs(self.cylinder_limits))
        self._cylinder_bounds = (
            self.cylinder_limits[:, 0] - tol[:, 0],
            self.cylinder_limits[:, 1] + tol[:, 1],
        )
        #: the bounds as floats (5 lower, 5 upper): one vector is checked in Python
        self._joint_floats = (*self._joint_bounds[0].tolist(), *self._joint_bounds[1].tolist())
        self._cylinder_floats = (*self._cylinder_bounds[0].tolist(),
                                 *self._cylinder_bounds[1].tolist())  # fmt: skip
        self._fixed = np.array([fixed_part(*row[1:]) for row in self.dh])
        self._is_revolute = np.array([t == "R" for t in self.joint_types])
        self._revolute = self._is_revolute.astype(float)
        self._theta0 = np.ascontiguousarray(self.dh[:, 0])
        #: locked joints -> the mask of the free ones, and their indices
        self._free: dict[tuple[int, ...], np.ndarray] = {}
        self._free_list: dict[tuple[int, ...], list[int]] = {}
        self._free_index: dict[tuple[int, ...], np.ndarray] = {}
        #: (damping lambda in m, rows) -> lambda^2 I of the damped least squares
        self._damped: dict[tuple[float, int], np.ndarray] = {}
        self._revolute_list = self._is_revolute.tolist()
        self._frame_cache: dict[bytes, np.ndarray] = {}
        self._cylinder_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        #: the compiled steps' parameters and D-H chain (:func:`step_params`)
        self._chain = step_params(self)
        self._load_linkage(data.get("linkage"), f"{source} [linkage]")
        #: joint index -> the linkage that turns its cylinder into the joint's motion
        self._laws: dict[int, CosineLaw | JibLinkage] = {
            0: self.pitch_law, 2: self.main_law, 3: self.jib_law}
        self._check_consistency()
        self._set_branches()
        self._linkage = pack(self.pitch_law, self.main_law, self.jib_law)  # for the kernels

    @classmethod
    def from_toml(cls, path: str | Path = "harvester.toml") -> BoomKinematics:
        """Load a machine file (a path, or a name in the models folder, e.g. "harvester.toml")."""
        data, p = load_toml(path, "machine file")
        return cls(data, str(p))

    # ------------------------------------------------------------------ input checks
    def check_joints(self, q: np.ndarray) -> np.ndarray:
        """Validate a joint vector (5,) or batch (N, 5): finite and within joint_limits."""
        return self._check(
            q, self.joint_limits, self._joint_bounds, JOINT_SYMBOLS, JOINT_UNITS, "joint",
            self._joint_floats,
        )

    def check_cylinders(self, c: np.ndarray) -> np.ndarray:
        """Validate a cylinder vector (5,) or batch (N, 5): finite and within cylinder_limits."""
        return self._check(
            c,
            self.cylinder_limits,
            self._cylinder_bounds,
            CYLINDER_NAMES,
            CYLINDER_UNITS,
            "cylinder",
            self._cylinder_floats,
        )

    @staticmethod
    def _check(
        x: np.ndarray,
        limits: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray],
        names: tuple[str, ...],
        units: tuple[str, ...],
        kind: str,
        floats: tuple[float, ...],
    ) -> np.ndarray:
        arr = np.asarray(x, dtype=float)
        if arr.shape == (5,):  # one vector: plain float comparisons (False for NaN)
            a, b, c, d, e = arr.tolist()
            la, lb, lc, ld, le, ha, hb, hc, hd, he = floats
            if la <= a <= ha and lb <= b <= hb and lc <= c <= hc and ld <= d <= hd and \
                    le <= e <= he:
                return arr
        if arr.shape[-1:] != (5,) or arr.ndim > 2:
            raise ValueError(
                f"{kind} vector must have shape (5,) or (N, 5) in the order "
                f"{names}, got shape {arr.shape}"
            )
        ok = (arr >= bounds[0]) & (arr <= bounds[1])  # False for NaN
        if not ok.all():
            i = int(np.nonzero(~ok.reshape(-1, 5).all(axis=0))[0][0])
            value = arr.reshape(-1, 5)[~ok.reshape(-1, 5)[:, i], i][0]
            lo, hi = limits[i]
            raise ValueError(
                f"{kind} {names[i]} ({JOINT_NAMES[i]}) = {value} {units[i]} "
                f"is outside its range [{lo}, {hi}] {units[i]}; "
                "give a finite value inside the range"
            )
        return arr

    # ------------------------------------------------------------------ forward kinematics
    def frames(self, q: np.ndarray) -> np.ndarray:
        """World poses (7, 4, 4) of D-H frames 0..5 and of the tool (hanging point), in {0}."""
        return self._frames(q).copy()

    def _frames(self, q: np.ndarray) -> np.ndarray:
        """:meth:`frames`, cached for the last few poses (the controller asks for the same
        pose several times a period); the caller must not modify the result."""
        key = pose_key(q)
        out = self._frame_cache.get(key)
        if out is not None:
            return out
        out = np.empty((7, 4, 4))
        if key is not None and q.flags.c_contiguous and pose_frames(q, *self._chain, out):
            remember(self._frame_cache, key, out)  # (the kernel checked q's range)
            return out
        q = self.check_joints(q)
        if q.ndim != 1:
            raise ValueError(f"frames(q) takes one joint vector of shape (5,), got {q.shape}")
        key = q.tobytes()
        dh_frames(self._theta0, np.ascontiguousarray(q), self._revolute, self._fixed,
                  self.base, self.tool, out)
        remember(self._frame_cache, key, out)
        return out

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """Positions (n, 3) in {0} (m) of the hanging point for the rows of joints ``q``
        (n, 5), in one call: each row as :meth:`forward`'s translation, bit for bit."""
        q = self.check_joints(np.atleast_2d(q))
        out = np.empty((len(q), 3))
        dh_tool_points(self._theta0, np.ascontiguousarray(q), self._revolute, self._fixed,
                       self.base, self.tool, out)
        return out

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Pose (4, 4) of the hanging point in {0}: base T1 T2 T3 T4 T5 tool (paper eq. 13)."""
        return self._frames(q)[6].copy()

    def tip(self, q: np.ndarray) -> np.ndarray:
        """Position (3,) in {0} (m) of the hanging point: :meth:`forward`'s translation."""
        return self._frames(q)[6, :3, 3].copy()

    # ------------------------------------------------------------------ differential kinematics
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian (6, 5) of the hanging point in {0}: rows (linear; angular).

        Units: m/rad or 1 (linear), 1/rad or 0 (angular), for q in (rad, rad, rad, rad, m).
        """
        F = self._frames(q)
        J = np.empty((6, 5))
        J[:3] = np.array(self._linear_columns(F, range(5))).T
        J[3:] = F[:5, :3, 2].T * self._revolute  # joint axes z_0 .. z_4 as columns
        return J

    def _linear_columns(self, F: np.ndarray, joints: Iterable[int]) -> list[list[float]]:
        """The linear part (3,) of the Jacobian column of each of ``joints``, from the frames
        ``F`` of :meth:`_frames`: z_i x (hanging point - origin_i) for a revolute joint, z_i
        for a prismatic one (m/rad or 1)."""
        axes_origins = F[:, :3, 2:].tolist()  # per frame, rows x, y, z of (axis z, origin)
        (_, tx), (_, ty), (_, tz) = axes_origins[6]
        out = []
        for i in joints:
            (zx, px), (zy, py), (zz, pz) = axes_origins[i]
            if self._revolute_list[i]:
                rx, ry, rz = tx - px, ty - py, tz - pz
                out.append([zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx])
            else:
                out.append([zx, zy, zz])
        return out

    def rates(
        self,
        q: np.ndarray,
        v: np.ndarray,
        *,
        damping: float = 0.0,
        locked: tuple[int, ...] = (),
    ) -> np.ndarray:
        """Joint rates (rad/s, m/s) for a Cartesian velocity of the hanging point in {0}.

        ``v``: (6,) (linear m/s; angular rad/s) uses the 6x5 Jacobian, (3,) (linear m/s) the
        position-only 3x5 Jacobian. ``damping`` = 0: least-squares solution by the pseudo-
        inverse (paper eq. 15); ``damping`` = lambda > 0 (m): damped least squares
        J^T (J J^T + lambda^2 I)^-1 v, bounded near singularities. ``locked``: joint indices
        held still (rate 0), e.g. (0,) for the pitch as in the paper's experiment.
        """
        v = np.asarray(v, dtype=float)
        if v.shape not in ((6,), (3,)) or not all(map(math.isfinite, v.tolist())):
            raise ValueError(
                f"v must be a finite (6,) twist (m/s; rad/s) or (3,) linear "
                f"velocity (m/s), got shape {v.shape}"
            )
        if not (math.isfinite(damping) and damping >= 0.0):
            raise ValueError(f"damping = {damping!r} must be >= 0 (m); 0 = pseudo-inverse")
        free = self._free.get(key := tuple(locked))
        if free is None:
            free = self._free[key] = free_joints(locked)
            self._free_index[key] = np.flatnonzero(free)
            self._free_list[key] = self._free_index[key].tolist()
        q_dot = np.zeros(5)
        if v.size == 3 and damping > 0.0:
            damped_rates(self._frames(q), self._free_index[key], self._revolute, damping, v,
                         q_dot)
            return q_dot
        if v.size == 3:  # the linear rows only, laid out (Fortran order) as J[:3, free]
            J = np.array(self._linear_columns(self._frames(q), self._free_list[key])).T
        else:
            J = self.jacobian(q)[:, free]
        if damping > 0.0:
            damped = self._damped.get((damping, v.size))
            if damped is None:
                damped = self._damped[damping, v.size] = damping**2 * np.eye(v.size)
            q_dot[free] = J.T @ np.linalg.solve(J @ J.T + damped, v)
            return q_dot
        try:  # pseudo-inverse of a full-rank J by its normal equations (5x faster than SVD)
            if J.shape[0] <= J.shape[1]:
                q_dot[free] = J.T @ np.linalg.solve(J @ J.T, v)
            else:
                q_dot[free] = np.linalg.solve(J.T @ J, J.T @ v)
        except np.linalg.LinAlgError:  # exactly rank deficient: SVD pseudo-inverse
            q_dot[free] = np.linalg.pinv(J) @ v
        return q_dot

    def limit_rates(self, q_dot: np.ndarray) -> tuple[np.ndarray, float]:
        """Scale all joint rates by one factor so none exceeds its limit (paper steps 7-8).

        Returns (scaled rates, factor <= 1); the direction of ``q_dot`` is kept.
        """
        q_dot = np.asarray(q_dot, dtype=float)
        if q_dot.shape != (5,) or not all(map(math.isfinite, rates := q_dot.tolist())):
            raise ValueError(f"q_dot must be finite with shape (5,), got {q_dot!r}")
        ratio = max(map(truediv, map(abs, rates), self.joint_rate_limits.tolist()))
        factor = 1.0 if ratio <= 1.0 else 1.0 / ratio
        return q_dot * factor, factor

    def joint_step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        dt: float,
        *,
        damping: float = 0.0,
        locked: tuple[int, ...] = (),
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """One control period of the paper's outer loop (steps 6-8).

        Joint rates for the Cartesian velocity ``v`` (see :meth:`rates`), limited by
        :meth:`limit_rates`, integrated over ``dt`` (s). Returns (desired joints at the end of
        the period, limited rates, scale factor). The desired joints are not clipped: check
        them with :meth:`check_joints` (the paper hands over to the operator at a limit).
        """
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt!r} must be a control period > 0 s")
        q_dot, factor = self.limit_rates(self.rates(q, v, damping=damping, locked=locked))
        return np.asarray(q, dtype=float) + q_dot * dt, q_dot, factor

    # ------------------------------------------------------------------ inverse position
    def reachability(
        self,
        target: np.ndarray,
        q0: np.ndarray | None = None,
        *,
        locked: tuple[int, ...] = (),
        tol: float = 1e-6,
    ) -> Reach:
        """Can the hanging point reach ``target`` (m, in {0}) with every joint and cylinder in
        range? Returns a :class:`~cosim.kinematics.ik.Reach` naming the limits in the way."""
        return solve_position(self, target, q0, locked, tol)

    def inverse_position(
        self,
        target: np.ndarray,
        q0: np.ndarray | None = None,
        *,
        locked: tuple[int, ...] = (),
        tol: float = 1e-6,
    ) -> np.ndarray:
        """Joint vector that puts the hanging point at ``target`` (m, in {0}) within ``tol`` (m).

        Raises ValueError naming the blocking limits if the target is out of reach.
        """
        reach = solve_position(self, target, q0, locked, tol)
        if not reach:
            raise ValueError(
                f"target {np.asarray(target).tolist()} m is out of reach (closest "
                f"{reach.error:.3f} m): {'; '.join(reach.blocking)}; move the "
                "machine or pick another target"
            )
        return reach.q

