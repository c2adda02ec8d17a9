"""Numeric frames of a robot description: the TF tree, forward kinematics and URDF text.

Frames (all right-handed, SI):

* ``world``: the ground plane is z = 0, z up.
* the body link's frame (named after the body link, e.g. ``body``): origin at the base point
  (x, y, z), rotation R_body = Rz(psi) Rx(phi) Ry(theta). Its local x axis is the body
  cylinder's axis (at theta = 90 deg it points down); a hip link is rigidly part of it.
* every leg link's frame (named after the link): origin at its proximal joint, rotation
  Rz(psi) Rx(phi) Ry(pitch) with the link's absolute pitch; the link runs along local +x.
  Relative to its parent it is the revolute joint (named after the JointSpec) about local y
  with angle ``child pitch - parent pitch``.
* every foot frame (named after the foot): the distal end of the leg's last link, with that
  link's rotation.

This is the same geometry as traj_gen.model.derivation (test_io_frames cross-checks the foot
positions against the model), computed from the description alone so that exporting a
trajectory never needs the symbolic derivation.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from traj_gen.errors import InvalidRequest
from traj_gen.model.description import (
    BODY_PITCH,
    RobotDescription,
    load_description,
)

WORLD_FRAME = "world"


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    r = np.asarray(rotation, dtype=float)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        w, x = 0.25 * s, (r[2, 1] - r[1, 2]) / s
        y, z = (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        w, x = (r[2, 1] - r[1, 2]) / s, 0.25 * s
        y, z = (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        w, x = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s
        y, z = 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        w, x = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s
        y, z = (r[1, 2] + r[2, 1]) / s, 0.25 * s
    quat = np.array([x, y, z, w])
    quat /= np.linalg.norm(quat)
    if quat[3] < 0:
        quat = -quat
    return float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])


def robot_file(name: str) -> Path:
    """The yaml file of a robot given by name (config/robots/<name>.yaml) or by path."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    here = Path(__file__).resolve().parents[2] / "config" / "robots" / f"{name}.yaml"
    share = Path(sys.prefix) / "share" / "traj_gen" / "config" / "robots" / f"{name}.yaml"
    candidates = [here, share]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    known = sorted(p.stem for p in here.parent.glob("*.yaml"))
    raise InvalidRequest("robot", f"unknown robot {name!r}; known: {known} or a path to a yaml")


def description(name: str) -> RobotDescription:
    return load_description(robot_file(name))


@dataclass(frozen=True)
class Frame:
    name: str
    parent: str
    joint: str  # joint name; "" for fixed or the floating base
    translation: tuple[float, float, float]  # in the parent frame, m (fixed part)


