# The contact state of one foot at one instant.

# Foot name from the robot description, e.g. "foot", "left_foot", "right_foot".
string foot

# Ground reaction force acting on the foot, world frame, N.
geometry_msgs/Vector3 force

# Foot position, world frame, m (z is the gap to the ground plane z = 0).
geometry_msgs/Point position

# Foot velocity, world frame, m/s.
geometry_msgs/Vector3 velocity

# True when the foot is within the contact height threshold of the ground or carries load.
bool in_contact

# True when the foot carries load and its tangential speed exceeds the slip threshold.
bool slipping
