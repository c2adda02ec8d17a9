"""Trajectory + robot model -> foot heights, foot speeds and a drawable skeleton (numpy only).

Foot positions and velocities come from the model layer's numpy functions
(``foot_positions(q)`` and ``foot_velocities(q, dq)``, flat and foot-major:
[x0, y0, z0, x1, ...], world frame, m and m/s), evaluated at every sample of the trajectory.
The ground is the plane z = 0, so a foot's height is its z and its tangential speed is the
norm of its horizontal velocity.

The skeleton (segment end points of every link, for drawing) is the model's kinematics too:
each link's cylinder axis placed by ``Robot.link_frames`` (COM and rotation), feet from
``foot_positions``. Only the link lengths and which axis is a cylinder's come from the
description.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # the model imports SymPy; analysis only needs the robot object it is given
    from traj_gen.model.robot import Robot

_CONFIG_ROBOTS = Path(__file__).resolve().parents[2] / "config" / "robots"


@dataclass(frozen=True)
class FootKinematics:
    positions: np.ndarray  # (M, F, 3) m, world frame
    velocities: np.ndarray  # (M, F, 3) m/s, world frame

    @property
    def heights(self) -> np.ndarray:
        """(M, F) m above the ground plane z = 0."""
        return self.positions[..., 2]

    @property
    def tangential_speeds(self) -> np.ndarray:
        """(M, F) m/s: the horizontal speed of each foot."""
        return np.hypot(self.velocities[..., 0], self.velocities[..., 1])


def model_functions(robot: Any) -> Any:
    """The object carrying ``foot_positions``/``foot_velocities``: the robot or its numpy set."""
    if hasattr(robot, "foot_positions") and hasattr(robot, "foot_velocities"):
        return robot
    functions = getattr(robot, "functions", None)
    if callable(functions):
        fns = functions("numpy")
        if hasattr(fns, "foot_positions"):
            return fns
    raise TypeError(f"{type(robot).__name__} has no numpy foot_positions/foot_velocities")


def foot_kinematics(traj: Any, robot: Any) -> FootKinematics:
    """Foot positions and velocities at every sample of ``traj``."""
    fns = model_functions(robot)
    n_feet = len(traj.feet)
    pos = np.array([np.asarray(fns.foot_positions(q), dtype=float).ravel() for q in traj.q])
    vel = np.array([np.asarray(fns.foot_velocities(q, dq), dtype=float).ravel()
                    for q, dq in zip(traj.q, traj.dq, strict=True)])
    m = len(traj.t)
    return FootKinematics(pos.reshape(m, n_feet, 3), vel.reshape(m, n_feet, 3))


def description(robot: Any, name: str | None = None) -> Any:
    """The robot's RobotDescription: ``robot.description``, or parsed from config/robots."""
    desc = getattr(robot, "description", None)
    if desc is not None and hasattr(desc, "legs"):
        return desc
    if hasattr(robot, "legs") and hasattr(robot, "body"):
        return robot  # already a description
    from traj_gen.model.description import load_description

    name = name or getattr(robot, "name", None)
    return load_description(_CONFIG_ROBOTS / f"{name}.yaml")


def gravity(robot: Any) -> float:
    """g (m/s^2) of the robot (its own or its description's; 9.81 if neither states it)."""
    # The model's Robot names g ``g`` (its ``gravity`` is the method G(q)); a description
    # or a plain object may carry a number called ``gravity``.
    for value in (getattr(robot, "g", None), getattr(robot, "gravity", None),
                  getattr(getattr(robot, "description", None), "gravity", None)):
        if isinstance(value, (int, float)):
            return float(value)
    return 9.81


def body_weight(robot: Any) -> float:
    """Total mass times g (N)."""
    mass = getattr(robot, "total_mass", None)
    if mass is None:
        mass = description(robot).total_mass
    return float(mass) * gravity(robot)


def leg_length(robot: Any) -> float:
    """Hip-to-foot distance with the leg straight (m): the sum of a leg's link lengths.

    The longest leg, should the legs differ (they do not for the monopod and biped: 0.4 m).
    """
    desc = description(robot)
    return float(max(sum(ll.link.length for ll in leg.links) for leg in desc.legs))


# ----- skeleton for drawing -----

@dataclass(frozen=True)
class Skeleton:
    """Segments to draw: names and, per sample, their end points (M, n_segments, 2, 3) m."""

    names: tuple[str, ...]
    segments: np.ndarray
    feet: np.ndarray  # (M, F, 3) m: the model's foot positions
    hips: np.ndarray  # (M, F, 3) m: where each leg joins the body


def skeleton(robot: Robot, q: np.ndarray) -> Skeleton:
    """End points of the body, hip link and every leg link at every sample of q (M, nq).

    Drawn from the model's own kinematics: each link is its cylinder axis (local x; the hip
    link's local y) through the COM of ``robot.link_frames``, and the feet are
    ``robot.foot_positions``. Segments run from local -length/2 to +length/2, so a leg link
    runs proximal -> distal, except an end-based body, which runs from its base point up.
    q is in the order of ``robot.coordinates``.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    desc = robot.description
    specs = desc.links
    names = tuple(robot.links)
    axes = [np.array([0.0, 1.0, 0.0]) if spec is desc.hip_link else np.array([1.0, 0.0, 0.0])
            for spec in specs]
    # Kept from the description-based drawing: an end-based body starts at its base point.
    body_from_base = desc.body_base_point == "end"
    first = [names.index(leg.links[0].link.name) for leg in desc.legs]  # proximal links
    segs = np.zeros((len(q), len(names), 2, 3))
    feet = np.zeros((len(q), len(desc.legs), 3))
    for k, qk in enumerate(q):
        for s_idx, (frame, spec, axis) in enumerate(zip(robot.link_frames(qk), specs, axes,
                                                        strict=True)):
            half = frame.rotation @ axis * (spec.length / 2)
            ends = (frame.position - half, frame.position + half)
            if s_idx == 0 and body_from_base:
                ends = ends[::-1]
            segs[k, s_idx] = ends
        feet[k] = robot.foot_positions(qk)
    hips = segs[:, first, 0].copy()
    return Skeleton(names, segs, feet, hips)
