"""A narrow view of the model layer's robot: exactly what the optimizer reads, in one place.

The model layer (traj_gen.model) owns the robot; this adapter only normalises attribute
names (e.g. the joint-rate matrix) and units so the rest of optimize/ never guesses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

_RATE_MATRIX_NAMES = ("joint_relative_rates_matrix", "joint_rates_matrix", "relative_rates",
                      "S")


@dataclass
class RobotView:
    name: str
    coordinates: tuple[str, ...]
    joints: tuple[str, ...]
    feet: tuple[str, ...]
    total_mass: float  # kg
    gravity: float  # m/s^2
    bounds: dict[str, tuple[float, float]]  # SI
    joint_limits: list[tuple[str, np.ndarray, float, float]]  # (3.40) rows over q, rad
    stall_torque: float  # N m
    no_load_speed: float  # rad/s
    joint_rates_matrix: np.ndarray  # (n_joints, nq): omega = S dq
    q_rest: np.ndarray  # (nq,)
    source: Any  # the model layer's object

    def functions(self, lib: str) -> Any:
        return self.source.functions(lib)


def _name(obj: Any) -> str:
    return obj if isinstance(obj, str) else str(getattr(obj, "name", obj))


def robot_view(robot: Any) -> RobotView:
    """Wrap a model-layer robot (or return a RobotView unchanged)."""
    if isinstance(robot, RobotView):
        return robot
    desc = getattr(robot, "description", None)
    gravity = getattr(robot, "g", None) or getattr(desc, "gravity", None) or 9.81
    motor = robot.motor
    stall = getattr(motor, "stall_torque", None)
    speed = getattr(motor, "no_load_speed", None)
    if stall is None:  # a (stall, no-load) pair
        stall, speed = motor
    S = None
    for attr in _RATE_MATRIX_NAMES:
        S = getattr(robot, attr, None)
        if S is not None:
            break
    if S is None:
        # Torque tau_k does virtual work tau_k * d(rel_k), so B's column k is d(rel_k)/dq and
        # the joint's relative rate is omega = B^T dq.
        S = np.asarray(robot.B, dtype=float).T
    S = np.asarray(S() if callable(S) else S, dtype=float)
    limits = [(_name(n), np.asarray(row, dtype=float), float(lo), float(hi))
              for n, row, lo, hi in robot.joint_limits]
    return RobotView(
        name=str(getattr(robot, "name", getattr(desc, "name", "robot"))),
        coordinates=tuple(robot.coordinates),
        joints=tuple(_name(j) for j in robot.joints),
        feet=tuple(_name(f) for f in robot.feet),
        total_mass=float(robot.total_mass),
        gravity=float(gravity),
        bounds={k: (float(v[0]), float(v[1])) for k, v in dict(robot.bounds).items()},
        joint_limits=limits,
        stall_torque=float(stall),
        no_load_speed=float(speed),
        joint_rates_matrix=S,
        q_rest=np.asarray(getattr(robot, "q_rest", np.zeros(len(robot.coordinates))),
                          dtype=float),
        source=robot,
    )