class RobotFrames:
    """The kinematic tree of one robot description, evaluated numerically."""

    def __init__(self, desc: RobotDescription) -> None:
        self.desc = desc
        self.coordinates = desc.coordinates
        self._idx = {c: i for i, c in enumerate(self.coordinates)}
        self.base = desc.body.name
        frames: list[Frame] = []
        self._pitch_of: dict[str, tuple[str, str]] = {}  # frame -> (parent pitch, own pitch)
        if desc.hip_link is not None:
            frames.append(Frame(desc.hip_link.name, self.base, "", (0.0, 0.0, 0.0)))
        for leg in desc.legs:
            parent, offset = self.base, (0.0, float(leg.lateral_offset), 0.0)
            parent_pitch = BODY_PITCH
            for ll in leg.links:
                frames.append(Frame(ll.link.name, parent, ll.joint.name, offset))
                self._pitch_of[ll.link.name] = (parent_pitch, ll.coordinate)
                parent, offset, parent_pitch = ll.link.name, (ll.link.length, 0.0, 0.0), \
                    ll.coordinate
            frames.append(Frame(leg.foot, parent, "", offset))
        self.frames = tuple(frames)
        self.joint_coordinates = {
            j.name: (j.parent_coordinate, j.child_coordinate) for j in desc.joints
        }

    # ----- per configuration -----

    def base_rotation(self, q: np.ndarray) -> np.ndarray:
        i = self._idx
        return rot_z(q[i["psi"]]) @ rot_x(q[i["phi"]]) @ rot_y(q[i[BODY_PITCH]])

    def joint_positions(self, q: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """Relative joint angles child - parent, rad, for joints ``names``."""
        return np.array([q[self._idx[c]] - q[self._idx[p]]
                         for p, c in (self.joint_coordinates[n] for n in names)])

    def joint_matrix(self, names: tuple[str, ...]) -> np.ndarray:
        """(n_joints, nq) matrix S with joint angle = S q (so rates are S dq)."""
        s = np.zeros((len(names), len(self.coordinates)))
        for row, name in enumerate(names):
            p, c = self.joint_coordinates[name]
            s[row, self._idx[c]] += 1.0
            s[row, self._idx[p]] -= 1.0
        return s

    def local_transforms(self, q: np.ndarray) -> list[tuple[Frame, np.ndarray, np.ndarray]]:
        """(frame, translation in parent, rotation relative to parent) for every frame."""
        out = []
        for frame in self.frames:
            pitches = self._pitch_of.get(frame.name)
            if pitches is None:
                rot = np.eye(3)
            else:
                rot = rot_y(q[self._idx[pitches[1]]] - q[self._idx[pitches[0]]])
            out.append((frame, np.array(frame.translation), rot))
        return out

    def world_poses(self, q: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """frame -> (position, rotation) in the world frame, base frame included."""
        i = self._idx
        poses = {self.base: (np.array([q[i["x"]], q[i["y"]], q[i["z"]]]),
                             self.base_rotation(q))}
        for frame, trans, rot in self.local_transforms(q):
            p_pos, p_rot = poses[frame.parent]
            poses[frame.name] = (p_pos + p_rot @ trans, p_rot @ rot)
        return poses

    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """(n_feet, 3) world-frame foot positions, m."""
        poses = self.world_poses(q)
        return np.array([poses[f][0] for f in self.desc.feet])

    def foot_velocities(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """(n_feet, 3) world-frame foot velocities, m/s (central difference along dq)."""
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        scale = max(1.0, float(np.max(np.abs(dq))))
        h = 1e-6 / scale
        return (self.foot_positions(q + h * dq) - self.foot_positions(q - h * dq)) / (2 * h)

    # ----- URDF -----

    def urdf(self) -> str:
        """URDF text: cylinder links with their inertias, revolute pitch joints about y."""
        d = self.desc
        lines = [f'<?xml version="1.0"?>\n<robot name={quoteattr(d.name)}>']

        def link(name: str, mass: float, length: float, radius: float, center: tuple,
                 axis: str, inertia: tuple[float, float, float]) -> None:
            rpy = {"x": "0 1.5707963267948966 0", "y": "-1.5707963267948966 0 0"}[axis]
            xyz = " ".join(f"{v:.9g}" for v in center)
            ixx, iyy, izz = inertia
            lines.append(
                f"  <link name={quoteattr(name)}>\n"
                f'    <inertial><origin xyz="{xyz}" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
                f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" '
                f'izz="{izz:.9g}"/></inertial>\n'
                f'    <visual><origin xyz="{xyz}" rpy="{rpy}"/><geometry>'
                f'<cylinder radius="{radius:.9g}" length="{length:.9g}"/></geometry>'
                f'<material name="grey"><color rgba="0.6 0.6 0.65 1"/></material></visual>\n'
                f'    <collision><origin xyz="{xyz}" rpy="{rpy}"/><geometry>'
                f'<cylinder radius="{radius:.9g}" length="{length:.9g}"/></geometry>'
                f"</collision>\n  </link>"
            )

        def along(spec, axis: str) -> tuple[float, float, float]:
            a, t = spec.axial_inertia, spec.transverse_inertia
            return (a, t, t) if axis == "x" else (t, a, t)

        body = d.body
        center = (0.0, 0.0, 0.0) if d.body_base_point == "center" else (-body.length / 2, 0, 0)
        link(body.name, body.mass, body.length, body.radius, center, "x", along(body, "x"))
        links = {ll.link.name: ll for leg in d.legs for ll in leg.links}
        for frame in self.frames:
            if d.hip_link is not None and frame.name == d.hip_link.name:
                hip = d.hip_link
                link(hip.name, hip.mass, hip.length, hip.radius, (0, 0, 0), "y", along(hip, "y"))
            elif frame.name in links:
                spec = links[frame.name].link
                link(spec.name, spec.mass, spec.length, spec.radius, (spec.length / 2, 0, 0),
                     "x", along(spec, "x"))
            else:  # a foot: a massless point frame
                lines.append(f"  <link name={quoteattr(frame.name)}/>")
            xyz = " ".join(f"{v:.9g}" for v in frame.translation)
            if frame.joint:
                joint = links[frame.name].joint
                lo, hi = (joint.flexion_sign * v for v in joint.limit)
                lo, hi = min(lo, hi), max(lo, hi)
                lines.append(
                    f'  <joint name={quoteattr(joint.name)} type="revolute">'
                    f"<parent link={quoteattr(frame.parent)}/><child link={quoteattr(frame.name)}/>"
                    f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="0 1 0"/>'
                    f'<limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{d.motor.stall_torque:.9g}"'
                    f' velocity="{d.motor.no_load_speed:.9g}"/></joint>'
                )
            else:
                lines.append(
                    f'  <joint name={quoteattr(frame.name + "_fixed")} type="fixed">'
                    f"<parent link={quoteattr(frame.parent)}/><child link={quoteattr(frame.name)}/>"
                    f'<origin xyz="{xyz}" rpy="0 0 0"/></joint>'
                )
        lines.append("</robot>\n")
        return "\n".join(lines)
