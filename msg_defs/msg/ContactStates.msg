# The contact state of every foot of a robot at one knot of a trajectory.

# stamp: when the trajectory starts (as in trajectory_msgs/JointTrajectory); frame_id: "world".
std_msgs/Header header

# Time of this knot from the start of the trajectory.
builtin_interfaces/Duration time_from_start

# One entry per foot, in the order of the robot description.
ContactState[] contacts
