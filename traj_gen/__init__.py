"""traj_gen: contact-implicit trajectory optimization of 3D legged robots (ROS 2 Jazzy)."""

__version__ = "0.1.0"
