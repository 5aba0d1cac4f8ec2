"""The harvester boom: D-H chain, joint <-> cylinder transforms and the linkage points."""

from __future__ import annotations

import math
from collections.abc import Iterable
from operator import truediv
from pathlib import Path

import numpy as np

from cosim.errors import ModelError
from cosim.kinematics.dh import fixed_part, rot_z
from cosim.kinematics.ik import Reach, free_joints, solve_position
from cosim.kinematics.linkage import CosineLaw, JibLinkage
from cosim.kinematics.names import (
    CYLINDER_NAMES,
    CYLINDER_UNITS,
    JOINT_NAMES,
    JOINT_SYMBOLS,
    JOINT_UNITS,
)
from cosim.paths import load_toml
from cosim.tables import number_array

BODIES = ("chassis", "pitch", "column", "main", "jib", "extension", "link_GJ", "link_JK")
#: every linkage point and the body it is fixed to in this mechanism
POINT_BODY = {
    "A": "chassis",  # pitch cylinder base
    "B": "pitch",  # pitch cylinder eye
    "C": "column",  # main cylinder base
    "M": "main",  # main cylinder eye
    "D": "main",  # jib cylinder base
    "E": "link_GJ",  # jib cylinder eye on the rocker
    "G": "main",  # rocker pivot
    "H": "jib",  # extension cylinder base
    "I": "extension",  # extension cylinder eye
    "J": "link_GJ",  # rocker-coupler pin
    "K": "jib",  # coupler-jib pin
    "O1": "chassis",  # pitch pivot
    "O2": "pitch",  # slew bearing centre
    "O3": "column",  # main pivot
    "O4": "main",  # jib pivot
}
#: revolute pins: point -> (body, body); the axis of every pin is :meth:`joint_axes_world`
PINS = {
    "O1": ("chassis", "pitch"),
    "O2": ("pitch", "column"),
    "O3": ("column", "main"),
    "O4": ("main", "jib"),
    "G": ("main", "link_GJ"),
    "J": ("link_GJ", "link_JK"),
    "K": ("link_JK", "jib"),
}
#: cylinder force elements: name -> (point on the barrel body, point on the rod body)
CYLINDER_POINTS = {"L_AB": ("A", "B"), "L_CM": ("C", "M"), "L_DE": ("D", "E"), "L_HI": ("H", "I")}
#: bodies whose points are given in D-H frame i (chassis points are given in {0})
_DH_FRAME = {"pitch": 1, "column": 2, "main": 3, "jib": 4, "extension": 5}
_PIN_AXIS_FRAME = {"O1": 0, "O2": 1, "O3": 2, "O4": 3, "G": 3, "J": 3, "K": 3}
_CHECK_SAMPLES = 801
_MIN_TRANSMISSION_SINE = np.sin(np.radians(10.0))
#: poses kept by the single-pose caches (the controller's measured and desired joints and
#: the poses of its rate limit)
_CACHE_SIZE = 8
_FLOAT = np.dtype(float)


def _pose_key(q: object) -> bytes | None:
    """The cache key of a joint vector that may be in a single-pose cache: its bytes if it is
    a float64 array of shape (5,) (a pose in a cache was checked when it entered), else None."""
    if type(q) is np.ndarray and q.dtype is _FLOAT and q.shape == (5,):
        return q.tobytes()
    return None


def _remember(cache: dict, key: bytes, value: object) -> None:
    """Keep ``value`` under ``key``, dropping the oldest entry beyond :data:`_CACHE_SIZE`."""
    if len(cache) >= _CACHE_SIZE:
        del cache[next(iter(cache))]
    cache[key] = value


