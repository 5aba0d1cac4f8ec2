"""The machine file (``models/harvester.toml``): the boom's D-H table, joint and cylinder
ranges, the linkage points and the mass data of the boom bodies and the hanging head."""

from __future__ import annotations

from typing import Any

from cosim.schema.core import Kind, Schema, Where, number, string, table, vector

JOINTS = ["pitch", "slew", "main", "jib", "extension"]
CYLINDERS = ["L_AB", "theta2", "L_CM", "L_DE", "d5"]
BODIES = ("pitch", "column", "main", "jib", "extension", "link_GJ", "link_JK")
HEAD = ("shackle", "rotator", "head")
POINTS = ("A", "B", "C", "M", "D", "E", "G", "H", "I", "J", "K", "O1", "O2", "O3", "O4")
POINT_BODIES = ("chassis", "pitch", "column", "main", "jib", "extension", "link_GJ",
                "link_JK")


def _rows(n: int, m: int, unit: str, description: str) -> Schema:
    return {"type": "array", "minItems": n, "maxItems": n, "unit": unit,
            "description": description,
            "items": {"type": "array", "items": {"type": "number"}, "minItems": m,
                      "maxItems": m}}


def _names(names: list[str], description: str) -> Schema:
    return {"type": "array", "const": names, "description": description, "default": names}


_MASS = number("kg", "mass", gt=0.0, le=1.0e5)
_INERTIA = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 6,
            "unit": "kg m^2", "description": "about the centre of mass: [Ixx, Iyy, Izz] "
            "or [Ixx, Iyy, Izz, Iyz, Ixz, Ixy]"}

KINEMATICS = table({
    "joints": _names(JOINTS, "the joints, in order"),
    "joint_types": string("R revolute, P prismatic", enum=("RRRRP",)),
    "dh": _rows(5, 4, "rad, m, m, rad", "D-H rows [theta_offset, d_offset, a, alpha]"),
    "base": _rows(4, 4, "m", "chassis frame {0} -> D-H frame 0 (homogeneous)"),
    "tool": _rows(4, 4, "m", "frame 5 -> the head's hanging point (homogeneous)"),
    "joint_limits": _rows(5, 2, "rad, m", "[lower, upper] of each joint"),
    "joint_rate_limits": vector(5, "rad/s, m/s", "largest joint rates",
                                {"type": "number", "exclusiveMinimum": 0.0}),
    "cylinders": _names(CYLINDERS, "the cylinder coordinates, in order"),
    "cylinder_limits": _rows(5, 2, "m, rad", "[min, max] pin-to-pin length (slew: angle)"),
}, "the boom's geometry (cosim.kinematics)",
    required=["joint_types", "dh", "base", "tool", "joint_limits", "joint_rate_limits",
              "cylinder_limits"])

LINKAGE = table({
    "l_GJ": number("m", "rocker G-J", gt=0.0, le=10.0),
    "l_JK": number("m", "coupler J-K", gt=0.0, le=10.0),
    "rocker_branch": {"type": "integer", "enum": [1, -1], "description": "J counter-clockwise "
                      "(+1) or clockwise (-1) of the line G->K"},
    "points": table({}, "linkage points: { body = ..., xyz = [x, y, z] } in the body's frame",
                    names=POINTS, values=table({
                        "body": string("the body it is fixed to", enum=POINT_BODIES),
                        "xyz": vector(3, "m", "coordinates in that body's frame"),
                    }, "a point", required=["body", "xyz"])),
}, "the linkage of the cylinders", required=["l_GJ", "l_JK", "rocker_branch", "points"])

_BODY = table({"mass": _MASS, "com": vector(3, "m", "centre of mass in the body frame"),
               "inertia": _INERTIA}, "a boom body's mass data",
              required=["mass", "com", "inertia"])
_HANGING = table({
    "mass": _MASS,
    "length": number("m", "upper joint to the next body's joint", ge=0.0, le=10.0),
    "com_below": number("m", "centre of mass below the upper joint", ge=0.0, le=10.0),
    "inertia": _INERTIA}, "a body of the hanging head",
    required=["mass", "length", "com_below", "inertia"])

MECHANICS = table({
    "gravity": vector(3, "m/s^2", "gravity in {0}", default=[0.0, 0.0, -9.81]),
    "joint_damping": number("N m s/rad", "viscous friction in every boom pin", ge=0.0,
                            default=0.0),
    "slide_damping": number("N s/m", "viscous friction of the extension slide", ge=0.0,
                            default=0.0),
    "bodies": table({n: _BODY for n in BODIES}, "mass data per boom body",
                    required=BODIES),
    "head": table({
        "shackle_damping": number("N m s/rad", "each shackle pin's damper", ge=0.0,
                                  default=0.0),
        "rotator_damping": number("N m s/rad", "the rotator's drag", ge=0.0, default=0.0),
        **{n: _HANGING for n in HEAD}}, "the hanging head", required=HEAD),
}, "mass data for the multibody model (cosim.mechanics)", required=["gravity", "bodies",
                                                                   "head"])

SCHEMA = table({"kinematics": KINEMATICS, "linkage": LINKAGE, "mechanics": MECHANICS},
               "a machine file", required=["kinematics", "linkage"])


def _ordered_limits(data: dict[str, Any], where: Where) -> list[str]:
    """Every [lower, upper] range must have lower < upper."""
    kin = data["kinematics"]
    out = []
    for key, names in (("joint_limits", JOINTS), ("cylinder_limits", CYLINDERS)):
        for name, (lo, hi) in zip(names, kin[key], strict=True):
            if not lo < hi:
                out.append(f"{where('')}: kinematics.{key} of {name} = [{lo:g}, {hi:g}] is "
                           "empty or reversed; give [lower, upper] with lower < upper")
    return out


def _inertias(data: dict[str, Any], where: Where) -> list[str]:
    """Principal moments positive and each at most the sum of the other two."""
    mech = data.get("mechanics")
    if mech is None:
        return []
    tables = [(f"mechanics.bodies.{n}", mech["bodies"][n]) for n in BODIES]
    tables += [(f"mechanics.head.{n}", mech["head"][n]) for n in HEAD]
    out = []
    for key, tab in tables:
        i = tab["inertia"][:3]
        if min(i) <= 0 or 2 * max(i) > sum(i) * (1 + 1e-9):
            out.append(f"{where(key + '.inertia')} kg m^2 is not a rigid body's: each of Ixx, "
                       "Iyy, Izz must be > 0 and at most the sum of the other two")
    return out


KIND = Kind("machine", "machine file", SCHEMA, (_ordered_limits, _inertias),
            example="models/harvester.toml")
