"""The 3D scene of a boom run, as plain data for the page.

Static part (:meth:`BoomScene.static`): each boom body as the box of its mass data (the
solid box with the body's mass, centre of mass and principal inertia from the machine
file's ``[mechanics]``), the linkage pins, the cylinders (barrel on the base pin, rod on
the eye pin, sized from their length range and the hydraulics file's bores), the hanging
head (shackle, rotator, head box), the stand's trees and the ground.

Per frame (:meth:`BoomScene.frames`): the world pose of every body from the forward
kinematics of the recorded joints ``boom.q1..q5`` (the multibody boom records its joint
encoders, not body poses; where the harvester drives, placed by the recorded chassis
pose ``boom.chassis_x/_y/_heading``), the hanging point (actual tip) and the desired tip from
``ctrl.q_des1..5``, the recorded head position, joints, chamber pressures, phase, load, and
the laser's trunk estimates. :meth:`BoomScene.scan` re-casts the laser's scan from the
recorded head pose (the scan the laser saw, up to its range noise: its points are not
recorded). The same functions feed the replay page and the live stream.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from cosim.control.controller import ACTUATORS
from cosim.errors import ModelError
from cosim.kinematics import CYLINDER_POINTS, BoomKinematics
from cosim.kinematics.names import JOINT_NAMES
from cosim.mechanics.chassis import Pose
from cosim.mechanics.data import MOVING_BODIES, MechanicsData
from cosim.paths import load_toml
from cosim.sensing.laser import LaserScanner
from cosim.sensing.stand import Stand, load_stand

#: the actuator whose chambers drive each cylinder force element (slew: the rack-and-pinion
#: drive, drawn on the pitch body)
CYLINDER_ACTUATOR = {"L_AB": "pitch", "L_CM": "main", "L_DE": "jib", "L_HI": "ext"}
#: the chassis pose signals of a harvester that drives (m, m, rad)
CHASSIS = ("boom.chassis_x", "boom.chassis_y", "boom.chassis_heading")
#: share of the shortest pin-to-pin length taken by the barrel
BARREL_SHARE = 0.9
#: m between the bands drawn on the extension (they slide out of the jib's collar)
BAND_SPACING = 0.25
#: the extension's cross section drawn as this share of the jib's (the inner tube)
INNER_SHARE = 0.8


@dataclass(frozen=True)
class Felling:
    """A felled tree: felled at ``t`` (s), cut at height ``cut_z`` (m, the head's bottom,
    where its saw is), gone at ``t_gone`` (s, its logs dropped; None: still in the head)."""

    t: float
    cut_z: float
    t_gone: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {"t": self.t, "cut_z": round(self.cut_z, 3), "t_gone": self.t_gone}


def felled_tree(message: str) -> str | None:
    """The tree an event message says was felled ("felled aspen1: 363 kg in the head")."""
    return message.split()[1].rstrip(":") if message.startswith("felled ") else None


def _box_of_inertia(mass: float, inertia: np.ndarray) -> list[float]:
    """Edge lengths (m) of the solid box with ``mass`` (kg) and principal ``inertia``
    (kg m^2): I_xx = m (b^2 + c^2) / 12, ..., so a^2 = 6 (tr I - 2 I_xx) / m."""
    d = np.diag(np.asarray(inertia, float))
    return [round(float(math.sqrt(max(6.0 * (d.sum() - 2.0 * i) / mass, 0.0025))), 3)
            for i in d]


def _r4(v: Any) -> list[float]:
    return [round(float(x), 4) for x in v]


def flat(values: Any, decimals: int) -> list[float | None]:
    """``values`` rounded to ``decimals`` as one flat list, non-finite ones as None (null
    in the page's JSON: drawn as missing)."""
    a = np.asarray(values, float)
    out = np.round(a, decimals).astype(object)
    out[~np.isfinite(a)] = None
    return out.ravel().tolist()


def _quats(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4), x y z w as three.js takes them, of rotations (N, 3, 3)."""
    return Rotation.from_matrix(R).as_quat()


class BoomScene:
    """Geometry of a boom run: kinematics ``kin``, mass data ``mech`` (None: boxes spanning
    each body's pins), the ``stand`` and the run's configuration ``config`` (run.json's)."""

    def __init__(self, kin: BoomKinematics, mech: MechanicsData | None, stand: Stand,
                 config: Mapping[str, Any], hydraulics: Mapping[str, Any] | None = None) -> None:
        self.kin, self.mech, self.stand, self.config = kin, mech, stand, config
        self.hydraulics = hydraulics or {}
        self.ground_z = stand.trees[0].ground_z if stand.trees else 0.0
        self.hang = float(config.get("control", {}).get("hang_length", 1.25))
        sens = config.get("sensing", {})
        self.scanner = LaserScanner(fov=float(sens.get("fov", np.pi)),
                                    resolution=float(sens.get("resolution", np.deg2rad(0.25))),
                                    max_range=float(sens.get("max_range", 15.0)),
                                    sigma=float(sens.get("sigma", 0.01)))
        self.bodies = list(MOVING_BODIES)

    @classmethod
    def from_files(cls, machine: str | Path, stand: str | Path, config: Mapping[str, Any],
                   hydraulics: str | Path | None = None) -> BoomScene:
        """From the machine, stand (and hydraulics) files of a run."""
        kin = BoomKinematics.from_toml(machine)
        try:
            mech: MechanicsData | None = MechanicsData.from_toml(machine)
        except ModelError:  # a kinematics-only machine file: pin-spanning boxes
            mech = None
        hyd = (load_toml(hydraulics, "hydraulics file", check=False)[0]  # only its sizes
               if hydraulics else None)
        return cls(kin, mech, load_stand(stand), config, hyd)

    def _q_mid(self) -> np.ndarray:
        return self.kin.joint_limits.mean(axis=1)

    # ------------------------------------------------------------------ static geometry
    def _body_box(self, name: str) -> dict[str, list[float]]:
        """Centre (body frame, m) and edge lengths (m) of the box drawn for body ``name``."""
        if self.mech is not None:
            b = self.mech.bodies[name]
            return {"centre": [round(float(v), 3) for v in b.com],
                    "size": _box_of_inertia(b.mass, b.inertia)}
        pts = [self.kin.points_local[n] for n, bn in self.kin.point_body.items() if bn == name]
        pts = np.array([np.zeros(3), *pts])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return {"centre": [round(float(v), 3) for v in (lo + hi) / 2],
                "size": [round(float(v), 3) for v in np.maximum(hi - lo, 0.15)]}

    def _cylinders(self) -> list[dict[str, Any]]:
        """Each cylinder force element: base and eye pins, barrel and rod length and radius."""
        lo = self.kin.cylinder_lengths_world(self.kin.joint_limits[:, 0])
        hi = self.kin.cylinder_lengths_world(self.kin.joint_limits[:, 1])
        act = self.hydraulics.get("actuator", {})
        out = []
        for name, (base, eye) in CYLINDER_POINTS.items():
            a = CYLINDER_ACTUATOR[name]
            L_min, L_max = sorted((lo[name], hi[name]))
            barrel = BARREL_SHARE * L_min
            bore = float(act.get(a, {}).get("D_piston", 0.12))
            rod = float(act.get(a, {}).get("D_rod", 0.6 * bore))
            out.append({"name": name, "actuator": a, "base": base, "eye": eye,
                        "barrel": round(barrel, 3), "rod": round(L_max - barrel, 3),
                        "r_barrel": round(0.5 * bore + 0.02, 3), "r_rod": round(0.5 * rod, 3)})
        return out

    def _telescope(self) -> dict[str, Any]:
        """The extension sliding in the jib (along the axis its origin moves in the jib's
        frame between the extension's limits): the collar at the jib box's mouth (box
        centre and edges, jib frame, m), the inner tube (extension frame) and bands
        every :data:`BAND_SPACING` m along the extension's box (centres, edges, extension
        frame, m), which show the slide against the collar."""
        q = self._q_mid()
        ends = []
        for q5 in self.kin.joint_limits[4]:
            q[4] = q5
            f = self.kin.body_frames(q)
            ends.append(np.linalg.inv(f["jib"]) @ f["extension"])
        axis = ends[1][:3, 3] - ends[0][:3, 3]
        axis /= np.linalg.norm(axis)
        axis_ext = ends[0][:3, :3].T @ axis
        jib, ext = self._body_box("jib"), self._body_box("extension")
        k = int(np.argmax(np.abs(axis)))
        size = np.asarray(jib["size"], float)
        mouth = np.asarray(jib["centre"]) + np.sign(axis[k]) * 0.5 * size[k] * np.eye(3)[k]
        collar = size * 1.18
        collar[k] = 0.12
        # the inner tube: the extension box's length on the jib's centre line, its cross
        # section INNER_SHARE of the jib's (the jib's box axes in the extension's frame)
        ke = int(np.argmax(np.abs(axis_ext)))
        inner_centre = (np.linalg.inv(ends[0]) @ [*jib["centre"], 1.0])[:3]
        inner_centre[ke] = ext["centre"][ke]
        inner = np.abs(ends[0][:3, :3].T @ size) * INNER_SHARE
        inner[ke] = ext["size"][ke]
        band = inner * 1.04
        band[ke] = 0.03
        n = int(inner[ke] // BAND_SPACING)
        offsets = (np.arange(n) - (n - 1) / 2) * BAND_SPACING
        bands = [inner_centre + o * np.eye(3)[ke] for o in offsets]
        return {"collar": {"centre": _r4(mouth - 0.06 * np.sign(axis[k]) * np.eye(3)[k]),
                           "size": _r4(collar)},
                "inner": {"centre": _r4(inner_centre), "size": _r4(inner)},
                "bands": [_r4(b) for b in bands], "band_size": _r4(band)}

    def _head(self) -> dict[str, Any]:
        """The hanging chain under the tool point: lengths (m) and the head's box."""
        if self.mech is None:
            return {"shackle": 0.25, "rotator": 0.3, "box": [0.9, 0.8, 1.2]}
        h = self.mech.head
        return {"shackle": h["shackle"].length, "rotator": h["rotator"].length,
                "box": _box_of_inertia(h["head"].body.mass, h["head"].body.inertia)}

    def fellings(self, events: list[dict[str, Any]], time: np.ndarray,
                 head_z: np.ndarray) -> dict[str, Felling]:
        """The trees felled in ``events`` (events.json), cut at the head's bottom (its box
        below the recorded head centre ``head_z``, m, over ``time``, s)."""
        half = 0.5 * self._head()["box"][2]
        out: dict[str, Felling] = {}
        for k, e in enumerate(events):
            name = felled_tree(e["message"])
            if name is None:
                continue
            t = float(e["t"])
            z = float(np.interp(t, time, head_z)) - half if len(time) else self.ground_z
            gone = next((float(f["t"]) for f in events[k + 1:]
                         if f["message"].startswith("processed")), None)
            out[name] = Felling(t, max(z, self.ground_z + 0.05), gone)
        return out

    def static(self) -> dict[str, Any]:
        """Everything that does not move: bodies, pins, cylinders, head, trees, scales."""
        kin = self.kin
        common = self.hydraulics.get("common", {})
        p_scale = float(common.get("p_relief", common.get("p_S", 26e6)))
        phases = [p.get("kind", "?") for p in self.config.get("phase", [])]
        return {
            "bodies": {b: self._body_box(b) for b in self.bodies},
            "pins": {n: {"body": b, "xyz": [round(float(v), 4) for v in kin.points_local[n]]}
                     for n, b in kin.point_body.items()},
            "tool": [round(float(v), 4) for v in kin.tool[:3, 3]],
            "cylinders": self._cylinders(),
            "telescope": self._telescope(),
            "slew_range": [round(float(v), 4) for v in self.kin.joint_limits[1]],
            "head": self._head(),
            "hang_length": self.hang,
            "ground_z": self.ground_z,
            "trees": [{"name": t.name, "species": t.species, "base": t.base.tolist(),
                       "axis": [round(float(v), 5) for v in t.axis], "radius": t.radius,
                       "height": t.height, "dbh": t.dbh, "marked": t.marked}
                      for t in self.stand.trees],
            "joints": list(JOINT_NAMES),
            "actuators": list(ACTUATORS),
            "p_scale_MPa": round(p_scale / 1e6, 3),
            "phases": phases,
            "cycle": bool(self.config.get("harvest", {}).get("cycle", False)),
        }

    # ------------------------------------------------------------------ per-frame state
    def joints(self, sig: Mapping[str, np.ndarray], prefix: str = "boom.q") -> np.ndarray:
        """Joints (N, 5) of signals ``prefix1..5``, within their limits (a diverging run's
        last rows are drawn at the end stops) and finite rows only."""
        q = np.column_stack([sig[f"{prefix}{i}"] for i in range(1, 6)])
        q = np.where(np.isfinite(q), q, self._q_mid())
        return np.clip(q, self.kin.joint_limits[:, 0], self.kin.joint_limits[:, 1])

    def frames(self, time: np.ndarray, sig: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """Per-frame state at ``time`` (s, N) from signals ``sig`` (name -> N values), as
        flat rounded lists (stride 7 for a body pose x y z qx qy qz qw, 3 for points)."""
        q = self.joints(sig)
        n = len(q)
        base = self.chassis(sig, n)
        bodies = (["chassis"] if CHASSIS[0] in sig else []) + self.bodies
        poses = {b: np.empty((n, 4, 4)) for b in bodies}
        tip = np.empty((n, 3))
        for k in range(n):
            frames = self.kin.body_frames(q[k])
            for b in bodies:
                poses[b][k] = base[k] @ frames[b]
            tip[k] = (poses["extension"][k] @ self.kin.tool)[:3, 3]
        out: dict[str, Any] = {"t": flat(time, 4)}
        out["bodies"] = {b: flat(np.hstack([np.round(P[:, :3, 3], 4),
                                            np.round(_quats(P[:, :3, :3]), 5)]), 5)
                         for b, P in poses.items()}
        out["tip"] = flat(tip, 4)
        out["q"] = flat(np.column_stack([sig[f"boom.q{i}"] for i in range(1, 6)]), 5)
        # the slew plane's azimuth in the world: the head's rotator faces along it
        yaw = sig["boom.scan_yaw"] if "boom.scan_yaw" in sig else q[:, 1]
        out["yaw"] = flat(yaw, 5)
        if all(f"ctrl.q_des{i}" in sig for i in range(1, 6)):
            q_des = self.joints(sig, "ctrl.q_des")
            out["q_des"] = flat(q_des, 5)
            out["tip_des"] = flat([(base[k] @ self.kin.forward(x))[:3, 3]
                                   for k, x in enumerate(q_des)], 4)
        head = tip - [0.0, 0.0, self.hang]
        for prefix in ("boom.head_w", "boom.head_"):  # the world's, where the chassis moves
            if all(f"{prefix}{c}" in sig for c in "xyz"):
                rec = np.column_stack([sig[f"{prefix}{c}"] for c in "xyz"])
                head = np.where(np.isfinite(rec), rec, head)
                break
        out["head"] = flat(head, 4)
        out["p"] = {a: {s: flat(sig[f"cyl_{a}.p_{s}"] / 1e6, 3) for s in "AB"}
                    for a in ACTUATORS if f"cyl_{a}.p_A" in sig and f"cyl_{a}.p_B" in sig}
        for key, name in (("phase", "ctrl.phase"), ("m_load", "ctrl.m_load")):
            if name in sig:
                out[key] = flat(sig[name], 1)
        trunks = [f"laser.trunk{k}_{c}" for k in range(3) for c in "xyzr"]
        if all(n in sig for n in trunks):
            out["trunks"] = flat(np.column_stack([sig[n] for n in trunks]), 3)
        return out

    def chassis(self, sig: Mapping[str, np.ndarray], n: int) -> np.ndarray:
        """World poses (n, 4, 4) of the chassis frame {0}: from ``boom.chassis_x``, ``_y``,
        ``_heading`` where the harvester drives (:mod:`cosim.mechanics.chassis`), else
        the identity."""
        if not all(c in sig for c in CHASSIS):
            return np.broadcast_to(np.eye(4), (n, 4, 4))
        xyh = np.nan_to_num(np.column_stack([sig[c] for c in CHASSIS]))
        return np.array([Pose(*row).matrix for row in xyh])

    def scan(self, head: np.ndarray, slew: float, felled: set[str]) -> list[float]:
        """The laser's scan from the head at ``head`` (m, world) facing the slew plane's
        azimuth ``slew`` (rad, world), without the ``felled`` trees: its returns on stems as
        flat x y (m, at the head's height)."""
        c, s = math.cos(slew), math.sin(slew)
        pose = np.eye(4)
        pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        pose[:3, 3] = head
        sc = self.scanner.scan(pose, self.stand, self.ground_z, exclude=felled)
        on_stem = (sc.hit >= 0) & sc.valid
        return flat(sc.points_world[on_stem, :2], 3)