class BoomKinematics:
    """Kinematics of the 5-joint harvester boom (pitch, slew, main, jib, extension).

    Build with :meth:`from_toml`. Joint vector ``q = (theta1, theta2, theta3, theta4, d5)``
    in (rad, rad, rad, rad, m); cylinder vector ``c = (L_AB, theta2, L_CM, L_DE, d5)`` in
    (m, rad, m, m, m). See the package docstring for frames, bodies and points.
    """

    joint_types = "RRRRP"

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
        self._prismatic = 1.0 - self._revolute
        #: Rz(theta) Tz(d) flattened, without theta and d: cos theta goes at 0 and 5, sin
        #: theta at 4, -sin theta at 1, d at 11
        self._rz = np.zeros((5, 16))
        self._rz[:, [10, 15]] = 1.0
        #: locked joints -> the mask of the free ones, and their indices
        self._free: dict[tuple[int, ...], np.ndarray] = {}
        self._free_list: dict[tuple[int, ...], list[int]] = {}
        #: (damping lambda in m, rows) -> lambda^2 I of the damped least squares
        self._damped: dict[tuple[float, int], np.ndarray] = {}
        self._revolute_list = self._is_revolute.tolist()
        self._frame_cache: dict[bytes, np.ndarray] = {}
        self._cylinder_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._load_linkage(data.get("linkage"), f"{source} [linkage]")
        #: joint index -> the linkage that turns its cylinder into the joint's motion
        self._laws: dict[int, CosineLaw | JibLinkage] = {
            0: self.pitch_law, 2: self.main_law, 3: self.jib_law}
        self._check_consistency()
        self._set_branches()

    @classmethod
    def from_toml(cls, path: str | Path = "harvester.toml") -> BoomKinematics:
        """Load a machine file (a path, or a name in the models folder, e.g. "harvester.toml")."""
        data, p = load_toml(path, "machine file")
        return cls(data, str(p))

    # ------------------------------------------------------------------ linkage set-up
    def _load_linkage(self, link: dict | None, where: str) -> None:
        if not isinstance(link, dict) or not isinstance(link.get("points"), dict):
            raise ModelError(f"{where}: missing table [linkage] with [linkage.points]")
        self.link_lengths = {k: float(number_array(link, k, (), where)) for k in ("l_GJ", "l_JK")}
        if min(self.link_lengths.values()) <= 0.0:
            raise ModelError(f"{where}: link lengths must be > 0, got {self.link_lengths}")
        branch = link.get("rocker_branch")
        if branch not in (1, -1):
            raise ModelError(f"{where}.rocker_branch = {branch!r}; use +1 or -1")
        self.point_body: dict[str, str] = {}
        self.points_local: dict[str, np.ndarray] = {}
        for name, body in POINT_BODY.items():
            entry = link["points"].get(name)
            if not isinstance(entry, dict) or entry.get("body") != body:
                raise ModelError(
                    f"{where}.points.{name}: need {{ body = {body!r}, xyz = [x, y, z] }} "
                    f"(the point's coordinates in that body's frame, m)"
                )
            self.point_body[name] = body
            self.points_local[name] = number_array(entry, "xyz", (3,), f"{where}.points.{name}")
        if not np.allclose(self.points_local["J"], [self.link_lengths["l_GJ"], 0.0, 0.0]):
            raise ModelError(f"{where}.points.J must be [l_GJ, 0, 0] in the link_GJ frame")
        for name, axis_frame in (("O1", 0), ("O2", 1), ("O3", 2), ("O4", 3)):
            p = self._in_frame(name, axis_frame)
            if np.hypot(p[0], p[1]) > 1e-9:
                raise ModelError(
                    f"{where}.points.{name} must lie on the axis of joint "
                    f"{JOINT_NAMES[axis_frame]} (z of D-H frame {axis_frame})"
                )
        for name in ("D", "G", "E", "K"):
            if abs(self._in_plane3(name)) > 1e-9:
                raise ModelError(
                    f"{where}.points.{name}: the jib linkage is planar; its "
                    "lateral coordinate (z in frame 3 / y in frame 4) must be 0"
                )
        self.pitch_law = CosineLaw(self._in_frame("A", 0), self._pre("B", 0), self.dh[0, 0])
        self.main_law = CosineLaw(self._in_frame("C", 2), self._pre("M", 2), self.dh[2, 0])
        self.jib_law = JibLinkage(
            self._in_frame("D", 3),
            self._in_frame("G", 3),
            self.points_local["E"],
            self.link_lengths["l_GJ"],
            self.link_lengths["l_JK"],
            self._pre("K", 3),
            self.dh[3, 0],
            branch,
        )

    def _in_frame(self, name: str, frame: int) -> np.ndarray:
        """A point fixed to the chassis or to the body of D-H frame ``frame``, in that frame."""
        body = self.point_body[name]
        p = np.append(self.points_local[name], 1.0)
        if body == "chassis":
            return (np.linalg.solve(self.base, p) if frame == 0 else p)[:3]
        if _DH_FRAME.get(body) != frame:
            raise ModelError(f"point {name} is on body {body}, not on the body of frame {frame}")
        return p[:3]

    def _pre(self, name: str, i: int) -> np.ndarray:
        """Point on body i+1 in frame i before the joint rotation: Tz Tx Rx p (m)."""
        return (self._fixed[i] @ np.append(self.points_local[name], 1.0))[:3]

    def _in_plane3(self, name: str) -> float:
        """Coordinate (m) along the jib axis z3 of a jib-linkage point; 0 in the linkage plane."""
        if self.point_body[name] == "jib":
            return float(self._pre(name, 3)[2])
        return float(self.points_local[name][2])

    def _check_consistency(self) -> None:
        """Every cylinder within its stroke and no dead point over the whole joint range."""
        for i in (0, 2, 3):
            q = np.linspace(*self.joint_limits[i], _CHECK_SAMPLES)
            name = f"{JOINT_SYMBOLS[i]} ({JOINT_NAMES[i]})"
            if i == 3 and np.any(np.abs(self.jib_law.state(q)["cos_G"]) > 1.0):
                raise ModelError(
                    f"{self.source}: the jib four-bar G-J-K-O4 cannot be assembled "
                    f"over {name} range {self.joint_limits[i]}; change l_GJ/l_JK"
                )
            margins = self.dead_point_margins(q, i)
            for key, m in margins.items():
                if np.any(m * np.sign(m[len(m) // 2]) < _MIN_TRANSMISSION_SINE):
                    raise ModelError(
                        f"{self.source}: {key} transmission angle of {name} comes "
                        f"within 10 deg of a dead point over the range "
                        f"{self.joint_limits[i]}; move the linkage points"
                    )
            c = self._cylinder(i, q)
            lo, hi = self.cylinder_limits[i]
            if c.min() < lo or c.max() > hi:
                raise ModelError(
                    f"{self.source}: {CYLINDER_NAMES[i]} spans [{c.min():.4f}, "
                    f"{c.max():.4f}] m over the {name} range, outside its stroke "
                    f"[{lo}, {hi}] m; widen cylinder_limits or narrow joint_limits"
                )

    def _set_branches(self) -> None:
        """Assembly branches of the inverse relations, from the middle of the joint range."""
        self._mid = mid = self.joint_limits.mean(axis=1)
        self.pitch_law.sign = np.sign(np.sin(self.pitch_law.phi(mid[0])))
        self.main_law.sign = np.sign(np.sin(self.main_law.phi(mid[2])))
        s = self.jib_law.state(mid[3])
        self.jib_law.drive.sign = np.sign(np.sin(self.jib_law.drive.phi(s["psi"])))
        self.jib_law.k_sign = np.sign(s["J"][0] * s["K"][1] - s["J"][1] * s["K"][0])
        self._psi_mid = float(s["psi"])

    def dead_point_margins(self, q_i: np.ndarray, i: int) -> dict[str, np.ndarray]:
        """Signed sines of the transmission angles of joint i's linkage at joint values q_i."""
        if i == 0:
            return {"pitch A-O1-B": np.sin(self.pitch_law.phi(q_i))}
        if i == 2:
            return {"main C-O3-M": np.sin(self.main_law.phi(q_i))}
        if i == 3:
            return {f"jib {k}": v for k, v in self.jib_law.margins(q_i).items()}
        raise ValueError(f"joint {i} ({JOINT_NAMES[i]}) is driven directly, it has no linkage")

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
        key = _pose_key(q)
        out = self._frame_cache.get(key)
        if out is not None:
            return out
        q = self.check_joints(q)
        if q.ndim != 1:
            raise ValueError(f"frames(q) takes one joint vector of shape (5,), got {q.shape}")
        key = q.tobytes()
        theta = self.dh[:, 0] + q * self._revolute
        Rz = self._rz.copy()
        Rz[:, 0] = Rz[:, 5] = np.cos(theta)
        s = np.sin(theta)
        Rz[:, 4] = s
        Rz[:, 1] = -s
        Rz[:, 11] = q * self._prismatic  # Tz(q) commutes with Rz: slide along z_(i-1)
        T = Rz.reshape(5, 4, 4) @ self._fixed  # T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)
        frame = self.base
        chain = [frame]
        for i in range(5):
            frame = frame.dot(T[i])  # ndarray.dot: the same BLAS product as @, less overhead
            chain.append(frame)
        chain.append(frame.dot(self.tool))
        out = np.array(chain)
        _remember(self._frame_cache, key, out)
        return out

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Pose (4, 4) of the hanging point in {0}: base T1 T2 T3 T4 T5 tool (paper eq. 13)."""
        return self._frames(q)[6].copy()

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
            self._free_list[key] = np.flatnonzero(free).tolist()
        if v.size == 3:  # the linear rows only, laid out (Fortran order) as J[:3, free]
            J = np.array(self._linear_columns(self._frames(q), self._free_list[key])).T
        else:
            J = self.jacobian(q)[:, free]
        q_dot = np.zeros(5)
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

    # ------------------------------------------------------------------ cylinders
    def _cylinder(self, i: int, q_i: np.ndarray) -> np.ndarray:
        law = self._laws.get(i)
        return np.asarray(q_i, dtype=float) if law is None else law.length(q_i)

    def to_cylinders(self, q: np.ndarray) -> np.ndarray:
        """Cylinder variables (L_AB, theta2, L_CM, L_DE, d5) in (m, rad, m, m, m) for joints q."""
        if np.ndim(q) == 1:
            return self._cylinders_one(q)[0].copy()
        q = self.check_joints(q)
        return np.stack([self._cylinder(i, q[..., i]) for i in range(5)], axis=-1)

    def _cylinders_one(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cylinder variables and the diagonal of dc/dq at one joint vector (checked here), in
        scalar closed form and cached for the last few poses; not to be modified."""
        out = self._cylinder_cache.get(_pose_key(q))
        if out is None:
            q = self.check_joints(q)
            if q.ndim != 1:
                raise ValueError(f"the cylinder transform takes one joint vector of shape (5,), "
                                 f"got {q.shape}")
            theta1, theta2, theta3, theta4, d5 = q.tolist()
            c0, r0 = self.pitch_law.length_rate(theta1)
            c2, r2 = self.main_law.length_rate(theta3)
            c3, r3 = self.jib_law.length_rate(theta4)
            out = np.array([c0, theta2, c2, c3, d5]), np.array([r0, 1.0, r2, r3, 1.0])
            _remember(self._cylinder_cache, q.tobytes(), out)
        return out

    def to_joints(self, c: np.ndarray) -> np.ndarray:
        """Joint vector q (rad, rad, rad, rad, m) for cylinder variables c; exact inverse."""
        c = self.check_cylinders(c)
        mid = self._mid
        q = np.stack(
            [
                self.pitch_law.angle(c[..., 0], mid[0]),
                c[..., 1],
                self.main_law.angle(c[..., 2], mid[2]),
                self.jib_law.angle(c[..., 3], self._psi_mid, mid[3]),
                c[..., 4],
            ],
            axis=-1,
        )
        bad = np.isnan(q)
        if bad.any():
            i = int(np.nonzero(bad.reshape(-1, 5).any(axis=0))[0][0])
            raise ValueError(
                f"cylinder {CYLINDER_NAMES[i]} ({JOINT_NAMES[i]}) = "
                f"{np.atleast_1d(c[..., i])[np.atleast_1d(bad[..., i])][0]} m cannot be "
                "assembled with the linkage; keep it inside the joint range's image"
            )
        return q

    def cylinder_jacobian(self, q: np.ndarray) -> np.ndarray:
        """dc/dq (5, 5), diagonal: each cylinder moves one joint; units m/rad or 1."""
        return np.diag(self.cylinder_rates(q))

    def cylinder_rates(self, q: np.ndarray) -> np.ndarray:
        """The diagonal (5,) of :meth:`cylinder_jacobian`: dc_i/dq_i (m/rad or 1)."""
        return self.cylinder_state(q)[1]

    def cylinder_state(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cylinder variables (5,) of :meth:`to_cylinders` and their rates dc_i/dq_i (5,) of
        :meth:`cylinder_rates` at one joint vector ``q``, from one evaluation of the linkage."""
        c, rates = self._cylinders_one(q)
        return c.copy(), rates.copy()

    def min_cylinder_rates(self, q: np.ndarray, reach: np.ndarray) -> np.ndarray:
        """The smallest |dc_i/dq_i| (5,) (m/rad or 1) at the joint values q_i - reach_i, q_i
        and q_i + reach_i, each clipped to the joint range: the slowest transmission within
        ``reach`` (5,) (rad, m; >= 0) of the joints ``q``. Each cylinder moves one joint, so
        the joints are taken one by one."""
        at_q = self._cylinders_one(q)[1].tolist()  # checks q (a cached pose was checked)
        reach = np.asarray(reach, dtype=float)
        if reach.shape != (5,) or not all(map((0.0).__le__, reach.tolist())):
            raise ValueError(f"min_cylinder_rates takes a reach (5,) >= 0, got {reach!r}")
        values, reach_list, limits = np.asarray(q).tolist(), reach.tolist(), \
            self.joint_limits.tolist()
        out = [1.0] * 5  # slew and extension: the joint is the actuator
        for i, law in self._laws.items():
            x, r, (a, b) = values[i], reach_list[i], limits[i]
            rate = law.length_rate
            mid = at_q[i] if a <= x <= b else rate(min(max(x, a), b))[1]
            out[i] = min(abs(rate(min(max(x - r, a), b))[1]), abs(mid),
                         abs(rate(min(max(x + r, a), b))[1]))
        return np.array(out)

    def rated_actuator_rates(self, samples: int = 21) -> np.ndarray:
        """Each actuator's rated speed (5,): its joint's rate limit times the largest
        |dc_i/dq_i| over the joint range (m/s; rad/s for the slew), the speed the joint-rate
        limiting lets it reach."""
        grid = np.linspace(self.joint_limits[:, 0], self.joint_limits[:, 1], samples)
        ratio = np.max([np.abs(np.diag(self.cylinder_jacobian(q))) for q in grid], axis=0)
        return self.joint_rate_limits * ratio

    # ------------------------------------------------------------------ bodies and points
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
        axes = {pin: F[f][:3, 2].copy() for pin, f in _PIN_AXIS_FRAME.items()}
        axes["extension"] = F[4][:3, 2].copy()
        return axes

    def cylinder_lengths_world(self, q: np.ndarray) -> dict[str, float]:
        """Distance (m) between the two end points of every cylinder in :data:`CYLINDER_POINTS`."""
        p = self.points_world(q)
        return {n: float(np.linalg.norm(p[b] - p[a])) for n, (a, b) in CYLINDER_POINTS.items()}
