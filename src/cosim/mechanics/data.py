"""Mass data of the boom and the hanging head: the ``[mechanics.*]`` tables of a machine file.

Every boom body of :data:`cosim.kinematics.boom.BODIES` (except the chassis, which is the
ground) needs ``mass`` (kg), ``com`` (m, in the body frame of ``BoomKinematics.body_frames``)
and ``inertia`` (kg m^2, about the centre of mass in the body frame, either the diagonal
``[Ixx, Iyy, Izz]`` or six values ``[Ixx, Iyy, Izz, Iyz, Ixz, Ixy]``).

The head hangs from the tool point through three bodies (``shackle``, ``rotator``, ``head``),
each given along the vertical hanging line: ``length`` (m, from its upper joint to the next
body's joint), ``com_below`` (m, centre of mass below its upper joint) and ``inertia``
(kg m^2, about the centre of mass in the hanging frame: x along the horizontal part of the
pin axis at the tip, z up).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from cosim.errors import ModelError
from cosim.paths import load_toml
from cosim.tables import number_array

#: boom bodies that carry mass (the chassis is the inertial frame)
MOVING_BODIES = ("pitch", "column", "main", "jib", "extension", "link_GJ", "link_JK")
#: bodies of the hanging head, top to bottom
HEAD_BODIES = ("shackle", "rotator", "head")


@dataclass(frozen=True)
class BodyData:
    """Rigid-body mass data: ``mass`` (kg), ``com`` (m, body frame), ``inertia`` (3, 3) (kg m^2,
    about the centre of mass, body frame)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def with_payload(self, mass: float, com: np.ndarray, inertia: np.ndarray) -> BodyData:
        """This body rigidly joined with a payload (same frame): combined mass, COM, inertia."""
        m = self.mass + mass
        c = (self.mass * self.com + mass * np.asarray(com, float)) / m
        inertia_sum = np.zeros((3, 3))
        for mi, ci, ii in ((self.mass, self.com, self.inertia), (mass, com, inertia)):
            d = np.asarray(ci, float) - c
            inertia_sum += np.asarray(ii, float) + mi * (d @ d * np.eye(3) - np.outer(d, d))
        return BodyData(m, c, inertia_sum)


@dataclass(frozen=True)
class HangingBody:
    """A body of the hanging head: ``length`` (m, upper joint to lower joint) and mass data
    with ``com`` on the hanging line, ``com_below`` (m) below the upper joint."""

    length: float
    com_below: float
    body: BodyData


@dataclass(frozen=True)
class MechanicsData:
    """All ``[mechanics]`` data of a machine file.

    ``gravity`` (m/s^2, world frame {0}); ``joint_damping`` (N m s/rad, viscous friction in
    every boom pin); ``slide_damping`` (N s/m, extension slide); ``shackle_damping`` (N m s/rad,
    each of the two shackle pins); ``rotator_damping`` (N m s/rad).
    """

    bodies: dict[str, BodyData]
    head: dict[str, HangingBody]
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    joint_damping: float = 0.0
    slide_damping: float = 0.0
    shackle_damping: float = 0.0
    rotator_damping: float = 0.0
    source: str = "<dict>"

    @classmethod
    def from_toml(cls, path: str | Path = "harvester.toml") -> MechanicsData:
        """Read the ``[mechanics]`` tables of a machine file (path or name in models/)."""
        data, p = load_toml(path, "machine file")
        return cls.from_dict(data, str(p))

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> MechanicsData:
        """Parse and check the ``mechanics`` table of an already loaded machine file."""
        mech = data.get("mechanics")
        if not isinstance(mech, dict):
            raise ModelError(f"{source}: missing table [mechanics]; add the mass data of the "
                             "boom bodies and the head (see models/harvester.toml)")
        bodies_tab = _table(mech, "bodies", f"{source} [mechanics]")
        bodies = {n: _body(_table(bodies_tab, n, f"{source} [mechanics.bodies]"),
                           f"{source} [mechanics.bodies.{n}]") for n in MOVING_BODIES}
        head_tab = _table(mech, "head", f"{source} [mechanics]")
        head = {}
        for n in HEAD_BODIES:
            where = f"{source} [mechanics.head.{n}]"
            tab = _table(head_tab, n, f"{source} [mechanics.head]")
            length = _number(tab, "length", where, minimum=0.0)
            below = _number(tab, "com_below", where, minimum=0.0)
            tab = {**tab, "com": [0.0, 0.0, -below]}
            head[n] = HangingBody(length, below, _body(tab, where))
        where = f"{source} [mechanics]"
        gravity = number_array(mech, "gravity", (3,), where)
        damping = {k: _number(mech, k, where, minimum=0.0, default=0.0)
                   for k in ("joint_damping", "slide_damping")}
        damping.update({k: _number(head_tab, k, f"{where}.head", minimum=0.0, default=0.0)
                        for k in ("shackle_damping", "rotator_damping")})
        return cls(bodies, head, gravity, source=source, **damping)

    def with_damping(self, **values: float) -> MechanicsData:
        """A copy with some damping coefficients replaced (e.g. ``shackle_damping=0``)."""
        return replace(self, **values)

    def total_boom_mass(self) -> float:
        """Mass of all boom bodies without the head (kg)."""
        return sum(b.mass for b in self.bodies.values())

    @property
    def swing_arms(self) -> tuple[float, float]:
        """The head's centre of mass below the shackle's upper (tip) pin and below its
        lower pin (m), along the hanging line: the lever arms of the two swing angles."""
        below = self.head["rotator"].length + self.head["head"].com_below
        return self.head["shackle"].length + below, below

    def total_head_mass(self) -> float:
        """Mass of shackle, rotator and head (kg)."""
        return sum(h.body.mass for h in self.head.values())


def _table(parent: dict, key: str, where: str) -> dict:
    tab = parent.get(key)
    if not isinstance(tab, dict):
        raise ModelError(f"{where}: missing table {key!r}; add [{where.split('[')[-1][:-1]}."
                         f"{key}] with its mass data")
    return tab


def _number(tab: dict, key: str, where: str, minimum: float | None = None,
            default: float | None = None) -> float:
    if key not in tab:
        if default is not None:
            return default
        raise ModelError(f"{where}: missing {key!r}; add it (SI units)")
    value = tab[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ModelError(f"{where}.{key} = {value!r}: expected a finite number")
    if minimum is not None and value < minimum:
        raise ModelError(f"{where}.{key} = {value}: must be >= {minimum}")
    return float(value)


def _body(tab: dict, where: str) -> BodyData:
    mass = _number(tab, "mass", where)
    if mass <= 0.0:
        raise ModelError(f"{where}.mass = {mass}: a rigid body needs a mass > 0 kg")
    com = number_array(tab, "com", (3,), where)
    raw = tab.get("inertia")
    if raw is None:
        raise ModelError(f"{where}: missing 'inertia'; add [Ixx, Iyy, Izz] (kg m^2 about the "
                         "centre of mass)")
    n = len(raw) if isinstance(raw, list) and len(raw) in (3, 6) else 3
    values = number_array(tab, "inertia", (n,), where)
    xx, yy, zz = values[:3]
    yz, xz, xy = values[3:] if values.size == 6 else (0.0, 0.0, 0.0)
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0.0 or eig[0] + eig[1] < eig[2] * (1.0 - 1e-9):
        raise ModelError(f"{where}.inertia = {raw}: not a physical inertia tensor (principal "
                         "moments must be > 0 and obey the triangle inequality)")
    return BodyData(mass, com, inertia)
