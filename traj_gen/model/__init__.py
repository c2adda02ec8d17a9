"""Robot-model layer of traj_gen: robot files -> symbolic and numeric manipulator equations.

Pure Python (SymPy, NumPy, PyYAML); no ROS imports. Entry point: ``load_robot``.
See docs/model.md for the conventions.
"""

from traj_gen.model.description import RobotDescription, load_description, parse_description
from traj_gen.model.robot import JointLimit, LinkFrame, Robot, known_robots, load_robot

__all__ = [
    "JointLimit",
    "LinkFrame",
    "Robot",
    "RobotDescription",
    "known_robots",
    "load_description",
    "load_robot",
    "parse_description",
]
