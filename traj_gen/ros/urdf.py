"""URDF text of a robot description (for /robot_description, rviz2 and Foxglove).

The geometry lives in traj_gen.io.robot_frames (pure, shared with the TF tree the recordings
carry); this module is the ROS layer's name for it.
"""

from __future__ import annotations

from traj_gen.io.robot_frames import RobotFrames, description


def urdf_text(robot: str) -> str:
    """URDF of a robot given by name (config/robots/<name>.yaml) or by yaml path."""
    return RobotFrames(description(robot)).urdf()
