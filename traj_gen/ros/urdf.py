"""URDF text of a robot description (for /robot_description, rviz2 and Foxglove).

The URDF lives in traj_gen.io.robot_frames (pure, the same tree the recordings' TF carries,
whose poses come from the model); this module is the ROS layer's name for it.
"""

from __future__ import annotations

from traj_gen.io.robot_frames import description, urdf


def urdf_text(robot: str) -> str:
    """URDF of a robot given by name (config/robots/<name>.yaml) or by yaml path."""
    return urdf(description(robot))
