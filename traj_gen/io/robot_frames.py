"""The TF tree and URDF of a robot, posed by the model's own kinematics.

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

There is one numeric kinematics, the model's (``Robot.link_frames``, ``foot_positions``,
``foot_velocities``: the code the equations of motion are built from). Everything posed in
the world here (the base, the feet) is read from it. What this module adds is the URDF's
parametrisation of the same tree: fixed joint origins taken from the description and
revolute joints about local y driven by the model's joint map ``S q`` -- exactly what a TF
consumer composes with the URDF. test_io_mcap composes the published tree and the URDF text
back into world poses and checks them against the model's link COMs and feet.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike

from traj_gen.model.description import JointSpec, LinkSpec, RobotDescription, load_description
from traj_gen.model.robot import THESIS_PITCH_ZERO, Robot, resolve_robot_file

WORLD_FRAME = "world"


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


def description(name: str) -> RobotDescription:
    """The description of a robot given by name (config/robots/<name>.yaml) or yaml path."""
    return load_description(resolve_robot_file(name))


def _revolute_y(angle: float) -> np.ndarray:
    """The rotation of a URDF revolute joint with axis (0 1 0) at ``angle``.

    This is the URDF's joint semantics (what a TF consumer applies to the joint's state), not
    a second forward kinematics: world poses are the model's.
    """
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class Frame:
    name: str
    parent: str
    joint: str  # joint name; "" for fixed or the floating base
    translation: tuple[float, float, float]  # in the parent frame, m (fixed part)


class RobotFrames:
    """The TF tree of a model robot: fixed joint origins, joint angles and world poses."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.desc = desc = robot.description
        self.coordinates = robot.coordinates
        self.base = desc.body.name
        self.frames = tuple(tree(desc))
        # Joint angle = the model's S row @ q (S = B^T: the joint torque map, transposed).
        self._joint_rows = dict(zip(robot.joints, robot.joint_relative_rates_matrix,
                                    strict=True))
        links = robot.links
        self._body_index = links.index(self.base)
        # A foot frame carries its leg's last link's rotation.
        self._foot_link_index = [links.index(leg.links[-1].link.name) for leg in desc.legs]

    # ----- per configuration -----

    def base_rotation(self, q: ArrayLike) -> np.ndarray:
        """R_body (3, 3), body frame -> world, from the model's link frames."""
        return self.robot.link_frames(q)[self._body_index].rotation

    def joint_matrix(self, names: tuple[str, ...]) -> np.ndarray:
        """(n_joints, nq) matrix S with joint angle = S q (so rates are S dq), rows by name."""
        return np.array([self._joint_rows[n] for n in names], dtype=float).reshape(
            len(names), len(self.coordinates))

    def local_transforms(self, q: ArrayLike) -> list[tuple[Frame, np.ndarray, np.ndarray]]:
        """(frame, translation in parent, rotation relative to parent) for every frame."""
        q = np.asarray(q, dtype=float)
        out = []
        for frame in self.frames:
            if frame.joint:
                rot = _revolute_y(float(self._joint_rows[frame.joint] @ q))
            else:
                rot = np.eye(3)
            out.append((frame, np.array(frame.translation), rot))
        return out

    def foot_rotations(self, q: ArrayLike) -> np.ndarray:
        """(n_feet, 3, 3) foot frame -> world: the last link of each leg, from the model."""
        links = self.robot.link_frames(q)
        return np.array([links[i].rotation for i in self._foot_link_index])

    def urdf(self) -> str:
        """URDF text of the robot (see ``urdf``)."""
        return urdf(self.desc)


def tree(desc: RobotDescription) -> list[Frame]:
    """The frames below the base, parents first: fixed joint origins from the description."""
    frames: list[Frame] = []
    if desc.hip_link is not None:
        frames.append(Frame(desc.hip_link.name, desc.body.name, "", (0.0, 0.0, 0.0)))
    for leg in desc.legs:
        parent, offset = desc.body.name, (0.0, float(leg.lateral_offset), 0.0)
        for ll in leg.links:
            frames.append(Frame(ll.link.name, parent, ll.joint.name, offset))
            parent, offset = ll.link.name, (ll.link.length, 0.0, 0.0)
        frames.append(Frame(leg.foot, parent, "", offset))
    return frames


def urdf_joint_range(d: RobotDescription, joint: JointSpec) -> tuple[float, float]:
    """The range (rad) of the URDF joint angle child - parent that (3.40) and the bounds allow.

    A relative limit maps directly. An absolute one (``hip_limit: absolute``) does not limit
    child - parent by itself; with both pitches inside their bounds the widest relative range
    is [child low - parent high, child high - parent low].
    """
    if joint.limit_reference == "absolute":
        c_lo, c_hi = d.bounds[joint.child_coordinate]
        p_lo, p_hi = d.bounds[joint.parent_coordinate]
        a_lo, a_hi = (v + THESIS_PITCH_ZERO for v in joint.limit)  # in our coordinates
        return max(a_lo, c_lo) - p_hi, min(a_hi, c_hi) - p_lo
    lo, hi = (joint.flexion_sign * v for v in joint.limit)
    return min(lo, hi), max(lo, hi)


def urdf(d: RobotDescription) -> str:
    """URDF text: cylinder links with their inertias, revolute pitch joints about y.

    From the description alone (publishing /robot_description needs no derivation). The joint
    origins are those of ``tree``; the link origins sit at the proximal joints, so a link's
    COM is its inertial origin (test_io_mcap checks both against the model).
    """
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

    def along(spec: LinkSpec, axis: str) -> tuple[float, float, float]:
        a, t = spec.axial_inertia, spec.transverse_inertia
        return (a, t, t) if axis == "x" else (t, a, t)

    body = d.body
    center = (0.0, 0.0, 0.0) if d.body_base_point == "center" else (-body.length / 2, 0, 0)
    link(body.name, body.mass, body.length, body.radius, center, "x", along(body, "x"))
    links = {ll.link.name: ll for leg in d.legs for ll in leg.links}
    for frame in tree(d):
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
            lo, hi = urdf_joint_range(d, joint)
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
