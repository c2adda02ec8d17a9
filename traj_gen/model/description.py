"""Robot description: a robot yaml file parsed into validated, immutable dataclasses.

The family covered: a floating body (optionally with a lateral hip link rigidly fixed to it)
and legs, each a chain of cylindrical links joined by actuated pitch joints, ending in a point
foot. Conventions are documented in docs/model.md. Units are SI; yaml keys ending in ``_deg``
hold degrees and are converted to radians here, so nothing downstream sees degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from traj_gen.errors import InvalidRequest

SCHEMA_VERSION = 1
BASE_COORDINATES = ("x", "y", "z", "phi", "theta", "psi")
BODY_PITCH = "theta"
# What the (3.40) limit of a hip (a joint whose parent is the body) is measured from
# (docs/model.md, "The hip limit"): "absolute" limits the thigh's absolute pitch, as (3.40)
# is printed (the default); "body" limits the flexion relative to the body axis (a physical
# hip stop, our first reading). The knee row is relative to the thigh in both.
HIP_LIMIT_REFERENCES = ("body", "absolute")
DEFAULT_HIP_LIMIT = "absolute"


@dataclass(frozen=True)
class LinkSpec:
    """A solid cylinder. Its axis is the link's local x axis (the hip link's: local y)."""

    name: str
    mass: float  # kg
    length: float  # m
    radius: float  # m

    @property
    def axial_inertia(self) -> float:
        """(3.20): 1/2 m r^2, about the cylinder axis (kg m^2)."""
        return 0.5 * self.mass * self.radius**2

    @property
    def transverse_inertia(self) -> float:
        """(3.18)/(3.19): m (3 r^2 + l^2) / 12, about any axis through the COM normal to it."""
        return self.mass * (3 * self.radius**2 + self.length**2) / 12.0


@dataclass(frozen=True)
class JointSpec:
    """An actuated pitch joint between two links given by their absolute pitch coordinates.

    The joint's relative angle is ``child - parent``; torque tau does virtual work
    ``tau * d(child - parent)``. The (3.40) limit ``limit`` (rad) applies, with
    ``limit_reference`` "parent", to the flexion ``flexion_sign * (child - parent)``; with
    "absolute", to the child's absolute pitch in the thesis's angle convention (a hip with
    ``hip_limit: absolute``; robot.py maps it to our coordinates).
    """

    name: str
    parent_coordinate: str
    child_coordinate: str
    flexion_sign: int
    limit: tuple[float, float]  # rad
    limit_reference: str = "parent"  # "parent" | "absolute"


@dataclass(frozen=True)
class LegLinkSpec:
    link: LinkSpec
    coordinate: str  # its absolute pitch coordinate
    joint: JointSpec  # the joint to its parent


@dataclass(frozen=True)
class LegSpec:
    name: str
    lateral_offset: float  # m along the body's +y (left) axis, from the base point
    links: tuple[LegLinkSpec, ...]  # proximal first
    foot: str


@dataclass(frozen=True)
class MotorSpec:
    """Linear speed-torque model (3.38)."""

    name: str
    stall_torque: float  # N m
    no_load_speed: float  # rad/s


@dataclass(frozen=True)
class RobotDescription:
    name: str
    gravity: float  # m/s^2, along world -z
    body: LinkSpec
    body_base_point: str  # "center" or "end": where (x, y, z) sits on the body axis
    hip_link: LinkSpec | None
    legs: tuple[LegSpec, ...]
    motor: MotorSpec
    hip_limit: str  # one of HIP_LIMIT_REFERENCES: what the hips' (3.40) limit is measured from
    bounds: dict[str, tuple[float, float]]  # coordinate -> (lower, upper), SI (m, rad)
    q_rest: tuple[float, ...]  # (nq,) SI
    source_text: str  # the yaml file's exact content
    source_path: str

    @property
    def coordinates(self) -> tuple[str, ...]:
        return BASE_COORDINATES + tuple(ll.coordinate for leg in self.legs for ll in leg.links)

    @property
    def joints(self) -> tuple[JointSpec, ...]:
        return tuple(ll.joint for leg in self.legs for ll in leg.links)

    @property
    def feet(self) -> tuple[str, ...]:
        return tuple(leg.foot for leg in self.legs)

    @property
    def links(self) -> tuple[LinkSpec, ...]:
        """All links: body, hip link (if any), then each leg's links proximal first."""
        hip = (self.hip_link,) if self.hip_link is not None else ()
        return (self.body, *hip, *(ll.link for leg in self.legs for ll in leg.links))

    @property
    def total_mass(self) -> float:
        return sum(link.mass for link in self.links)


def _err(path: str, message: str) -> InvalidRequest:
    return InvalidRequest("robot", f"{path}: {message}")


def _positive(data: dict, key: str, where: str) -> float:
    if key not in data:
        raise _err(where, f"missing '{key}'")
    try:
        value = float(data[key])
    except (TypeError, ValueError):
        raise _err(where, f"'{key}' must be a number, got {data[key]!r}") from None
    if not value > 0 or not math.isfinite(value):
        raise _err(where, f"'{key}' must be positive and finite, got {value}")
    return value


