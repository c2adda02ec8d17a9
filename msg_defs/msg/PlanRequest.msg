# What to plan. Zero or empty fields take the task's default (config/experiments/*.yaml).

# Robot description: a name from config/robots/ or a path to a robot YAML file.
string robot
string ROBOT_MONOPOD="monopod"
string ROBOT_BIPED="biped"

# Task; one of the TASK_* values.
string task
string TASK_MONOPOD_HOP="monopod-hop"
string TASK_STEADY_STATE="steady-state"
string TASK_ACCELERATION="acceleration"
string TASK_DECELERATION="deceleration"
string TASK_TURN="turn"

# Target average forward speed, m/s (biped tasks: 0.5 to 4.0). 0 = task default.
float64 target_speed

# Turn angle for TASK_TURN, deg; positive = right turn (clockwise seen from above),
# as in the thesis. Allowed magnitude: 22.5 to 90.
float64 turn_angle

# Friction model; one of the FRICTION_* values. Empty = task default ("cone").
string friction
string FRICTION_CONE="cone"
string FRICTION_PYRAMID="pyramid"

# Coulomb friction coefficient, dimensionless, > 0. 0 = task default.
float64 mu

# Number of collocation nodes N. 0 = task default.
uint32 nodes

# Random seeds for the initial guess, tried in order until one succeeds. Empty = task default.
int64[] seeds

# Final complementarity relaxation epsilon (the ladder goes 1e3, 1e2, ... down to it). 0 = 1e-4.
float64 final_eps

# Wall-time limit for the whole request, s. 0 = the planner's default.
float64 time_limit

# Solver backend: "auto" (or empty), "casadi", "pounce" or "ipopt".
string backend

# Task-specific extra parameters as a YAML mapping (docs/formulation.md, docs/tasks.md),
# e.g. "{flight_time: 0.15}" or "{apex_from: /path/steady.mcap}". Empty = none.
string extra_yaml
