# What one epsilon-relaxation stage of a solve did.

# Seed of the initial guess this stage belongs to.
int64 seed

# Stage index within the ladder (0 = the first, eps = 1000) and the number of stages planned.
uint32 stage
uint32 stage_count

# Complementarity relaxation of this stage.
float64 eps

# Objective of this stage: "initialize", "time" or "torque".
string objective_name

# Solver status: "solved", "acceptable", "max_iter", "time_limit", "infeasible" or "error".
string status
bool success

uint32 iterations
float64 objective

# Largest constraint violation at the returned point (SI units of each constraint).
float64 constraint_violation

# Wall time of this stage and since the request started, s.
float64 wall_time
float64 elapsed