def _link(data: Any, where: str) -> LinkSpec:
    if not isinstance(data, dict) or "name" not in data:
        raise _err(where, "a link needs a mapping with name, mass, length, radius")
    return LinkSpec(
        name=str(data["name"]),
        mass=_positive(data, "mass", where),
        length=_positive(data, "length", where),
        radius=_positive(data, "radius", where),
    )


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise _err(where, f"expected [lower, upper], got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise _err(where, f"lower {lo} must be below upper {hi}")
    return lo, hi


def _bounds(data: Any, coordinates: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """Keys are '<coordinate>_m' (x, y, z) or '<coordinate>_deg' (angles); every one required."""
    if not isinstance(data, dict):
        raise _err("bounds", "missing mapping")
    out: dict[str, tuple[float, float]] = {}
    for c in coordinates:
        if c in ("x", "y", "z"):
            out[c] = _pair(data.get(f"{c}_m"), f"bounds.{c}_m")
        else:
            lo, hi = _pair(data.get(f"{c}_deg"), f"bounds.{c}_deg")
            out[c] = (math.radians(lo), math.radians(hi))
    known = {f"{c}_m" for c in ("x", "y", "z")} | {f"{c}_deg" for c in coordinates}
    extra = sorted(set(data) - known)
    if extra:
        raise _err("bounds", f"unknown keys {extra}; allowed: {sorted(known)}")
    return out


def _q_rest(data: Any, coordinates: tuple[str, ...]) -> tuple[float, ...]:
    if not isinstance(data, dict):
        raise _err("q_rest", "missing mapping with position_m and angles_deg")
    pos, ang = data.get("position_m") or {}, data.get("angles_deg") or {}
    values = []
    for c in coordinates:
        if c in ("x", "y", "z"):
            if c not in pos:
                raise _err("q_rest.position_m", f"missing '{c}'")
            values.append(float(pos[c]))
        else:
            if c not in ang:
                raise _err("q_rest.angles_deg", f"missing '{c}'")
            values.append(math.radians(float(ang[c])))
    return tuple(values)


def parse_description(text: str, source_path: str = "<string>") -> RobotDescription:
    """Parse and validate a robot yaml document. Raises InvalidRequest("robot", ...)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise _err(source_path, f"not valid yaml: {exc}") from None
    if not isinstance(data, dict):
        raise _err(source_path, "top level must be a mapping")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise _err(source_path, f"schema_version must be {SCHEMA_VERSION}")

    body = _link(data.get("body"), "body")
    base_point = (data.get("body") or {}).get("base_point")
    if base_point not in ("center", "end"):
        raise _err("body.base_point", f"must be 'center' or 'end', got {base_point!r}")
    hip = None if data.get("hip_link") is None else _link(data["hip_link"], "hip_link")
    hip_limit = data.get("hip_limit", DEFAULT_HIP_LIMIT)
    if hip_limit not in HIP_LIMIT_REFERENCES:
        raise _err("hip_limit", f"must be 'body' (the hip flexion relative to the body axis) "
                   f"or 'absolute' (the thigh's absolute pitch, (3.40) as printed), "
                   f"got {hip_limit!r}")

    legs_data = data.get("legs")
    if not isinstance(legs_data, list) or not legs_data:
        raise _err("legs", "need a non-empty list of legs")
    legs = []
    for i, leg in enumerate(legs_data):
        where = f"legs[{i}]"
        offset = float(leg.get("lateral_offset", 0.0))
        half_width = 0.0 if hip is None else hip.length / 2
        if abs(offset) > half_width + 1e-12:
            # Without a hip link (or beyond its ends) nothing would carry the leg.
            raise _err(where, f"|lateral_offset| {abs(offset)} exceeds the hip half-width")
        parent = BODY_PITCH
        links = []
        for j, ld in enumerate(leg.get("links") or []):
            lw = f"{where}.links[{j}]"
            link = _link(ld, lw)
            coord, joint = ld.get("coordinate"), ld.get("joint")
            if not coord or not joint:
                raise _err(lw, "needs 'coordinate' and 'joint' names")
            sign = ld.get("flexion_sign", 1)
            if sign not in (1, -1):
                raise _err(lw, f"flexion_sign must be 1 or -1, got {sign!r}")
            lo, hi = _pair(ld.get("limit_deg"), f"{lw}.limit_deg")
            # Only a hip (the joint to the body) can be limited absolutely: the thesis's
            # second row of (3.40) is the knee relative to the thigh.
            reference = "absolute" if parent == BODY_PITCH and hip_limit == "absolute" \
                else "parent"
            spec = JointSpec(str(joint), parent, str(coord), int(sign),
                             (math.radians(lo), math.radians(hi)), reference)
            links.append(LegLinkSpec(link, str(coord), spec))
            parent = str(coord)
        if not links:
            raise _err(where, "a leg needs at least one link")
        legs.append(LegSpec(str(leg.get("name", f"leg{i}")), offset, tuple(links),
                            str(leg.get("foot", f"foot{i}"))))

    motor_data = data.get("motor") or {}
    motor = MotorSpec(
        name=str(motor_data.get("name", "")),
        stall_torque=_positive(motor_data, "stall_torque_Nm", "motor"),
        no_load_speed=_positive(motor_data, "no_load_speed_rad_s", "motor"),
    )

    partial = RobotDescription(
        name=str(data.get("name") or Path(source_path).stem),
        gravity=_positive(data, "gravity", source_path),
        body=body, body_base_point=base_point, hip_link=hip, legs=tuple(legs), motor=motor,
        hip_limit=hip_limit, bounds={}, q_rest=(), source_text=text, source_path=source_path,
    )
    coords = partial.coordinates
    names = [lk.name for lk in partial.links] + list(coords) + [j.name for j in partial.joints]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise _err(source_path, f"duplicate link/coordinate/joint names {dupes}")
    if len(set(partial.feet)) != len(partial.feet):
        raise _err(source_path, "duplicate foot names")

    return RobotDescription(
        **{**partial.__dict__, "bounds": _bounds(data.get("bounds"), coords),
           "q_rest": _q_rest(data.get("q_rest"), coords)}
    )


def load_description(path: str | Path) -> RobotDescription:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InvalidRequest("robot", f"cannot read robot file {path}: {exc}") from None
    return parse_description(text, str(path))
