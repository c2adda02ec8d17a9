"""Trajectory + robot model -> foot heights, foot speeds and a drawable skeleton (numpy only).

Foot positions and velocities come from the model layer's numpy functions
(``foot_positions(q)`` and ``foot_velocities(q, dq)``, flat and foot-major:
[x0, y0, z0, x1, ...], world frame, m and m/s), evaluated at every sample of the trajectory.
The ground is the plane z = 0, so a foot's height is its z and its tangential speed is the
norm of its horizontal velocity.

The skeleton (segment end points of every link, for drawing) is computed here from the robot
description with the conventions of docs/model.md: the base point p = (x, y, z), body
orientation Rz(psi) Rx(phi) Ry(theta), every link's axis its local x (pointing down at pitch
90 deg), leg links at absolute pitches, hips at the body's lateral offsets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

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

def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class Skeleton:
    """Segments to draw: names and, per sample, their end points (M, n_segments, 2, 3) m."""

    names: tuple[str, ...]
    segments: np.ndarray
    feet: np.ndarray  # (M, F, 3) m: the last point of every leg
    hips: np.ndarray  # (M, F, 3) m: where each leg joins the body


def skeleton(desc: Any, coordinates: tuple[str, ...], q: np.ndarray) -> Skeleton:
    """End points of the body, hip link and every leg link at every sample of q (M, nq)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    idx = {c: i for i, c in enumerate(coordinates)}
    x_hat = np.array([1.0, 0.0, 0.0])
    names = [desc.body.name] + ([desc.hip_link.name] if desc.hip_link is not None else [])
    names += [ll.link.name for leg in desc.legs for ll in leg.links]
    segs = np.zeros((len(q), len(names), 2, 3))
    feet = np.zeros((len(q), len(desc.legs), 3))
    hips = np.zeros_like(feet)
    for k, qk in enumerate(q):
        p0 = qk[[idx["x"], idx["y"], idx["z"]]]
        rzx = _rot_z(qk[idx["psi"]]) @ _rot_x(qk[idx["phi"]])
        body = rzx @ _rot_y(qk[idx["theta"]])
        axis = body @ x_hat * desc.body.length
        if desc.body_base_point == "center":
            rows = [(p0 - axis / 2, p0 + axis / 2)]
        else:  # the body protrudes upward from its lower end at the base point
            rows = [(p0, p0 - axis)]
        if desc.hip_link is not None:
            half = body @ np.array([0.0, desc.hip_link.length / 2, 0.0])
            rows.append((p0 - half, p0 + half))
        for f, leg in enumerate(desc.legs):
            joint = p0 + body @ np.array([0.0, leg.lateral_offset, 0.0])
            hips[k, f] = joint
            for ll in leg.links:
                end = joint + rzx @ _rot_y(qk[idx[ll.coordinate]]) @ x_hat * ll.link.length
                rows.append((joint, end))
                joint = end
            feet[k, f] = joint
        segs[k] = np.array(rows)
    return Skeleton(tuple(names), segs, feet, hips)
